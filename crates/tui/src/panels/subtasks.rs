//! The focused run's subtask list with each subtask's state at the current step.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};

use super::{block, message};
use crate::app::App;
use crate::layout::{Panel, inner};
use agrivln_core::episode::TimeKey;
use agrivln_core::run::{LogEntry, Subtask, SubtaskState};

/// The log entry in force at `key`: the one with the largest time not after it.
pub(crate) fn state_at(log: &[LogEntry], key: TimeKey) -> Option<&LogEntry> {
    log.iter()
        .filter_map(|e| e.time.parse::<TimeKey>().ok().map(|k| (k, e)))
        .filter(|(k, _)| *k <= key)
        .max_by_key(|(k, _)| *k)
        .map(|(_, e)| e)
}

/// The state of subtask `s` in log entry `entry`, if it says.
fn state_of(entry: Option<&LogEntry>, s: &Subtask) -> Option<SubtaskState> {
    entry?
        .subtask_list
        .iter()
        .find(|x| agrivln_core::run::stl::step_number(&x.step) == s.step_no())?
        .parsed_state()
}

/// A state's mark, word and colour.
fn look(
    app: &App,
    state: Option<SubtaskState>,
) -> (&'static str, &'static str, ratatui::style::Color) {
    let t = &app.theme;
    match state {
        Some(SubtaskState::Pending) => ("○", "pending", t.pending),
        Some(SubtaskState::Doing) => ("◐", "doing", t.doing),
        Some(SubtaskState::Done) => ("●", "done", t.done),
        None => ("?", "unknown", t.warn),
    }
}

/// The subtask list in one line of `width` columns, for a screen too narrow for its panel:
/// how many are done, doing and pending, and the one under way (or next), cut with `…`
/// (the thought below it is what the line must leave room for). `None` without a readable
/// run.
pub(crate) fn summary(app: &App, width: u16) -> Option<Line<'static>> {
    let t = &app.theme;
    if app.run_problem(app.view.run).is_some() {
        return None;
    }
    let (run, _) = app.run_episode(app.view.run)?;
    let Some(stl) = run.stl.as_deref() else {
        return Some(Line::from(Span::styled(
            "subtasks: no STL.json",
            t.dimmed(),
        )));
    };
    if stl.is_empty() {
        return Some(Line::from(Span::styled(
            "subtasks: none listed",
            t.dimmed(),
        )));
    }
    let entry = run.log.as_deref().and_then(|l| state_at(l, app.key()));
    let states: Vec<Option<SubtaskState>> = stl.iter().map(|s| state_of(entry, s)).collect();
    let mut spans = vec![Span::styled("subtasks ", t.dimmed())];
    for state in [
        SubtaskState::Done,
        SubtaskState::Doing,
        SubtaskState::Pending,
    ] {
        let n = states.iter().filter(|s| **s == Some(state)).count();
        let (mark, _, colour) = look(app, Some(state));
        spans.push(Span::styled(format!("{mark}{n} "), t.strong(colour)));
    }
    let now = stl
        .iter()
        .zip(&states)
        .find(|(_, s)| **s == Some(SubtaskState::Doing))
        .or_else(|| {
            stl.iter()
                .zip(&states)
                .find(|(_, s)| **s == Some(SubtaskState::Pending))
        });
    if let Some((s, state)) = now {
        let (_, word, colour) = look(app, *state);
        spans.push(Span::styled(format!("· {word}: "), t.text(colour)));
        let used: usize = spans.iter().map(|s| s.width()).sum();
        let room = (width as usize).saturating_sub(used);
        let text = crate::shown::line(&s.subtask).into_owned();
        let text = if text.chars().count() > room {
            let mut cut: String = text.chars().take(room.saturating_sub(1)).collect();
            cut.push('…');
            cut
        } else {
            text
        };
        spans.push(Span::styled(text, t.base()));
    }
    Some(Line::from(spans))
}

/// Draws the subtask panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(
        block(
            t,
            format!(" subtasks{} ", super::run_suffix(app)),
            app.view.zoom == Some(Panel::Subtasks),
        ),
        area,
    );
    let body = inner(area);
    if app.runs.is_empty() {
        return message(f, body, t, super::NO_RUN, false);
    }
    if let Some(p) = app.run_problem(app.view.run) {
        return message(f, body, t, &p, true);
    }
    let Some((run, _)) = app.run_episode(app.view.run) else {
        return;
    };
    let Some(stl) = run.stl.as_deref() else {
        return message(f, body, t, "this run has no STL.json", false);
    };
    let entry = run.log.as_deref().and_then(|l| state_at(l, app.key()));
    let mut lines = Vec::new();
    for s in stl {
        let (mark, word, colour) = look(app, state_of(entry, s));
        lines.push(Line::from(vec![
            Span::styled(format!("{mark} {} ", s.step), t.strong(colour)),
            Span::styled(format!("{word:<7} "), t.text(colour)),
            Span::styled(crate::shown::line(&s.subtask).into_owned(), t.base()),
        ]));
        if !s.end_condition.is_empty() {
            lines.push(Line::from(Span::styled(
                format!("    until {}", s.end_condition),
                t.dimmed(),
            )));
        }
    }
    if lines.is_empty() {
        return message(f, body, t, "STL.json lists no subtasks", false);
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .style(t.base()),
        body,
    );
}
