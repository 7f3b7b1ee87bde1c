//! The depth matrix the model sees, values coloured like the depth map, with the
//! misalignment cursor on one cell. Every value keeps at least one decimal (`.54`, `1.49`,
//! `12.3`), so the depth rule's 1.5 m threshold stays readable; what does not fit scrolls
//! (the layout's `MatrixGeometry`).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{block, message, rgb};
use crate::app::App;
use crate::depth_adapter::color_of;
use crate::layout::{Panel, inner};

/// Draws the matrix panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let (cols, rows) = app.matrix;
    let mut title = vec![Span::raw(format!(
        " depth matrix {cols}×{rows} ({}) ",
        app.units().label()
    ))];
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
            title.push(Span::styled(
                format!("[{c},{r}] = {v:.2} @ ({x}, {y}) "),
                t.text(t.cursor),
            ));
        }
        if g.shown_rows < g.rows {
            title.push(Span::styled(
                format!(
                    "rows {}–{}/{} ",
                    g.first_row + 1,
                    g.first_row + g.shown_rows,
                    g.rows
                ),
                t.dimmed(),
            ));
        }
        if g.shown_cols < g.cols {
            title.push(Span::styled(
                format!(
                    "cols {}–{}/{} ",
                    g.first_col + 1,
                    g.first_col + g.shown_cols,
                    g.cols
                ),
                t.dimmed(),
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
                        match cited.get(&(c, r)) {
                            Some(&verdict) if !on_cursor => {
                                super::claims::cited_cell(app, v, cw, verdict)
                            }
                            _ => cell(app, v, d.lo, d.hi, cw, on_cursor),
                        }
                    })
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    f.render_widget(Paragraph::new(lines).style(t.base()), body);
}

/// A value in `w` characters with at least one decimal where any fits: `12.34`/`1.54` in 5,
/// `1.54`/`12.3` in 4, and `.54`/`1.5` in 3 (whole metres only from 10 m up, far beyond any
/// threshold).
pub fn value_text(v: f32, w: usize) -> String {
    if !v.is_finite() {
        return format!("{:>w$}", "nan");
    }
    let mut forms = vec![format!("{v:.2}")];
    if (0.0..1.0).contains(&v) {
        // `.54`: the leading zero gives way to the second decimal.
        forms.push(format!("{v:.2}")[1..].to_string());
    }
    forms.push(format!("{v:.1}"));
    forms.push(format!("{v:.0}"));
    let s = forms
        .into_iter()
        .find(|f| f.chars().count() <= w)
        .unwrap_or_else(|| format!("{v:.0}"));
    format!("{s:>w$}")
}

fn cell(app: &App, v: f32, lo: f32, hi: f32, cw: usize, on_cursor: bool) -> Span<'static> {
    let t = &app.theme;
    let sep = if on_cursor { "▶" } else { " " };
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

#[cfg(test)]
mod tests {
    use super::value_text;

    #[test]
    fn values_keep_a_decimal_at_every_width() {
        // The depth rule's threshold is 1.5 m: 1.49 and 1.54 must not both read "1".
        assert_eq!(value_text(1.49, 5), " 1.49");
        assert_eq!(value_text(0.54, 4), "0.54");
        assert_eq!(value_text(1.54, 4), "1.54");
        assert_eq!(value_text(12.34, 4), "12.3");
        assert_eq!(value_text(12.34, 5), "12.34");
        assert_eq!(value_text(60.0, 4), "60.0");
        assert_eq!(value_text(0.54, 3), ".54");
        assert_eq!(value_text(1.49, 3), "1.5");
        for v in [0.54f32, 0.69, 0.94, 1.49, 3.21, 9.5] {
            for w in 3..=5 {
                let s = value_text(v, w);
                assert!(s.contains('.'), "{v} in {w}: {s:?}");
                assert_eq!(s.chars().count(), w, "{v} in {w}: {s:?}");
            }
        }
    }
}
