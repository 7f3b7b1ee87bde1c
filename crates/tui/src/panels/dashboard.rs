//! The dashboard screen, over the browser: per-scene SR and NE bars for every run, the
//! focused run's NE histogram and outcome counts (ratatui `BarChart`s), the selected bar's
//! numbers, and the keys. Numbers come from `tui::dashboard` (the evaluator's aggregates).

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Bar, BarChart, BarGroup, Clear, Paragraph};

use super::{block, message};
use crate::action::Command;
use crate::app::App;
use crate::dashboard::{Chart, NE_BINS, OUTCOMES, Pick};
use crate::keymap::Context;
use crate::theme::Theme;
use agrivln_core::episode::Place;

/// Each run's bar colour, by its index.
fn run_colour(t: &Theme, i: usize) -> Color {
    [t.accent, t.warn, t.ok, t.deviation, t.left, t.pred_stop][i % 6]
}

/// A scene's name cut to `w` characters for a group label.
fn short(p: Place, w: usize) -> String {
    p.as_str().chars().take(w.max(1)).collect()
}

/// The dashboard's four chart areas, header and footer for `area`.
pub(crate) fn areas(area: Rect) -> (Rect, [Rect; 4], Rect) {
    let [header, body, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(0),
        Constraint::Length(2),
    ])
    .areas(area);
    let [top, bottom] =
        Layout::vertical([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(body);
    let [a, b] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(top);
    let [c, d] =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(bottom);
    (header, [a, b, c, d], footer)
}

/// Bar width for `groups` groups of `bars` bars in `w` columns, with one column between
/// groups and `gap` between the bars of a group.
fn bar_width(w: u16, groups: usize, bars: usize, gap: u16) -> u16 {
    let gaps = groups.saturating_sub(1) as u16 + (groups * bars.saturating_sub(1)) as u16 * gap;
    (w.saturating_sub(gaps) / (groups * bars).max(1) as u16).clamp(1, 6)
}

/// Draws the dashboard over `area`.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(Clear, area);
    f.render_widget(Paragraph::new("").style(t.base()), area);
    let d = &app.dashboard;
    let (header, charts, footer) = areas(area);
    let mut head = vec![
        Span::styled(" dashboard ", t.strong(t.accent)),
        Span::styled(
            format!("· {} episodes · ", app.episodes.loaded.len()),
            t.dimmed(),
        ),
    ];
    for (i, r) in d.runs.iter().enumerate() {
        let mark = if i == app.view.run { "▸" } else { "" };
        head.push(Span::styled(
            format!("■ {mark}{} ", r.name),
            t.text(run_colour(t, i)),
        ));
    }
    let pending: usize = d.runs.iter().map(|r| r.pending).sum();
    if pending > 0 {
        head.push(Span::styled(
            format!("⟳ scoring, {pending} episodes to go "),
            t.text(t.warn),
        ));
    }
    f.render_widget(Paragraph::new(Line::from(head)).style(t.base()), header);
    if d.runs.is_empty() {
        let body = Rect::new(
            area.x,
            header.bottom(),
            area.width,
            area.height.saturating_sub(3),
        );
        message(f, body, t, super::NO_RUN, false);
    } else {
        for (k, (chart, r)) in Chart::ALL.iter().zip(charts).enumerate() {
            draw_chart(f, r, app, *chart, k == d.chart);
        }
    }
    let [detail, keys] =
        Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(footer);
    let mut info = Vec::new();
    if let Some(s) = &app.status {
        info.push(Span::styled(format!(" {s} "), t.strong(t.warn)));
    }
    info.push(Span::styled(format!(" {}", selection(app)), t.base()));
    f.render_widget(Paragraph::new(Line::from(info)).style(t.base()), detail);
    let k = |c: Command| app.keys.describe(Context::Dashboard, c);
    let hint = format!(
        " {}/{} bar  {}/{} chart  {} filter the browser  {} run  {} back",
        k(Command::StepBack),
        k(Command::StepForward),
        k(Command::Up),
        k(Command::Down),
        k(Command::Open),
        k(Command::NextRun),
        app.keys.describe(Context::Global, Command::Back),
    );
    f.render_widget(
        Paragraph::new(Span::styled(hint, t.dimmed())).style(t.base()),
        keys,
    );
}

/// The selected bar's numbers, in words.
fn selection(app: &App) -> String {
    let d = &app.dashboard;
    let run = app.view.run;
    let Some(focus) = d.runs.get(run) else {
        return String::new();
    };
    match d.pick() {
        Some(Pick::Scene(p)) => {
            let per: Vec<String> = d
                .runs
                .iter()
                .filter_map(|r| {
                    r.splits.scene(p).map(|a| {
                        format!(
                            "{} SR {:.1}% NE {:.2} m ({} ep)",
                            r.name,
                            a.sr * 100.0,
                            a.ne,
                            a.episodes
                        )
                    })
                })
                .collect();
            format!("{p}: {}", per.join(" · "))
        }
        Some(Pick::Ne(lo, hi)) => {
            let h = focus.histogram();
            let i = NE_BINS.iter().position(|&e| e == lo).unwrap_or(0);
            format!(
                "{}: {} episode(s) with NE {}",
                focus.name,
                h.get(i).copied().unwrap_or(0),
                crate::dashboard::bin_label(lo, hi)
            )
        }
        Some(Pick::Outcome(o)) => {
            let n = focus.splits.all.as_ref().map_or(0, |a| o.count(a));
            let extra = if focus.unreadable > 0 {
                format!(" ({} unreadable, left out)", focus.unreadable)
            } else {
                String::new()
            };
            format!("{}: {} {n}{extra}", focus.name, o.label())
        }
        None => String::new(),
    }
}

fn draw_chart(f: &mut Frame, r: Rect, app: &App, chart: Chart, focused: bool) {
    let t = &app.theme;
    let d = &app.dashboard;
    let sel = d.bar[Chart::ALL.iter().position(|c| *c == chart).unwrap_or(0)];
    let focus_name = d.runs.get(app.view.run).map_or("", |r| r.name.as_str());
    let title = match chart {
        Chart::SceneSr => " SR % per scene ".to_string(),
        Chart::SceneNe => " NE m per scene ".to_string(),
        Chart::NeHistogram => format!(" NE histogram · {focus_name} "),
        Chart::Outcomes => format!(" outcomes · {focus_name} "),
    };
    let inner_w = r.width.saturating_sub(2);
    let picked = |i: usize| focused && i == sel;
    let label_style = |i: usize| {
        if picked(i) {
            t.strong(t.accent).add_modifier(Modifier::REVERSED)
        } else {
            t.dimmed()
        }
    };
    let mut bc = BarChart::default()
        .block(block(t, title, focused))
        .style(t.base())
        .value_style(Style::default().fg(t.bg).add_modifier(Modifier::BOLD))
        .group_gap(1)
        .bar_gap(0);
    match chart {
        Chart::SceneSr | Chart::SceneNe => {
            let k = d.runs.len().max(1);
            let bw = bar_width(inner_w, d.scenes.len(), k, 0);
            let ne_max = d
                .runs
                .iter()
                .flat_map(|r| r.splits.scenes.iter().map(|(_, a)| a.ne))
                .fold(0.0f64, f64::max);
            for (i, &p) in d.scenes.iter().enumerate() {
                let bars: Vec<Bar> = d
                    .runs
                    .iter()
                    .enumerate()
                    .map(|(ri, run)| {
                        let a = run.splits.scene(p);
                        let (v, text) = match (chart, a) {
                            (Chart::SceneSr, Some(a)) => (
                                (a.sr * 100.0).round() as u64,
                                format!("{:.0}", a.sr * 100.0),
                            ),
                            (_, Some(a)) => ((a.ne * 100.0).round() as u64, format!("{:.1}", a.ne)),
                            (_, None) => (0, "–".into()),
                        };
                        Bar::default()
                            .value(v)
                            .text_value(text)
                            .style(Style::default().fg(run_colour(t, ri)))
                    })
                    .collect();
                let w = (bw as usize * k).max(1);
                bc = bc.data(
                    BarGroup::default()
                        .label(Line::styled(short(p, w), label_style(i)))
                        .bars(&bars),
                );
            }
            bc = bc.bar_width(bw).max(match chart {
                Chart::SceneSr => 100,
                _ => ((ne_max * 100.0).ceil() as u64).max(1),
            });
        }
        Chart::NeHistogram => {
            let h = d
                .runs
                .get(app.view.run)
                .map(|r| r.histogram())
                .unwrap_or_default();
            let bw = bar_width(inner_w, 1, h.len(), 1);
            let bars: Vec<Bar> = h
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    let (lo, hi) = (NE_BINS[i], NE_BINS[i + 1]);
                    let label = if hi.is_finite() {
                        format!("{lo}-{hi}")
                    } else {
                        format!("{lo}+")
                    };
                    Bar::default()
                        .value(n as u64)
                        .label(Line::styled(label, label_style(i)))
                        .style(Style::default().fg(t.accent))
                })
                .collect();
            bc = bc
                .data(BarGroup::default().bars(&bars))
                .bar_width(bw)
                .bar_gap(1);
        }
        Chart::Outcomes => {
            let all = d.runs.get(app.view.run).and_then(|r| r.splits.all.clone());
            let bw = bar_width(inner_w, 1, OUTCOMES.len(), 1);
            let bars: Vec<Bar> = OUTCOMES
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let n = all.as_ref().map_or(0, |a| o.count(a));
                    let colour = match i {
                        0 => t.ok,
                        1 => t.deviation,
                        2 => t.bad,
                        3 => t.error,
                        _ => t.dim,
                    };
                    Bar::default()
                        .value(n as u64)
                        .label(Line::styled(o.label(), label_style(i)))
                        .style(Style::default().fg(colour))
                })
                .collect();
            bc = bc
                .data(BarGroup::default().bars(&bars))
                .bar_width(bw)
                .bar_gap(1);
        }
    }
    f.render_widget(bc, r);
}
