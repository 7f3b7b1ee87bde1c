//! What the panels draw of the claims: cited cells on the matrix and their patches on the
//! frame and depth map, in the verdict's colour (the cursor's outline, reused).

use std::collections::HashMap;

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::Span;

use crate::claims::Verdict;
use crate::tui::app::App;
use crate::tui::panels::{outline_cells, patch_cells};

/// The verdict of each cell the focused run's claims cite at this step, when they cite
/// cells of the grid on screen (empty otherwise).
pub fn cited_on_screen(app: &App) -> HashMap<(usize, usize), Verdict> {
    if app.claims_grid_note().is_some() {
        return HashMap::new();
    }
    app.step_claims()
        .map(super::cell_verdicts)
        .unwrap_or_default()
}

/// A cited matrix cell: `◆` and the value in the verdict's colour, bold and underlined on
/// the panel's background, so it reads apart from the depth colours around it.
pub fn cited_cell(app: &App, v: f32, cw: usize, verdict: Verdict) -> Span<'static> {
    let t = &app.theme;
    let s = format!(
        "◆{}",
        crate::tui::panels::matrix::value_text(v, cw.saturating_sub(1))
    );
    Span::styled(
        s,
        Style::default()
            .fg(super::verdict_colour(t, verdict))
            .bg(t.bg)
            .add_modifier(Modifier::BOLD | Modifier::UNDERLINED),
    )
}

/// Outlines the patch of every cited cell on an image drawn at `rect` (halfblocks: the
/// outline is drawn over the picture's cells); mismatches last, so they stay on top.
pub fn outline_patches(f: &mut Frame, app: &App, rect: Rect) {
    let mut cells: Vec<((usize, usize), Verdict)> = cited_on_screen(app).into_iter().collect();
    // Severe verdicts sort first; draw them last.
    cells.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    for ((c, r), v) in cells {
        if let Some((patch, dims)) = app.cell_patch(c, r) {
            outline_cells(
                f,
                patch_cells(rect, patch, dims),
                super::verdict_colour(&app.theme, v),
            );
        }
    }
}
