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

/// The longest of `forms` (whole words or abbreviations, longest first) that fits `w`
/// columns: a label is never cut mid-word ("greenh"), the shortest form is cut only when
/// even it does not fit.
fn fitted(forms: &[&str], w: usize) -> String {
    forms
        .iter()
        .find(|f| f.chars().count() <= w)
        .map(|f| f.to_string())
        .unwrap_or_else(|| {
            forms
                .last()
                .map_or("", |f| f)
                .chars()
                .take(w.max(1))
                .collect()
        })
}

/// A scene's group label in `w` columns.
fn scene_label(p: Place, w: usize) -> String {
    let forms: &[&str] = match p {
        Place::Farm => &["farm"],
        Place::Greenhouse => &["greenhouse", "g.house", "gh."],
        Place::Forest => &["forest", "for."],
        Place::Mountain => &["mountain", "mount.", "mtn"],
        Place::Garden => &["garden", "gdn."],
        Place::Village => &["village", "vill.", "vil"],
    };
    fitted(forms, w)
}

/// An outcome's bar label in `w` columns.
fn outcome_label(o: crate::dashboard::Outcome, w: usize) -> String {
    use crate::dashboard::Outcome;
    use agrivln_core::run::StopType;
    let forms: &[&str] = match o {
        Outcome::Kind(StopType::ValidStop) => &["stop"],
        Outcome::Kind(StopType::Deviation) => &["deviation", "deviat.", "dev."],
        Outcome::Kind(StopType::NoStop) => &["no_stop", "nostop", "none"],
        Outcome::ModelError => &["model error", "error", "err."],
        Outcome::Missing => &["missing", "miss."],
    };
    fitted(forms, w)
}

/// The value drawn inside a bar of colour `bar`: black or white, whichever reads on it, on
/// the bar's own colour (drawn on the panel's background it read as a dark notch).
fn value_on(bar: Color) -> Style {
    let fg = match bar {
        Color::Rgb(r, g, b) => {
            // Relative luminance, sRGB weights; light bars get black digits.
            let l = 0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b);
            if l > 140.0 {
                Color::Black
            } else {
                Color::White
            }
        }
        _ => return Style::default().add_modifier(Modifier::REVERSED | Modifier::BOLD),
    };
    Style::default().fg(fg).bg(bar).add_modifier(Modifier::BOLD)
}

/// Draws the dashboard over `area`.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    f.render_widget(Clear, area);
    f.render_widget(Paragraph::new("").style(t.base()), area);
    let d = &app.dashboard;
    let (header, charts, footer) = crate::dashboard_layout::areas(area);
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
    let place = crate::dashboard_layout::place(d, app.view.run, chart, r);
    f.render_widget(block(t, title, focused), r);
    draw_axis(f, place.axis, &place.top, t);
    let picked = |i: usize| focused && i == sel;
    let label_style = |i: usize| {
        if picked(i) {
            t.strong(t.accent).add_modifier(Modifier::REVERSED)
        } else {
            t.dimmed()
        }
    };
    let mut bc = BarChart::default().style(t.base()).group_gap(1).bar_gap(0);
    match chart {
        Chart::SceneSr | Chart::SceneNe => {
            let k = d.runs.len().max(1);
            let bw = place.bar_w;
            let ne_max = crate::dashboard_layout::scene_ne_max(d);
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
                            .value_style(value_on(run_colour(t, ri)))
                    })
                    .collect();
                let w = (bw as usize * k).max(1);
                bc = bc.data(
                    BarGroup::default()
                        .label(Line::styled(scene_label(p, w), label_style(i)))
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
            let bw = place.bar_w;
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
                        .value_style(value_on(t.accent))
                })
                .collect();
            bc = bc
                .data(BarGroup::default().bars(&bars))
                .bar_width(bw)
                .bar_gap(1);
        }
        Chart::Outcomes => {
            let all = d.runs.get(app.view.run).and_then(|r| r.splits.all.clone());
            let bw = place.bar_w;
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
                        .label(Line::styled(outcome_label(*o, bw as usize), label_style(i)))
                        .style(Style::default().fg(colour))
                        .value_style(value_on(colour))
                })
                .collect();
            bc = bc
                .data(BarGroup::default().bars(&bars))
                .bar_width(bw)
                .bar_gap(1);
        }
    }
    f.render_widget(bc, place.plot);
}

/// A vertical scale in `area`: `top` at the first row, `0` at the bars' baseline (the row
/// above the label row), a rule between.
fn draw_axis(f: &mut Frame, area: Rect, top: &str, t: &Theme) {
    if area.width < 2 || area.height < 3 {
        return;
    }
    let w = area.width as usize - 1;
    let base = area.height - 2;
    let lines: Vec<Line> = (0..area.height)
        .map(|row| {
            let (label, tick) = match row {
                0 => (top, '┤'),
                r if r == base => ("0", '┤'),
                r if r > base => ("", ' '),
                _ => ("", '│'),
            };
            Line::from(vec![
                Span::styled(format!("{label:>w$}"), t.dimmed()),
                Span::styled(tick.to_string(), t.text(t.border)),
            ])
        })
        .collect();
    f.render_widget(Paragraph::new(lines).style(t.base()), area);
}
