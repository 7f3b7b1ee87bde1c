//! The episode's metrics per run, from the evaluator: SR, NE, stop type and time, ISR,
//! tokens; and who wrote it (host, job, endpoint), from its run_status.json.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Paragraph, Wrap};

use super::{block, message};
use crate::app::App;
use crate::layout::{Panel, inner};
use crate::shown;
use crate::theme::Theme;
use agrivln_core::run::Writer;
use agrivln_eval::EpisodeScore;

/// `SR 1 · NE 1.23 m · valid_stop 5.4 s`, in the theme's success or failure colour.
pub fn summary<'a>(t: &Theme, s: &EpisodeScore) -> Vec<Span<'a>> {
    let colour = if s.sr == 1 { t.ok } else { t.bad };
    vec![
        Span::styled(format!("SR\u{a0}{}", s.sr), t.strong(colour)),
        Span::styled(format!(" NE\u{a0}{:.2}\u{a0}m ", s.ne), t.base()),
        Span::styled(
            format!("{}\u{a0}{:.1}\u{a0}s", s.kind.as_str(), s.stop_t),
            t.text(colour),
        ),
    ]
}

/// `node1 · job 77_1 · http://gpu1:11434, then node2 · …`: each process that wrote steps
/// of the episode, oldest first.
fn written_on(ws: &[Writer]) -> String {
    ws.iter()
        .map(Writer::describe)
        .collect::<Vec<_>>()
        .join(", then ")
}

/// Draws the metrics panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(
        block(t, " metrics ", app.view.zoom == Some(Panel::Metrics)),
        area,
    );
    let body = inner(area);
    let Some(ep) = app.episode() else { return };
    // Values are held together with no-break spaces: a narrow panel wraps between items,
    // never inside one ("7.2 m", "high (4)").
    let nb = |s: String| s.replace(' ', "\u{a0}");
    let mut lines = vec![Line::from(vec![
        Span::styled(
            nb(format!("label stop {:.1} s", ep.stop_time())),
            t.text(t.label_stop),
        ),
        Span::styled(
            format!(
                "  {}  {}",
                nb(format!(
                    "length {}",
                    ep.info
                        .known_length()
                        .map_or("unknown".into(), |l| format!("{l:.1} m"))
                )),
                nb(format!(
                    "{} ({})",
                    ep.complexity().as_str(),
                    ep.subtask_count()
                ))
            ),
            t.dimmed(),
        ),
    ])];
    if app.runs.is_empty() {
        lines.push(Line::default());
        f.render_widget(Paragraph::new(lines).style(t.base()), body);
        let rest = Rect {
            y: body.y + 1,
            height: body.height.saturating_sub(1),
            ..body
        };
        return message(f, rest, t, super::NO_RUN, false);
    }
    for (i, run) in app.runs.iter().enumerate() {
        let style = if i == app.view.run {
            t.strong(t.accent)
        } else {
            t.strong(t.fg)
        };
        lines.push(Line::from(Span::styled(run.name.clone(), style)));
        match run.get(ep.id) {
            Some((_, s)) => {
                let mut l = vec![Span::raw("  ")];
                l.extend(summary(t, s));
                lines.push(Line::from(l));
                let (tp, tc) = s.mean_tokens();
                let tok = match (tp, tc) {
                    (Some(p), Some(c)) => format!("  tokens\u{a0}{p:.0}\u{a0}/\u{a0}{c:.0}"),
                    _ => String::new(),
                };
                lines.push(Line::from(Span::styled(
                    format!(
                        "  ISR\u{a0}{}/{}  steps\u{a0}{}{tok}",
                        s.isr.0, s.isr.1, s.steps
                    ),
                    t.dimmed(),
                )));
                match run.written_by.get(&ep.id) {
                    Some(Ok(ws)) if !ws.is_empty() => lines.push(Line::from(Span::styled(
                        format!("  written on {}", shown::line(&written_on(ws))),
                        t.dimmed(),
                    ))),
                    Some(Err(why)) => lines.push(Line::from(Span::styled(
                        format!("  {}", shown::line(why)),
                        t.text(t.error),
                    ))),
                    _ => {}
                }
            }
            None => lines.push(Line::from(Span::styled(
                format!("  {}", app.run_problem(i).unwrap_or_default()),
                t.text(t.error),
            ))),
        }
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: false })
            .style(t.base()),
        body,
    );
}
