//! What the `?` overlay lists: every live binding of the current screen, read from the key
//! map (so remapped keys show as remapped), and notes on the screen's marks. The overlay
//! (panels/help.rs) styles these lines; the app counts them to scroll.

use crate::action::Command;
use crate::keymap::{Context, KeyMap};
use crate::mode::Screen;

/// One line of the help.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum HelpLine {
    /// A context's name.
    Heading(String),
    /// Keys and what they do.
    Key(String, &'static str),
    /// A note on the screen's marks or the mouse.
    Note(&'static str),
}

/// The help for `now` (the contexts whose keys act now) on `screen`; `live`: a live runner
/// is attached (its keys mean something); `runs`: runs are loaded.
pub(crate) fn lines(
    keys: &KeyMap,
    now: Vec<Context>,
    screen: Screen,
    live: bool,
    runs: bool,
) -> Vec<HelpLine> {
    let mut lines = Vec::new();
    // The cursor's section says what the keys do once it is on.
    let mut contexts = now.clone();
    if matches!(screen, Screen::Episode | Screen::Annotate) && !contexts.contains(&Context::Cursor)
    {
        contexts.insert(0, Context::Cursor);
    }
    for ctx in contexts.iter().rev() {
        let is_live =
            |a: &Command| matches!(a, Command::RunLive | Command::PauseLive | Command::StopLive);
        let b: Vec<_> = keys
            .bindings(*ctx, if now.contains(ctx) { &now } else { &contexts })
            .into_iter()
            .filter(|(a, _)| live || !is_live(a))
            .collect();
        if b.is_empty() {
            continue;
        }
        lines.push(HelpLine::Heading(match ctx {
            Context::Cursor => "cursor (while it is on)".to_string(),
            c => c.name().to_string(),
        }));
        for (a, k) in b {
            lines.push(HelpLine::Key(k, help_in(*ctx, a)));
        }
    }
    if screen == Screen::Browser && runs {
        // What the browser's marks mean, beside the keys that filter on them.
        for l in [
            "mism: the focused run's steps with a claim mismatch;",
            "  … still analysed, ! analysis failed (status line), – no folder",
            "✓/✗ SR 1/0, then NE in metres and how the episode ended",
        ] {
            lines.push(HelpLine::Note(l));
        }
    }
    if screen != Screen::Annotate {
        lines.push(HelpLine::Note("mouse: click a matrix cell or an image"));
        lines.push(HelpLine::Note("to place the cursor; the timeline to jump"));
    } else {
        lines.push(HelpLine::Note("while the cursor is on, the action keys"));
        lines.push(HelpLine::Note("wait: esc ends marking first"));
    }
    lines.push(HelpLine::Note(
        "cells are (row,col) from 1, as misalign prints",
    ));
    lines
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
        (Context::Annotate, Command::Cursor) => "cursor on / off, to mark objects on the frame",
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
