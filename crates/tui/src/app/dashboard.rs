//! The app's side of the dashboard (`tui::dashboard`): opening it on the runs' numbers,
//! making them again when scores arrive, and its keys.

use super::App;
use crate::dashboard::Dashboard;

impl App {
    /// Before a frame: the numbers made again when scores arrived while the dashboard is
    /// open (never while drawing).
    pub(crate) fn prepare_dashboard(&mut self) {
        if self.dashboard.stale && self.mode().has_overlay(crate::mode::Overlay::Dashboard) {
            self.open_dashboard();
        }
    }

    /// Opens the dashboard on the runs' numbers as they are now.
    pub(crate) fn open_dashboard(&mut self) {
        let keep = (self.dashboard.chart, self.dashboard.bar);
        self.dashboard = Dashboard::of(&self.runs, &self.episodes.loaded);
        (self.dashboard.chart, self.dashboard.bar) = keep;
    }

    /// A click on the dashboard at `(x, y)`: a bar is selected, the selected one picked as
    /// enter picks it (`true`: the browser now shows its episodes).
    pub(crate) fn dashboard_click(&mut self, x: u16, y: u16) -> bool {
        let Some((chart, bar)) =
            crate::dashboard_layout::bar_at(&self.dashboard, self.view.run, self.area, x, y)
        else {
            return false;
        };
        if (self.dashboard.chart, self.dashboard.bar[chart]) == (chart, bar) {
            return self.dashboard_command(crate::action::Command::Open);
        }
        self.dashboard.chart = chart;
        self.dashboard.bar[chart] = bar;
        false
    }

    /// A command on the dashboard; `true` when it picked a bar (the browser now shows its
    /// episodes, and the dashboard closes).
    pub(crate) fn dashboard_command(&mut self, c: crate::action::Command) -> bool {
        use crate::action::Command;
        match c {
            Command::Up => self.dashboard.step(-1, 0),
            Command::Down => self.dashboard.step(1, 0),
            Command::StepBack => self.dashboard.step(0, -1),
            Command::StepForward => self.dashboard.step(0, 1),
            Command::NextRun if !self.runs.is_empty() => {
                self.view.run = (self.view.run + 1) % self.runs.len();
            }
            Command::Open => {
                if self.runs.is_empty() {
                    self.status = Some("no run to filter by: start with --run RUN".into());
                    return false;
                }
                let Some(p) = self.dashboard.pick() else {
                    return false;
                };
                self.browser.pick = Some(p);
                self.browser.selected = 0;
                let n = self.browser_rows().len();
                self.status = Some(format!(
                    "{n} episode{} · {} (esc clears)",
                    if n == 1 { "" } else { "s" },
                    p.describe(self.focused_run().unwrap_or("no run"))
                ));
                return true;
            }
            _ => {}
        }
        false
    }
}
