//! The RGB frame at the current step, with the misalignment cursor's patch outlined.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};

use super::{block, image_body, loading_note};
use crate::app::{App, FRAME_SIZE};
use crate::layout::{Panel, inner};

/// Draws the frame panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let key = app.key();
    let mut title = vec![Span::raw(format!(" frame {key} "))];
    if let Some(((x0, y0, x1, y1), (w, _))) = app.cursor_patch() {
        // The frame is the depth array's size times this factor (2 for A2A).
        let k = FRAME_SIZE.0 as f64 / w.max(1) as f64;
        let (cx, cy) = (
            ((x0 + x1) as f64 / 2.0 * k) as u32,
            ((y0 + y1) as f64 / 2.0 * k) as u32,
        );
        if app.screen() == crate::mode::Screen::Annotate
            && let Some((c, r)) = app.cursor()
        {
            // No matrix panel while annotating: the title names the cell, (row,col) from 1.
            title.push(Span::styled(
                format!("({},{}) ", r + 1, c + 1),
                t.strong(t.cursor),
            ));
        }
        title.push(Span::styled(format!("px ({cx}, {cy}) "), t.text(t.cursor)));
        if let Some(name) = app.cursor_object() {
            title.push(Span::styled(format!("{name} "), t.strong(t.cursor)));
        }
    }
    if let Some(n) = loading_note(app, Panel::Frame) {
        title.push(Span::styled(n, t.text(t.warn)));
    }
    f.render_widget(
        block(t, Line::from(title), app.view.zoom == Some(Panel::Frame)),
        area,
    );
    image_body(f, app, Panel::Frame, inner(area));
}
