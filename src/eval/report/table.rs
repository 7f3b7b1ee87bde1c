//! The paper-style comparison table, as aligned text or Markdown.

use super::{ReportContext, complexity_columns, fmt_tokens, fmt2};
use crate::episode::Place;
use crate::eval::aggregate::Aggregate;
use crate::eval::run::RunEvaluation;

const METRICS: [&str; 4] = ["SR", "NE", "TU_p", "TU_c"];

fn metric_cells(a: Option<&Aggregate>) -> [String; 4] {
    [
        fmt2(a.map(|a| a.sr)),
        fmt2(a.map(|a| a.ne)),
        fmt_tokens(a.and_then(|a| a.tu_p)),
        fmt_tokens(a.and_then(|a| a.tu_c)),
    ]
}

fn count(a: Option<&Aggregate>) -> usize {
    a.map_or(0, |a| a.episodes)
}

/// Column groups: a title and the cells of each row (one row per run).
struct Group {
    title: String,
    heads: Vec<&'static str>,
    rows: Vec<Vec<String>>,
}

fn comparison_groups(runs: &[RunEvaluation]) -> Vec<Group> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    (0..3)
        .map(|i| {
            let (title, agg) = complexity_columns(first)[i];
            Group {
                title: format!("{title} ({})", count(agg)),
                heads: METRICS.to_vec(),
                rows: runs
                    .iter()
                    .map(|r| metric_cells(complexity_columns(r)[i].1).to_vec())
                    .collect(),
            }
        })
        .collect()
}

fn scene_groups(runs: &[RunEvaluation]) -> Vec<Group> {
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
                .map(|r| {
                    let a = r.splits.scene(p);
                    vec![fmt2(a.map(|a| a.sr)), fmt2(a.map(|a| a.ne))]
                })
                .collect(),
        })
        .collect()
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

fn names(runs: &[RunEvaluation]) -> Vec<String> {
    runs.iter().map(|r| r.name.clone()).collect()
}

fn footer(ctx: &ReportContext) -> String {
    format!(
        "SR: success rate · NE: navigation error (m) · TU_p / TU_c: mean prompt / completion tokens per step (Tukey-trimmed; – = no token.json) · protocol: {} · dataset: {}\n",
        match ctx.protocol {
            crate::eval::Protocol::A2a => "a2a (reference)",
            crate::eval::Protocol::Strict => "strict",
        },
        ctx.dataset
    )
}

/// The text table: the comparison table, then SR/NE per scene.
pub fn render_text(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let n = names(runs);
    let mut out = text_grid("Run", &n, &comparison_groups(runs));
    out.push('\n');
    out.push_str(&text_grid("By scene", &n, &scene_groups(runs)));
    out.push('\n');
    out.push_str(&footer(ctx));
    out
}

/// The same two tables in Markdown.
pub fn render_markdown(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let n = names(runs);
    let mut out = markdown_grid("Run", &n, &comparison_groups(runs));
    out.push('\n');
    out.push_str(&markdown_grid("Run", &n, &scene_groups(runs)));
    out.push('\n');
    out.push_str(&footer(ctx));
    out
}
