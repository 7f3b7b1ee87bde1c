//! The viewer's state and how it changes: `handle_event` turns events into [`Action`]s and
//! applies them with `update`; `prepare` asks the image worker for what the next draw needs.
//! Drawing (`super::draw`) only reads this state.

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use ratatui::crossterm::event::{Event, KeyEventKind, MouseButton, MouseEvent, MouseEventKind};
use ratatui::layout::Rect;
use ratatui_image::FontSize;
use ratatui_image::picker::ProtocolType;

use super::action::Action;
use super::annotation::Annotation;
use super::data::{DepthSource, Episodes, RunData, RunEpisode, score};
use super::depth_adapter::{self, Units};
use super::event::{AppEvent, LiveEvent};
use super::images::{
    self, ByteLru, DepthInfo, ImageClient, ImageFrom, ImageKey, Job, Outline, Rendered, Source,
};
use super::keymap::{Context, Key, KeyMap};
use super::layout::{self, EpisodeLayout, Panel};
use super::live::LiveRunner;
use super::theme::Theme;
use crate::episode::{Episode, EpisodeId, Place, TimeKey};
use crate::eval::EpisodeScore;
use crate::run::{EpisodeRun, Prediction, StopType};

/// Width and height of A2A frames, and of the depth arrays they are resized to (§4).
pub const FRAME_SIZE: (u32, u32) = (1280, 720);
/// The depth array size the matrix geometry assumes before a depth file is read.
pub const DEPTH_SIZE: (usize, usize) = (640, 360);

/// A rectangle `(x0, y0, x1, y1)` in depth-array pixels, end exclusive.
pub type Patch = (u32, u32, u32, u32);

/// Playback speeds, in multiples of real time (one frame per 0.2 s at 1×).
pub const SPEEDS: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// Which screen is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Screen {
    /// The episode list.
    Browser,
    /// One episode.
    Episode,
    /// Annotation mode: one frame at a time, actions entered by hand.
    Annotate,
}

/// Browser sort orders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sort {
    /// Scene, then number (dataset order).
    Id,
    /// Largest navigation error of the first run first.
    NeDesc,
    /// High complexity first.
    Complexity,
    /// Longest episodes first.
    Length,
}

impl Sort {
    fn next(self) -> Sort {
        match self {
            Sort::Id => Sort::NeDesc,
            Sort::NeDesc => Sort::Complexity,
            Sort::Complexity => Sort::Length,
            Sort::Length => Sort::Id,
        }
    }

    /// Shown in the browser's title.
    pub fn label(self) -> &'static str {
        match self {
            Sort::Id => "id",
            Sort::NeDesc => "NE ↓",
            Sort::Complexity => "complexity",
            Sort::Length => "length",
        }
    }
}

/// The browser's filters, sort, search and selection.
#[derive(Debug, Clone)]
pub struct BrowserState {
    /// Only episodes some run failed (SR 0).
    pub failed_only: bool,
    /// Only episodes some run ended by deviation.
    pub deviation_only: bool,
    /// Only this scene.
    pub scene: Option<Place>,
    /// The order.
    pub sort: Sort,
    /// Case-insensitive text the instruction must contain.
    pub search: String,
    /// The search line is being typed.
    pub typing: bool,
    /// Index into the filtered rows.
    pub selected: usize,
}

/// The episode view's state.
#[derive(Debug, Clone, Default)]
pub struct ViewState {
    /// Index into the loaded episodes.
    pub episode: usize,
    /// The time keys stepped through.
    pub steps: Vec<TimeKey>,
    /// Index into `steps`.
    pub step: usize,
    /// Playing.
    pub playing: bool,
    /// Index into [`SPEEDS`].
    pub speed: usize,
    /// The run the thought panel and the jumps follow.
    pub run: usize,
    /// Show the raw reply instead of the thought.
    pub raw: bool,
    /// Thought scroll, in lines.
    pub scroll: u16,
    /// The zoomed panel.
    pub zoom: Option<Panel>,
    /// The misalignment cursor: matrix cell `(col, row)`.
    pub cursor: Option<(usize, usize)>,
    /// Follow the live run: each new step is shown as it starts.
    pub follow: bool,
}

/// A live step in progress.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LiveStep {
    /// The step.
    pub key: Option<TimeKey>,
    /// The reply so far.
    pub text: String,
}

/// Everything the viewer knows.
pub struct App {
    /// Colours.
    pub theme: Theme,
    /// Key bindings.
    pub keys: KeyMap,
    /// The dataset folder.
    pub root: PathBuf,
    /// Its episodes.
    pub episodes: Episodes,
    /// The runs given.
    pub runs: Vec<RunData>,
    /// Where depth comes from.
    pub depth: DepthSource,
    /// Units of depth values.
    pub units: Units,
    /// Depth matrix shape `(cols, rows)`.
    pub matrix: (usize, usize),
    /// The image protocol in use.
    pub protocol: ProtocolType,
    /// The font size images are encoded for.
    pub font: FontSize,
    /// Which screen.
    pub screen: Screen,
    /// Browser state.
    pub browser: BrowserState,
    /// Episode view state.
    pub view: ViewState,
    /// The help overlay is open.
    pub help: bool,
    /// Quit requested.
    pub quit: bool,
    /// One line shown in the footer until the next action.
    pub status: Option<String>,
    /// The terminal area of the last layout.
    pub area: Rect,
    /// Encoded images (bounded by bytes).
    pub rendered: ByteLru<ImageKey, Result<Arc<Rendered>, String>>,
    /// Depth matrices and ranges (bounded by bytes).
    pub depth_info: ByteLru<(EpisodeId, TimeKey), Result<Arc<DepthInfo>, String>>,
    /// The last image drawn per source, shown while the next one is being made.
    pub shown: HashMap<Source, (EpisodeId, Arc<Rendered>)>,
    /// Live steps per (run, episode).
    pub live: HashMap<(String, EpisodeId), LiveStep>,
    /// Annotation mode's session, when annotating.
    pub annotation: Option<Annotation>,
    /// The live runner (`agrivln run` without `--headless`).
    pub runner: Option<LiveRunner>,
    /// Something changed since the last draw.
    pub dirty: bool,
    images: ImageClient,
    pending: HashSet<ImageKey>,
    pending_depth: HashSet<(EpisodeId, TimeKey)>,
    visible: HashSet<ImageKey>,
    generation: u64,
}

/// What the app is built from.
pub struct AppConfig {
    /// The dataset folder.
    pub root: PathBuf,
    /// Its episodes.
    pub episodes: Episodes,
    /// Runs.
    pub runs: Vec<RunData>,
    /// Depth.
    pub depth: DepthSource,
    /// Matrix shape `(cols, rows)`.
    pub matrix: (usize, usize),
    /// Colours.
    pub theme: Theme,
    /// Keys.
    pub keys: KeyMap,
    /// Protocol.
    pub protocol: ProtocolType,
    /// Font size images are encoded for.
    pub font: FontSize,
}

impl App {
    /// A new app on the browser screen.
    pub fn new(cfg: AppConfig, images: ImageClient) -> App {
        let units = cfg.depth.units();
        App {
            theme: cfg.theme,
            keys: cfg.keys,
            root: cfg.root,
            episodes: cfg.episodes,
            runs: cfg.runs,
            depth: cfg.depth,
            units,
            matrix: cfg.matrix,
            protocol: cfg.protocol,
            font: cfg.font,
            screen: Screen::Browser,
            browser: BrowserState {
                failed_only: false,
                deviation_only: false,
                scene: None,
                sort: Sort::Id,
                search: String::new(),
                typing: false,
                selected: 0,
            },
            view: ViewState {
                speed: 2,
                ..Default::default()
            },
            help: false,
            quit: false,
            status: None,
            area: Rect::new(0, 0, 80, 24),
            rendered: ByteLru::new(images::RENDERED_CACHE_BYTES),
            depth_info: ByteLru::new(16 << 20),
            shown: HashMap::new(),
            live: HashMap::new(),
            annotation: None,
            runner: None,
            dirty: true,
            images,
            pending: HashSet::new(),
            pending_depth: HashSet::new(),
            visible: HashSet::new(),
            generation: 0,
        }
    }

    // ----- queries used by the panels -----

    /// The open episode.
    pub fn episode(&self) -> Option<&Episode> {
        self.episodes.loaded.get(self.view.episode)
    }

    /// The current time key.
    pub fn key(&self) -> TimeKey {
        self.view
            .steps
            .get(self.view.step)
            .copied()
            .unwrap_or(TimeKey::ZERO)
    }

    /// The files and score of run `i` for the open episode.
    pub fn run_episode(&self, i: usize) -> Option<(&EpisodeRun, &EpisodeScore)> {
        let id = self.episode()?.id;
        self.runs.get(i)?.get(id)
    }

    /// Why run `i` has nothing for the open episode, if it has nothing.
    pub fn run_problem(&self, i: usize) -> Option<String> {
        let id = self.episode()?.id;
        let run = self.runs.get(i)?;
        match run.episodes.get(&id) {
            None => Some(format!("{} has no folder for {id}", run.name)),
            Some(RunEpisode::Broken(e)) => Some(e.clone()),
            Some(RunEpisode::Loaded { .. }) => None,
        }
    }

    /// The prediction of run `i` at the current step, with its judge.
    pub fn prediction(&self, i: usize) -> Option<(&Prediction, Option<bool>)> {
        let (run, score) = self.run_episode(i)?;
        let key = self.key();
        let idx = run
            .predictions()
            .iter()
            .position(|p| p.key() == Some(key))?;
        Some((&run.predictions()[idx], score.judges.get(idx).copied()))
    }

    /// Whether the open episode has depth to show (a depth folder, or the exact depth of a
    /// synthetic episode).
    pub fn has_depth(&self) -> bool {
        self.episode()
            .is_some_and(|e| self.depth.locate(e, self.key()).is_some())
    }

    /// The depth of the current step: `None` while it loads or without a depth folder.
    pub fn current_depth(&self) -> Option<&Result<Arc<DepthInfo>, String>> {
        let id = self.episode()?.id;
        self.depth_info.peek(&(id, self.key()))
    }

    /// The sample points of the matrix: from the depth file when read, else A2A's geometry.
    pub fn sample_points(&self) -> (depth_adapter::SamplePoints, (usize, usize), usize) {
        if let Some(Ok(d)) = self.current_depth() {
            return (d.points.clone(), (d.width, d.height), d.step);
        }
        let (w, h) = DEPTH_SIZE;
        let (c, r) = self.matrix;
        (
            depth_adapter::sample_points(w, h, c, r),
            (w, h),
            depth_adapter::sample_step(w, c),
        )
    }

    /// The cursor's patch in depth-array pixels: `(x0, y0, x1, y1)` and the array size.
    pub fn cursor_patch(&self) -> Option<(Patch, (usize, usize))> {
        let (c, r) = self.view.cursor?;
        let (points, dims, step) = self.sample_points();
        let &(x, y) = points.get(r)?.get(c)?;
        let half = step / 2;
        let x0 = x.saturating_sub(half) as u32;
        let y0 = y.saturating_sub(half) as u32;
        Some(((x0, y0, x0 + step as u32, y0 + step as u32), dims))
    }

    /// The rows the browser shows, as indices into the loaded episodes.
    pub fn browser_rows(&self) -> Vec<usize> {
        let b = &self.browser;
        let needle = b.search.to_lowercase();
        let mut rows: Vec<usize> = self
            .episodes
            .loaded
            .iter()
            .enumerate()
            .filter(|(_, e)| b.scene.is_none_or(|s| e.place() == s))
            .filter(|(_, e)| needle.is_empty() || e.instruction().to_lowercase().contains(&needle))
            .filter(|(_, e)| {
                !b.failed_only
                    || self
                        .runs
                        .iter()
                        .any(|r| r.get(e.id).is_none_or(|(_, s)| s.sr == 0))
            })
            .filter(|(_, e)| {
                !b.deviation_only
                    || self.runs.iter().any(|r| {
                        r.get(e.id)
                            .is_some_and(|(_, s)| s.kind == StopType::Deviation)
                    })
            })
            .map(|(i, _)| i)
            .collect();
        let eps = &self.episodes.loaded;
        match b.sort {
            Sort::Id => {}
            Sort::NeDesc => rows.sort_by(|&a, &b| {
                let ne = |i: usize| {
                    self.runs
                        .first()
                        .and_then(|r| r.get(eps[i].id))
                        .map_or(-1.0, |(_, s)| s.ne)
                };
                ne(b).total_cmp(&ne(a))
            }),
            Sort::Complexity => rows.sort_by_key(|&i| std::cmp::Reverse(eps[i].subtask_count())),
            Sort::Length => {
                rows.sort_by(|&a, &b| eps[b].stop_time().total_cmp(&eps[a].stop_time()))
            }
        }
        rows
    }

    /// The contexts key lookups go through, most specific first.
    pub fn contexts(&self) -> Vec<Context> {
        match self.screen {
            Screen::Browser => vec![Context::Browser, Context::Global],
            Screen::Episode if self.view.cursor.is_some() => {
                vec![Context::Cursor, Context::Episode, Context::Global]
            }
            Screen::Episode => vec![Context::Episode, Context::Global],
            Screen::Annotate => vec![Context::Annotate, Context::Global],
        }
    }

    /// The layout of the episode view at the current size.
    pub fn episode_layout(&self) -> EpisodeLayout {
        match (&self.annotation, self.screen) {
            (Some(a), Screen::Annotate) => {
                layout::annotate(self.area, self.view.zoom.is_some(), a.show_depth, a.reveal)
            }
            _ => layout::episode(self.area, self.view.zoom, self.runs.len()),
        }
    }

    /// How long to wait for input before the next playback tick (`None`: no timer, so an
    /// idle viewer uses no CPU).
    pub fn tick_timeout(&self) -> Option<Duration> {
        (self.screen == Screen::Episode && self.view.playing)
            .then(|| Duration::from_secs_f64(0.2 / SPEEDS[self.view.speed]))
    }

    // ----- events -----

    /// Applies one event.
    pub fn handle_event(&mut self, ev: AppEvent) {
        match ev {
            AppEvent::Input(Event::Key(k)) if k.kind != KeyEventKind::Release => {
                self.status = None;
                if self.browser.typing && self.screen == Screen::Browser {
                    self.type_search(k.code);
                    return;
                }
                if self.screen == Screen::Annotate && self.typing_note() {
                    self.type_note(k);
                    return;
                }
                let action =
                    Key::from_event(&k).and_then(|key| self.keys.lookup(&self.contexts(), key));
                if self.screen == Screen::Annotate && action != Some(Action::Confirm) {
                    // Any key but the confirmation takes a pending STOP back, bound or not.
                    if self.cancel_pending_stop() {
                        return;
                    }
                }
                if let Some(a) = action {
                    self.update(a);
                }
            }
            AppEvent::Input(Event::Mouse(m)) => self.mouse(m),
            AppEvent::Input(Event::Resize(w, h)) => {
                self.area = Rect::new(0, 0, w, h);
                self.dirty = true;
            }
            AppEvent::Input(_) => {}
            AppEvent::ImageReady(key, r) => {
                self.pending.remove(&key);
                let bytes = r.as_ref().map_or(256, |x| x.bytes);
                if self.visible.contains(&key) {
                    self.dirty = true;
                }
                self.rendered.put(key, r, bytes);
            }
            AppEvent::DepthReady(id, key, r) => {
                self.pending_depth.remove(&(id, key));
                let bytes = r.as_ref().map_or(256, |d| {
                    d.matrix.len() * d.matrix.first().map_or(0, Vec::len) * 24 + 1024
                });
                if self.episode().map(|e| e.id) == Some(id) && self.key() == key {
                    self.dirty = true;
                }
                self.depth_info.put((id, key), r, bytes);
            }
            AppEvent::Tick => {
                if self.view.playing {
                    if self.view.step + 1 < self.view.steps.len() {
                        self.set_step(self.view.step + 1);
                    } else {
                        self.view.playing = false;
                        self.dirty = true;
                    }
                }
            }
            AppEvent::Live(l) => self.live(l),
        }
    }

    fn type_search(&mut self, code: ratatui::crossterm::event::KeyCode) {
        use ratatui::crossterm::event::KeyCode;
        match code {
            KeyCode::Char(c) => self.browser.search.push(c),
            KeyCode::Backspace => {
                self.browser.search.pop();
            }
            KeyCode::Enter => self.browser.typing = false,
            KeyCode::Esc => {
                self.browser.typing = false;
                self.browser.search.clear();
            }
            _ => {}
        }
        self.browser.selected = 0;
        self.dirty = true;
    }

    /// Applies one action.
    pub fn update(&mut self, a: Action) {
        self.dirty = true;
        if self.help && !matches!(a, Action::Help | Action::Back | Action::Quit) {
            return;
        }
        match a {
            Action::Quit => self.quit = true,
            Action::Help => self.help = !self.help,
            Action::RunLive | Action::PauseLive | Action::StopLive
                if self.screen != Screen::Annotate =>
            {
                self.live_key(a)
            }
            Action::Back => {
                if self.help {
                    self.help = false;
                } else if self.screen == Screen::Annotate {
                    self.annotate_back();
                } else if self.screen == Screen::Episode {
                    if self.view.cursor.is_some() {
                        self.view.cursor = None;
                    } else if self.view.zoom.is_some() {
                        self.view.zoom = None;
                    } else {
                        self.view.playing = false;
                        self.screen = Screen::Browser;
                    }
                } else if !self.browser.search.is_empty() {
                    self.browser.search.clear();
                }
            }
            _ => match self.screen {
                Screen::Browser => self.update_browser(a),
                Screen::Episode => self.update_episode(a),
                Screen::Annotate => self.update_annotate(a),
            },
        }
    }

    fn update_browser(&mut self, a: Action) {
        let n = self.browser_rows().len();
        let b = &mut self.browser;
        let page = self.area.height.saturating_sub(6).max(1) as usize;
        match a {
            Action::Up => b.selected = b.selected.saturating_sub(1),
            Action::Down => b.selected = (b.selected + 1).min(n.saturating_sub(1)),
            Action::PageUp => b.selected = b.selected.saturating_sub(page),
            Action::PageDown => b.selected = (b.selected + page).min(n.saturating_sub(1)),
            Action::First => b.selected = 0,
            Action::Last => b.selected = n.saturating_sub(1),
            Action::FilterFailed => {
                b.failed_only = !b.failed_only;
                b.selected = 0;
            }
            Action::FilterDeviation => {
                b.deviation_only = !b.deviation_only;
                b.selected = 0;
            }
            Action::FilterScene => {
                let places: Vec<Place> = Place::ALL
                    .into_iter()
                    .filter(|p| self.episodes.loaded.iter().any(|e| e.place() == *p))
                    .collect();
                b.scene = match b.scene {
                    None => places.first().copied(),
                    Some(s) => places
                        .iter()
                        .position(|p| *p == s)
                        .and_then(|i| places.get(i + 1).copied()),
                };
                b.selected = 0;
            }
            Action::Sort => b.sort = b.sort.next(),
            Action::Search => {
                b.typing = true;
            }
            Action::Open => {
                if let Some(&i) = self.browser_rows().get(self.browser.selected) {
                    self.open(i);
                }
            }
            _ => {}
        }
    }

    /// Opens episode `i` (index into the loaded episodes) at its first step.
    pub fn open(&mut self, i: usize) {
        let Some(ep) = self.episodes.loaded.get(i) else {
            return;
        };
        let mut steps = ep.step_keys();
        // Runs may hold predictions past the reference's loop (their frames may be absent:
        // the panels say so).
        for r in &self.runs {
            if let Some((run, _)) = r.get(ep.id) {
                steps.extend(run.predictions().iter().filter_map(Prediction::key));
            }
        }
        steps.sort();
        steps.dedup();
        self.view.episode = i;
        self.view.steps = steps;
        self.view.playing = false;
        self.view.scroll = 0;
        self.screen = Screen::Episode;
        self.set_step(0);
    }

    pub(super) fn set_step(&mut self, step: usize) {
        let step = step.min(self.view.steps.len().saturating_sub(1));
        if step != self.view.step || self.generation == 0 {
            self.view.scroll = 0;
        }
        self.view.step = step;
        self.generation += 1;
        self.dirty = true;
    }

    fn update_episode(&mut self, a: Action) {
        let last = self.view.steps.len().saturating_sub(1);
        let step = self.view.step;
        let (cols, rows) = self.sample_points_shape();
        if matches!(
            a,
            Action::StepBack | Action::StepForward | Action::First | Action::Last
        ) {
            self.view.follow = false;
        }
        match a {
            Action::StepBack => self.set_step(step.saturating_sub(1)),
            Action::StepForward => self.set_step((step + 1).min(last)),
            Action::First => self.set_step(0),
            Action::Last => self.set_step(last),
            Action::PlayPause => {
                self.view.playing = !self.view.playing;
                if self.view.playing && step == last {
                    self.set_step(0);
                }
            }
            Action::Slower => self.view.speed = self.view.speed.saturating_sub(1),
            Action::Faster => self.view.speed = (self.view.speed + 1).min(SPEEDS.len() - 1),
            Action::NextDisagreement | Action::PrevDisagreement => {
                let forward = a == Action::NextDisagreement;
                match self.jump(&self.disagreements(), forward) {
                    Some(s) => self.set_step(s),
                    None => {
                        self.status = Some(format!(
                            "no {} disagreement",
                            if forward { "later" } else { "earlier" }
                        ))
                    }
                }
            }
            Action::NextMarker | Action::PrevMarker => {
                let forward = a == Action::NextMarker;
                let marks: Vec<f64> = self.markers().iter().map(|m| m.0).collect();
                match self.jump(&marks, forward) {
                    Some(s) => self.set_step(s),
                    None => {
                        self.status = Some(format!(
                            "no {} marker",
                            if forward { "later" } else { "earlier" }
                        ))
                    }
                }
            }
            Action::NextRun if !self.runs.is_empty() => {
                self.view.run = (self.view.run + 1) % self.runs.len();
                self.view.scroll = 0;
            }
            Action::ToggleRaw => {
                self.view.raw = !self.view.raw;
                self.view.scroll = 0;
            }
            Action::Zoom => {
                let order = Panel::ZOOM_ORDER;
                self.view.zoom = match self.view.zoom {
                    None => Some(order[0]),
                    Some(p) => order
                        .iter()
                        .position(|q| *q == p)
                        .and_then(|i| order.get(i + 1).copied()),
                };
            }
            Action::Cursor => {
                self.view.cursor = match self.view.cursor {
                    Some(_) => None,
                    None => Some((cols / 2, rows / 2)),
                };
            }
            Action::CursorLeft | Action::CursorRight | Action::CursorUp | Action::CursorDown => {
                if let Some((c, r)) = self.view.cursor {
                    self.view.cursor = Some(match a {
                        Action::CursorLeft => (c.saturating_sub(1), r),
                        Action::CursorRight => ((c + 1).min(cols.saturating_sub(1)), r),
                        Action::CursorUp => (c, r.saturating_sub(1)),
                        _ => (c, (r + 1).min(rows.saturating_sub(1))),
                    });
                }
            }
            Action::PageUp => self.view.scroll = self.view.scroll.saturating_sub(5),
            Action::PageDown => self.view.scroll = self.view.scroll.saturating_add(5),
            _ => {}
        }
    }

    fn sample_points_shape(&self) -> (usize, usize) {
        let (p, _, _) = self.sample_points();
        (p.first().map_or(0, Vec::len), p.len())
    }

    /// The step index of the first time in `times` after (or before) the current time.
    fn jump(&self, times: &[f64], forward: bool) -> Option<usize> {
        let now = self.key().seconds();
        let eps = 1e-9;
        let target = if forward {
            times
                .iter()
                .copied()
                .filter(|t| *t > now + eps)
                .min_by(f64::total_cmp)
        } else {
            times
                .iter()
                .copied()
                .filter(|t| *t < now - eps)
                .max_by(f64::total_cmp)
        }?;
        // The first step at or after the target time.
        self.view
            .steps
            .iter()
            .position(|k| k.seconds() >= target - eps)
            .or(Some(self.view.steps.len().saturating_sub(1)))
    }

    /// Times of the focused run's predictions the judge marked wrong.
    pub fn disagreements(&self) -> Vec<f64> {
        let Some((run, score)) = self.run_episode(self.view.run) else {
            return Vec::new();
        };
        run.predictions()
            .iter()
            .zip(&score.judges)
            .filter(|(_, ok)| !**ok)
            .filter_map(|(p, _)| p.seconds())
            .collect()
    }

    /// Timeline markers of the focused run: `(time, label)`: the label stop, the verdict's
    /// stop, the start of the deviation window, and every predicted `[STOP]`.
    pub fn markers(&self) -> Vec<(f64, &'static str)> {
        let mut m = Vec::new();
        let Some(ep) = self.episode() else {
            return m;
        };
        m.push((ep.stop_time(), "label stop"));
        if let Some((run, score)) = self.run_episode(self.view.run) {
            match score.kind {
                StopType::ValidStop => m.push((score.stop_t, "predicted stop")),
                StopType::Deviation => {
                    m.push((deviation_window(score).0, "deviation window"));
                    m.push((score.stop_t, "deviation stop"));
                }
                StopType::NoStop => {}
            }
            for p in run.predictions().iter().filter(|p| p.is_stop()) {
                if let Some(t) = p.seconds() {
                    m.push((t, "[STOP]"));
                }
            }
        }
        m.sort_by(|a, b| a.0.total_cmp(&b.0));
        m
    }

    fn mouse(&mut self, m: MouseEvent) {
        match self.screen {
            // Annotators use the keys; a stray click must not change anything.
            Screen::Annotate => {}
            Screen::Browser => match m.kind {
                MouseEventKind::ScrollDown => self.update(Action::Down),
                MouseEventKind::ScrollUp => self.update(Action::Up),
                MouseEventKind::Down(MouseButton::Left) => {
                    // Rows start under the title, the border and the table header.
                    let first_row = self.area.y + 3;
                    if m.row >= first_row {
                        let top = super::panels::browser::scroll_top(self);
                        let i = top + (m.row - first_row) as usize;
                        if i < self.browser_rows().len() {
                            if i == self.browser.selected {
                                self.update(Action::Open);
                            } else {
                                self.browser.selected = i;
                                self.dirty = true;
                            }
                        }
                    }
                }
                _ => {}
            },
            Screen::Episode => {
                let l = self.episode_layout();
                let hit = l.hit(m.column, m.row);
                match (m.kind, hit) {
                    (MouseEventKind::ScrollDown, Some((Panel::Thought, _))) => {
                        self.update(Action::PageDown)
                    }
                    (MouseEventKind::ScrollUp, Some((Panel::Thought, _))) => {
                        self.update(Action::PageUp)
                    }
                    (MouseEventKind::ScrollDown, _) => self.update(Action::StepForward),
                    (MouseEventKind::ScrollUp, _) => self.update(Action::StepBack),
                    (MouseEventKind::Down(MouseButton::Left), Some((p, r))) => {
                        self.click(p, r, m.column, m.row)
                    }
                    _ => {}
                }
            }
        }
    }

    fn click(&mut self, p: Panel, r: Rect, x: u16, y: u16) {
        match p {
            Panel::Matrix => {
                if let Some(cell) = super::panels::matrix::cell_at(self, layout::inner(r), x, y) {
                    self.view.cursor = Some(cell);
                    self.dirty = true;
                }
            }
            Panel::Frame | Panel::DepthMap => {
                let img = self.image_rect(p, r);
                if img.width == 0 || x < img.x || y < img.y || x >= img.right() || y >= img.bottom()
                {
                    return;
                }
                // The centre of the clicked cell, as a fraction of the picture.
                let fx = (x - img.x) as f64 + 0.5;
                let fy = (y - img.y) as f64 + 0.5;
                let (points, (w, h), _) = self.sample_points();
                let px = fx / img.width as f64 * w as f64;
                let py = fy / img.height as f64 * h as f64;
                if let Some(cell) = nearest_cell(&points, px, py) {
                    self.view.cursor = Some(cell);
                    self.dirty = true;
                }
            }
            Panel::Timeline => {
                if let Some(t) = super::panels::timeline::time_at(self, layout::inner(r), x) {
                    let s = self.view.steps.iter().position(|k| k.seconds() >= t - 1e-9);
                    self.set_step(s.unwrap_or(self.view.steps.len().saturating_sub(1)));
                }
            }
            _ => {}
        }
    }

    /// Where the picture of an image panel is drawn.
    pub fn image_rect(&self, p: Panel, r: Rect) -> Rect {
        let mut inner = layout::inner(r);
        if p == Panel::DepthMap {
            // The colour bar takes the last line.
            inner.height = inner.height.saturating_sub(1);
        }
        let (w, h) = match p {
            Panel::DepthMap => self
                .current_depth()
                .and_then(|d| d.as_ref().ok())
                .map_or((DEPTH_SIZE.0 as u32, DEPTH_SIZE.1 as u32), |d| {
                    (d.width as u32, d.height as u32)
                }),
            _ => FRAME_SIZE,
        };
        layout::image_rect(inner, self.font, w, h)
    }

    fn live(&mut self, l: LiveEvent) {
        match l {
            LiveEvent::Notice { message } => self.status = Some(message),
            LiveEvent::StepStarted { run, episode, key } => {
                if self.screen == Screen::Episode && self.episode().map(|e| e.id) == Some(episode) {
                    if !self.view.steps.contains(&key) {
                        self.view.steps.push(key);
                        self.view.steps.sort();
                    }
                    let i = self.view.steps.iter().position(|k| *k == key).unwrap_or(0);
                    // Follow when asked to, or when the view was on the step just before.
                    if self.view.follow || self.view.step + 1 == i {
                        self.set_step(i);
                    }
                }
                self.live.insert(
                    (run, episode),
                    LiveStep {
                        key: Some(key),
                        text: String::new(),
                    },
                );
            }
            LiveEvent::Token { run, episode, text } => {
                self.live
                    .entry((run, episode))
                    .or_default()
                    .text
                    .push_str(&text);
            }
            LiveEvent::Idle { run, message } => {
                self.live.retain(|(r, _), _| *r != run);
                self.view.follow = false;
                self.status = Some(message);
                // R pressed while the run was stopping: start it now.
                if let Some(r) = self.runner.as_mut()
                    && let Some(ids) = r.on_idle()
                {
                    self.view.follow = self.screen == Screen::Episode;
                    let first = ids.first().map(ToString::to_string).unwrap_or_default();
                    self.status = Some(format!("{}: running {first}", r.name()));
                }
            }
            LiveEvent::StepFinished {
                run,
                episode,
                prediction,
                log,
                tokens,
            } => {
                self.live.remove(&(run.clone(), episode));
                let Some(ep) = self.episodes.loaded.iter().find(|e| e.id == episode) else {
                    return;
                };
                let idx = match self.runs.iter().position(|r| r.name == run) {
                    Some(i) => i,
                    None => {
                        self.runs.push(RunData {
                            name: run.clone(),
                            root: PathBuf::new(),
                            episodes: Default::default(),
                            unknown: Vec::new(),
                        });
                        self.runs.len() - 1
                    }
                };
                let key = prediction.key();
                // The first step seen of an episode: read what is on disk (its subtask list,
                // earlier steps), so scores are what `eval` will see. Later steps come
                // complete in their events; the UI thread does no file work for them.
                let root = self.runs[idx].root.clone();
                let known = matches!(
                    self.runs[idx].episodes.get(&episode),
                    Some(RunEpisode::Loaded { .. })
                );
                if !known {
                    let run = (!root.as_os_str().is_empty())
                        .then(|| EpisodeRun::load(&root.join(episode.to_string())).ok())
                        .flatten()
                        .unwrap_or_default();
                    let s = score(ep, &run);
                    self.runs[idx].episodes.insert(
                        episode,
                        RunEpisode::Loaded {
                            run: Box::new(run),
                            score: Box::new(s),
                        },
                    );
                }
                // The event's step replaces the same step read from disk.
                if let Some(RunEpisode::Loaded { run, score: s }) =
                    self.runs[idx].episodes.get_mut(&episode)
                {
                    let preds = run.predictions.get_or_insert_with(Vec::new);
                    preds.retain(|p| p.key().is_none() || p.key() != key);
                    preds.push(*prediction);
                    if let Some(l) = log {
                        let logs = run.log.get_or_insert_with(Vec::new);
                        logs.retain(|e| e.time != l.time);
                        logs.push(*l);
                    }
                    if let Some(t) = tokens {
                        let toks = run.tokens.get_or_insert_with(Vec::new);
                        toks.retain(|e| e.time != t.time);
                        toks.push(t);
                    }
                    **s = score(ep, run);
                }
                if let Some(k) = key
                    && self.episode().map(|e| e.id) == Some(episode)
                    && !self.view.steps.contains(&k)
                {
                    self.view.steps.push(k);
                    self.view.steps.sort();
                }
            }
        }
        self.dirty = true;
    }

    // ----- image requests -----

    /// Asks for the images and depth the next draw needs, plus neighbours of the current
    /// step, and remembers the terminal size.
    pub fn prepare(&mut self, area: Rect) {
        if area != self.area {
            self.area = area;
        }
        self.visible.clear();
        if self.screen == Screen::Browser {
            return;
        }
        let Some(ep) = self.episode().cloned() else {
            return;
        };
        let annotating_done = self
            .annotation
            .as_ref()
            .is_some_and(|a| a.session.current().is_none());
        if self.view.steps.is_empty() || annotating_done {
            return;
        }
        let l = self.episode_layout();
        let n = self.view.steps.len();
        let cur = self.view.step;
        let mut order = vec![cur];
        for d in 1..=images::PREFETCH {
            if cur + d < n {
                order.push(cur + d);
            }
            if cur >= d {
                order.push(cur - d);
            }
        }
        let (cols, rows) = self.matrix;
        for (i, &s) in order.iter().enumerate() {
            let key = self.view.steps[s];
            let urgent = i == 0;
            let depth = self.depth.locate(&ep, key);
            if let Some(depth) = depth.clone()
                && self.depth_info.peek(&(ep.id, key)).is_none()
                && self.pending_depth.insert((ep.id, key))
            {
                self.images.submit(Job::Depth {
                    episode: ep.id,
                    key,
                    depth,
                    cols,
                    rows,
                    generation: self.generation,
                    urgent,
                });
            }
            for p in [Panel::Frame, Panel::DepthMap] {
                let Some(r) = l.get(p) else { continue };
                let Some(ik) = self.image_key(&ep, key, p, r) else {
                    continue;
                };
                if urgent {
                    self.visible.insert(ik.clone());
                }
                if self.rendered.peek(&ik).is_some() || self.pending.contains(&ik) {
                    continue;
                }
                let from = match p {
                    Panel::Frame => ImageFrom::Frame(ep.frame_path(key)),
                    _ => match depth.clone() {
                        Some(d) => ImageFrom::Depth(d),
                        None => continue,
                    },
                };
                self.pending.insert(ik.clone());
                self.images.submit(Job::Image {
                    key: ik,
                    from,
                    cols,
                    rows,
                    generation: self.generation,
                    urgent,
                });
            }
        }
        // Remember what is on screen so the next step can show it until its own is ready.
        for p in [Panel::Frame, Panel::DepthMap] {
            let src = if p == Panel::Frame {
                Source::Frame
            } else {
                Source::DepthMap
            };
            if let Some(r) = l.get(p)
                && let Some(ik) = self.image_key(&ep, self.key(), p, r)
                && let Some(Ok(img)) = self.rendered.peek(&ik)
            {
                self.shown.insert(src, (ep.id, img.clone()));
            }
        }
    }

    /// The key of the image a panel shows at `key`.
    pub fn image_key(&self, ep: &Episode, key: TimeKey, p: Panel, r: Rect) -> Option<ImageKey> {
        let rect = self.image_rect(p, r);
        if rect.width == 0 || rect.height == 0 {
            return None;
        }
        let outline = if self.protocol == ProtocolType::Halfblocks {
            // Halfblocks are overdrawn with box characters at draw time: no re-encode.
            None
        } else {
            self.cursor_patch()
                .map(|((x0, y0, x1, y1), (w, h))| Outline {
                    x0,
                    y0,
                    x1,
                    y1,
                    of_w: w as u32,
                    of_h: h as u32,
                })
        };
        Some(ImageKey {
            episode: ep.id,
            key,
            source: if p == Panel::Frame {
                Source::Frame
            } else {
                Source::DepthMap
            },
            cells: (rect.width, rect.height),
            outline,
        })
    }
}

/// The deviation window `[t − 4 s, t]` of a deviation verdict, where the scan stood at
/// `t = stop_t + 2 s` (A2A.md §5.2b: stop_t = t − 2).
pub fn deviation_window(s: &EpisodeScore) -> (f64, f64) {
    let params = crate::eval::Params::default();
    let t = s.stop_t + 2.0;
    ((t - params.window).max(0.0), t)
}

/// The matrix cell whose sample point is nearest to `(px, py)`.
pub fn nearest_cell(
    points: &depth_adapter::SamplePoints,
    px: f64,
    py: f64,
) -> Option<(usize, usize)> {
    let mut best: Option<((usize, usize), f64)> = None;
    for (r, row) in points.iter().enumerate() {
        for (c, &(x, y)) in row.iter().enumerate() {
            let d = (x as f64 - px).powi(2) + (y as f64 - py).powi(2);
            if best.is_none_or(|(_, b)| d < b) {
                best = Some(((c, r), d));
            }
        }
    }
    best.map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_points_pick_the_nearest_cell() {
        let pts = depth_adapter::sample_points(640, 360, 16, 9);
        assert_eq!(nearest_cell(&pts, 0.0, 0.0), Some((0, 0)));
        assert_eq!(nearest_cell(&pts, 639.0, 359.0), Some((15, 8)));
        assert_eq!(nearest_cell(&pts, 61.0, 99.0), Some((1, 2)));
    }
}
