//! What `agrivln misalign` prints: per run and scene, how the claims fared and which
//! failures followed a mismatch; then the cases, worst first.

use std::borrow::Cow;
use std::fmt::Write as _;

use super::cases::{Case, cited_objects, claims, clause_text, tier};
use super::finder::{EpisodeFindings, RunFindings, StepFindings, StopWhen};
use super::region::describe_regions;
use super::{Finding, Verdict};
use agrivln_core::csv::field;
use agrivln_core::episode::Place;
use agrivln_core::text::visible;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    /// Aligned text.
    #[default]
    Table,
    /// GitHub Markdown tables.
    Markdown,
    /// One JSON document: summaries and every case.
    Json,
    /// Two CSV sections: summary rows, then case rows.
    Csv,
}

/// Counts over a set of episodes.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub(crate) struct Summary {
    pub episodes: usize,
    /// Steps with predictions.
    pub steps: usize,
    /// Steps with at least one claim.
    pub(crate) steps_with_claims: usize,
    pub claims: usize,
    /// Claims that cite cells (not unresolved).
    pub resolved: usize,
    /// Claims per verdict.
    pub verdicts: std::collections::BTreeMap<Verdict, usize>,
    /// Steps whose action was wrong and which hold a mismatch.
    pub(crate) wrong_after_mismatch: usize,
    /// Premature `[STOP]`s in steps that hold a mismatch.
    pub premature_stops_after_mismatch: usize,
    /// Mean |claimed − true distance to the named object| (synthetic episodes), metres.
    pub mean_distance_error: Option<f64>,
    /// Claims that entered the mean.
    pub(crate) distance_errors: usize,
    /// Claims whose named object was checked, by where the object was known from (label
    /// maps, human marks, a grounder), with the object mismatches among them.
    pub object_truth: std::collections::BTreeMap<String, ObjectChecks>,
}

/// Claims checked against one source of object truth.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub(crate) struct ObjectChecks {
    pub checked: usize,
    pub object_mismatches: usize,
}

impl Summary {
    /// Sums the episodes.
    pub fn of<'a>(eps: impl IntoIterator<Item = &'a EpisodeFindings>) -> Summary {
        let mut s = Summary {
            verdicts: Verdict::ALL.iter().map(|&v| (v, 0)).collect(),
            ..Summary::default()
        };
        let mut err_sum = 0.0;
        for e in eps {
            s.episodes += 1;
            s.steps += e.steps;
            for st in &e.claimed {
                s.steps_with_claims += 1;
                let mism = st.has_mismatch();
                s.wrong_after_mismatch += usize::from(mism && !st.right);
                s.premature_stops_after_mismatch +=
                    usize::from(mism && st.stop == Some(StopWhen::Premature));
                for f in &st.findings {
                    s.claims += 1;
                    s.resolved += usize::from(f.verdict != Verdict::Unresolved);
                    *s.verdicts.entry(f.verdict).or_default() += 1;
                    if let Some(by) = f.truth.as_ref().and_then(|t| t.named_by.clone()) {
                        let c = s.object_truth.entry(by).or_default();
                        c.checked += 1;
                        c.object_mismatches += usize::from(f.verdict == Verdict::ObjectMismatch);
                    }
                    if let Some(err) = f.truth.as_ref().and_then(|t| t.error) {
                        err_sum += err;
                        s.distance_errors += 1;
                    }
                }
            }
        }
        s.mean_distance_error = (s.distance_errors > 0).then(|| err_sum / s.distance_errors as f64);
        s
    }

    /// The count of one verdict.
    pub fn count(&self, v: Verdict) -> usize {
        self.verdicts.get(&v).copied().unwrap_or(0)
    }

    /// Its share of the claims.
    pub fn rate(&self, v: Verdict) -> f64 {
        if self.claims == 0 {
            0.0
        } else {
            self.count(v) as f64 / self.claims as f64
        }
    }
}

fn cells_text(f: &Finding) -> String {
    let mut parts: Vec<String> = f
        .cells
        .iter()
        .take(4)
        .map(|c| {
            format!(
                "{}={}",
                super::cell_label(c.row, c.col),
                super::extract::trim(c.value)
            )
        })
        .collect();
    if f.cells.len() > 4 {
        parts.push(format!("+{}", f.cells.len() - 4));
    }
    let s = parts.join(" ");
    if f.approximate && !f.cells.is_empty() {
        format!("≈ {s}")
    } else if f.cells.is_empty() {
        "none".into()
    } else {
        s
    }
}

fn named_text(f: &Finding) -> String {
    let r = f.claim.region.as_ref().map(|r| r.describe());
    let o = f.claim.object.as_ref().map(|o| o.text.clone());
    match (r, o) {
        (Some(r), Some(o)) => format!("{r} / {o}"),
        (Some(r), None) => r,
        (None, Some(o)) => o,
        (None, None) => "–".into(),
    }
}

fn actual_text(f: &Finding) -> String {
    let r = describe_regions(&f.regions);
    match cited_objects(f) {
        Some(o) if !r.is_empty() => format!("{r} / {o}"),
        Some(o) => o,
        None if r.is_empty() => "–".into(),
        None => r,
    }
}

fn action_text(st: &StepFindings) -> String {
    let a = st.action.as_deref().unwrap_or("null");
    let l = st.label.map_or("–", |l| l.as_str());
    let mut s = format!("{a} vs {l}");
    if st.ended {
        s.push_str(" (ended)");
    }
    s
}

fn clip(s: &str, n: usize) -> String {
    let s: String = s.split_whitespace().collect::<Vec<_>>().join(" ");
    if s.chars().count() <= n {
        s
    } else {
        let mut t: String = s.chars().take(n.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

fn summary_rows(runs: &[RunFindings]) -> Vec<(String, String, Summary)> {
    let mut rows = Vec::new();
    for r in runs {
        rows.push((r.name.clone(), "all".to_string(), Summary::of(&r.episodes)));
        for p in r.places() {
            let s = Summary::of(r.episodes.iter().filter(|e| e.id.place == p));
            rows.push((r.name.clone(), Place::as_str(p).to_string(), s));
        }
    }
    rows
}

const SUMMARY_HEAD: [&str; 13] = [
    "run",
    "scene",
    "episodes",
    "steps",
    "steps w/ claims",
    "claims",
    "resolved",
    "consistent",
    "region mism.",
    "object mism.",
    "ambiguous",
    "unresolved",
    "wrong after mism.",
];

fn summary_cells(run: &str, scene: &str, s: &Summary) -> Vec<String> {
    let vr = |v: Verdict| format!("{} ({:.0}%)", s.count(v), 100.0 * s.rate(v));
    vec![
        run.to_string(),
        scene.to_string(),
        s.episodes.to_string(),
        s.steps.to_string(),
        s.steps_with_claims.to_string(),
        s.claims.to_string(),
        s.resolved.to_string(),
        vr(Verdict::Consistent),
        vr(Verdict::RegionMismatch),
        vr(Verdict::ObjectMismatch),
        vr(Verdict::Ambiguous),
        vr(Verdict::Unresolved),
        s.wrong_after_mismatch.to_string(),
        s.premature_stops_after_mismatch.to_string(),
        s.mean_distance_error
            .map_or("–".into(), |e| format!("{e:.2} m")),
    ]
}

/// The verdicts the summary counts, in its column order.
const SUMMARY_VERDICTS: [(Verdict, &str); 5] = [
    (Verdict::Consistent, "consistent"),
    (Verdict::RegionMismatch, "region mism."),
    (Verdict::ObjectMismatch, "object mism."),
    (Verdict::Ambiguous, "ambiguous"),
    (Verdict::Unresolved, "unresolved"),
];

/// The summary's CSV header: every number in a column of its own, its unit in the header
/// (the table's `19 (17%)` and `3.31 m` are for reading, not for a script).
fn summary_csv_head() -> Vec<String> {
    let mut h: Vec<String> = SUMMARY_HEAD[..7].iter().map(|s| s.to_string()).collect();
    for (_, name) in SUMMARY_VERDICTS {
        h.push(name.to_string());
        h.push(format!("{name} (%)"));
    }
    h.extend([
        "wrong after mism.".to_string(),
        "premature STOPs after mism.".to_string(),
        "distance error (m)".to_string(),
    ]);
    h
}

/// A summary row for [`summary_csv_head`]: plain numbers, a rate in percent with one
/// decimal, and an empty field where there is no distance error to average.
fn summary_csv_cells(run: &str, scene: &str, s: &Summary) -> Vec<String> {
    let mut c = vec![
        run.to_string(),
        scene.to_string(),
        s.episodes.to_string(),
        s.steps.to_string(),
        s.steps_with_claims.to_string(),
        s.claims.to_string(),
        s.resolved.to_string(),
    ];
    for (v, _) in SUMMARY_VERDICTS {
        c.push(s.count(v).to_string());
        c.push(format!("{:.1}", 100.0 * s.rate(v)));
    }
    c.extend([
        s.wrong_after_mismatch.to_string(),
        s.premature_stops_after_mismatch.to_string(),
        s.mean_distance_error
            .map_or(String::new(), |e| format!("{e:.3}")),
    ]);
    c
}

const CASE_HEAD: [&str; 9] = [
    "#",
    "run",
    "episode",
    "time",
    "claim",
    "cited cells (row,col)=value",
    "named",
    "actual",
    "action vs label",
];

fn case_cells(i: usize, c: &Case<'_>) -> Vec<String> {
    vec![
        (i + 1).to_string(),
        c.run.to_string(),
        c.episode.clone(),
        c.step.time.clone(),
        clip(clause_text(c), 70),
        cells_text(c.finding),
        named_text(c.finding),
        format!("{}: {}", c.finding.verdict.name(), actual_text(c.finding)),
        action_text(c.step),
    ]
}

/// Aligned text or Markdown. Cells hold model and dataset text, so control characters are
/// made visible ([`visible`]) before the widths are measured; in Markdown a `|` in a
/// clause would end its cell and shift the row, so it is escaped.
fn table(head: &[&str], rows: &[Vec<String>], markdown: bool) -> String {
    let rows: Vec<Vec<Cow<'_, str>>> = rows
        .iter()
        .map(|r| {
            r.iter()
                .map(|c| match visible(c) {
                    v if markdown && v.contains('|') => Cow::Owned(v.replace('|', "\\|")),
                    v => v,
                })
                .collect()
        })
        .collect();
    let n = head.len();
    let mut w: Vec<usize> = head.iter().map(|h| h.chars().count()).collect();
    for r in &rows {
        for (i, c) in r.iter().enumerate().take(n) {
            w[i] = w[i].max(c.chars().count());
        }
    }
    let line = |cells: Vec<&str>| {
        let padded: Vec<String> = cells
            .iter()
            .enumerate()
            .map(|(i, c)| format!("{c}{}", " ".repeat(w[i] - c.chars().count())))
            .collect();
        if markdown {
            format!("| {} |", padded.join(" | "))
        } else {
            padded.join("  ").trim_end().to_string()
        }
    };
    let mut s = String::new();
    let _ = writeln!(s, "{}", line(head.to_vec()));
    if markdown {
        let dashes: Vec<String> = w.iter().map(|&k| "-".repeat(k)).collect();
        let _ = writeln!(s, "| {} |", dashes.join(" | "));
    } else {
        let dashes: Vec<String> = w.iter().map(|&k| "─".repeat(k)).collect();
        let _ = writeln!(s, "{}", dashes.join("  "));
    }
    for r in &rows {
        let _ = writeln!(s, "{}", line(r.iter().map(|c| c.as_ref()).collect()));
    }
    s
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// What the report lists besides the summaries.
#[derive(Debug, Clone, Copy, Default)]
pub struct Listing {
    /// How many cases (0: all).
    pub limit: usize,
    /// Consistent claims too, after the cases.
    pub all: bool,
    /// For each case listed (text and Markdown), how it was read and why the verdict.
    pub explain: bool,
}

/// Renders the report.
pub fn render(runs: &[RunFindings], format: Format, listing: Listing) -> String {
    let Listing {
        limit,
        all: with_consistent,
        explain,
    } = listing;
    let all = claims(runs, with_consistent);
    let shown: Vec<&Case<'_>> = all
        .iter()
        .take(if limit == 0 { usize::MAX } else { limit })
        .collect();
    let summaries = summary_rows(runs);
    let mut shead: Vec<&str> = SUMMARY_HEAD.to_vec();
    shead.push("premature STOPs after mism.");
    shead.push("distance error");
    match format {
        Format::Table | Format::Markdown => {
            let md = format == Format::Markdown;
            let mut s = String::new();
            for r in runs {
                let _ = writeln!(
                    s,
                    "{}: matrices from {}",
                    visible(&r.name),
                    visible(&r.source)
                );
            }
            s.push('\n');
            let rows: Vec<Vec<String>> = summaries
                .iter()
                .map(|(r, sc, su)| summary_cells(r, sc, su))
                .collect();
            s.push_str(&table(&shead, &rows, md));
            s.push('\n');
            let total = Summary::of(runs.iter().flat_map(|r| &r.episodes));
            if !total.object_truth.is_empty() {
                let parts: Vec<String> = total
                    .object_truth
                    .iter()
                    .map(|(by, c)| {
                        format!(
                            "{by}: {} claim{} checked, {} object mismatch{}",
                            c.checked,
                            plural(c.checked),
                            c.object_mismatches,
                            if c.object_mismatches == 1 { "" } else { "es" }
                        )
                    })
                    .collect();
                let _ = writeln!(s, "objects known from {}", parts.join("; "));
                s.push('\n');
            }
            if all.is_empty() {
                let total = Summary::of(runs.iter().flat_map(|r| &r.episodes));
                if total.claims == 0 {
                    // "Every claim is consistent" would be true of no claims at all, and
                    // read as a clean bill of health.
                    let _ = writeln!(
                        s,
                        "no depth claims found in {} step{} of {} episode{}",
                        total.steps,
                        plural(total.steps),
                        total.episodes,
                        plural(total.episodes)
                    );
                } else {
                    let _ = writeln!(
                        s,
                        "no cases: every claim is consistent with the matrix its model was sent"
                    );
                }
                return s;
            }
            let consistent = all.iter().filter(|c| c.tier == tier::CONSISTENT).count();
            let _ = writeln!(
                s,
                "{} cases ({} mismatches){}; {} shown, worst first:",
                all.len() - consistent,
                all.iter().filter(|c| c.tier < tier::UNCHECKED).count(),
                if with_consistent {
                    format!(" and {consistent} consistent claims")
                } else {
                    String::new()
                },
                shown.len()
            );
            s.push('\n');
            let rows: Vec<Vec<String>> = shown
                .iter()
                .enumerate()
                .map(|(i, c)| case_cells(i, c))
                .collect();
            s.push_str(&table(&CASE_HEAD, &rows, md));
            if explain {
                for (i, c) in shown.iter().enumerate() {
                    s.push('\n');
                    s.push_str(&super::explain::explain(i + 1, c, md));
                }
            }
            s
        }
        Format::Csv => {
            let mut s = String::new();
            let _ = writeln!(
                s,
                "{}",
                summary_csv_head()
                    .iter()
                    .map(|h| field(h))
                    .collect::<Vec<_>>()
                    .join(",")
            );
            for (r, sc, su) in &summaries {
                let cells = summary_csv_cells(r, sc, su);
                let _ = writeln!(
                    s,
                    "{}",
                    cells.iter().map(|c| field(c)).collect::<Vec<_>>().join(",")
                );
            }
            s.push('\n');
            let mut head = CASE_HEAD.to_vec();
            head.push("verdict");
            head.push("tier");
            let _ = writeln!(
                s,
                "{}",
                head.iter().map(|h| field(h)).collect::<Vec<_>>().join(",")
            );
            for (i, c) in shown.iter().enumerate() {
                let mut cells = case_cells(i, c);
                cells[4] = clause_text(c).to_string();
                cells.push(c.finding.verdict.name().to_string());
                cells.push(c.tier_name().to_string());
                let _ = writeln!(
                    s,
                    "{}",
                    cells.iter().map(|c| field(c)).collect::<Vec<_>>().join(",")
                );
            }
            s
        }
        Format::Json => {
            let summ: Vec<serde_json::Value> = summaries
                .iter()
                .map(|(r, sc, su)| serde_json::json!({"run": r, "scene": sc, "summary": su}))
                .collect();
            let cs: Vec<serde_json::Value> = shown
                .iter()
                .map(|c| {
                    let mut v = case_json(c);
                    if explain {
                        v["explanation"] = super::explain::explain(0, c, false)
                            .lines()
                            .skip(1)
                            .map(|l| l.trim().to_string())
                            .collect::<Vec<_>>()
                            .into();
                    }
                    v
                })
                .collect();
            let v = serde_json::json!({
                "runs": runs.iter().map(|r| serde_json::json!({
                    "name": r.name, "root": r.root, "matrices": r.source,
                    "missing": r.missing.iter().map(|m| m.to_string()).collect::<Vec<_>>(),
                    "errors": r.errors,
                })).collect::<Vec<_>>(),
                "summaries": summ,
                "cases_total": all.iter().filter(|c| c.tier != tier::CONSISTENT).count(),
                "cases": cs,
            });
            let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
            s.push('\n');
            s
        }
    }
}

fn case_json(c: &Case<'_>) -> serde_json::Value {
    let f = c.finding;
    serde_json::json!({
        "run": c.run,
        "episode": c.episode,
        "time": c.step.time,
        "tier": c.tier_name(),
        "verdict": f.verdict,
        "claim": &c.text[f.claim.span.clone()],
        "clause": clause_text(c),
        "span": [f.claim.span.start, f.claim.span.end],
        "value_m": [f.claim.value.lo, f.claim.value.hi],
        "bound": f.claim.value.bound,
        "unit": f.claim.unit,
        "read_as_depth_by": f.claim.basis,
        "approximate": f.approximate,
        "cells": f.cells,
        "named_region": f.claim.region.as_ref().map(|r| r.describe()),
        "named_object": f.claim.object.as_ref().map(|o| o.text.clone()),
        "object_read": f.claim.attribution,
        "denied_object": f.claim.denied.as_ref().map(|o| o.text.clone()),
        "actual_regions": describe_regions(&f.regions),
        "actual_objects": cited_objects(f),
        "truth": f.truth,
        "action": c.step.action,
        "label": c.step.label.map(|l| l.as_str()),
        "right": c.step.right,
        "stop": c.step.stop,
        "ended": c.step.ended,
        "episode_sr": c.sr,
        "episode_ne": c.ne,
    })
}
