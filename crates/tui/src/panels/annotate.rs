//! Annotation mode's own pieces: the header with progress, the annotation pane (instruction,
//! the steps entered so far, the note, the STOP question) and the screen shown when every
//! episode is done.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};

use super::{block, message};
use crate::action::Command;
use crate::app::App;
use crate::keymap::Context;
use crate::layout::inner;

/// `farm_1  2'4  episode 2/6  annotator ana` (and the revealed metrics when the metrics
/// panel has no room). Nothing derived from the frame count or the labels: the number of
/// frames tells roughly where the label stop is.
pub fn header(f: &mut Frame, area: Rect, app: &App, compact: bool) {
    let t = &app.theme;
    let Some(an) = app.mode().annotation() else {
        return;
    };
    let s = &an.session;
    let Some(ep) = s.current() else { return };
    let (i, n) = s.progress();
    let mut spans = vec![
        Span::styled(format!(" {} ", ep.id), t.strong(t.accent)),
        Span::styled(format!("{} ", s.time()), t.strong(t.title)),
        Span::styled(format!("episode {}/{n} ", i + 1), t.text(t.fg)),
        Span::styled(format!("annotator {} ", s.annotator()), t.dimmed()),
    ];
    if compact && let Some((_, score)) = app.run_episode(0) {
        spans.extend(super::metrics::summary(t, score));
    }
    f.render_widget(Paragraph::new(Line::from(spans)).style(t.base()), area);
}

/// Draws the annotation pane.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let Some(an) = app.mode().annotation() else {
        return;
    };
    let s = &an.session;
    let Some(ep) = s.current() else { return };
    f.render_widget(block(t, " annotate ", false), area);
    let body = inner(area);
    let key = |a: Command| app.keys.describe(Context::Annotate, a);

    let mut lines = vec![
        Line::from(Span::styled("instruction", t.strong(t.title))),
        Line::from(Span::styled(
            crate::shown::line(ep.instruction()).into_owned(),
            t.base(),
        )),
        Line::default(),
    ];
    // The question or the note being typed comes first: it is what the next key does.
    if s.confirming_stop() {
        lines.push(Line::from(Span::styled(
            format!(
                "STOP at {}? {} confirms, any other key cancels",
                s.time(),
                key(Command::Confirm)
            ),
            t.strong(t.warn),
        )));
    }
    if let Some(text) = &an.typing {
        lines.push(Line::from(vec![
            Span::styled("note: ", t.strong(t.accent)),
            Span::styled(format!("{text}▏"), t.base()),
        ]));
        lines.push(Line::from(Span::styled(
            "enter keeps it for the next action, esc cancels",
            t.dimmed(),
        )));
    } else {
        match s.draft_thought() {
            Some(n) => lines.push(Line::from(vec![
                Span::styled("note: ", t.strong(t.accent)),
                Span::styled(n.to_string(), t.base()),
            ])),
            None => lines.push(Line::from(Span::styled(
                format!("{} adds a note to this step", key(Command::Thought)),
                t.dimmed(),
            ))),
        }
    }
    lines.push(Line::default());
    lines.extend(marks(app));
    lines.push(Line::default());
    lines.push(Line::from(vec![
        Span::styled("entered ", t.strong(t.title)),
        Span::styled(
            format!(
                "{} steps · {} undoes the last",
                s.steps().len(),
                key(Command::Undo)
            ),
            t.dimmed(),
        ),
    ]));
    // The newest steps, as many as fit under the lines above as they wrap, oldest first.
    let w = body.width.max(1) as usize;
    let above: usize = lines.iter().map(|l| l.width().div_ceil(w).max(1)).sum();
    let room = (body.height as usize).saturating_sub(above);
    let from = s.steps().len().saturating_sub(room);
    for (i, st) in s.steps().iter().enumerate().skip(from) {
        let mut l = vec![
            Span::styled(
                format!(
                    "{:>5} ",
                    agrivln_core::episode::TimeKey::from_step(i).to_string()
                ),
                t.dimmed(),
            ),
            Span::styled(
                st.action.as_str().to_string(),
                t.strong(t.action(st.action)),
            ),
        ];
        if let Some(n) = &st.thought {
            // One line a step, so the newest always fit.
            let used = 8 + st.action.as_str().chars().count();
            let note = super::ellipsis(n, w.saturating_sub(used));
            l.push(Span::styled(format!("  {note}"), t.dimmed()));
        }
        lines.push(Line::from(l));
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .style(t.base()),
        body,
    );
}

/// The object marks of the frame: the saved ones (`tank (3 cells)`), and while the cursor
/// is on, its cell (row,col) from 1 and the cells of the mark being made.
fn marks(app: &App) -> Vec<Line<'static>> {
    let t = &app.theme;
    let key = |c: Context, a: Command| app.keys.describe(c, a);
    let mut lines = Vec::new();
    let mut saved = vec![Span::styled("marks ", t.strong(t.title))];
    let here = app.marks_here();
    if let Some(e) = app.marks_problem() {
        saved.push(Span::styled(format!("not read: {e}"), t.text(t.warn)));
    } else if here.is_empty() {
        saved.push(Span::styled(
            match app.cursor() {
                Some(_) => "none on this frame".to_string(),
                None => format!(
                    "none ({} to mark an object)",
                    key(Context::Annotate, Command::Cursor)
                ),
            },
            t.dimmed(),
        ));
    } else {
        let names: Vec<String> = here
            .iter()
            .map(|(name, cells)| {
                let n = cells.len();
                format!(
                    "{} ({n} cell{})",
                    crate::shown::line(name),
                    if n == 1 { "" } else { "s" }
                )
            })
            .collect();
        saved.push(Span::styled(names.join(" · "), t.text(t.ok)));
    }
    lines.push(Line::from(saved));
    if let Some((c, r)) = app.cursor() {
        let mut l = vec![Span::styled(
            format!("cursor ({},{})", r + 1, c + 1),
            t.strong(t.cursor),
        )];
        if let Some(m) = app.mode().mark() {
            let n = m.cells.len();
            l.push(Span::styled(
                format!(" · {n} cell{} marked", if n == 1 { "" } else { "s" }),
                t.text(t.accent),
            ));
        }
        lines.push(Line::from(l));
        // The footer has the marking keys; moving is the one it has no room for.
        lines.push(Line::from(Span::styled(
            format!(
                "{} move it",
                [
                    Command::CursorLeft,
                    Command::CursorDown,
                    Command::CursorUp,
                    Command::CursorRight
                ]
                .map(|a| key(Context::Cursor, a))
                .join(" ")
            ),
            t.dimmed(),
        )));
    }
    lines
}

/// The screen once every episode is annotated: where the run is and how to score it.
pub fn finished(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(block(t, " annotation finished ", true), area);
    let Some(an) = app.mode().annotation() else {
        return;
    };
    let s = &an.session;
    let (_, n) = s.progress();
    let text = format!(
        "All {n} episodes are annotated and saved in {}. Score them with `agrivln eval --dataset {} --run {}`. {} undoes the last step, {} quits.",
        s.out().display(),
        app.root.display(),
        s.out().display(),
        app.keys.describe(Context::Annotate, Command::Undo),
        app.keys
            .describe_live(Context::Annotate.stack(), Command::Quit),
    );
    message(f, inner(area), t, &text, false);
}
