//! Ground-truth label segments against each run's predicted actions, coloured by judge,
//! with markers for the label stop (▼), the verdict's stop (◆), the deviation window (═)
//! and the current time (┃).

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::style::{Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::block;
use crate::app::App;
use crate::domain::{MarkerKind, deviation_window};
use crate::layout::{Panel, TimelineGeometry};
use agrivln_core::episode::Action;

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

/// Seconds between two time ticks, so that labels stay at least `min_cols` apart.
fn tick_step(span: f64, axis_w: usize, min_cols: usize) -> f64 {
    let per_col = span / axis_w.max(1) as f64;
    [
        0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0,
    ]
    .into_iter()
    .find(|s| s / per_col >= min_cols as f64)
    .unwrap_or(600.0)
}

/// The tick line: `0s      2s      4s` under the axis columns.
fn ticks(g: &TimelineGeometry) -> String {
    let w = g.axis_w() as usize;
    let step = tick_step(g.span, w, 6);
    let mut line = vec![' '; w];
    let mut t = 0.0;
    while t < g.span {
        let c = g.col_of(t);
        let label = if step < 1.0 {
            format!("{t:.1}s")
        } else {
            format!("{t:.0}s")
        };
        if c + label.len() <= w && line[c..c + label.len()].iter().all(|ch| *ch == ' ') {
            for (k, ch) in label.chars().enumerate() {
                line[c + k] = ch;
            }
        }
        t += step;
    }
    line.into_iter().collect()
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
    let Some(ep) = app.episode() else { return };
    let Some(g) = app.geometry().episode.as_ref().and_then(|e| e.timeline) else {
        return;
    };
    let body = g.body;
    let nw = g.name_w as usize;
    let w = g.axis_w() as usize;
    if w == 0 {
        return;
    }
    let col_of = |s: f64| g.col_of(s);
    let col_time = |c: usize| g.time_of(c);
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

    // Markers: the same list the marker jumps follow.
    let marks_list = app.markers();
    let focus = app.run_episode(app.view.run).map(|(_, s)| s);
    let dev = marks_list
        .iter()
        .any(|m| m.kind == MarkerKind::DeviationWindow)
        .then(|| focus.map(deviation_window))
        .flatten();
    let at = |c: usize, kinds: &[MarkerKind]| {
        marks_list
            .iter()
            .any(|m| kinds.contains(&m.kind) && col_of(m.t) == c)
    };
    let mut marks: Vec<Span> = vec![Span::styled(name(""), t.dimmed())];
    for c in 0..w {
        let (sym, colour) = if c == now_col {
            ("┃", t.time_cursor)
        } else if at(c, &[MarkerKind::LabelStop]) {
            ("▼", t.label_stop)
        } else if at(c, &[MarkerKind::PredictedStop, MarkerKind::DeviationStop]) {
            ("◆", t.pred_stop)
        } else if dev.is_some_and(|(a, b)| col_time(c) >= a && col_time(c) <= b) {
            ("═", t.deviation)
        } else {
            (" ", t.dim)
        };
        marks.push(Span::styled(sym, t.strong(colour)));
    }
    let mut lines = Vec::new();
    // Time ticks when there is a line for them.
    if body.height as usize >= app.runs.len() + 3 {
        lines.push(Line::from(vec![
            Span::styled(name("t"), t.dimmed()),
            Span::styled(ticks(&g), t.dimmed()),
        ]));
    }
    lines.push(Line::from(marks));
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
                    if s < 0.0 || s >= g.span {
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
