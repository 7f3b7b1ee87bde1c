//! The `?` overlay: every live binding of the current screen, read from the key map (so
//! remapped keys show as remapped).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};

use super::block;
use crate::app::App;
use crate::help_text::HelpLine;

/// Draws the help overlay centred on `area`.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let mut lines: Vec<Line> = app
        .help_lines()
        .into_iter()
        .map(|l| match l {
            HelpLine::Heading(h) => Line::from(Span::styled(h, t.strong(t.title))),
            HelpLine::Key(keys, what) => Line::from(vec![
                Span::styled(format!("  {keys:<16}"), t.strong(t.accent)),
                Span::styled(what.to_string(), t.base()),
            ]),
            HelpLine::Note(n) => Line::from(Span::styled(n, t.dimmed())),
        })
        .collect();
    // Two columns when one does not fit and the terminal is wide enough.
    let max_h = area.height.saturating_sub(2) as usize;
    let col_w: u16 = 72;
    let two = lines.len() + 2 > max_h && area.width >= col_w * 2 + 3;
    let w = if two { col_w * 2 + 3 } else { col_w + 2 }.min(area.width);
    let per_col = if two {
        lines.len().div_ceil(2)
    } else {
        lines.len()
    };
    let h = (per_col as u16 + 2).min(area.height);
    let r = Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    );
    f.render_widget(Clear, r);
    // One column longer than the terminal: a window on it, moved by the scrolling keys.
    let rows = app.help_rows().max(1);
    let n = lines.len();
    let title = if !two && n > rows {
        let at = app.help_scroll.min(n - rows);
        lines = lines.split_off(at);
        lines.truncate(rows);
        format!(
            " keys {}–{} of {n} · ↑/↓ pgup/pgdn scroll · ? closes ",
            at + 1,
            at + rows
        )
    } else if per_col + 2 > h as usize {
        " keys (more: enlarge the terminal) ".to_string()
    } else {
        " keys · ? or esc closes ".to_string()
    };
    f.render_widget(block(t, title, true), r);
    let body = crate::layout::inner(r);
    let right = if two {
        lines.split_off(per_col)
    } else {
        Vec::new()
    };
    f.render_widget(
        Paragraph::new(lines).style(t.base()),
        Rect {
            width: col_w.min(body.width),
            ..body
        },
    );
    if two {
        let x = body.x + col_w + 1;
        f.render_widget(
            Paragraph::new(right).style(t.base()),
            Rect {
                x,
                width: body.right().saturating_sub(x),
                ..body
            },
        );
    }
}
