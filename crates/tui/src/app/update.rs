//! `App::update`: the one place the state changes in answer to the user.

use ratatui::layout::Rect;

use super::{App, SPEEDS};
use crate::action::{Action, Command};
use crate::event::AppEvent;
use crate::layout::Panel;
use crate::mode::{Mode, Overlay, Screen};
use agrivln_core::episode::Place;
use agrivln_core::run::Prediction;

impl App {
    /// Applies one event: input through `tui::input::map`, then [`App::update`]; worker
    /// results, ticks and live-run progress to their own handlers.
    pub fn handle_event(&mut self, ev: AppEvent) {
        match ev {
            AppEvent::Input(e) => {
                if let Some(a) = crate::input::map(&e, &self.mode, &self.geometry, &self.keys) {
                    self.update(a);
                }
            }
            AppEvent::Work(r) => self.receive(r),
            AppEvent::Scored((i, id, s)) => {
                if let Some(r) = self.runs.get_mut(i) {
                    r.set_score(id, s);
                    self.dashboard.stale = true;
                    self.dirty = true;
                }
            }
            AppEvent::Tick => self.tick(),
            AppEvent::Live(l) => self.live(l),
            AppEvent::Claims(c) => {
                self.claims.receive(c);
                self.dirty = true;
            }
            AppEvent::Stop(what, code) => {
                self.stopped_by = Some((what, code));
                self.quit = true;
            }
        }
    }

    /// Applies one action.
    pub fn update(&mut self, a: Action) {
        self.dirty = true;
        if let Action::Resize(w, h) = a {
            self.area = Rect::new(0, 0, w, h);
            return;
        }
        self.status = None;
        if a == Action::Command(Command::Quit) {
            self.quit = true;
            return;
        }
        if self.mode.overlay() == Some(Overlay::Dashboard) {
            match a {
                Action::Command(Command::Help) => self.push_overlay(Overlay::Help),
                Action::Command(Command::Back | Command::Dashboard) => self.pop_overlay(),
                Action::Command(c) if self.dashboard_command(c) => self.pop_overlay(),
                Action::ClickDashboard(x, y) if self.dashboard_click(x, y) => self.pop_overlay(),
                _ => {}
            }
            return;
        }
        if self.mode.overlay() == Some(Overlay::Help)
            && let Action::Command(c) = a
            && let Some(to) = self.help_scrolled(c)
        {
            self.help_scroll = to;
            return;
        }
        if let Some(o) = self.mode.overlay() {
            // An overlay takes the keys until it is closed.
            let closes = match a {
                Action::Command(Command::Help) => o == Overlay::Help,
                Action::Command(Command::Instruction) => o == Overlay::Instruction,
                Action::Command(Command::Back) => true,
                _ => false,
            };
            if closes {
                self.pop_overlay();
            }
            return;
        }
        match a {
            Action::Elsewhere(c, ctx) => {
                let keys = self.keys.describe_live(ctx.stack(), c);
                self.status = Some(format!("{keys} ({}) works {} only", c.help(), ctx.place()));
            }
            Action::Command(Command::Help) => self.push_overlay(Overlay::Help),
            Action::Command(Command::Instruction) => {
                let has = match self.screen() {
                    Screen::Browser => self.selected_episode().is_some(),
                    _ => self.episode().is_some(),
                };
                if has {
                    self.push_overlay(Overlay::Instruction);
                }
            }
            Action::Command(c @ (Command::RunLive | Command::PauseLive | Command::StopLive))
                if self.screen() != Screen::Annotate =>
            {
                self.live_key(c)
            }
            _ => match self.screen() {
                Screen::Browser => self.update_browser(a),
                Screen::Episode => self.update_episode(a),
                Screen::Annotate => self.update_annotate(a),
            },
        }
    }

    fn push_overlay(&mut self, o: Overlay) {
        if o == Overlay::Help {
            self.help_scroll = 0;
        }
        let under = std::mem::replace(&mut self.mode, Mode::Browser { typing: false });
        self.mode = Mode::Overlay(o, Box::new(under));
    }

    /// Where a scrolling command takes a help too long for the terminal; `None` for other
    /// commands.
    fn help_scrolled(&self, c: Command) -> Option<usize> {
        let rows = self.help_rows().max(1);
        let last = self.help_lines().len().saturating_sub(rows);
        let at = self.help_scroll.min(last);
        Some(match c {
            Command::Down | Command::StepForward => (at + 1).min(last),
            Command::Up | Command::StepBack => at.saturating_sub(1),
            Command::PageDown => (at + rows).min(last),
            Command::PageUp => at.saturating_sub(rows),
            Command::First => 0,
            Command::Last => last,
            _ => return None,
        })
    }

    fn pop_overlay(&mut self) {
        if let Mode::Overlay(_, under) =
            std::mem::replace(&mut self.mode, Mode::Browser { typing: false })
        {
            self.mode = *under;
        }
    }

    fn tick(&mut self) {
        if self.view.playing {
            if self.view.step + 1 < self.view.steps.len() {
                self.set_step(self.view.step + 1);
            } else {
                self.view.playing = false;
                self.dirty = true;
            }
        }
    }

    fn update_browser(&mut self, a: Action) {
        if let Mode::Browser { typing: true } = self.mode {
            match a {
                Action::Type(c) => self.browser.search.push(c),
                Action::Erase => {
                    self.browser.search.pop();
                }
                Action::Submit => self.mode = Mode::Browser { typing: false },
                Action::Cancel => {
                    self.browser.search.clear();
                    self.mode = Mode::Browser { typing: false };
                }
                _ => return,
            }
            self.browser.selected = 0;
            return;
        }
        let n = self.browser_rows().len();
        let page = self.geometry.browser.map_or(10, |b| b.shown).max(1);
        let last = n.saturating_sub(1);
        let b = &mut self.browser;
        let Action::Command(c) = a else {
            if let Action::ClickRow(i) = a
                && i < n
            {
                if i == b.selected {
                    self.open_selected();
                } else {
                    b.selected = i;
                }
            }
            return;
        };
        match c {
            Command::Up => b.selected = b.selected.saturating_sub(1),
            Command::Down => b.selected = (b.selected + 1).min(last),
            Command::PageUp => b.selected = b.selected.saturating_sub(page),
            Command::PageDown => b.selected = (b.selected + page).min(last),
            Command::First => b.selected = 0,
            Command::Last => b.selected = last,
            Command::FilterFailed => {
                b.failed_only = !b.failed_only;
                b.selected = 0;
            }
            Command::FilterDeviation => {
                b.deviation_only = !b.deviation_only;
                b.selected = 0;
            }
            Command::FilterMismatch => {
                b.mismatch_only = !b.mismatch_only;
                b.selected = 0;
            }
            Command::FilterScene => {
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
            Command::Sort => b.sort = b.sort.next(),
            Command::Search => self.mode = Mode::Browser { typing: true },
            Command::NextRun => self.next_run(),
            // Back clears every filter at once and says so; with none set, says what
            // would leave, and the selection stays where it is.
            Command::Back => {
                self.status = Some(if b.clear_filters() {
                    "filters cleared: every episode is listed".into()
                } else {
                    format!(
                        "no filter to clear; {} quits",
                        self.keys
                            .describe_live(&self.mode.contexts(), Command::Quit)
                    )
                });
            }
            Command::Dashboard => {
                self.open_dashboard();
                self.push_overlay(Overlay::Dashboard);
            }
            Command::Open => self.open_selected(),
            _ => {}
        }
    }

    fn next_run(&mut self) {
        if self.runs.is_empty() {
            self.status = Some("no run to focus: start with --run RUN".into());
            return;
        }
        self.view.run = (self.view.run + 1) % self.runs.len();
        self.view.scroll = 0;
        self.status = Some(format!(
            "focused run: {} (thought, jumps, filters and sort follow it)",
            self.runs[self.view.run].name
        ));
    }

    fn open_selected(&mut self) {
        if let Some(&i) = self.browser_rows().get(self.browser.selected) {
            self.open(i);
        }
    }

    /// Opens episode `i` (index into the loaded episodes) at its first step.
    pub fn open(&mut self, i: usize) {
        let Some(ep) = self.episodes.loaded.get(i) else {
            return;
        };
        // Only the episode in view has its run files in memory.
        let previous = self.episodes.loaded.get(self.view.episode).map(|e| e.id);
        for r in &mut self.runs {
            if let Some(p) = previous
                && p != ep.id
            {
                r.forget_files(p);
            }
            r.read_episode(ep);
        }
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
        self.view.matrix_scroll = (0, 0);
        self.mode = Mode::Episode {
            cursor: None,
            mark: None,
        };
        // Read afresh: `agrivln marks` may have changed them since the episode was last open.
        self.saved_marks = None;
        self.read_marks();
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
        if self.mode.typing() {
            return self.update_naming(a);
        }
        let last = self.view.steps.len().saturating_sub(1);
        let step = self.view.step;
        let (_, rows) = self.matrix_shape();
        let c = match a {
            Action::Command(c) => c,
            Action::PlaceCursor(c, r) => return self.set_cursor(Some((c, r))),
            Action::PickPoint(fx, fy) => {
                let (points, (w, h), _) = self.sample_points();
                let cell = crate::domain::nearest_cell(&points, fx * w as f64, fy * h as f64);
                if cell.is_some() {
                    self.set_cursor(cell);
                }
                return;
            }
            Action::Seek(t) => {
                self.view.follow = false;
                let s = self.view.steps.iter().position(|k| k.seconds() >= t - 1e-9);
                return self.set_step(s.unwrap_or(last));
            }
            Action::ScrollMatrix(d) => {
                let r = &mut self.view.matrix_scroll.1;
                *r = r
                    .saturating_add_signed(d as isize)
                    .min(rows.saturating_sub(1));
                return;
            }
            _ => return,
        };
        if matches!(
            c,
            Command::StepBack | Command::StepForward | Command::First | Command::Last
        ) {
            self.view.follow = false;
        }
        if self.cursor_command(c) {
            return;
        }
        match c {
            Command::Back => {
                if self.cursor_back() {
                } else if self.view.zoom.is_some() {
                    self.view.zoom = None;
                } else {
                    self.view.playing = false;
                    self.mode = Mode::Browser { typing: false };
                }
            }
            Command::StepBack => self.set_step(step.saturating_sub(1)),
            Command::StepForward => self.set_step((step + 1).min(last)),
            Command::First => self.set_step(0),
            Command::Last => self.set_step(last),
            Command::PlayPause => {
                self.view.playing = !self.view.playing;
                if self.view.playing && step == last {
                    self.set_step(0);
                }
            }
            Command::Slower => self.view.speed = self.view.speed.saturating_sub(1),
            Command::Faster => self.view.speed = (self.view.speed + 1).min(SPEEDS.len() - 1),
            Command::NextDisagreement | Command::PrevDisagreement => {
                let forward = c == Command::NextDisagreement;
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
            Command::NextMismatch | Command::PrevMismatch => {
                let forward = c == Command::NextMismatch;
                let times = match self.episode() {
                    Some(e) => self.claims.mismatch_times(self.view.run, e.id),
                    None => Vec::new(),
                };
                match self.jump(&times, forward) {
                    Some(s) => self.set_step(s),
                    None => {
                        self.status = Some(format!(
                            "no {} step with a claim mismatch",
                            if forward { "later" } else { "earlier" }
                        ))
                    }
                }
            }
            Command::NextMarker | Command::PrevMarker => {
                let forward = c == Command::NextMarker;
                let marks: Vec<f64> = self.markers().iter().map(|m| m.t).collect();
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
            Command::NextRun => self.next_run(),
            Command::ExportFigure => self.export_figure(),
            Command::ToggleRaw => {
                self.view.raw = !self.view.raw;
                self.view.scroll = 0;
            }
            Command::Zoom => {
                let order = Panel::ZOOM_ORDER;
                self.view.zoom = match self.view.zoom {
                    None => Some(order[0]),
                    Some(p) => order
                        .iter()
                        .position(|q| *q == p)
                        .and_then(|i| order.get(i + 1).copied()),
                };
            }
            Command::PageUp => self.view.scroll = self.view.scroll.saturating_sub(5),
            Command::PageDown => {
                self.view.scroll = self
                    .view
                    .scroll
                    .saturating_add(5)
                    .min(self.thought_scroll_max())
            }
            _ => {}
        }
    }

    /// The step of the nearest time in `times` after (or before) the current step. Each
    /// time stands for the first step at or after it (the step the timeline draws it on),
    /// so `m` and `M` visit the same steps, and a marker between two steps (a label stop at
    /// 8.051 s is the 8'2 frame) is never skipped nor stuck on.
    fn jump(&self, times: &[f64], forward: bool) -> Option<usize> {
        let steps = &self.view.steps;
        let cur = self.view.step;
        let step_of = |t: f64| {
            steps
                .iter()
                .position(|k| k.seconds() >= t - 1e-6)
                .unwrap_or(steps.len().saturating_sub(1))
        };
        let mut at: Vec<usize> = times.iter().map(|&t| step_of(t)).collect();
        at.sort_unstable();
        if forward {
            at.into_iter().find(|&s| s > cur)
        } else {
            at.into_iter().rev().find(|&s| s < cur)
        }
    }
}
