//! Drawing: a pure function of the app state, so tests render it on a `TestBackend`.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph};

use super::action::Action;
use super::app::{App, SPEEDS, Screen};
use super::layout::Panel;
use super::panels;

/// Draws the whole screen.
pub fn draw(f: &mut Frame, app: &App) {
    let area = f.area();
    f.render_widget(Block::default().style(app.theme.base()), area);
    match app.screen {
        Screen::Browser => panels::browser::draw(f, area, app),
        Screen::Episode => episode(f, area, app),
        Screen::Annotate => annotate(f, area, app),
    }
    if app.help {
        panels::help::draw(f, area, app);
    }
}

fn episode(f: &mut Frame, area: Rect, app: &App) {
    let l = super::layout::episode(area, app.view.zoom, app.runs.len());
    header(f, l.header, app, l.compact_metrics);
    draw_panels(f, &l.panels, app);
    let hints = panels::browser::hints(
        app,
        &[
            Action::StepForward,
            Action::PlayPause,
            Action::NextDisagreement,
            Action::NextMarker,
            Action::Cursor,
            Action::Zoom,
            Action::NextRun,
            Action::ToggleRaw,
            Action::Back,
            Action::Help,
        ],
    );
    f.render_widget(Paragraph::new(hints).style(app.theme.base()), l.footer);
}

/// The annotation screen: the same panels, laid out for entering actions.
fn annotate(f: &mut Frame, area: Rect, app: &App) {
    let Some(a) = app
        .annotation
        .as_ref()
        .filter(|a| a.session.current().is_some())
    else {
        panels::annotate::finished(f, area, app);
        return;
    };
    let l = super::layout::annotate(area, app.view.zoom.is_some(), a.show_depth, a.reveal);
    panels::annotate::header(f, l.header, app, l.compact_metrics);
    draw_panels(f, &l.panels, app);
    let hints = panels::browser::hints(
        app,
        &[
            Action::Forward,
            Action::LeftRotate,
            Action::RightRotate,
            Action::Stop,
            Action::Thought,
            Action::Undo,
            Action::Zoom,
            Action::Quit,
            Action::Help,
        ],
    );
    f.render_widget(Paragraph::new(hints).style(app.theme.base()), l.footer);
}

fn draw_panels(f: &mut Frame, panels: &[(Panel, Rect)], app: &App) {
    for (p, r) in panels {
        match p {
            Panel::Frame => panels::frame::draw(f, *r, app),
            Panel::DepthMap => panels::depthmap::draw(f, *r, app),
            Panel::Matrix => panels::matrix::draw(f, *r, app),
            Panel::Subtasks => panels::subtasks::draw(f, *r, app),
            Panel::Thought => panels::thought::draw(f, *r, app),
            Panel::Timeline => panels::timeline::draw(f, *r, app),
            Panel::Metrics => panels::metrics::draw(f, *r, app),
            Panel::Annotation => panels::annotate::draw(f, *r, app),
        }
    }
}

/// `farm_1  3'4  step 18/40  ▶ 1×  instruction…` (with the focused run's metrics when the
/// metrics panel has no room).
fn header(f: &mut Frame, area: Rect, app: &App, compact: bool) {
    let t = &app.theme;
    let Some(ep) = app.episode() else { return };
    let mut spans = vec![
        Span::styled(format!(" {} ", ep.id), t.strong(t.accent)),
        Span::styled(format!("{} ", app.key()), t.strong(t.title)),
        Span::styled(
            format!("{}/{} ", app.view.step + 1, app.view.steps.len()),
            t.dimmed(),
        ),
        Span::styled(
            format!(
                "{} {}× ",
                if app.view.playing { "▶" } else { "⏸" },
                SPEEDS[app.view.speed]
            ),
            t.text(t.fg),
        ),
    ];
    if let Some(b) = app.live_badge() {
        spans.push(Span::styled(format!("{b} "), t.strong(t.warn)));
    }
    if compact && let Some((_, s)) = app.run_episode(app.view.run) {
        spans.extend(panels::metrics::summary(t, s));
        spans.push(Span::raw(" "));
    }
    spans.push(Span::styled(ep.instruction().to_string(), t.dimmed()));
    f.render_widget(Paragraph::new(Line::from(spans)).style(t.base()), area);
}
