//! The scores as a text table, markdown (for the README) or JSON.

use serde_json::{Value, json};

use super::Corpus;
use super::score::{Counts, Scores};

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Table,
    Markdown,
    Json,
}

/// What the corpus holds, in one line.
pub fn summary(corpus: &Corpus, s: &Scores) -> String {
    let o = &s.overall;
    format!(
        "seed {}: {} thoughts from {} families in {} styles on {} frames; {} depth claims ({} misaligned: {} by object, {} by region; {} negations) and {} numbers that are no claim",
        corpus.seed,
        o.thoughts,
        corpus.families.len(),
        corpus.styles().len(),
        corpus.frames.len(),
        o.claims,
        o.misaligned,
        o.misaligned_object,
        o.misaligned_region,
        o.negations,
        o.non_claims
    )
}

fn pct(r: Option<f64>) -> String {
    r.map_or_else(|| "-".into(), |r| format!("{:.1}%", 100.0 * r))
}

const HEAD: [&str; 11] = [
    "",
    "style",
    "thoughts",
    "claims",
    "recall",
    "precision",
    "misaligned flagged",
    "aligned flagged",
    "negations flagged",
    "label-free misaligned flagged",
    "with marks misaligned flagged",
];

fn cells(name: &str, style: &str, c: &Counts) -> [String; 11] {
    [
        name.to_string(),
        style.to_string(),
        c.thoughts.to_string(),
        c.claims.to_string(),
        pct(c.recall()),
        pct(c.precision()),
        pct(c.misaligned_rate()),
        pct(c.aligned_rate()),
        format!("{} of {}", c.negations_flagged, c.negations),
        pct(c.label_free_rate()),
        pct(c.marked_rate()),
    ]
}

fn rows(s: &Scores) -> Vec<[String; 11]> {
    let mut out = vec![cells("all", "", &s.overall)];
    for (style, c) in &s.by_style {
        out.push(cells(&format!("style {}", style.name()), style.name(), c));
    }
    for (name, style, c) in &s.by_family {
        out.push(cells(name, style.name(), c));
    }
    out
}

/// The whole report in `format`.
pub fn render(corpus: &Corpus, s: &Scores, format: Format) -> String {
    match format {
        Format::Table => table(corpus, s),
        Format::Markdown => markdown(corpus, s),
        Format::Json => serde_json::to_string_pretty(&json(corpus, s)).unwrap_or_default() + "\n",
    }
}

fn overall_lines(s: &Scores) -> Vec<String> {
    let o = &s.overall;
    vec![
        format!(
            "claims found (recall): {} ({} of {})",
            pct(o.recall()),
            o.found,
            o.claims
        ),
        format!(
            "findings on a claim (precision): {} ({} false of {}, {} of them on numbers that are no claim)",
            pct(o.precision()),
            o.false_findings,
            o.findings,
            o.on_non_claims
        ),
        format!(
            "misaligned flagged: {} ({} of {}; by object {} of {}, by region {} of {})",
            pct(o.misaligned_rate()),
            o.misaligned_flagged,
            o.misaligned,
            o.misaligned_object_flagged,
            o.misaligned_object,
            o.misaligned_region_flagged,
            o.misaligned_region
        ),
        format!(
            "aligned flagged (false alarms): {} ({} of {})",
            pct(o.aligned_rate()),
            o.aligned_flagged,
            o.aligned
        ),
        format!(
            "negations flagged: {} of {}",
            o.negations_flagged, o.negations
        ),
        format!(
            "misaligned flagged without labels: {} ({} of {})",
            pct(o.label_free_rate()),
            o.misaligned_flagged_label_free,
            o.misaligned
        ),
        format!(
            "without labels, with a person's marks of the named objects: misaligned flagged {} ({} of {}), aligned flagged {} ({} of {})",
            pct(o.marked_rate()),
            o.misaligned_flagged_marked,
            o.misaligned,
            pct(o.marked_aligned_rate()),
            o.aligned_flagged_marked,
            o.aligned
        ),
    ]
}

fn table(corpus: &Corpus, s: &Scores) -> String {
    let rows = rows(s);
    let mut width = [0usize; 11];
    for r in std::iter::once(HEAD.map(String::from)).chain(rows.iter().cloned()) {
        for (w, c) in width.iter_mut().zip(&r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |r: &[String; 11]| {
        let mut l = String::new();
        for (i, (c, w)) in r.iter().zip(width).enumerate() {
            if i == 0 {
                l.push_str(&format!("{c:<w$}"));
            } else {
                l.push_str(&format!("  {c:>w$}"));
            }
        }
        l.trim_end().to_string() + "\n"
    };
    let mut out = format!("claim corpus, {}\n\n", summary(corpus, s));
    for l in overall_lines(s) {
        out.push_str(&format!("  {l}\n"));
    }
    out.push('\n');
    out.push_str(&line(&HEAD.map(String::from)));
    for (i, r) in rows.iter().enumerate() {
        if i == 1 || i == 1 + s.by_style.len() {
            out.push('\n');
        }
        out.push_str(&line(r));
    }
    out
}

fn markdown(corpus: &Corpus, s: &Scores) -> String {
    let mut out = format!("Claim corpus, {}.\n\n", summary(corpus, s));
    for l in overall_lines(s) {
        out.push_str(&format!("- {l}\n"));
    }
    out.push('\n');
    let head: Vec<&str> = std::iter::once("family")
        .chain(HEAD[1..].iter().copied())
        .collect();
    out.push_str(&format!("| {} |\n", head.join(" | ")));
    out.push_str(&format!(
        "|{}\n",
        head.iter()
            .enumerate()
            .map(|(i, _)| if i < 2 { "---|" } else { "---:|" })
            .collect::<String>()
    ));
    for r in rows(s) {
        let name = if r[0] == "all" || r[0].starts_with("style ") {
            format!("**{}**", r[0])
        } else {
            format!("`{}`", r[0])
        };
        out.push_str(&format!("| {name} | {} |\n", r[1..].join(" | ")));
    }
    out
}

fn counts_json(c: &Counts) -> Value {
    let mut v = serde_json::to_value(c).unwrap_or(Value::Null);
    v["recall"] = json!(c.recall());
    v["precision"] = json!(c.precision());
    v["misaligned_flagged_rate"] = json!(c.misaligned_rate());
    v["aligned_flagged_rate"] = json!(c.aligned_rate());
    v["misaligned_flagged_label_free_rate"] = json!(c.label_free_rate());
    v["misaligned_flagged_marked_rate"] = json!(c.marked_rate());
    v["aligned_flagged_marked_rate"] = json!(c.marked_aligned_rate());
    v
}

fn json(corpus: &Corpus, s: &Scores) -> Value {
    json!({
        "seed": corpus.seed,
        "frames": corpus.frames.len(),
        "families": corpus.families.len(),
        "styles": corpus.styles().iter().map(|s| s.name()).collect::<Vec<_>>(),
        "overall": counts_json(&s.overall),
        "by_style": s.by_style.iter().map(|(st, c)| {
            let mut v = counts_json(c);
            v["style"] = json!(st.name());
            v
        }).collect::<Vec<_>>(),
        "by_family": s.by_family.iter().map(|(n, st, c)| {
            let mut v = counts_json(c);
            v["family"] = json!(n);
            v["style"] = json!(st.name());
            v
        }).collect::<Vec<_>>(),
    })
}
