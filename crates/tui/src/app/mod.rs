//! The viewer's state and the queries the panels ask of it. State changes only through
//! [`App::update`] (in `update.rs`), fed by `tui::input::map`; worker results and live-run
//! progress are applied in `results.rs` and `live.rs`; `prepare.rs` lays out the frame and
//! asks the workers for what it needs. Drawing (`tui::draw`, `tui::panels`) only reads.

mod annotate;
mod claims;
mod dashboard;
mod export;
mod live;
mod marks;
mod prepare;
mod results;
mod update;

use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use ratatui::layout::Rect;
use ratatui_image::FontSize;
use ratatui_image::picker::ProtocolType;

use super::data::{DepthSource, Episodes, RunData, RunEpisode};
use super::depth_adapter::{self, Units};
use super::domain::{self, Marker};
use super::images::{ByteLru, DepthInfo, ImageClient, ImageKey, Rendered, Source};
use super::keymap::KeyMap;
use super::layout::{Geometry, Panel};
use super::live::LiveRunner;
use super::mode::{Mode, Screen};
use super::theme::Theme;
use agrivln_core::episode::{Episode, EpisodeId, Place, TimeKey};
use agrivln_core::run::{EpisodeRun, Prediction, StopType};
use agrivln_eval::EpisodeScore;

pub use agrivln_depth::estimator::{DEPTH_HEIGHT, DEPTH_WIDTH};
pub use agrivln_synth::FRAME_SIZE;

/// A rectangle `(x0, y0, x1, y1)` in depth-array pixels, end exclusive.
pub(crate) type Patch = (u32, u32, u32, u32);

/// Field names a raw model reply may be stored under in predict.json.
pub(crate) const RAW_FIELDS: [&str; 3] = ["raw_reply", "raw", "reply"];

/// Playback speeds, in multiples of real time (one frame per 0.2 s at 1×).
pub(crate) const SPEEDS: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// Browser sort orders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sort {
    /// Scene, then number (dataset order).
    #[default]
    Id,
    /// Largest navigation error of the focused run first.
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

    /// Whether the order depends on a run's scores.
    pub(crate) fn by_run(self) -> bool {
        self == Sort::NeDesc
    }
}

/// The browser's filters, sort, search and selection (kept while an episode is open).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BrowserState {
    /// Only episodes the focused run failed (SR 0, or no folder for it).
    pub(crate) failed_only: bool,
    /// Only episodes the focused run ended by deviation.
    pub(crate) deviation_only: bool,
    /// Only episodes where the focused run's thoughts hold a claim mismatch.
    pub(crate) mismatch_only: bool,
    /// Only this scene.
    pub scene: Option<Place>,
    /// Only the episodes of the bar picked on the dashboard.
    pub pick: Option<super::dashboard::Pick>,
    /// The order.
    pub sort: Sort,
    /// Case-insensitive text the instruction must contain.
    pub search: String,
    /// Index into the filtered rows.
    pub selected: usize,
}

impl BrowserState {
    /// Resets every filter (search, dashboard pick, failed/deviation/mismatch, scene) and
    /// the selection with them; true when any was set.
    pub(crate) fn clear_filters(&mut self) -> bool {
        let cleared = BrowserState {
            sort: self.sort,
            selected: 0,
            ..BrowserState::default()
        };
        let any = BrowserState {
            selected: 0,
            ..self.clone()
        } != cleared;
        if any {
            *self = cleared;
        }
        any
    }
}

/// Which episode and step are in view, and how it plays.
#[derive(Debug, Clone, Default)]
pub struct ViewState {
    /// Index into the loaded episodes.
    pub episode: usize,
    /// The time keys stepped through.
    pub steps: Vec<TimeKey>,
    /// Index into `steps`.
    pub step: usize,
    pub(crate) playing: bool,
    /// Index into [`SPEEDS`].
    pub speed: usize,
    /// The focused run: the thought panel, the jumps, and the browser's filters and sort
    /// follow it.
    pub run: usize,
    /// Show the raw reply instead of the thought.
    pub raw: bool,
    /// Thought scroll, in lines.
    pub scroll: u16,
    /// The zoomed panel.
    pub zoom: Option<Panel>,
    /// The matrix scroll: first `(col, row)` asked for (the cursor keeps itself in view).
    pub(crate) matrix_scroll: (usize, usize),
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

/// The last image drawn of a source: its episode, step and size in cells, shown while the
/// next step's is being made.
type ShownImage = (EpisodeId, TimeKey, (u16, u16), Arc<Rendered>);

/// What the panel of an image shows now.
#[derive(Debug)]
pub(crate) enum Shown<'a> {
    /// The image of the current step.
    Current(&'a Rendered),
    /// An earlier step's image, while the current one is being made.
    Stale(&'a Rendered, TimeKey),
    /// Making it failed: the sentence to show.
    Failed(&'a str),
    /// Nothing yet.
    Loading,
}

/// Everything the viewer knows.
pub struct App {
    pub(crate) theme: Theme,
    /// Key bindings.
    pub(crate) keys: KeyMap,
    /// The dataset folder.
    pub(crate) root: PathBuf,
    pub(crate) episodes: Episodes,
    /// The runs given.
    pub(crate) runs: Vec<RunData>,
    /// Where depth comes from (and its units).
    depth: DepthSource,
    /// Depth matrix shape `(cols, rows)`.
    pub(crate) matrix: (usize, usize),
    /// The image protocol in use.
    pub(crate) protocol: ProtocolType,
    /// The font size images are encoded for.
    font: FontSize,
    /// Browser state.
    pub(crate) browser: BrowserState,
    /// The episode in view.
    pub(crate) view: ViewState,
    /// One line shown in the footer until the next key.
    pub(crate) status: Option<String>,
    /// Live steps per (run, episode).
    pub(crate) live: HashMap<(String, EpisodeId), LiveStep>,
    /// The live runner (`agrivln run` without `--headless`).
    pub(crate) runner: Option<LiveRunner>,
    /// Where the export key writes step figures (`tui::export`).
    figures: PathBuf,
    /// The dashboard's numbers and selection (`tui::dashboard`).
    pub(crate) dashboard: super::dashboard::Dashboard,
    /// The runs' depth claims and the label maps under the cursor (`tui::claims_view`).
    pub(crate) claims: super::claims_view::ClaimsState,
    /// The saved object marks of the episode in view (`app/marks.rs`).
    pub(crate) saved_marks: Option<marks::SavedMarks>,
    /// Something changed since the last draw.
    pub(crate) dirty: bool,
    /// Quit requested.
    pub(crate) quit: bool,
    /// The first help line shown when the help does not fit the terminal.
    pub(crate) help_scroll: usize,
    /// The signal that ended the viewer, if one did (see `AppEvent::Stop`).
    stopped_by: Option<(&'static str, u8)>,
    mode: Mode,
    geometry: Geometry,
    area: Rect,
    rendered: ByteLru<ImageKey, Result<Arc<Rendered>, String>>,
    depth_info: ByteLru<(EpisodeId, TimeKey), Result<Arc<DepthInfo>, String>>,
    shown: HashMap<Source, ShownImage>,
    images: ImageClient,
    pending: HashSet<ImageKey>,
    pending_depth: HashSet<(EpisodeId, TimeKey)>,
    visible: HashSet<ImageKey>,
    generation: u64,
}

/// What the app is built from (resolved once from the command line: `cli::view`).
pub struct AppConfig {
    /// The dataset folder.
    pub root: PathBuf,
    pub episodes: Episodes,
    pub runs: Vec<RunData>,
    pub depth: DepthSource,
    /// Matrix shape `(cols, rows)`.
    pub matrix: (usize, usize),
    pub theme: Theme,
    pub keys: KeyMap,
    pub protocol: ProtocolType,
    /// Font size images are encoded for.
    pub font: FontSize,
    /// A line for the status bar at start (which image protocol, and why).
    pub status: Option<String>,
}

impl App {
    /// A new app on the browser screen.
    pub fn new(cfg: AppConfig, images: ImageClient) -> App {
        App {
            theme: cfg.theme,
            keys: cfg.keys,
            root: cfg.root,
            episodes: cfg.episodes,
            runs: cfg.runs,
            depth: cfg.depth,
            matrix: cfg.matrix,
            protocol: cfg.protocol,
            font: cfg.font,
            browser: BrowserState::default(),
            view: ViewState {
                speed: 2,
                ..Default::default()
            },
            status: cfg.status,
            live: HashMap::new(),
            runner: None,
            claims: Default::default(),
            saved_marks: None,
            dashboard: Default::default(),
            figures: PathBuf::from(export::DEFAULT_DIR),
            dirty: true,
            quit: false,
            stopped_by: None,
            help_scroll: 0,
            mode: Mode::Browser { typing: false },
            geometry: Geometry::default(),
            area: Rect::new(0, 0, 80, 24),
            rendered: ByteLru::new(super::images::RENDERED_CACHE_BYTES),
            depth_info: ByteLru::new(16 << 20),
            shown: HashMap::new(),
            images,
            pending: HashSet::new(),
            pending_depth: HashSet::new(),
            visible: HashSet::new(),
            generation: 0,
        }
    }

    // ----- the state, read by the commands that open the viewer and by tests -----

    pub fn theme(&self) -> &Theme {
        &self.theme
    }

    /// The dataset's episodes.
    pub fn episodes(&self) -> &Episodes {
        &self.episodes
    }

    /// The runs shown, in column order.
    pub fn runs(&self) -> &[RunData] {
        &self.runs
    }

    /// The depth matrix shape asked for, `(cols, rows)` (the one on screen is the depth
    /// file's once it is read).
    pub fn matrix(&self) -> (usize, usize) {
        self.matrix
    }

    /// The browser's filters, sort, search and selection.
    pub fn browser(&self) -> &BrowserState {
        &self.browser
    }

    /// The episode in view and how it plays.
    pub fn view(&self) -> &ViewState {
        &self.view
    }

    /// The line shown in the footer, if any.
    pub fn status(&self) -> Option<&str> {
        self.status.as_deref()
    }

    /// Whether the user asked to quit.
    pub fn quit_requested(&self) -> bool {
        self.quit
    }

    /// What the `?` help lists now.
    pub(crate) fn help_lines(&self) -> Vec<crate::help_text::HelpLine> {
        crate::help_text::lines(
            &self.keys,
            self.mode.contexts(),
            self.screen(),
            self.runner.is_some(),
            !self.runs.is_empty(),
        )
    }

    /// The help lines one column shows on this terminal (inside the overlay's border).
    pub(crate) fn help_rows(&self) -> usize {
        self.area.height.saturating_sub(2) as usize
    }

    /// The signal that ended the viewer: how to say it, and the exit status it gives.
    pub fn stopped_by(&self) -> Option<(&'static str, u8)> {
        self.stopped_by
    }

    /// The live steps in progress, per (run, episode).
    pub fn live_steps(&self) -> &HashMap<(String, EpisodeId), LiveStep> {
        &self.live
    }

    /// The live runner, when one is attached.
    pub fn runner(&self) -> Option<&LiveRunner> {
        self.runner.as_ref()
    }

    /// Follows the live run: each new step is shown as it starts.
    pub fn follow_live(&mut self) {
        self.view.follow = true;
    }

    /// The live runner, handed over (to be shut down once the viewer is closed).
    pub fn take_runner(&mut self) -> Option<LiveRunner> {
        self.runner.take()
    }

    /// The export key writes its figures into `dir` from now on.
    pub fn write_figures_to(&mut self, dir: PathBuf) {
        self.figures = dir;
    }

    // ----- the mode and the layout -----

    /// What the viewer is doing.
    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    /// The screen under any overlay.
    pub fn screen(&self) -> Screen {
        self.mode.screen()
    }

    /// The misalignment cursor, when on.
    pub fn cursor(&self) -> Option<(usize, usize)> {
        self.mode.cursor()
    }

    /// The layout of the last frame (what was drawn, and what clicks hit).
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Units of depth values.
    pub(crate) fn units(&self) -> Units {
        self.depth.units
    }

    // ----- queries used by the panels -----

    /// The open episode.
    pub fn episode(&self) -> Option<&Episode> {
        self.episodes.loaded.get(self.view.episode)
    }

    /// The episode the browser's selection is on.
    pub(crate) fn selected_episode(&self) -> Option<&Episode> {
        let i = *self.browser_rows().get(self.browser.selected)?;
        self.episodes.loaded.get(i)
    }

    /// The current time key.
    pub fn key(&self) -> TimeKey {
        self.view
            .steps
            .get(self.view.step)
            .copied()
            .unwrap_or(TimeKey::ZERO)
    }

    /// The focused run's name.
    pub(crate) fn focused_run(&self) -> Option<&str> {
        self.runs.get(self.view.run).map(|r| r.name.as_str())
    }

    /// The files and score of run `i` for the open episode.
    pub fn run_episode(&self, i: usize) -> Option<(&EpisodeRun, &EpisodeScore)> {
        let id = self.episode()?.id;
        self.runs.get(i)?.get(id)
    }

    /// Why run `i` has nothing for the open episode, if it has nothing.
    pub(crate) fn run_problem(&self, i: usize) -> Option<String> {
        let id = self.episode()?.id;
        let run = self.runs.get(i)?;
        match run.episodes.get(&id) {
            None => Some(format!("{} has no folder for {id}", run.name)),
            Some(RunEpisode::Broken(e)) => Some(e.clone()),
            Some(_) => None,
        }
    }

    /// The prediction of run `i` at the current step, with its judge.
    pub(crate) fn prediction(&self, i: usize) -> Option<(&Prediction, Option<bool>)> {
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
    pub(crate) fn has_depth(&self) -> bool {
        self.episode()
            .is_some_and(|e| self.depth.locate(e, self.key()).is_some())
    }

    /// The depth of the current step: `None` while it loads or without a depth folder.
    pub fn current_depth(&self) -> Option<&Result<Arc<DepthInfo>, String>> {
        let id = self.episode()?.id;
        self.depth_info.peek(&(id, self.key()))
    }

    /// The sample points of the matrix: from the depth file when read, else A2A's geometry.
    pub(crate) fn sample_points(&self) -> (depth_adapter::SamplePoints, (usize, usize), usize) {
        if let Some(Ok(d)) = self.current_depth() {
            return (d.points.clone(), (d.width, d.height), d.step);
        }
        let (w, h) = (DEPTH_WIDTH, DEPTH_HEIGHT);
        let (c, r) = self.matrix;
        (
            depth_adapter::sample_points(w, h, c, r),
            (w, h),
            depth_adapter::sample_step(w, c),
        )
    }

    /// The matrix shape on screen: the depth file's when read, else the asked one.
    pub(crate) fn matrix_shape(&self) -> (usize, usize) {
        match self.current_depth() {
            Some(Ok(d)) => (d.matrix.first().map_or(0, Vec::len), d.matrix.len()),
            _ => self.matrix,
        }
    }

    /// The cursor's patch in depth-array pixels: `(x0, y0, x1, y1)` and the array size.
    pub(crate) fn cursor_patch(&self) -> Option<(Patch, (usize, usize))> {
        let (c, r) = self.cursor()?;
        self.cell_patch(c, r)
    }

    /// The patch of matrix cell `(c, r)` in depth-array pixels, and the array size.
    pub(crate) fn cell_patch(&self, c: usize, r: usize) -> Option<(Patch, (usize, usize))> {
        let (points, dims, step) = self.sample_points();
        let &(x, y) = points.get(r)?.get(c)?;
        let half = step / 2;
        let x0 = x.saturating_sub(half) as u32;
        let y0 = y.saturating_sub(half) as u32;
        Some(((x0, y0, x0 + step as u32, y0 + step as u32), dims))
    }

    /// The outline of matrix cell `(c, r)` on the images, for a mark drawn into them.
    pub(crate) fn cell_outline(&self, c: usize, r: usize) -> Option<super::images::Outline> {
        let ((x0, y0, x1, y1), (w, h)) = self.cell_patch(c, r)?;
        Some(super::images::Outline {
            x0,
            y0,
            x1,
            y1,
            of_w: w as u32,
            of_h: h as u32,
        })
    }

    /// The focused run's score of episode `id`, if it has one.
    fn focused_score(&self, id: EpisodeId) -> Option<&EpisodeScore> {
        self.runs.get(self.view.run)?.score(id)
    }

    /// Whether the focused run failed episode `id`: SR 0, or no folder for it (eval scores
    /// a missing episode as failed); one not scored yet is not counted until it is.
    fn focused_failed(&self, id: EpisodeId) -> bool {
        let Some(run) = self.runs.get(self.view.run) else {
            return true;
        };
        match run.episodes.get(&id) {
            None | Some(RunEpisode::Broken(_)) => true,
            Some(RunEpisode::Pending) => false,
            Some(_) => run.score(id).is_some_and(|s| s.sr == 0),
        }
    }

    /// The rows the browser shows, as indices into the loaded episodes. The failed and
    /// deviation filters and the NE sort follow the focused run.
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
            .filter(|(_, e)| !b.failed_only || self.focused_failed(e.id))
            .filter(|(_, e)| {
                !b.deviation_only
                    || self
                        .focused_score(e.id)
                        .is_some_and(|s| s.kind == StopType::Deviation)
            })
            .filter(|(_, e)| {
                !b.mismatch_only
                    || self
                        .claims
                        .mismatches(self.view.run, e.id)
                        .is_some_and(|n| n > 0)
            })
            .filter(|(_, e)| {
                b.pick
                    .is_none_or(|p| super::dashboard::admits(&self.runs, p, e, self.view.run))
            })
            .map(|(i, _)| i)
            .collect();
        let eps = &self.episodes.loaded;
        match b.sort {
            Sort::Id => {}
            Sort::NeDesc => rows.sort_by(|&a, &b| {
                let ne = |i: usize| self.focused_score(eps[i].id).map_or(-1.0, |s| s.ne);
                ne(b).total_cmp(&ne(a))
            }),
            Sort::Complexity => rows.sort_by_key(|&i| std::cmp::Reverse(eps[i].subtask_count())),
            Sort::Length => {
                rows.sort_by(|&a, &b| eps[b].stop_time().total_cmp(&eps[a].stop_time()))
            }
        }
        rows
    }

    /// Lines of notices under the browser's table: runs with episodes the dataset lacks,
    /// unloadable episodes.
    pub(crate) fn notices(&self) -> Vec<String> {
        let mut out = Vec::new();
        for r in &self.runs {
            if !r.unknown.is_empty() {
                let ids: Vec<String> = r.unknown.iter().map(ToString::to_string).collect();
                out.push(format!(
                    "run {}: {} episode{} not in the dataset: {}",
                    r.name,
                    ids.len(),
                    if ids.len() == 1 { "" } else { "s" },
                    ids.join(", ")
                ));
            }
        }
        for (id, e) in &self.episodes.broken {
            out.push(format!("{id} cannot be opened: {e}"));
        }
        out
    }

    /// The text of the thought panel below its header lines: the thought or the raw reply
    /// of the focused run at this step (`None` when it has no prediction here).
    pub(crate) fn thought_text(&self) -> Option<String> {
        let (p, _) = self.prediction(self.view.run)?;
        Some(if self.view.raw {
            RAW_FIELDS
                .iter()
                .find_map(|k| p.extra.get(*k))
                .map(|v| match v {
                    serde_json::Value::String(s) => s.clone(),
                    other => serde_json::to_string_pretty(other).unwrap_or_default(),
                })
                .unwrap_or_else(|| "(no raw reply stored in predict.json)".into())
        } else {
            p.thought.clone().unwrap_or_else(|| "(no thought)".into())
        })
    }

    /// The furthest the thought can scroll: its wrapped lines past the panel's height, so
    /// that `J` never scrolls a short thought away to a blank panel.
    pub(crate) fn thought_scroll_max(&self) -> u16 {
        let Some(r) = self
            .geometry
            .episode
            .as_ref()
            .and_then(|e| e.layout.get(Panel::Thought))
        else {
            return 0;
        };
        let body = super::layout::inner(r);
        let w = body.width.max(1) as usize;
        let text = self.thought_text().unwrap_or_default();
        // The action line, the state sentence and a blank line come first.
        let lines: usize = 3 + text
            .lines()
            .map(|l| l.chars().count().div_ceil(w).max(1))
            .sum::<usize>();
        lines.saturating_sub(body.height as usize) as u16
    }

    /// How long to wait for input before the next playback tick (`None`: no timer, so an
    /// idle viewer uses no CPU).
    pub(crate) fn tick_timeout(&self) -> Option<Duration> {
        (self.screen() == Screen::Episode && self.view.playing)
            .then(|| Duration::from_secs_f64(0.2 / SPEEDS[self.view.speed]))
    }

    /// Times of the focused run's predictions the judge marked wrong.
    pub(crate) fn disagreements(&self) -> Vec<f64> {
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

    /// The focused run's markers on the timeline, the same list the marker jumps use.
    pub fn markers(&self) -> Vec<Marker> {
        let Some(ep) = self.episode() else {
            return Vec::new();
        };
        domain::markers(ep, self.run_episode(self.view.run))
    }

    /// What the panel of an image shows: the current image, or the last one shown for this
    /// episode while the current one is being made (with the step it is of).
    pub(crate) fn image_shown(&self, p: Panel) -> Shown<'_> {
        let Some(ep) = self.episode() else {
            return Shown::Loading;
        };
        let Some(key) = self.image_key(ep, self.key(), p) else {
            return Shown::Loading;
        };
        match self.rendered.peek(&key) {
            Some(Ok(img)) => Shown::Current(img),
            Some(Err(e)) => Shown::Failed(e.as_str()),
            None => self
                .shown
                .get(&key.source)
                .filter(|(id, _, cells, _)| *id == ep.id && *cells == key.cells)
                .map_or(Shown::Loading, |(_, k, _, img)| Shown::Stale(img, *k)),
        }
    }

    /// The key of the image a panel shows at `key`.
    pub fn image_key(&self, ep: &Episode, key: TimeKey, p: Panel) -> Option<ImageKey> {
        let rect = self.geometry.episode.as_ref()?.image(p)?;
        if rect.width == 0 || rect.height == 0 {
            return None;
        }
        let marks = if self.protocol == ProtocolType::Halfblocks {
            Vec::new()
        } else {
            let mut m = self.claim_marks(ep.id, key);
            m.extend(self.object_marks(key));
            m
        };
        let outline = if self.protocol == ProtocolType::Halfblocks {
            // Halfblocks are overdrawn with box characters at draw time: no re-encode.
            None
        } else {
            self.cursor().and_then(|(c, r)| self.cell_outline(c, r))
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
            marks,
        })
    }

    /// Whether the encoded image for `key` is cached (benchmarks wait for it).
    #[cfg(any(test, feature = "test-support"))]
    pub fn has_image(&self, key: &ImageKey) -> bool {
        self.rendered.peek(key).is_some()
    }
}
