//! Drawing: a pure function of the app state and the geometry computed for this frame
//! (`App::prepare`), so tests render it on a `TestBackend`.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Clear, Paragraph, Wrap};

use super::action::Command;
use super::app::{App, SPEEDS};
use super::layout::{EpisodeLayout, Panel};
use super::mode::{Overlay, Screen};
use super::panels;

/// Draws the whole screen.
pub fn draw(f: &mut Frame, app: &App) {
    let area = f.area();
    f.render_widget(Block::default().style(app.theme.base()), area);
    match app.screen() {
        Screen::Browser => panels::browser::draw(f, area, app),
        Screen::Episode => episode(f, area, app),
        Screen::Annotate => annotate(f, area, app),
    }
    match app.mode().overlay() {
        Some(Overlay::Help) => panels::help::draw(f, area, app),
        Some(Overlay::Instruction) => instruction(f, area, app),
        Some(Overlay::Dashboard) => panels::dashboard::draw(f, area, app),
        None => {}
    }
}

fn episode(f: &mut Frame, area: Rect, app: &App) {
    let Some(g) = app.geometry().episode.as_ref() else {
        return;
    };
    let l = &g.layout;
    header(f, l.header, app, l.compact_metrics);
    if too_small(f, app, l) {
        return;
    }
    draw_panels(f, &l.panels, app);
    let hints = panels::browser::hints(
        app,
        &panels::claims::with_hint(
            app,
            &[
                Command::StepForward,
                Command::PlayPause,
                Command::NextDisagreement,
                Command::NextMarker,
                Command::Cursor,
                Command::MarkCell,
                Command::MarkObject,
                Command::Zoom,
                Command::NextRun,
                Command::ToggleRaw,
                Command::Instruction,
                Command::Back,
                Command::Help,
            ],
            Command::NextMarker,
            Command::NextMismatch,
        ),
    );
    let footer = match app.mark_naming() {
        Some((name, cells)) => panels::matrix::naming_line(app, name, cells),
        None => hints,
    };
    f.render_widget(Paragraph::new(footer).style(app.theme.base()), l.footer);
    let _ = area;
}

/// The notice drawn instead of the panels when the terminal is too small for them.
fn too_small(f: &mut Frame, app: &App, l: &EpisodeLayout) -> bool {
    let Some((w, h)) = app.geometry().too_small else {
        return false;
    };
    let a = app.geometry().area;
    let body = Rect::new(a.x, l.header.bottom(), a.width, a.height.saturating_sub(2));
    let text = format!(
        "The terminal is {}×{}: the episode view needs {w}×{h}. Enlarge it, or press {} to zoom one panel ({} goes back).",
        a.width,
        a.height,
        app.keys
            .describe(super::keymap::Context::Episode, Command::Zoom),
        app.keys
            .describe(super::keymap::Context::Global, Command::Back),
    );
    panels::message(f, body, &app.theme, &text, false);
    let hints = panels::browser::hints(app, &[Command::Zoom, Command::Back, Command::Quit]);
    f.render_widget(Paragraph::new(hints).style(app.theme.base()), l.footer);
    true
}

/// The annotation screen: the same panels, laid out for entering actions.
fn annotate(f: &mut Frame, area: Rect, app: &App) {
    let Some(g) = app.geometry().episode.as_ref() else {
        panels::annotate::finished(f, area, app);
        return;
    };
    let l = &g.layout;
    panels::annotate::header(f, l.header, app, l.compact_metrics);
    if too_small(f, app, l) {
        return;
    }
    draw_panels(f, &l.panels, app);
    let mut keys = if app.cursor().is_some() {
        // The action keys wait while marking: the footer offers what works.
        vec![
            Command::MarkCell,
            Command::MarkObject,
            Command::Unmark,
            Command::Zoom,
            Command::Back,
            Command::Help,
        ]
    } else {
        vec![
            Command::Forward,
            Command::LeftRotate,
            Command::RightRotate,
            Command::Stop,
            Command::Thought,
            Command::Undo,
            Command::Cursor,
            Command::Zoom,
            Command::Quit,
            Command::Help,
        ]
    };
    let mut hints = panels::browser::hints(app, &keys);
    // At 80 columns the zoom key gives way, so that help and quit stay on the line.
    if hints.width() > l.footer.width as usize {
        keys.retain(|c| *c != Command::Zoom);
        hints = panels::browser::hints(app, &keys);
    }
    let footer = match app.mark_naming() {
        Some((name, cells)) => panels::matrix::naming_line(app, name, cells),
        None => hints,
    };
    f.render_widget(Paragraph::new(footer).style(app.theme.base()), l.footer);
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

/// `farm_1  3'4  18/40  ▶ 1×  instruction…` (with the focused run's metrics when the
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
    let used: usize = spans.iter().map(|s| s.content.chars().count()).sum();
    let room = (area.width as usize).saturating_sub(used);
    spans.push(Span::styled(
        panels::ellipsis(ep.instruction(), room),
        t.dimmed(),
    ));
    f.render_widget(Paragraph::new(Line::from(spans)).style(t.base()), area);
}

/// The whole instruction, wrapped in a box over the screen.
fn instruction(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let ep = match app.screen() {
        Screen::Browser => app.selected_episode(),
        _ => app.episode(),
    };
    let Some(ep) = ep else { return };
    let w = area.width.saturating_sub(4).clamp(20, 90).min(area.width);
    let text = ep.instruction();
    let inner_w = w.saturating_sub(2).max(1) as usize;
    let lines = text.chars().count().div_ceil(inner_w) as u16 + 1;
    let h = (lines + 3).min(area.height);
    let r = Rect::new(
        area.x + (area.width - w) / 2,
        area.y + (area.height - h) / 2,
        w,
        h,
    );
    f.render_widget(Clear, r);
    let title = format!(
        " {} · instruction · {} or esc closes ",
        ep.id,
        app.keys
            .describe(super::keymap::Context::Episode, Command::Instruction)
    );
    f.render_widget(panels::block(t, title, true), r);
    f.render_widget(
        Paragraph::new(text.to_string())
            .wrap(Wrap { trim: true })
            .style(t.base()),
        super::layout::inner(r),
    );
}
