//! One CSV row per run and split (low, high, all, then each scene).

use super::ReportContext;
use crate::aggregate::Aggregate;
use crate::run::RunEvaluation;
use crate::stats::Interval;
use crate::uncertainty::{Difference, Split};
use agrivln_core::csv::field;

fn num(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.4}")).unwrap_or_default()
}

/// The columns: the original twelve first (scripts reading them by position keep working),
/// then intervals, failed steps and the comparison with the baseline (empty when absent).
const HEADER: &str = "run,split,episodes,SR,NE,ISR,TU_p,TU_c,valid_stop,deviation,no_stop,missing,\
SR_lo,SR_hi,NE_lo,NE_hi,ISR_lo,ISR_hi,failed_episodes,failed_steps,\
baseline,paired,dSR,dSR_lo,dSR_hi,p_SR,dNE,dNE_lo,dNE_hi,p_NE,dISR,dISR_lo,dISR_hi,p_ISR\n";

fn interval(i: Option<Interval>) -> String {
    match i {
        Some(i) => format!("{},{}", num(Some(i.lo)), num(Some(i.hi))),
        None => ",".into(),
    }
}

fn difference(d: Option<&Difference>) -> String {
    match d {
        Some(d) => format!(
            "{},{},{}",
            num(Some(d.delta)),
            interval(Some(d.ci)),
            format_p(d.p)
        ),
        None => ",,,".into(),
    }
}

/// p-values keep their small values readable (4 decimals would print 0.0000).
fn format_p(p: f64) -> String {
    format!("{p:.6}")
}

/// Renders the CSV.
pub fn render(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let mut out = String::from(HEADER);
    let u = ctx.uncertainty.as_ref();
    let baseline = u.and_then(|u| u.baseline).and_then(|b| runs.get(b));
    for (ri, r) in runs.iter().enumerate() {
        let mut rows: Vec<(Split, &Aggregate)> = Vec::new();
        for (split, agg) in [
            (Split::Low, &r.splits.low),
            (Split::High, &r.splits.high),
            (Split::All, &r.splits.all),
        ] {
            if let Some(a) = agg {
                rows.push((split, a));
            }
        }
        for (p, a) in &r.splits.scenes {
            rows.push((Split::Scene(*p), a));
        }
        for (split, a) in rows {
            let iv = u
                .filter(|u| u.show_intervals)
                .and_then(|u| u.interval(ri, split));
            let paired = u.and_then(|u| u.paired(ri, split));
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                field(&r.name),
                split.name(),
                a.episodes,
                num(Some(a.sr)),
                num(Some(a.ne)),
                num(Some(a.isr)),
                num(a.tu_p),
                num(a.tu_c),
                a.valid_stop,
                a.deviation,
                a.no_stop,
                a.missing,
                interval(iv.map(|i| i.sr)),
                interval(iv.map(|i| i.ne)),
                interval(iv.map(|i| i.isr)),
                a.failed_episodes,
                a.failed_steps,
                match (baseline, paired) {
                    (Some(b), Some(_)) => field(&b.name),
                    _ => String::new(),
                },
                paired.map(|p| p.paired.to_string()).unwrap_or_default(),
                difference(paired.map(|p| &p.sr)),
                difference(paired.map(|p| &p.ne)),
                difference(paired.map(|p| &p.isr)),
            ));
        }
    }
    out
}
