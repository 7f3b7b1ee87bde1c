//! The `?` overlay: every live binding of the current screen, read from the key map (so
//! remapped keys show as remapped).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Clear, Paragraph};

use super::block;
use crate::action::Command;
use crate::app::App;
use crate::keymap::Context;

/// Draws the help overlay centred on `area`.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let mut lines = Vec::new();
    // The keys as they act now; the cursor's section says what they do once it is on.
    let now = app.mode().contexts();
    let mut contexts = now.clone();
    if app.screen() == crate::mode::Screen::Episode && !contexts.contains(&Context::Cursor) {
        contexts.insert(0, Context::Cursor);
    }
    for ctx in contexts.iter().rev() {
        let live =
            |a: &Command| matches!(a, Command::RunLive | Command::PauseLive | Command::StopLive);
        // Live keys only mean something with a live runner.
        let b: Vec<_> = app
            .keys
            .bindings(*ctx, if now.contains(ctx) { &now } else { &contexts })
            .into_iter()
            .filter(|(a, _)| app.runner.is_some() || !live(a))
            .collect();
        if b.is_empty() {
            continue;
        }
        let heading = match ctx {
            Context::Cursor => "cursor (while it is on)".to_string(),
            c => c.name().to_string(),
        };
        lines.push(Line::from(Span::styled(heading, t.strong(t.title))));
        for (a, keys) in b {
            lines.push(Line::from(vec![
                Span::styled(format!("  {keys:<16}"), t.strong(t.accent)),
                Span::styled(help_in(*ctx, a).to_string(), t.base()),
            ]));
        }
    }
    if app.screen() == crate::mode::Screen::Browser && !app.runs.is_empty() {
        // What the browser's marks mean, beside the keys that filter on them.
        for l in [
            "mism: the focused run's steps with a claim mismatch;",
            "  … still analysed, ! analysis failed (status line), – no folder",
            "✓/✗ SR 1/0, then NE in metres and how the episode ended",
        ] {
            lines.push(Line::from(Span::styled(l, t.dimmed())));
        }
    }
    if app.screen() != crate::mode::Screen::Annotate {
        lines.push(Line::from(Span::styled(
            "mouse: click a matrix cell or an image",
            t.dimmed(),
        )));
        lines.push(Line::from(Span::styled(
            "to place the cursor; the timeline to jump",
            t.dimmed(),
        )));
    }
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
    let title = if per_col + 2 > h as usize {
        " keys (more: enlarge the terminal) "
    } else {
        " keys · ? or esc closes "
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

/// What a command does in a context: the browser's keys move the selection, not frames.
pub(crate) fn help_in(ctx: Context, c: Command) -> &'static str {
    match (ctx, c) {
        (Context::Browser, Command::Up) => "selection up",
        (Context::Browser, Command::Down) => "selection down",
        (Context::Browser, Command::PageUp) => "page up",
        (Context::Browser, Command::PageDown) => "page down",
        (Context::Browser, Command::First) => "first episode",
        (Context::Browser, Command::Last) => "last episode",
        (Context::Browser, Command::NextRun) => "focus the next run (filters and NE sort use it)",
        (Context::Episode, Command::PageUp) => "scroll the thought up",
        (Context::Episode, Command::PageDown) => "scroll the thought down",
        (Context::Episode, Command::NextRun) => "focus the next run (thought, jumps)",
        (Context::Cursor, Command::Up | Command::Down) => c.help(),
        (Context::Dashboard, Command::Up) => "previous chart",
        (Context::Dashboard, Command::Down) => "next chart",
        (Context::Dashboard, Command::StepBack) => "previous bar",
        (Context::Dashboard, Command::StepForward) => "next bar",
        (Context::Dashboard, Command::Open) => "filter the browser to the bar's episodes",
        (Context::Dashboard, Command::NextRun) => "focus the next run (histogram, outcomes)",
        (Context::Dashboard, Command::Dashboard) => "close the dashboard",
        _ => c.help(),
    }
}
