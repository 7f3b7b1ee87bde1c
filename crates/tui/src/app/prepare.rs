//! Before each draw: the frame's [`Geometry`](crate::layout::Geometry) is computed once
//! and kept (drawing and clicks use it), then the workers are asked for the images and depth
//! it needs, with neighbours of the current step prefetched.

use ratatui::layout::Rect;

use super::{App, DEPTH_HEIGHT, DEPTH_WIDTH, FRAME_SIZE};
use crate::images::{self, ImageFrom, Job, Source};
use crate::layout::{self, LayoutInput, LayoutScreen, Panel};
use crate::mode::Mode;

impl App {
    /// The sizes the layout depends on, read from the state.
    pub(crate) fn layout_input(&self, area: Rect) -> LayoutInput {
        let screen = match self.mode.base() {
            Mode::Browser { .. } => LayoutScreen::Browser {
                selected: self.browser.selected,
                rows: self.browser_rows().len(),
                notices: self.notices().len(),
            },
            Mode::Annotate(a) => LayoutScreen::Annotate {
                zoom: self.view.zoom.is_some(),
                show_depth: a.show_depth,
                reveal: a.reveal,
                finished: a.session.current().is_none(),
            },
            _ => LayoutScreen::Episode {
                zoom: self.view.zoom,
            },
        };
        let depth_px = match self.current_depth() {
            Some(Ok(d)) => (d.width as u32, d.height as u32),
            _ => (DEPTH_WIDTH as u32, DEPTH_HEIGHT as u32),
        };
        LayoutInput {
            area,
            screen,
            font: self.font,
            frame_px: (FRAME_SIZE.0 as u32, FRAME_SIZE.1 as u32),
            depth_px,
            matrix: self.matrix_shape(),
            matrix_scroll: self.view.matrix_scroll,
            cursor: self.cursor(),
            span_seconds: self.view.steps.last().map_or(1.0, |k| k.seconds() + 0.2),
            runs: self.runs.len(),
        }
    }

    /// Lays out the frame for `area` and asks for the images and depth the draw needs,
    /// plus neighbours of the current step.
    pub fn prepare(&mut self, area: Rect) {
        self.area = area;
        self.geometry = layout::compute(&self.layout_input(area));
        self.prepare_claims();
        self.prepare_dashboard();
        if let Some(m) = self.geometry.episode.as_ref().and_then(|e| e.matrix) {
            // What the cursor scrolled to is where the wheel goes on from.
            self.view.matrix_scroll = (m.first_col, m.first_row);
        }
        self.visible.clear();
        let Some(ep) = self.episode().cloned() else {
            return;
        };
        if self.geometry.episode.is_none() || self.view.steps.is_empty() {
            return;
        }
        let n = self.view.steps.len();
        let cur = self.view.step;
        let mut order = vec![cur];
        for d in 1..=images::PREFETCH {
            if cur + d < n {
                order.push(cur + d);
            }
            if cur >= d {
                order.push(cur - d);
            }
        }
        let (cols, rows) = self.matrix;
        for (i, &s) in order.iter().enumerate() {
            let key = self.view.steps[s];
            let urgent = i == 0;
            let depth = self.depth.locate(&ep, key);
            if let Some(depth) = depth.clone()
                && self.depth_info.peek(&(ep.id, key)).is_none()
                && self.pending_depth.insert((ep.id, key))
            {
                self.images.submit(Job::Depth {
                    episode: ep.id,
                    key,
                    depth,
                    cols,
                    rows,
                    generation: self.generation,
                    urgent,
                });
            }
            for p in [Panel::Frame, Panel::DepthMap] {
                let Some(ik) = self.image_key(&ep, key, p) else {
                    continue;
                };
                if urgent {
                    self.visible.insert(ik.clone());
                }
                if self.rendered.peek(&ik).is_some() || self.pending.contains(&ik) {
                    continue;
                }
                let from = match p {
                    Panel::Frame => ImageFrom::Frame(ep.frame_path(key)),
                    _ => match depth.clone() {
                        Some(d) => ImageFrom::Depth(d),
                        None => continue,
                    },
                };
                self.pending.insert(ik.clone());
                self.images.submit(Job::Image {
                    key: ik,
                    from,
                    cols,
                    rows,
                    generation: self.generation,
                    urgent,
                });
            }
        }
        // Remember what is on screen so the next step can show it until its own is ready.
        for p in [Panel::Frame, Panel::DepthMap] {
            let src = if p == Panel::Frame {
                Source::Frame
            } else {
                Source::DepthMap
            };
            if let Some(ik) = self.image_key(&ep, self.key(), p)
                && let Some(Ok(img)) = self.rendered.peek(&ik)
            {
                self.shown
                    .insert(src, (ep.id, self.key(), ik.cells, img.clone()));
            }
        }
    }
}
