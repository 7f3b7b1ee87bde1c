//! Each run's thought at the step, wrapped to the panel, with claim spans marked (coloured
//! and underlined) where the caller gives them.

use super::Style;
use crate::source::EpisodeData;
use crate::svg::{Anchor, Span, Svg};
use crate::wrap::{Mark, wrap};
use agrivln_core::episode::TimeKey;

/// Lines of one run's thought at most (a figure is not a transcript).
pub(crate) const MAX_LINES: usize = 14;

/// Draws the thoughts of every run at `(x, y)`, `w` wide; `marks[i]` are the claim spans of
/// run `i`'s thought (byte ranges into it). Returns the height used.
#[allow(clippy::too_many_arguments)]
pub fn draw(
    svg: &mut Svg,
    st: &Style,
    x: f32,
    y: f32,
    w: f32,
    data: &EpisodeData,
    key: TimeKey,
    marks: &[Vec<Mark>],
) -> f32 {
    svg.open_group("panel-thought");
    let f = st.font * 0.9;
    let lh = (f * 1.3).round();
    let mut cy = y;
    for (i, r) in data.runs.iter().enumerate() {
        let title = format!("Thought — {}", r.name);
        svg.text(
            x,
            cy + st.title(),
            st.title(),
            st.palette.text,
            Anchor::Start,
            &title,
        );
        cy += st.title_band();
        let thought = r.at(key).and_then(|(p, _)| p.thought.clone());
        let lines: Vec<Vec<Span>> = match &thought {
            Some(t) if !t.trim().is_empty() => {
                let ms: Vec<Mark> = marks
                    .get(i)
                    .map(|v| {
                        v.iter()
                            .copied()
                            .filter(|m| {
                                m.start < m.end
                                    && m.end <= t.len()
                                    && t.is_char_boundary(m.start)
                                    && t.is_char_boundary(m.end)
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                wrap(t, &ms, w, f, MAX_LINES)
            }
            _ => vec![vec![Span {
                text: "(no thought recorded at this step)".into(),
                mark: None,
            }]],
        };
        for l in &lines {
            cy += lh;
            svg.spans(x, cy - lh * 0.25, f, st.palette.text, Anchor::Start, l);
        }
        cy += lh * 0.6;
    }
    svg.close_group();
    cy - y
}
