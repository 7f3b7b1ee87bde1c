//! The paper-style comparison table, as aligned text or Markdown.

use super::cells::{Metric, cell, notes, percent};
use super::{ReportContext, complexity_columns, fmt_tokens};
use crate::aggregate::Aggregate;
use crate::run::RunEvaluation;
use crate::uncertainty::Split;
use agrivln_core::episode::Place;

const METRICS: [&str; 4] = ["SR", "NE", "TU_p", "TU_c"];

fn metric_cells(
    ctx: &ReportContext,
    ri: usize,
    split: Split,
    a: Option<&Aggregate>,
) -> Vec<String> {
    vec![
        cell(ctx, ri, split, a, Metric::Sr).text(),
        cell(ctx, ri, split, a, Metric::Ne).text(),
        fmt_tokens(a.and_then(|a| a.tu_p)),
        fmt_tokens(a.and_then(|a| a.tu_c)),
    ]
}

fn count(a: Option<&Aggregate>) -> usize {
    a.map_or(0, |a| a.episodes)
}

/// Column groups: a title and the cells of each row (one row per run).
#[derive(Clone)]
struct Group {
    title: String,
    heads: Vec<&'static str>,
    rows: Vec<Vec<String>>,
}

fn comparison_groups(runs: &[RunEvaluation], ctx: &ReportContext) -> Vec<Group> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    (0..3)
        .map(|i| {
            let (title, split, agg) = complexity_columns(first)[i];
            Group {
                title: format!("{title} ({})", count(agg)),
                heads: METRICS.to_vec(),
                rows: runs
                    .iter()
                    .enumerate()
                    .map(|(ri, r)| metric_cells(ctx, ri, split, complexity_columns(r)[i].2))
                    .collect(),
            }
        })
        .collect()
}

fn scene_groups(runs: &[RunEvaluation], ctx: &ReportContext) -> Vec<Group> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    Place::ALL
        .into_iter()
        .filter(|&p| first.splits.scene(p).is_some())
        .map(|p| Group {
            title: format!("{p} ({})", count(first.splits.scene(p))),
            heads: vec!["SR", "NE"],
            rows: runs
                .iter()
                .enumerate()
                .map(|(ri, r)| {
                    let a = r.splits.scene(p);
                    let split = Split::Scene(p);
                    vec![
                        cell(ctx, ri, split, a, Metric::Sr).text(),
                        cell(ctx, ri, split, a, Metric::Ne).text(),
                    ]
                })
                .collect(),
        })
        .collect()
}

/// What each run's numbers are made of: verdicts, missing episodes and failed steps, so a
/// reader sees when a mean rests on no-stop zeros or on model errors.
fn outcome_groups(runs: &[RunEvaluation]) -> Vec<Group> {
    let row = |r: &RunEvaluation| -> Vec<String> {
        let Some(a) = r.splits.all.as_ref() else {
            return vec!["–".into(); 6];
        };
        let o = super::Outcomes::of(r);
        vec![
            o.stops.to_string(),
            o.deviations.to_string(),
            o.no_stops.to_string(),
            o.missing.to_string(),
            o.reference_fails.to_string(),
            if a.failed_steps == 0 {
                "0".to_string()
            } else {
                let s = if a.failed_steps == 1 { "" } else { "s" };
                format!("{} ({} step{s})", a.failed_episodes, a.failed_steps)
            },
        ]
    };
    vec![Group {
        title: "Episodes by outcome (all)".into(),
        heads: vec![
            "stop",
            "deviation",
            "no_stop",
            "missing",
            "ref. fails",
            "failed steps",
        ],
        rows: runs.iter().map(row).collect(),
    }]
}

/// Per compared run, one row per split: Δ (run − baseline) with its interval and p-value.
fn paired_rows(
    runs: &[RunEvaluation],
    ctx: &ReportContext,
) -> Option<(String, Vec<String>, Vec<Group>)> {
    let u = ctx.uncertainty.as_ref()?;
    let base = runs.get(u.baseline?)?;
    let mut names = Vec::new();
    let mut rows = Vec::new();
    let diff = |d: &crate::uncertainty::Difference| {
        format!(
            "{:+.2} [{:+.2}, {:+.2}] p{}",
            d.delta,
            d.ci.lo,
            d.ci.hi,
            fmt_p(d.p)
        )
    };
    for (ri, r) in runs.iter().enumerate() {
        let Some(c) = u.comparisons.get(ri).and_then(Option::as_ref) else {
            continue;
        };
        for (split, p) in &c.splits {
            names.push(format!("{} · {}", r.name, split.name()));
            rows.push(vec![
                p.paired.to_string(),
                diff(&p.sr),
                diff(&p.ne),
                diff(&p.isr),
            ]);
        }
    }
    if rows.is_empty() {
        return None;
    }
    let title = format!(
        "Paired with {} (Δ = run − baseline, {}% interval)",
        base.name,
        percent(u.options.level)
    );
    Some((
        title.clone(),
        names,
        vec![Group {
            title,
            heads: vec!["paired", "ΔSR", "ΔNE", "ΔISR"],
            rows,
        }],
    ))
}

/// A p-value with its relation, as a reader wants it: `=0.031`, or `<0.001`.
pub(crate) fn fmt_p(p: f64) -> String {
    if p < 0.001 {
        "<0.001".into()
    } else {
        format!("={p:.3}")
    }
}

/// Episodes left out of each comparison, named.
fn excluded_lines(runs: &[RunEvaluation], ctx: &ReportContext) -> Vec<String> {
    let Some(u) = ctx.uncertainty.as_ref() else {
        return Vec::new();
    };
    runs.iter()
        .enumerate()
        .filter_map(|(ri, r)| {
            let c = u.comparisons.get(ri)?.as_ref()?;
            (!c.excluded.is_empty()).then(|| {
                format!(
                    "{}: {} episode{} left out of the pairing (missing from one of the two runs): {}",
                    r.name,
                    c.excluded.len(),
                    if c.excluded.len() == 1 { "" } else { "s" },
                    c.excluded.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect()
}

/// [`text_grid`] in blocks of whole groups, each at most `width` columns where one group
/// fits, stacked with a blank line between (`None`: one block).
fn text_grids(label: &str, names: &[String], groups: &[Group], width: Option<usize>) -> String {
    let Some(width) = width else {
        return text_grid(label, names, groups);
    };
    let mut out = String::new();
    let mut block: Vec<Group> = Vec::new();
    for g in groups {
        let mut with = block.clone();
        with.push(g.clone());
        if !block.is_empty() && grid_width(&text_grid(label, names, &with)) > width {
            out.push_str(&text_grid(label, names, &block));
            out.push('\n');
            block = vec![g.clone()];
        } else {
            block = with;
        }
    }
    if !block.is_empty() {
        out.push_str(&text_grid(label, names, &block));
    }
    out
}

/// The widest line of a rendered grid, in characters, trailing spaces aside.
fn grid_width(grid: &str) -> usize {
    grid.lines()
        .map(|l| l.trim_end().chars().count())
        .max()
        .unwrap_or(0)
}

/// `text` wrapped at spaces into lines of at most `width` characters (a longer word stays
/// whole), continuation lines indented two spaces past the first line's indent.
pub(crate) fn wrap(text: &str, width: usize) -> Vec<String> {
    let body = text.trim_start();
    let lead = &text[..text.len() - body.len()];
    let mut lines = Vec::new();
    let mut line = lead.to_string();
    let mut words = 0;
    for word in body.split(' ') {
        if words > 0 && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::replace(&mut line, format!("{lead}  ")));
            words = 0;
        }
        if words > 0 {
            line.push(' ');
        }
        line.push_str(word);
        words += 1;
    }
    lines.push(line);
    lines
}

fn text_grid(label: &str, names: &[String], groups: &[Group]) -> String {
    let name_w = names
        .iter()
        .map(|n| n.chars().count())
        .chain([label.len()])
        .max()
        .unwrap_or(3);
    let widths: Vec<Vec<usize>> = groups
        .iter()
        .map(|g| {
            g.heads
                .iter()
                .enumerate()
                .map(|(j, h)| {
                    g.rows
                        .iter()
                        .map(|r| r[j].chars().count())
                        .chain([h.len(), 4])
                        .max()
                        .unwrap_or(4)
                })
                .collect()
        })
        .collect();
    let group_w: Vec<usize> = groups
        .iter()
        .zip(&widths)
        .map(|(g, w)| {
            let inner = w.iter().sum::<usize>() + 2 * w.len();
            inner.max(g.title.chars().count() + 2)
        })
        .collect();
    let mut out = String::new();
    let pad = |s: &str, w: usize| format!("{s:<w$}");
    // Row 1: group titles.
    out.push_str(&pad("", name_w));
    for (g, &w) in groups.iter().zip(&group_w) {
        out.push_str(" │ ");
        out.push_str(&pad(&g.title, w));
    }
    out.push('\n');
    // Row 2: metric names.
    out.push_str(&pad(label, name_w));
    for ((g, w), &gw) in groups.iter().zip(&widths).zip(&group_w) {
        out.push_str(" │ ");
        let cells: String = g
            .heads
            .iter()
            .zip(w)
            .map(|(h, &cw)| format!("{h:>cw$}  "))
            .collect();
        out.push_str(&pad(&cells, gw));
    }
    out.push('\n');
    out.push_str(&"─".repeat(name_w));
    for &gw in &group_w {
        out.push_str("─┼─");
        out.push_str(&"─".repeat(gw));
    }
    out.push('\n');
    for (i, name) in names.iter().enumerate() {
        out.push_str(&pad(name, name_w));
        for ((g, w), &gw) in groups.iter().zip(&widths).zip(&group_w) {
            out.push_str(" │ ");
            let cells: String = g.rows[i]
                .iter()
                .zip(w)
                .map(|(c, &cw)| format!("{c:>cw$}  "))
                .collect();
            out.push_str(&pad(&cells, gw));
        }
        out.push('\n');
    }
    out
}

fn markdown_grid(label: &str, names: &[String], groups: &[Group]) -> String {
    let mut head = vec![label.to_string()];
    for g in groups {
        for h in &g.heads {
            head.push(format!("{} {h}", g.title));
        }
    }
    let mut out = format!("| {} |\n", head.join(" | "));
    out.push('|');
    for (i, _) in head.iter().enumerate() {
        out.push_str(if i == 0 { " --- |" } else { " ---: |" });
    }
    out.push('\n');
    for (i, name) in names.iter().enumerate() {
        let mut row = vec![name.replace('|', "\\|")];
        for g in groups {
            row.extend(g.rows[i].iter().cloned());
        }
        out.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    out
}

/// Made visible before the columns are measured (see `render` in mod.rs).
fn names(runs: &[RunEvaluation]) -> Vec<String> {
    runs.iter()
        .map(|r| agrivln_core::text::visible(&r.name).into_owned())
        .collect()
}

fn footer(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let mut out = String::new();
    for line in excluded_lines(runs, ctx)
        .into_iter()
        .chain(notes(runs, ctx))
    {
        out.push_str(&line);
        out.push('\n');
    }
    out.push_str(&format!(
        "SR: success rate · NE: navigation error (m) · TU_p / TU_c: mean prompt / completion tokens per step (Tukey-trimmed; – = no token.json) · protocol: {} · dataset: {}\n",
        match ctx.protocol {
            crate::Protocol::A2a => "a2a (reference)",
            crate::Protocol::Strict => "strict",
        },
        ctx.dataset
    ));
    out
}

/// The text table: the comparison table, then SR/NE per scene, the outcomes behind each
/// run's numbers and, with a baseline, the paired comparisons.
pub(crate) fn render_text(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let n = names(runs);
    let mut out = String::new();
    for line in super::provenance(runs, ctx) {
        match ctx.width {
            None => {
                out.push_str(&line);
                out.push('\n');
            }
            Some(w) => {
                for l in wrap(&line, w) {
                    out.push_str(&l);
                    out.push('\n');
                }
            }
        }
    }
    if !ctx.manifests.is_empty() {
        out.push('\n');
    }
    let w = ctx.width;
    out.push_str(&text_grids("Run", &n, &comparison_groups(runs, ctx), w));
    out.push('\n');
    out.push_str(&text_grids("By scene", &n, &scene_groups(runs, ctx), w));
    out.push('\n');
    out.push_str(&text_grids("Outcomes", &n, &outcome_groups(runs), w));
    out.push('\n');
    if let Some((_, pn, groups)) = paired_rows(runs, ctx) {
        out.push_str(&text_grids("Run · split", &pn, &groups, w));
        out.push('\n');
    }
    let foot = footer(runs, ctx);
    match w {
        None => out.push_str(&foot),
        Some(w) => {
            for line in foot.lines() {
                for l in wrap(line, w) {
                    out.push_str(&l);
                    out.push('\n');
                }
            }
        }
    }
    out
}

/// The same tables in Markdown.
pub(crate) fn render_markdown(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let n = names(runs);
    let mut out = String::new();
    for line in super::provenance(runs, ctx) {
        out.push_str(&format!("- {}\n", line.replace('|', "\\|")));
    }
    if !ctx.manifests.is_empty() {
        out.push('\n');
    }
    out.push_str(&markdown_grid("Run", &n, &comparison_groups(runs, ctx)));
    out.push('\n');
    out.push_str(&markdown_grid("Run", &n, &scene_groups(runs, ctx)));
    out.push('\n');
    out.push_str(&markdown_grid("Run", &n, &outcome_groups(runs)));
    out.push('\n');
    if let Some((_, pn, groups)) = paired_rows(runs, ctx) {
        out.push_str(&markdown_grid("Run · split", &pn, &groups));
        out.push('\n');
    }
    for line in footer(runs, ctx).lines() {
        out.push_str(line);
        out.push_str("  \n");
    }
    out
}

#[cfg(test)]
mod wrap_tests {
    use super::wrap;

    #[test]
    fn lines_are_wrapped_at_spaces_with_whole_words_and_an_indent() {
        assert_eq!(wrap("a bb ccc dddd", 6), ["a bb", "  ccc", "  dddd"]);
        assert_eq!(
            wrap("  x yyyyyyyyyy z", 6),
            ["  x", "    yyyyyyyyyy", "    z"]
        );
        assert_eq!(wrap("short", 80), ["short"]);
        assert_eq!(wrap("", 80), [""]);
    }
}
