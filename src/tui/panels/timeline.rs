//! Ground-truth label segments against each run's predicted actions, coloured by judge,
//! with markers for the label stop (▼), the verdict's stop (◆), the deviation window (═)
//! and the current time (┃).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::block;
use crate::episode::Action;
use crate::run::StopType;
use crate::tui::app::{App, deviation_window};
use crate::tui::layout::{Panel, inner};

/// One letter per action.
fn letter(a: Action) -> char {
    match a {
        Action::Forward => 'F',
        Action::LeftRotate => 'L',
        Action::RightRotate => 'R',
        Action::Stop => 'S',
        Action::Wait => 'W',
    }
}

/// Columns taken by the row names.
fn name_width(body: Rect) -> u16 {
    (body.width / 5).clamp(6, 14)
}

/// The seconds the timeline spans.
fn span_seconds(app: &App) -> f64 {
    app.view
        .steps
        .last()
        .map_or(1.0, |k| k.seconds() + 0.2)
        .max(0.2)
}

/// The time at terminal column `x` of the panel's inside, if it is on the time axis.
pub fn time_at(app: &App, body: Rect, x: u16) -> Option<f64> {
    let nw = name_width(body);
    let w = body.width.saturating_sub(nw);
    if w == 0 || x < body.x + nw || x >= body.right() {
        return None;
    }
    Some((x - body.x - nw) as f64 / w as f64 * span_seconds(app))
}

/// Draws the timeline panel.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(
        block(
            t,
            " timeline  ▼ label stop  ◆ stop  ═ deviation window ",
            app.view.zoom == Some(Panel::Timeline),
        ),
        area,
    );
    let body = inner(area);
    let Some(ep) = app.episode() else { return };
    let nw = name_width(body) as usize;
    let w = (body.width as usize).saturating_sub(nw);
    if w == 0 {
        return;
    }
    let total = span_seconds(app);
    let col_of = |s: f64| (((s / total) * w as f64).floor() as usize).min(w - 1);
    let col_time = |c: usize| (c as f64 + 0.5) / w as f64 * total;
    let now_col = col_of(app.key().seconds());
    let name = |s: &str| {
        let mut n: String = s.chars().take(nw - 1).collect();
        while n.chars().count() < nw {
            n.push(' ');
        }
        n
    };
    let cursor = |st: Style, c: usize| {
        if c == now_col {
            st.add_modifier(Modifier::REVERSED)
        } else {
            st
        }
    };

    // Markers.
    let mut marks: Vec<Span> = vec![Span::styled(name(""), t.dimmed())];
    let focus = app.run_episode(app.view.run).map(|(_, s)| s);
    let dev = focus
        .filter(|s| s.kind == StopType::Deviation)
        .map(deviation_window);
    let stop = focus
        .filter(|s| s.kind != StopType::NoStop)
        .map(|s| s.stop_t);
    for c in 0..w {
        let (sym, colour) = if c == now_col {
            ("┃", t.time_cursor)
        } else if c == col_of(ep.stop_time()) {
            ("▼", t.label_stop)
        } else if stop.is_some_and(|s| c == col_of(s)) {
            ("◆", t.pred_stop)
        } else if dev.is_some_and(|(a, b)| col_time(c) >= a && col_time(c) <= b) {
            ("═", t.deviation)
        } else {
            (" ", t.dim)
        };
        marks.push(Span::styled(sym, t.strong(colour)));
    }
    let mut lines = vec![Line::from(marks)];

    // Labels.
    let mut row = vec![Span::styled(name("label"), t.strong(t.fg))];
    for c in 0..w {
        let span = match ep.labels.action_at(col_time(c)) {
            Some(a) => Span::styled(
                letter(a).to_string(),
                cursor(Style::default().fg(t.bg).bg(t.action(a)), c),
            ),
            None => Span::styled("·", cursor(t.dimmed(), c)),
        };
        row.push(span);
    }
    lines.push(Line::from(row));

    // Runs.
    for (i, run) in app.runs.iter().enumerate() {
        let focused = i == app.view.run;
        let label_style = if focused {
            t.strong(t.accent)
        } else {
            t.base()
        };
        let mut row = vec![Span::styled(name(&run.name), label_style)];
        match app.runs[i].get(ep.id) {
            None => {
                let why = app.run_problem(i).unwrap_or_default();
                row.push(Span::styled(
                    why.chars().take(w).collect::<String>(),
                    t.text(t.error),
                ));
            }
            Some((r, score)) => {
                // Each column shows the predictions in its time span: wrong if any is wrong.
                let mut cols: Vec<Option<(char, bool)>> = vec![None; w];
                for (p, ok) in r.predictions().iter().zip(&score.judges) {
                    let Some(s) = p.seconds() else { continue };
                    if s < 0.0 || s >= total {
                        continue;
                    }
                    let c = col_of(s);
                    let ch = p.parsed_action().map_or('?', letter);
                    cols[c] = Some(match cols[c] {
                        Some((first, prev_ok)) => (first, prev_ok && *ok),
                        None => (ch, *ok),
                    });
                }
                // A column between two predictions repeats the one before (wide timelines).
                let mut last: Option<(char, bool)> = None;
                for (c, cell) in cols.iter().enumerate() {
                    let shown = match cell {
                        Some(x) => {
                            last = Some(*x);
                            Some(*x)
                        }
                        None if col_time(c)
                            < r.predictions()
                                .iter()
                                .filter_map(|p| p.seconds())
                                .fold(0.0, f64::max)
                                + 0.2 =>
                        {
                            last
                        }
                        None => None,
                    };
                    row.push(match shown {
                        Some((ch, ok)) => Span::styled(
                            ch.to_string(),
                            cursor(
                                Style::default().fg(t.bg).bg(if ok { t.ok } else { t.bad }),
                                c,
                            ),
                        ),
                        None => Span::styled("·", cursor(t.dimmed(), c)),
                    });
                }
            }
        }
        lines.push(Line::from(row));
    }
    f.render_widget(Paragraph::new(lines).style(t.base()), body);
}
