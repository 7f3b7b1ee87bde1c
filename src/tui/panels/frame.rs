//! The RGB frame at the current step, with the misalignment cursor's patch outlined.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};

use super::{block, current_image, message, outline_cells, patch_cells, picture};
use crate::tui::app::{App, FRAME_SIZE};
use crate::tui::layout::{Panel, inner};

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
        title.push(Span::styled(format!("px ({cx}, {cy}) "), t.text(t.cursor)));
    }
    f.render_widget(
        block(t, Line::from(title), app.view.zoom == Some(Panel::Frame)),
        area,
    );
    let body = inner(area);
    match current_image(app, Panel::Frame, area) {
        Some(Ok(img)) => {
            let rect = app.image_rect(Panel::Frame, area);
            picture(f, rect, img);
            if app.protocol == ratatui_image::picker::ProtocolType::Halfblocks
                && let Some((patch, dims)) = app.cursor_patch()
            {
                outline_cells(f, patch_cells(rect, patch, dims), t.cursor);
            }
        }
        Some(Err(e)) => message(f, body, t, e, true),
        None => message(f, body, t, "loading…", false),
    }
}
