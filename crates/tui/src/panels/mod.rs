//! One file per panel; each draws from the app state and the frame's geometry alone
//! (`&App`, never changed here).

pub mod annotate;
pub mod browser;
pub mod claims;
pub mod dashboard;
pub(crate) mod depthmap;
pub mod format;
pub mod frame;
pub mod help;
pub mod matrix;
pub mod metrics;
pub mod subtasks;
pub mod thought;
pub mod timeline;

use ratatui::Frame;
use ratatui::layout::{Alignment, Rect};
use ratatui::style::Color;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, BorderType, Borders, Paragraph, Wrap};

use super::app::{App, Shown};
use super::images::Rendered;
use super::theme::Theme;

/// What a run panel says without `--run`.
pub(crate) const NO_RUN: &str = "no run: start with --run RUN";

/// ` · {run}` for the focused run in a panel title, nothing without runs.
pub(crate) fn run_suffix(app: &App) -> String {
    app.runs
        .get(app.view.run)
        .map(|r| format!(" · {}", crate::shown::line(&r.name)))
        .unwrap_or_default()
}

/// A panel title of `parts` joined by ` · ` in their order, for a panel `width` columns
/// wide: parts that do not fit are left out whole, the highest rank number first (rank 0
/// is always kept), so a title never ends in half a value ("· 2'", "3 clai").
pub(crate) fn fit_title(parts: &[(u8, Option<String>)], width: u16) -> String {
    let room = (width as usize).saturating_sub(4);
    let mut kept: Vec<(u8, &str)> = parts
        .iter()
        .filter_map(|(rank, p)| p.as_deref().map(|p| (*rank, p)))
        .collect();
    let len = |k: &[(u8, &str)]| -> usize {
        k.iter().map(|(_, p)| p.chars().count()).sum::<usize>() + 3 * k.len().saturating_sub(1) + 2
    };
    drop_to_fit(&mut kept, |k| len(k) <= room);
    let joined: Vec<&str> = kept.iter().map(|(_, p)| *p).collect();
    format!(" {} ", joined.join(" · "))
}

/// A title of styled `parts` for a panel `width` columns wide, leaving out whole parts
/// that do not fit, the highest rank number first (rank 0 is always kept).
pub(crate) fn fit_spans<'a>(mut parts: Vec<(u8, Span<'a>)>, width: u16) -> Line<'a> {
    let room = (width as usize).saturating_sub(2);
    drop_to_fit(&mut parts, |p| {
        p.iter().map(|(_, s)| s.width()).sum::<usize>() <= room
    });
    Line::from(parts.into_iter().map(|(_, s)| s).collect::<Vec<_>>())
}

/// Removes the part of the highest rank number (the last of equals) until `fits` says the
/// rest fits, or only rank-0 parts are left.
fn drop_to_fit<T>(parts: &mut Vec<(u8, T)>, fits: impl Fn(&[(u8, T)]) -> bool) {
    while !fits(parts) {
        let Some(worst) = parts
            .iter()
            .enumerate()
            .filter(|(_, (rank, _))| *rank > 0)
            .max_by_key(|(_, (rank, _))| *rank)
            .map(|(i, _)| i)
        else {
            break;
        };
        parts.remove(worst);
    }
}

/// A bordered panel block in the theme's colours.
pub fn block<'a>(theme: &Theme, title: impl Into<Line<'a>>, focused: bool) -> Block<'a> {
    Block::default()
        .borders(Borders::ALL)
        .border_type(BorderType::Rounded)
        .border_style(theme.text(if focused {
            theme.border_focus
        } else {
            theme.border
        }))
        .title(title.into().style(theme.strong(theme.title)))
        .style(theme.base())
}

/// A message centred in a panel: errors in the error colour, notes dimmed.
pub fn message(f: &mut Frame, area: Rect, theme: &Theme, text: &str, error: bool) {
    let style = if error {
        theme.text(theme.error)
    } else {
        theme.dimmed()
    };
    let lines = if area.height > 2 {
        vec![Line::default(); (area.height as usize - 1) / 2]
    } else {
        Vec::new()
    };
    let mut lines: Vec<Line> = lines;
    lines.extend(crate::shown::lines(text, style));
    f.render_widget(
        Paragraph::new(lines)
            .alignment(Alignment::Center)
            .wrap(Wrap { trim: true })
            .style(theme.base()),
        area,
    );
}

/// Draws an encoded picture at `rect`.
pub fn picture(f: &mut Frame, rect: Rect, img: &Rendered) {
    f.render_widget(
        ratatui_image::Image::new(&img.protocol).allow_clipping(true),
        rect,
    );
}

/// Outlines a cell rectangle with box characters in colour `c`, keeping each cell's
/// background (so on halfblocks the picture shows through beside the lines).
pub(crate) fn outline_cells(f: &mut Frame, r: Rect, c: Color) {
    outline_cells_in(f, r, c, LIGHT);
}

/// The box characters of an outline: corners ┌ ┐ └ ┘, then horizontal, vertical, and a
/// rectangle one cell wide and high.
type BoxChars = [&'static str; 7];
const LIGHT: BoxChars = ["┌", "┐", "└", "┘", "─", "│", "▣"];
/// Object marks keep apart from the cursor and the claims' outlines without colour too:
/// heavy lines for the mark being made, double ones for the saved marks.
pub(crate) const HEAVY: BoxChars = ["┏", "┓", "┗", "┛", "━", "┃", "■"];
pub(crate) const DOUBLE: BoxChars = ["╔", "╗", "╚", "╝", "═", "║", "◘"];

/// [`outline_cells`] drawn with the box characters `b`.
pub(crate) fn outline_cells_in(f: &mut Frame, r: Rect, c: Color, b: BoxChars) {
    if r.width == 0 || r.height == 0 {
        return;
    }
    let buf = f.buffer_mut();
    let (x1, y1) = (r.right() - 1, r.bottom() - 1);
    for y in r.y..=y1 {
        for x in r.x..=x1 {
            let edge_x = x == r.x || x == x1;
            let edge_y = y == r.y || y == y1;
            if !(edge_x || edge_y) {
                continue;
            }
            let sym = match (x == r.x, x == x1, y == r.y, y == y1) {
                _ if r.width == 1 && r.height == 1 => b[6],
                _ if r.width == 1 => b[5],
                _ if r.height == 1 => b[4],
                (true, _, true, _) => b[0],
                (_, true, true, _) => b[1],
                (true, _, _, true) => b[2],
                (_, true, _, true) => b[3],
                _ if edge_y => b[4],
                _ => b[5],
            };
            if let Some(cell) = buf.cell_mut((x, y)) {
                // The picture's upper half-block colour becomes the background, so the
                // line is drawn over what was there.
                if cell.symbol() == "▀" {
                    let fg = cell.fg;
                    cell.set_bg(fg);
                }
                cell.set_symbol(sym).set_fg(c);
            }
        }
    }
}

/// The cells of `img` covering depth pixels `(x0, y0, x1, y1)` of a `w × h` array.
pub(crate) fn patch_cells(img: Rect, patch: (u32, u32, u32, u32), dims: (usize, usize)) -> Rect {
    let (w, h) = (dims.0.max(1) as f64, dims.1.max(1) as f64);
    let cx0 = (patch.0 as f64 / w * img.width as f64).floor() as u16;
    let cy0 = (patch.1 as f64 / h * img.height as f64).floor() as u16;
    let cx1 =
        ((patch.2 as f64 / w * img.width as f64).ceil() as u16).clamp(cx0 + 1, img.width.max(1));
    let cy1 =
        ((patch.3 as f64 / h * img.height as f64).ceil() as u16).clamp(cy0 + 1, img.height.max(1));
    Rect::new(
        img.x + cx0.min(img.width.saturating_sub(1)),
        img.y + cy0.min(img.height.saturating_sub(1)),
        cx1 - cx0,
        cy1 - cy0,
    )
}

/// ` · loading 1'6` in an image panel's title while the current step's picture is being
/// made (the picture shown is then an earlier step's, named too).
pub(crate) fn loading_note(app: &App, p: super::layout::Panel) -> Option<String> {
    match app.image_shown(p) {
        Shown::Stale(_, k) => Some(format!("⟳ loading {} (showing {k}) ", app.key())),
        Shown::Loading => Some(format!("⟳ loading {} ", app.key())),
        _ => None,
    }
}

/// Draws an image panel's picture (the current one, or the last one while it loads), or
/// its error or loading line.
pub(crate) fn image_body(f: &mut Frame, app: &App, p: super::layout::Panel, body: Rect) {
    let t = &app.theme;
    let rect = app
        .geometry()
        .episode
        .as_ref()
        .and_then(|e| e.image(p))
        .unwrap_or_default();
    match app.image_shown(p) {
        Shown::Current(img) | Shown::Stale(img, _) => {
            picture(f, rect, img);
            if app.protocol == ratatui_image::picker::ProtocolType::Halfblocks {
                claims::outline_patches(f, app, rect);
                // Saved marks, then the one being made, then the cursor: what the next key
                // changes is drawn on top.
                let saved = app.marks_here().into_iter().flat_map(|(_, cells)| cells);
                let draft = app
                    .mode()
                    .mark()
                    .into_iter()
                    .flat_map(|d| d.cells.iter().copied());
                for (cells, colour, lines) in [
                    (saved.collect::<Vec<_>>(), t.ok, DOUBLE),
                    (draft.collect(), t.accent, HEAVY),
                ] {
                    for (c, r) in cells {
                        if let Some((patch, dims)) = app.cell_patch(c, r) {
                            outline_cells_in(f, patch_cells(rect, patch, dims), colour, lines);
                        }
                    }
                }
                if let Some((patch, dims)) = app.cursor_patch() {
                    outline_cells(f, patch_cells(rect, patch, dims), t.cursor);
                }
            }
        }
        Shown::Failed(e) => message(f, body, t, e, true),
        Shown::Loading => message(f, body, t, &format!("loading {}…", app.key()), false),
    }
}

/// `s` cut to `w` characters, ending in `…` when cut.
pub fn ellipsis(s: &str, w: usize) -> String {
    // What is cut is what is drawn: names and instructions come from the dataset.
    let s = &*crate::shown::line(s);
    if s.chars().count() <= w {
        return s.to_string();
    }
    if w == 0 {
        return String::new();
    }
    let mut out: String = s.chars().take(w - 1).collect();
    out.push('…');
    out
}

/// A colour as an RGB array (for colormap lookups drawn as cell colours).
pub fn rgb(c: [u8; 3]) -> Color {
    Color::Rgb(c[0], c[1], c[2])
}

#[cfg(test)]
mod title_tests {
    use super::fit_title;

    #[test]
    fn titles_leave_out_whole_parts_highest_rank_first() {
        let parts = [
            (0, Some("thought".to_string())),
            (2, Some("good-run".to_string())),
            (0, Some("0'4".to_string())),
            (1, Some("3 claims".to_string())),
        ];
        assert_eq!(
            fit_title(&parts, 60),
            " thought · good-run · 0'4 · 3 claims "
        );
        assert_eq!(fit_title(&parts, 34), " thought · 0'4 · 3 claims ");
        assert_eq!(fit_title(&parts, 20), " thought · 0'4 ");
        // Rank 0 stays, whatever the width.
        assert_eq!(fit_title(&parts, 5), " thought · 0'4 ");
    }
}
