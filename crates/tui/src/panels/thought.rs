//! The focused run's reply at the current step: action with its judge, the state sentence
//! and the thought (or the raw reply), scrollable; a live step's text as it streams.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};

use super::{block, message};
use crate::app::App;
use crate::layout::{Panel, inner};
use crate::shown;

/// Draws the thought panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let what = if app.view.raw { "raw reply" } else { "thought" };
    // Parts that do not fit are left out whole, least needed first, never cut mid-value.
    let run = app
        .runs
        .get(app.view.run)
        .map(|r| crate::shown::line(&r.name).into_owned());
    let line = (app.view.scroll > 0).then(|| format!("line {}", app.view.scroll + 1));
    let claims = app.claims_summary();
    let title = super::fit_title(
        &[
            (0, Some(what.to_string())),
            (2, run),
            (0, Some(app.key().to_string())),
            (3, line),
            (1, claims.clone()),
        ],
        area.width,
    );
    // Too long for the title (a reason the claims were not checked): said in the body.
    let claims_below = claims.filter(|c| !title.contains(c.as_str()));
    f.render_widget(block(t, title, app.view.zoom == Some(Panel::Thought)), area);
    let body = inner(area);
    if app.runs.is_empty() {
        // The largest panel says how to get a run, the others only that there is none.
        let hint = format!(
            "{}; make one with `agrivln run {} --headless --out runs/NAME`",
            super::NO_RUN,
            app.root.display()
        );
        return message(f, body, t, &hint, false);
    }
    let run = &app.runs[app.view.run];
    let live = app
        .episode()
        .and_then(|e| app.live.get(&(run.name.clone(), e.id)))
        .filter(|l| l.key == Some(app.key()));
    let mut lines: Vec<Line> = Vec::new();
    // Too narrow a screen for the subtask panel: its gist heads the thought, and no
    // blank line is spent before the thought.
    let compact = app.geometry().episode.as_ref().is_some_and(|g| {
        g.layout.get(Panel::Subtasks).is_none() && g.layout.get(Panel::Timeline).is_some()
    });
    if compact && let Some(l) = super::subtasks::summary(app, inner(area).width) {
        lines.push(l);
    }
    if let Some(c) = claims_below {
        lines.push(Line::from(Span::styled(c, t.dimmed())));
    }
    match (app.prediction(app.view.run), live) {
        (_, Some(l)) => {
            lines.push(Line::from(Span::styled("● live", t.strong(t.warn))));
            lines.extend(shown::lines(&l.text, t.base()));
        }
        (Some((p, judge)), None) => {
            let action = p.action.as_deref().unwrap_or("(no action parsed)");
            let (mark, colour) = match judge {
                Some(true) => ("✓ right", t.ok),
                Some(false) => ("✗ wrong", t.bad),
                None => ("", t.dim),
            };
            let label = app
                .episode()
                .and_then(|e| e.labels.action_at(app.key().seconds()))
                .map_or("none".to_string(), |a| a.as_str().to_string());
            lines.push(Line::from(vec![
                Span::styled(shown::line(action).into_owned(), t.strong(t.accent)),
                Span::raw(" "),
                Span::styled(mark, t.strong(colour)),
                Span::styled(format!("  label {label}"), t.dimmed()),
            ]));
            if let Some(s) = &p.state {
                lines.extend(shown::lines(s, t.text(t.doing)));
            }
            if !compact {
                lines.push(Line::default());
            }
            let text = app.thought_text().unwrap_or_default();
            match app.step_claims().filter(|c| c.text == text) {
                // The claims' spans index the text they were read from: marked only
                // when that is the text shown.
                Some(c) => lines.extend(crate::claims_view::highlight::lines(
                    &text,
                    &crate::claims_view::highlight::marks(t, c),
                    t.base(),
                )),
                None => lines.extend(shown::lines(&text, t.base())),
            }
        }
        (None, None) => {
            let why = app
                .run_problem(app.view.run)
                .unwrap_or_else(|| format!("no prediction at {}", app.key()));
            return message(f, body, t, &why, app.run_problem(app.view.run).is_some());
        }
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .scroll((app.view.scroll.min(app.thought_scroll_max()), 0))
            .style(t.base()),
        body,
    );
}
