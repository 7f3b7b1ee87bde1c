//! Per-episode and aggregate values as JSON.

use serde_json::{Map, Value, json};

use super::ReportContext;
use crate::run::RunEvaluation;

/// Renders the JSON document.
pub fn render(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let u = ctx.uncertainty.as_ref();
    let baseline = u.and_then(|u| u.baseline).and_then(|b| runs.get(b));
    let runs: Vec<Value> = runs
        .iter()
        .enumerate()
        .map(|(ri, r)| {
            let mut scenes = Map::new();
            for (p, a) in &r.splits.scenes {
                scenes.insert(p.to_string(), json!(a));
            }
            let mut intervals = Map::new();
            for (split, iv) in u
                .filter(|u| u.show_intervals)
                .and_then(|u| u.intervals.get(ri))
                .into_iter()
                .flatten()
            {
                intervals.insert(split.name(), json!(iv));
            }
            let comparison = match (baseline, u.and_then(|u| u.comparisons.get(ri)?.as_ref())) {
                (Some(b), Some(c)) => {
                    let mut splits = Map::new();
                    for (split, p) in &c.splits {
                        splits.insert(split.name(), json!(p));
                    }
                    json!({
                        "baseline": b.name,
                        "excluded": c.excluded.iter().map(ToString::to_string).collect::<Vec<_>>(),
                        "splits": splits,
                    })
                }
                _ => Value::Null,
            };
            let episodes: Vec<Value> = r
                .scores
                .iter()
                .map(|s| {
                    let (tp, tc) = s.mean_tokens();
                    json!({
                        "episode_id": s.id.to_string(),
                        "scene": s.place(),
                        "complexity": s.complexity,
                        "subtasks": s.subtask_count,
                        "type": s.kind,
                        "stop_t": s.stop_t,
                        "label_stop_time": s.label_stop_time,
                        "SR": s.sr,
                        "NE": s.ne,
                        "ISR": [s.isr.0, s.isr.1],
                        "steps": s.steps,
                        "accuracy": if s.judges.is_empty() { Value::Null } else {
                            json!(s.judges.iter().filter(|&&j| j).count() as f64 / s.judges.len() as f64)
                        },
                        "TU_p": tp,
                        "TU_c": tc,
                        "missing": s.missing,
                        "failed_steps": s.failed_steps,
                        "reference_fails": s.reference_fails,
                    })
                })
                .collect();
            let mut run = json!({
                "name": r.name,
                "path": r.root.display().to_string(),
                "aggregates": {
                    "low": r.splits.low,
                    "high": r.splits.high,
                    "all": r.splits.all,
                    "scenes": scenes,
                },
                "manifest": ctx.manifests.get(ri).cloned().flatten(),
                "intervals": intervals,
                "comparison": comparison,
                "missing_episodes": r.missing.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "unknown_episodes": r.unknown.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "errors": r.errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "episodes": episodes,
            });
            // Only for merged shard folders: one folder's document stays as it was.
            if r.folders.len() > 1 {
                run["folders"] = json!(r
                    .folders
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>());
            }
            run
        })
        .collect();
    let doc = json!({
        "uncertainty": u.map(|u| json!({
            "level": u.options.level,
            "resamples": u.options.resamples,
            "seed": u.options.seed,
            "method": "percentile bootstrap over episodes; differences with paired-bootstrap intervals; SR compared by the exact McNemar test, NE and ISR by the sign-flip permutation test",
            "baseline": baseline.map(|b| b.name.clone()),
        })),
        "protocol": ctx.protocol,
        "dataset": ctx.dataset,
        "runs": runs,
    });
    String::from_utf8(agrivln_core::fsio::to_json_bytes(&doc, 2)).unwrap_or_default()
}
