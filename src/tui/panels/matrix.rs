//! The depth matrix the model sees, values coloured like the depth map, with the
//! misalignment cursor on one cell.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{block, message, rgb};
use crate::tui::app::App;
use crate::tui::depth_adapter::color_of;
use crate::tui::layout::{Panel, inner};

/// Widest cell: a separator and `99.99`.
const MAX_CELL: u16 = 6;

/// Draws the matrix panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let (cols, rows) = app.matrix;
    let mut title = vec![Span::raw(format!(
        " depth matrix {cols}×{rows} ({}) ",
        app.units.label()
    ))];
    let body = inner(area);
    let depth = app.current_depth();
    let (first, shown) = visible_rows(app, body.height);
    if let Some(Ok(d)) = depth {
        let n = d.matrix.len();
        if shown < n {
            title.push(Span::styled(
                format!("rows {}–{} of {n} ", first + 1, first + shown),
                t.dimmed(),
            ));
        }
        if let Some((c, r)) = app.view.cursor
            && let (Some(v), Some(&(x, y))) = (
                d.matrix.get(r).and_then(|row| row.get(c)),
                d.points.get(r).and_then(|row| row.get(c)),
            )
        {
            title.push(Span::styled(
                format!("[{c},{r}] = {v:.2} @ ({x}, {y}) "),
                t.text(t.cursor),
            ));
        }
    }
    f.render_widget(
        block(t, Line::from(title), app.view.zoom == Some(Panel::Matrix)),
        area,
    );
    let d = match depth {
        _ if !app.has_depth() => {
            return message(f, body, t, "no depth source: start with --depth DIR", false);
        }
        None => return message(f, body, t, "loading…", false),
        Some(Err(e)) => return message(f, body, t, e, true),
        Some(Ok(d)) => d,
    };
    let ncols = d.matrix.first().map_or(0, Vec::len).max(1) as u16;
    let cw = (body.width / ncols).clamp(1, MAX_CELL) as usize;
    let lines: Vec<Line> = d
        .matrix
        .iter()
        .enumerate()
        .skip(first)
        .take(shown)
        .map(|(r, row)| {
            Line::from(
                row.iter()
                    .enumerate()
                    .map(|(c, &v)| {
                        let on_cursor = app.view.cursor == Some((c, r));
                        cell(app, v, d.lo, d.hi, cw, on_cursor)
                    })
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    f.render_widget(Paragraph::new(lines).style(t.base()), body);
}

fn cell(app: &App, v: f32, lo: f32, hi: f32, cw: usize, on_cursor: bool) -> Span<'static> {
    let t = &app.theme;
    let text = match cw {
        6.. => format!("{v:>5.2}"),
        5 => format!("{v:>4.1}"),
        3 | 4 => format!("{:>w$.0}", v, w = cw - 1),
        _ => String::new(),
    };
    let sep = if on_cursor { "▶" } else { " " };
    let s = if cw <= 1 {
        if on_cursor {
            "▶".to_string()
        } else {
            " ".to_string()
        }
    } else {
        format!("{sep}{text}")
    };
    if on_cursor {
        return Span::styled(
            s,
            Style::default()
                .fg(t.cursor)
                .bg(t.bg)
                .add_modifier(Modifier::BOLD | Modifier::UNDERLINED),
        );
    }
    let c = color_of(v, lo, hi);
    Span::styled(s, Style::default().bg(rgb(c)).fg(contrast(app, c)))
}

/// The theme's text or background colour, whichever reads better on `c`.
fn contrast(app: &App, c: [u8; 3]) -> Color {
    let lum = |c: Color| match c {
        Color::Rgb(r, g, b) => 0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64,
        _ => 128.0,
    };
    let l = lum(rgb(c));
    let (fg, bg) = (app.theme.fg, app.theme.bg);
    if (lum(fg) - l).abs() >= (lum(bg) - l).abs() {
        fg
    } else {
        bg
    }
}

/// The first matrix row shown and how many fit in `height` lines, keeping the cursor in
/// view.
pub fn visible_rows(app: &App, height: u16) -> (usize, usize) {
    let rows = match app.current_depth() {
        Some(Ok(d)) => d.matrix.len(),
        _ => app.matrix.1,
    };
    let shown = rows.min(height as usize);
    let cursor = app.view.cursor.map_or(0, |(_, r)| r);
    let first = if shown == 0 {
        0
    } else {
        cursor.saturating_sub(shown - 1).min(rows - shown)
    };
    (first, shown)
}

/// The matrix cell under terminal cell `(x, y)` of the panel's inside.
pub fn cell_at(app: &App, body: Rect, x: u16, y: u16) -> Option<(usize, usize)> {
    if x < body.x || y < body.y || x >= body.right() || y >= body.bottom() {
        return None;
    }
    let Some(Ok(d)) = app.current_depth() else {
        return None;
    };
    let ncols = d.matrix.first().map_or(0, Vec::len);
    let cw = (body.width / ncols.max(1) as u16).clamp(1, MAX_CELL);
    let c = ((x - body.x) / cw) as usize;
    let (first, shown) = visible_rows(app, body.height);
    let r = first + (y - body.y) as usize;
    (c < ncols && r < first + shown).then_some((c, r))
}
