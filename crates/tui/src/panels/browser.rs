//! The episode browser: scene, complexity, instruction and each run's SR / NE / stop type,
//! with filters, sort and search.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::block;
use crate::action::Command;
use crate::app::App;
use agrivln_core::run::StopType;

/// Width of one run's column.
const RUN_COL: usize = 20;

/// Width of the focused run's claim-mismatch column.
const CLAIMS_COL: usize = 6;

/// `s` in exactly `w` columns: cut with `…` so that one column never runs into the next,
/// and always followed by at least one space.
fn pad(s: &str, w: usize) -> String {
    let mut out = super::ellipsis(s, w.saturating_sub(1));
    while out.chars().count() < w {
        out.push(' ');
    }
    out
}

/// Draws the browser screen.
pub fn draw(f: &mut Frame, area: Rect, app: &App) {
    let t = &app.theme;
    let rows = app.browser_rows();
    let b = &app.browser;
    let mut filters = Vec::new();
    // Filters and the NE sort follow the focused run: say which.
    let focus = app.focused_run().unwrap_or("no run");
    if b.failed_only {
        filters.push(format!("failed in {focus}"));
    }
    if b.deviation_only {
        filters.push(format!("deviation in {focus}"));
    }
    if b.mismatch_only {
        filters.push(format!("claim mismatches in {focus}"));
    }
    if let Some(p) = &b.pick {
        filters.push(p.describe(focus));
    }
    if let Some(s) = b.scene {
        filters.push(format!("scene {s}"));
    }
    if !b.search.is_empty() {
        filters.push(format!("\"{}\"", b.search));
    }
    let pending: usize = app.runs.iter().map(|r| r.pending()).sum();
    let scoring = if pending > 0 {
        format!(" · scoring, {pending} to go")
    } else {
        String::new()
    };
    let header = Line::from(vec![
        Span::styled(" agrivln ", t.strong(t.accent)),
        Span::styled(format!("{} ", app.root.display()), t.base()),
        Span::styled(
            format!(
                "· {} of {} episodes · {} run{}",
                rows.len(),
                app.episodes.loaded.len(),
                app.runs.len(),
                if app.runs.len() == 1 { "" } else { "s" }
            ),
            t.dimmed(),
        ),
        Span::styled(scoring, t.text(t.warn)),
        Span::styled(
            app.claims
                .progress(app.episodes.loaded.len())
                .map(|(done, all)| {
                    // A cold cache renders every frame's exact depth first: it can take a
                    // minute, which without a count looks like a hang.
                    format!(" · claims: {done} of {all} episodes analysed")
                })
                .unwrap_or_default(),
            t.text(t.warn),
        ),
    ]);
    f.render_widget(
        Paragraph::new(header).style(t.base()),
        Rect { height: 1, ..area },
    );

    let Some(g) = app.geometry().browser else {
        return;
    };
    let table = g.table;
    let title = format!(
        " episodes · sort {}{}{}{} ",
        b.sort.label(),
        if b.sort.by_run() {
            format!(" of {focus}")
        } else {
            String::new()
        },
        if filters.is_empty() {
            String::new()
        } else {
            format!(" · filter {}", filters.join(", "))
        },
        app.live_badge()
            .map(|l| format!(" · {l}"))
            .unwrap_or_default()
    );
    f.render_widget(block(t, title, false), table);
    let inner = crate::layout::inner(table);
    let mut head = format!(
        "{}{}{}{}",
        pad("episode", 14),
        pad("scene", 11),
        pad("cplx", 5),
        pad("T_stop", 8)
    );
    for (i, r) in app.runs.iter().enumerate() {
        let mark = if i == app.view.run && app.runs.len() > 1 {
            "▸"
        } else {
            ""
        };
        head.push_str(&pad(&format!("{mark}{}", r.name), RUN_COL));
    }
    let claims_col = !app.runs.is_empty() && app.claims.started();
    if claims_col {
        head.push_str(&pad(super::claims::COLUMN, CLAIMS_COL));
    }
    head.push_str("instruction");
    let mut lines = vec![Line::from(Span::styled(head, t.strong(t.title)))];
    if rows.is_empty() {
        lines.push(Line::from(Span::styled(
            "no episode matches the filters",
            t.dimmed(),
        )));
    }
    for (n, &i) in rows.iter().enumerate().skip(g.top).take(g.shown) {
        let e = &app.episodes.loaded[i];
        let sel = n == b.selected;
        let base = if sel { t.selected() } else { t.base() };
        let mut spans = vec![
            Span::styled(
                pad(&e.id.to_string(), 14),
                if sel { base } else { t.strong(t.accent) },
            ),
            Span::styled(pad(e.place().as_str(), 11), base),
            Span::styled(pad(e.complexity().as_str(), 5), base),
            Span::styled(pad(&format!("{:.1} s", e.stop_time()), 8), base),
        ];
        for r in &app.runs {
            let cell = match r.score(e.id) {
                Some(s) => {
                    let kind = match s.kind {
                        StopType::ValidStop => "stop",
                        StopType::Deviation => "deviation",
                        StopType::NoStop => "no_stop",
                    };
                    let mark = if s.sr == 1 { "✓" } else { "✗" };
                    let colour = if s.sr == 1 { t.ok } else { t.bad };
                    let style = if sel { base.fg(colour) } else { t.text(colour) };
                    Span::styled(pad(&format!("{mark} {:>5.2} {kind}", s.ne), RUN_COL), style)
                }
                None => {
                    let what = match r.episodes.get(&e.id) {
                        Some(crate::data::RunEpisode::Pending) => "…",
                        Some(_) => "unreadable",
                        None => "–",
                    };
                    Span::styled(pad(what, RUN_COL), if sel { base } else { t.dimmed() })
                }
            };
            spans.push(cell);
        }
        if claims_col {
            let (text, colour) = super::claims::count_cell(app, e.id);
            let style = if sel { base.fg(colour) } else { t.text(colour) };
            spans.push(Span::styled(pad(&text, CLAIMS_COL), style));
        }
        let used = 38 + RUN_COL * app.runs.len() + if claims_col { CLAIMS_COL } else { 0 };
        let room = (inner.width as usize).saturating_sub(used);
        spans.push(Span::styled(super::ellipsis(e.instruction(), room), base));
        lines.push(Line::from(spans));
    }
    f.render_widget(Paragraph::new(lines).style(t.base()), inner);

    let notes = app.notices();
    let y0 = table.bottom();
    for (k, n) in notes
        .iter()
        .enumerate()
        .take((area.bottom().saturating_sub(1 + y0)) as usize)
    {
        f.render_widget(
            Paragraph::new(Span::styled(n.clone(), t.text(t.warn))).style(t.base()),
            Rect::new(area.x, y0 + k as u16, area.width, 1),
        );
    }
    let footer = if app.mode().typing() {
        Line::from(vec![
            Span::styled(" search: ", t.strong(t.accent)),
            Span::styled(format!("{}▏", b.search), t.base()),
            Span::styled("  enter keep · esc clear", t.dimmed()),
        ])
    } else {
        hints(
            app,
            &super::claims::with_hint(
                app,
                &[
                    Command::Open,
                    Command::FilterFailed,
                    Command::FilterDeviation,
                    Command::FilterScene,
                    Command::Sort,
                    Command::Search,
                    Command::NextRun,
                    Command::Instruction,
                    Command::Help,
                    Command::Quit,
                ],
                Command::FilterDeviation,
                Command::FilterMismatch,
            ),
        )
    };
    f.render_widget(
        Paragraph::new(footer).style(t.base()),
        Rect::new(area.x, area.bottom().saturating_sub(1), area.width, 1),
    );
}

/// A footer of `key action` hints from the live bindings.
pub(crate) fn hints(app: &App, actions: &[Command]) -> Line<'static> {
    let t = &app.theme;
    let mut spans = Vec::new();
    if let Some(s) = &app.status {
        spans.push(Span::styled(format!(" {s} "), t.strong(t.warn)));
    }
    for &a in actions {
        // Only a key that does the action here: `q` bound to STOP in [annotate] is not
        // offered as quit.
        let key = app
            .keys
            .live_keys(&app.mode().contexts(), a)
            .first()
            .copied();
        let Some(key) = key else { continue };
        let short = key.to_string();
        spans.push(Span::styled(format!(" {short}"), t.strong(t.accent)));
        // An annotator turns the cursor on to mark objects, not to read depth.
        let annotating = app.screen() == crate::mode::Screen::Annotate;
        let name = match a {
            Command::Cursor if annotating => "mark",
            Command::Back if annotating && app.mode().mark().is_some() => "drop mark",
            Command::Back if annotating && app.cursor().is_some() => "end marking",
            a => short_name(a),
        };
        spans.push(Span::styled(format!(" {name} "), t.dimmed()));
    }
    Line::from(spans)
}

fn short_name(a: Command) -> &'static str {
    match a {
        Command::Open => "open",
        Command::FilterFailed => "failed",
        Command::FilterDeviation => "deviation",
        Command::FilterMismatch => "mismatch",
        Command::NextMismatch => "mismatch",
        Command::FilterScene => "scene",
        Command::Sort => "sort",
        Command::Search => "search",
        Command::Help => "help",
        Command::Quit => "quit",
        Command::StepForward => "step",
        Command::PlayPause => "play",
        Command::NextDisagreement => "disagree",
        Command::NextMarker => "marker",
        Command::Cursor => "cursor",
        Command::MarkCell => "mark cell",
        Command::MarkObject => "name object",
        Command::Unmark => "unmark",
        Command::Zoom => "zoom",
        Command::NextRun => "run",
        Command::ToggleRaw => "raw",
        Command::Back => "back",
        Command::Forward => "FORWARD",
        Command::LeftRotate => "LEFT",
        Command::RightRotate => "RIGHT",
        Command::Stop => "STOP",
        Command::Thought => "note",
        Command::Instruction => "instruction",
        _ => a.name(),
    }
}
