//! Actions against the labels: at the step, the label's action and each run's with the
//! evaluator's judge; over the episode, a timeline of labels and actions with the step
//! marked; and each run's verdict for the episode.

use super::Style;
use crate::font::Metrics;
use crate::source::EpisodeData;
use crate::svg::{Anchor, Svg};
use crate::theme::action_colour;
use agrivln_core::episode::{Action, TimeKey};

/// One timeline cell: the action (none when missing or unknown) and the judge (none for
/// the label row and missing predictions).
type Step = (Option<Action>, Option<bool>);

/// The short name of an action for tight captions.
pub fn short(a: &str) -> &str {
    a.trim_start_matches('[').trim_end_matches(']')
}

/// ✓ or ✗.
pub fn tick(ok: bool) -> &'static str {
    if ok { "✓" } else { "✗" }
}

/// Draws the panel at `(x, y)`, `w` wide; returns the height used.
pub fn draw(
    svg: &mut Svg,
    st: &Style,
    x: f32,
    y: f32,
    w: f32,
    data: &EpisodeData,
    key: TimeKey,
) -> f32 {
    svg.open_group("panel-actions");
    let f = st.font;
    let line = (f * 1.45).round();
    let t = key.seconds();
    svg.text(
        x,
        y + st.title(),
        st.title(),
        st.palette.text,
        Anchor::Start,
        &format!("Action at {key} vs label"),
    );
    let mut cy = y + st.title_band();
    let m = Metrics::get();
    let names: Vec<String> = std::iter::once("label".to_string())
        .chain(data.runs.iter().map(|r| r.name.clone()))
        .collect();
    let name_w = names
        .iter()
        .map(|n| m.width(n, f))
        .fold(0.0, f32::max)
        .min(w * 0.4)
        + f;
    let label = data.episode.labels.action_at(t);
    cy += f;
    svg.text(x, cy, f, st.palette.muted, Anchor::Start, "label");
    svg.text(
        x + name_w,
        cy,
        f,
        st.palette.text,
        Anchor::Start,
        label.map_or("(none)", Action::as_str),
    );
    for r in &data.runs {
        cy += line;
        svg.text(
            x,
            cy,
            f,
            st.palette.muted,
            Anchor::Start,
            &clip(&r.name, name_w - f, f),
        );
        let (text, ok) = match r.at(key) {
            Some((p, ok)) => (
                p.action.clone().unwrap_or_else(|| "(no action)".into()),
                Some(ok),
            ),
            None => ("(no prediction)".into(), None),
        };
        svg.text(x + name_w, cy, f, st.palette.text, Anchor::Start, &text);
        if let Some(ok) = ok {
            let ax = x + name_w + m.width(&text, f) + f * 0.5;
            let c = if ok {
                st.palette.right
            } else {
                st.palette.wrong
            };
            svg.text(
                ax,
                cy,
                f,
                c,
                Anchor::Start,
                &format!("{} {}", tick(ok), if ok { "right" } else { "wrong" }),
            );
        }
    }
    // The timeline: one cell per step, label row then one row per run.
    let keys = data.episode.step_keys();
    let n = keys.len().max(1);
    let tl_x = x + name_w;
    let tl_w = (w - name_w).max(10.0);
    let cell = tl_w / n as f32;
    let row_h = (f * 0.9).round();
    cy += line * 0.6;
    let top = cy;
    let mut rows: Vec<(String, Vec<Step>)> = Vec::new();
    rows.push((
        "label".into(),
        keys.iter()
            .map(|k| (data.episode.labels.action_at(k.seconds()), None))
            .collect(),
    ));
    for r in &data.runs {
        rows.push((
            r.name.clone(),
            keys.iter()
                .map(|k| match r.at(*k) {
                    Some((p, ok)) => (p.parsed_action(), Some(ok)),
                    None => (None, None),
                })
                .collect(),
        ));
    }
    for (i, (name, cells)) in rows.iter().enumerate() {
        let ry = top + i as f32 * (row_h + 6.0);
        svg.text(
            x,
            ry + row_h * 0.8,
            f * 0.75,
            st.palette.muted,
            Anchor::Start,
            &clip(name, name_w - f, f * 0.75),
        );
        // Runs of equal cells are drawn as one rectangle: no seams between steps.
        let mut j = 0;
        while j < cells.len() {
            let (a, ok) = cells[j];
            let mut k = j + 1;
            while k < cells.len() && cells[k] == (a, ok) {
                k += 1;
            }
            let (cx, cw) = (tl_x + j as f32 * cell, (k - j) as f32 * cell);
            if !(a.is_none() && ok.is_none() && i > 0) {
                svg.rect(cx, ry, cw, row_h, &action_colour(a).hex(), None);
                if ok == Some(false) {
                    // Wrong steps: a dark bar under the cells (reads in greyscale).
                    svg.rect(cx, ry + row_h, cw, 3.0, &st.palette.wrong.hex(), None);
                }
            }
            j = k;
        }
    }
    let bottom = top + rows.len() as f32 * (row_h + 6.0);
    if let Some(j) = keys.iter().position(|k| *k == key) {
        let cx = tl_x + j as f32 * cell;
        svg.rect(
            cx - 1.0,
            top - 3.0,
            cell + 2.0,
            bottom - top + 2.0,
            "none",
            Some((st.palette.now, 2.0)),
        );
    }
    // The label stop.
    let stop = data.episode.stop_time();
    let sx = tl_x + (stop / 0.2) as f32 * cell;
    svg.polygon(
        &[
            (sx - 5.0, top - 10.0),
            (sx + 5.0, top - 10.0),
            (sx, top - 2.0),
        ],
        &st.palette.text.hex(),
    );
    cy = bottom + f * 0.4;
    // The legend of the action colours.
    let mut lx = tl_x;
    let lf = f * 0.75;
    for a in Action::ALL {
        let name = short(a.as_str());
        svg.rect(lx, cy, lf, lf, &action_colour(Some(a)).hex(), None);
        svg.text(
            lx + lf * 1.3,
            cy + lf * 0.85,
            lf,
            st.palette.muted,
            Anchor::Start,
            name,
        );
        lx += lf * 2.2 + m.width(name, lf);
    }
    svg.text(
        lx,
        cy + lf * 0.85,
        lf,
        st.palette.muted,
        Anchor::Start,
        "▼ label stop",
    );
    cy += lf * 1.8;
    // Each run's verdict for the episode.
    for r in &data.runs {
        cy += line * 0.9;
        let s = &r.score;
        let text = format!(
            "{}: {} at {:.1} s · SR {} · NE {:.2} m ({})",
            r.name,
            s.kind.as_str(),
            s.stop_t,
            s.sr,
            s.ne,
            protocol_name(data.protocol)
        );
        svg.text(
            x,
            cy,
            f * 0.85,
            st.palette.muted,
            Anchor::Start,
            &clip(&text, w, f * 0.85),
        );
    }
    svg.close_group();
    cy - y + f * 0.5
}

/// `s` cut with "…" to fit `w` at size `f`.
pub fn clip(s: &str, w: f32, f: f32) -> String {
    let m = Metrics::get();
    if m.width(s, f) <= w {
        return s.to_string();
    }
    let mut out = String::new();
    for c in s.chars() {
        if m.width(&out, f) + m.width(&c.to_string(), f) + m.width("…", f) > w {
            break;
        }
        out.push(c);
    }
    out.push('…');
    out
}

/// The protocol as `--protocol` spells it.
pub(crate) fn protocol_name(p: agrivln_eval::Protocol) -> &'static str {
    match p {
        agrivln_eval::Protocol::A2a => "a2a",
        agrivln_eval::Protocol::Strict => "strict",
    }
}
