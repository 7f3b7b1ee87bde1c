//! One CSV row per run and split (low, high, all, then each scene).

use crate::eval::aggregate::Aggregate;
use crate::eval::run::RunEvaluation;

fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

/// Renders the CSV.
pub fn render(runs: &[RunEvaluation]) -> String {
    let mut out = String::from(
        "run,split,episodes,SR,NE,ISR,TU_p,TU_c,valid_stop,deviation,no_stop,missing\n",
    );
    for r in runs {
        let mut rows: Vec<(String, &Aggregate)> = Vec::new();
        for (name, agg) in [
            ("low", &r.splits.low),
            ("high", &r.splits.high),
            ("all", &r.splits.all),
        ] {
            if let Some(a) = agg {
                rows.push((name.to_string(), a));
            }
        }
        for (p, a) in &r.splits.scenes {
            rows.push((p.to_string(), a));
        }
        for (split, a) in rows {
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                field(&r.name),
                split,
                a.episodes,
                num(Some(a.sr)),
                num(Some(a.ne)),
                num(Some(a.isr)),
                num(a.tu_p),
                num(a.tu_c),
                a.valid_stop,
                a.deviation,
                a.no_stop,
                a.missing
            ));
        }
    }
    out
}
