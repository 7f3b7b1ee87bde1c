//! The depth matrix the model sees, values coloured like the depth map, with the
//! misalignment cursor on one cell. Every value keeps at least one decimal (`.54`, `1.49`,
//! `12.3`), so the depth rule's 1.5 m threshold stays readable; what does not fit scrolls
//! (the layout's `MatrixGeometry`).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::format::value_text;
use super::{block, message, rgb};
use crate::app::App;
use crate::depth_adapter::color_of;
use crate::layout::{Panel, inner};

/// Draws the matrix panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let (cols, rows) = app.matrix;
    let mut title = vec![(
        0,
        Span::raw(format!(
            " depth matrix {cols}×{rows} ({}) ",
            app.units().label()
        )),
    )];
    let body = inner(area);
    let depth = app.current_depth();
    let g = app.geometry().episode.as_ref().and_then(|e| e.matrix);
    if let (Some(Ok(d)), Some(g)) = (depth, g) {
        if let Some((c, r)) = app.cursor()
            && let (Some(v), Some(&(x, y))) = (
                d.matrix.get(r).and_then(|row| row.get(c)),
                d.points.get(r).and_then(|row| row.get(c)),
            )
        {
            let cell = Span::styled(
                format!(
                    "{} = {v:.2} @ px ({x}, {y}) ",
                    agrivln_claims::cell_label(r, c)
                ),
                t.text(t.cursor),
            );
            // The cell under the cursor is what the user is reading: in a narrow panel
            // the name gives way to it.
            if title[0].1.width() + cell.width() + 2 > area.width as usize {
                title[0].1 = Span::raw(format!(" {cols}×{rows} "));
            }
            title.push((0, cell));
        }
        if g.shown_rows < g.rows {
            title.push((
                3,
                Span::styled(
                    format!(
                        "rows {}–{}/{} ",
                        g.first_row + 1,
                        g.first_row + g.shown_rows,
                        g.rows
                    ),
                    t.dimmed(),
                ),
            ));
        }
        if g.shown_cols < g.cols {
            title.push((
                2,
                Span::styled(
                    format!(
                        "cols {}–{}/{} ",
                        g.first_col + 1,
                        g.first_col + g.shown_cols,
                        g.cols
                    ),
                    t.dimmed(),
                ),
            ));
        }
    }
    // The name gives way before the rows and columns shown do.
    let total: usize = title.iter().map(|(_, s)| s.width()).sum();
    if total + 2 > area.width as usize && title[0].1.content.starts_with(" depth matrix") {
        title[0].1 = Span::raw(format!(" {cols}×{rows} ({}) ", app.units().label()));
    }
    f.render_widget(
        block(
            t,
            super::fit_spans(title, area.width),
            app.view.zoom == Some(Panel::Matrix),
        ),
        area,
    );
    let d = match depth {
        _ if !app.has_depth() => {
            return message(
                f,
                body,
                t,
                "no depth source: start with --depth-dir DIR",
                false,
            );
        }
        None => return message(f, body, t, "loading…", false),
        Some(Err(e)) => return message(f, body, t, e, true),
        Some(Ok(d)) => d,
    };
    let Some(g) = g.filter(|g| g.shown_cols > 0 && g.shown_rows > 0) else {
        return message(f, body, t, "too small: z zooms this panel", false);
    };
    let cw = g.cell_w as usize;
    let cited = super::claims::cited_on_screen(app);
    let lines: Vec<Line> = d
        .matrix
        .iter()
        .enumerate()
        .skip(g.first_row)
        .take(g.shown_rows)
        .map(|(r, row)| {
            Line::from(
                row.iter()
                    .enumerate()
                    .skip(g.first_col)
                    .take(g.shown_cols)
                    .map(|(c, &v)| {
                        let on_cursor = app.cursor() == Some((c, r));
                        let marked = app.mode().mark().is_some_and(|m| m.cells.contains(&(c, r)));
                        match cited.get(&(c, r)) {
                            Some(&verdict) if !on_cursor && !marked => {
                                super::claims::cited_cell(app, v, cw, verdict)
                            }
                            _ => cell(app, v, d.lo, d.hi, cw, on_cursor, marked),
                        }
                    })
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    f.render_widget(Paragraph::new(lines).style(t.base()), body);
}

/// The footer while an object mark is named: what is typed, and what the keys do.
pub(crate) fn naming_line(app: &App, name: &str, cells: usize) -> Line<'static> {
    let t = &app.theme;
    // A mark that could not be saved says why here, beside the name kept for another try.
    let status = app
        .status
        .as_ref()
        .map(|s| Span::styled(format!(" {s} "), t.strong(t.warn)));
    Line::from_iter(status.into_iter().chain([
        Span::styled(
            format!(
                " object on {cells} marked cell{}: ",
                if cells == 1 { "" } else { "s" }
            ),
            t.strong(t.accent),
        ),
        Span::styled(format!("{}▏", agrivln_core::text::visible(name)), t.base()),
        Span::styled(
            "  enter saves the mark, esc goes back to the cells",
            t.dimmed(),
        ),
    ]))
}

/// One value; `marked`: in the object mark being made (`+`).
fn cell(
    app: &App,
    v: f32,
    lo: f32,
    hi: f32,
    cw: usize,
    on_cursor: bool,
    marked: bool,
) -> Span<'static> {
    let t = &app.theme;
    let sep = match (on_cursor, marked) {
        (true, _) => "▶",
        (false, true) => "+",
        _ => " ",
    };
    let s = format!("{sep}{}", value_text(v, cw.saturating_sub(1)));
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
    let style = Style::default().bg(rgb(c)).fg(contrast(app, c));
    if marked {
        return Span::styled(s, style.add_modifier(Modifier::BOLD | Modifier::UNDERLINED));
    }
    Span::styled(s, style)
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
