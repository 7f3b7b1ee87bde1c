//! The coloured depth map (turbo reversed: near red, far blue) with a colour bar and units.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::{block, image_body, loading_note, message, rgb};
use crate::app::App;
use crate::depth_adapter::color_of;
use crate::layout::{Panel, inner};

/// Draws the depth map panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let mut title = vec![Span::raw(format!(" depth map {} ", app.key()))];
    let depth = app.current_depth().and_then(|d| d.as_ref().ok());
    if let (Some((c, r)), Some(d)) = (app.cursor(), depth)
        && let Some(v) = d.matrix.get(r).and_then(|row| row.get(c))
    {
        title.push(Span::styled(
            format!("{v:.2} {} ", app.units().label()),
            t.text(t.cursor),
        ));
    }
    if app.has_depth()
        && let Some(n) = loading_note(app, Panel::DepthMap)
    {
        title.push(Span::styled(n, t.text(t.warn)));
    }
    f.render_widget(
        block(t, Line::from(title), app.view.zoom == Some(Panel::DepthMap)),
        area,
    );
    let body = inner(area);
    if !app.has_depth() {
        message(
            f,
            body,
            t,
            "no depth source: start with --depth-dir DIR",
            false,
        );
        return;
    }
    image_body(f, app, Panel::DepthMap, body);
    let rect = app
        .geometry()
        .episode
        .as_ref()
        .and_then(|e| e.depth_img)
        .unwrap_or_default();
    if let Some(d) = depth
        && rect.height > 0
    {
        let bar = Rect::new(
            body.x,
            rect.bottom().min(body.bottom().saturating_sub(1)),
            body.width,
            1,
        );
        colour_bar(f, bar, app, d.lo, d.hi);
    }
}

/// `lo ████████ hi unit`: the map's clip range and what the colours mean.
fn colour_bar(f: &mut Frame, area: Rect, app: &App, lo: f32, hi: f32) {
    let t = &app.theme;
    let left = format!("{lo:.2} ");
    let right = format!(" {hi:.2} {}", app.units().label());
    let n = (area.width as usize).saturating_sub(left.chars().count() + right.chars().count());
    let mut spans = vec![Span::styled(left, t.dimmed())];
    for i in 0..n {
        let v = lo + (hi - lo) * (i as f32 + 0.5) / n.max(1) as f32;
        spans.push(Span::styled(
            " ",
            Style::default().bg(rgb(color_of(v, lo, hi))),
        ));
    }
    spans.push(Span::styled(right, t.dimmed()));
    f.render_widget(Paragraph::new(Line::from(spans)).style(t.base()), area);
}
