//! What the panels draw of the claims (`tui::claims_view` holds them): cited cells on the matrix and their patches on the
//! frame and depth map, in the verdict's colour (the cursor's outline, reused).

use std::collections::HashMap;

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::Span;

use super::format::value_text;
use super::{outline_cells, patch_cells};
use crate::action::Command;
use crate::app::App;
use crate::claims_view::verdict_colour;
use agrivln_claims::Verdict;
use agrivln_core::episode::EpisodeId;

/// The verdict of each cell the focused run's claims cite at this step, when they cite
/// cells of the grid on screen (empty otherwise).
pub(crate) fn cited_on_screen(app: &App) -> HashMap<(usize, usize), Verdict> {
    if app.claims_grid_note().is_some() {
        return HashMap::new();
    }
    app.step_claims()
        .map(crate::claims_view::cell_verdicts)
        .unwrap_or_default()
}

/// A cited matrix cell: `◆` and the value in the verdict's colour, bold and underlined on
/// the panel's background, so it reads apart from the depth colours around it.
pub(crate) fn cited_cell(app: &App, v: f32, cw: usize, verdict: Verdict) -> Span<'static> {
    let t = &app.theme;
    let s = format!("◆{}", value_text(v, cw.saturating_sub(1)));
    Span::styled(
        s,
        Style::default()
            .fg(verdict_colour(t, verdict))
            .bg(t.bg)
            .add_modifier(Modifier::BOLD | Modifier::UNDERLINED),
    )
}

/// Outlines the patch of every cited cell on an image drawn at `rect` (halfblocks: the
/// outline is drawn over the picture's cells); mismatches last, so they stay on top.
pub(crate) fn outline_patches(f: &mut Frame, app: &App, rect: Rect) {
    let mut cells: Vec<((usize, usize), Verdict)> = cited_on_screen(app).into_iter().collect();
    // Severe verdicts sort first; draw them last.
    cells.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    for ((c, r), v) in cells {
        if let Some((patch, dims)) = app.cell_patch(c, r) {
            outline_cells(
                f,
                patch_cells(rect, patch, dims),
                verdict_colour(&app.theme, v),
            );
        }
    }
}

/// `commands` with `c` inserted after `after` when the claims are analysed, so footers
/// offer the mismatch keys only where they do something.
pub(crate) fn with_hint(
    app: &App,
    commands: &[Command],
    after: Command,
    c: Command,
) -> Vec<Command> {
    let mut out = commands.to_vec();
    if app.claims.started() {
        let at = out
            .iter()
            .position(|x| *x == after)
            .map_or(out.len(), |i| i + 1);
        out.insert(at, c);
    }
    out
}

/// The browser's cell for episode `id`: steps with a mismatch in the focused run (`…` while
/// analysing, `!` when the episode or the run could not be analysed, `–` when the run has
/// no folder for it), and its colour.
pub(crate) fn count_cell(app: &App, id: EpisodeId) -> (String, Color) {
    let t = &app.theme;
    let run = app.view.run;
    let failed = app.claims.runs.get(run).is_some_and(|r| r.error.is_some())
        || matches!(app.claims.episode(run, id), Some(Err(_)));
    let no_folder = app
        .runs
        .get(run)
        .is_some_and(|r| !r.episodes.contains_key(&id));
    match app.claims.mismatches(run, id) {
        _ if no_folder => ("–".into(), t.dim),
        _ if failed => ("!".into(), t.warn),
        Some(0) => ("0".into(), t.dim),
        Some(n) => (n.to_string(), t.bad),
        None => ("…".into(), t.dim),
    }
}

/// The browser's header of the focused run's mismatch column.
pub(crate) const COLUMN: &str = "mism";
