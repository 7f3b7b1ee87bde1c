//! The focused run's subtask list with each subtask's state at the current step.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};

use super::{block, message};
use crate::app::App;
use crate::layout::{Panel, inner};
use agrivln_core::episode::TimeKey;
use agrivln_core::run::{LogEntry, SubtaskState};

/// The log entry in force at `key`: the one with the largest time not after it.
pub(crate) fn state_at(log: &[LogEntry], key: TimeKey) -> Option<&LogEntry> {
    log.iter()
        .filter_map(|e| e.time.parse::<TimeKey>().ok().map(|k| (k, e)))
        .filter(|(k, _)| *k <= key)
        .max_by_key(|(k, _)| *k)
        .map(|(_, e)| e)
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
        let state = entry.and_then(|e| {
            e.subtask_list
                .iter()
                .find(|x| agrivln_core::run::stl::step_number(&x.step) == s.step_no())
        });
        let (mark, word, colour) = match state.and_then(|x| x.parsed_state()) {
            Some(SubtaskState::Pending) => ("○", "pending", t.pending),
            Some(SubtaskState::Doing) => ("◐", "doing", t.doing),
            Some(SubtaskState::Done) => ("●", "done", t.done),
            None => ("?", "unknown", t.warn),
        };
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
