//! The episode browser: scene, complexity, instruction and each run's SR / NE / stop type,
//! with filters, sort and search.

use ratatui::Frame;
use ratatui::layout::Rect;
use ratatui::text::{Line, Span};
use ratatui::widgets::Paragraph;

use super::block;
use crate::run::StopType;
use crate::tui::action::Action;
use crate::tui::app::App;

/// Width of one run's column.
const RUN_COL: usize = 20;

/// Lines of notices under the table: runs with episodes the dataset lacks, unloadable
/// episodes.
pub fn notices(app: &App) -> Vec<String> {
    let mut out = Vec::new();
    for r in &app.runs {
        if !r.unknown.is_empty() {
            let ids: Vec<String> = r.unknown.iter().map(ToString::to_string).collect();
            out.push(format!(
                "run {}: {} episode{} not in the dataset: {}",
                r.name,
                ids.len(),
                if ids.len() == 1 { "" } else { "s" },
                ids.join(", ")
            ));
        }
    }
    for (id, e) in &app.episodes.broken {
        out.push(format!("{id} cannot be opened: {e}"));
    }
    out
}

/// The table's rectangle (with its border) inside the screen.
pub fn table_rect(app: &App) -> Rect {
    let a = app.area;
    let n = notices(app)
        .len()
        .min(a.height.saturating_sub(6) as usize / 2) as u16;
    Rect::new(a.x, a.y + 1, a.width, a.height.saturating_sub(2 + n))
}

/// Rows of episodes that fit in the table.
fn visible(app: &App) -> usize {
    table_rect(app).height.saturating_sub(3).max(1) as usize
}

/// The first row shown, keeping the selection in view.
pub fn scroll_top(app: &App) -> usize {
    app.browser.selected.saturating_sub(visible(app) - 1)
}

fn pad(s: &str, w: usize) -> String {
    let mut out: String = s.chars().take(w).collect();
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
    if b.failed_only {
        filters.push("failed".to_string());
    }
    if b.deviation_only {
        filters.push("deviation".to_string());
    }
    if let Some(s) = b.scene {
        filters.push(format!("scene {s}"));
    }
    if !b.search.is_empty() {
        filters.push(format!("\"{}\"", b.search));
    }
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
    ]);
    f.render_widget(
        Paragraph::new(header).style(t.base()),
        Rect { height: 1, ..area },
    );

    let table = table_rect(app);
    let title = format!(
        " episodes · sort {}{}{} ",
        b.sort.label(),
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
    let inner = crate::tui::layout::inner(table);
    let mut head = format!(
        "{}{}{}{}",
        pad("episode", 14),
        pad("scene", 11),
        pad("cplx", 5),
        pad("T_stop", 8)
    );
    for r in &app.runs {
        head.push_str(&pad(&r.name, RUN_COL));
    }
    head.push_str("instruction");
    let mut lines = vec![Line::from(Span::styled(head, t.strong(t.title)))];
    if rows.is_empty() {
        lines.push(Line::from(Span::styled(
            "no episode matches the filters",
            t.dimmed(),
        )));
    }
    let top = scroll_top(app);
    for (n, &i) in rows.iter().enumerate().skip(top).take(visible(app)) {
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
            let cell = match r.get(e.id) {
                Some((_, s)) => {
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
                    let what = if r.episodes.contains_key(&e.id) {
                        "unreadable"
                    } else {
                        "–"
                    };
                    Span::styled(pad(what, RUN_COL), if sel { base } else { t.dimmed() })
                }
            };
            spans.push(cell);
        }
        spans.push(Span::styled(e.instruction().to_string(), base));
        lines.push(Line::from(spans));
    }
    f.render_widget(Paragraph::new(lines).style(t.base()), inner);

    let notes = notices(app);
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
    let footer = if b.typing {
        Line::from(vec![
            Span::styled(" search: ", t.strong(t.accent)),
            Span::styled(format!("{}▏", b.search), t.base()),
            Span::styled("  enter keep · esc clear", t.dimmed()),
        ])
    } else {
        hints(
            app,
            &[
                Action::Open,
                Action::FilterFailed,
                Action::FilterDeviation,
                Action::FilterScene,
                Action::Sort,
                Action::Search,
                Action::Help,
                Action::Quit,
            ],
        )
    };
    f.render_widget(
        Paragraph::new(footer).style(t.base()),
        Rect::new(area.x, area.bottom().saturating_sub(1), area.width, 1),
    );
}

/// A footer of `key action` hints from the live bindings.
pub fn hints(app: &App, actions: &[Action]) -> Line<'static> {
    let t = &app.theme;
    let mut spans = Vec::new();
    if let Some(s) = &app.status {
        spans.push(Span::styled(format!(" {s} "), t.strong(t.warn)));
    }
    for &a in actions {
        let key = app
            .contexts()
            .iter()
            .find_map(|c| app.keys.keys(*c, a).first().copied());
        let Some(key) = key else { continue };
        let short = key.to_string();
        spans.push(Span::styled(format!(" {short}"), t.strong(t.accent)));
        spans.push(Span::styled(format!(" {} ", short_name(a)), t.dimmed()));
    }
    Line::from(spans)
}

fn short_name(a: Action) -> &'static str {
    match a {
        Action::Open => "open",
        Action::FilterFailed => "failed",
        Action::FilterDeviation => "deviation",
        Action::FilterScene => "scene",
        Action::Sort => "sort",
        Action::Search => "search",
        Action::Help => "help",
        Action::Quit => "quit",
        Action::StepForward => "step",
        Action::PlayPause => "play",
        Action::NextDisagreement => "disagree",
        Action::NextMarker => "marker",
        Action::Cursor => "cursor",
        Action::Zoom => "zoom",
        Action::NextRun => "run",
        Action::ToggleRaw => "raw",
        Action::Back => "back",
        Action::Forward => "FORWARD",
        Action::LeftRotate => "LEFT",
        Action::RightRotate => "RIGHT",
        Action::Stop => "STOP",
        Action::Thought => "note",
        _ => a.name(),
    }
}
