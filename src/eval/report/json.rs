//! Per-episode and aggregate values as JSON.

use serde_json::{Map, Value, json};

use super::ReportContext;
use crate::eval::run::RunEvaluation;

/// Renders the JSON document.
pub fn render(runs: &[RunEvaluation], ctx: &ReportContext) -> String {
    let runs: Vec<Value> = runs
        .iter()
        .map(|r| {
            let mut scenes = Map::new();
            for (p, a) in &r.splits.scenes {
                scenes.insert(p.to_string(), json!(a));
            }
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
                    })
                })
                .collect();
            json!({
                "name": r.name,
                "path": r.root.display().to_string(),
                "aggregates": {
                    "low": r.splits.low,
                    "high": r.splits.high,
                    "all": r.splits.all,
                    "scenes": scenes,
                },
                "missing_episodes": r.missing.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "unknown_episodes": r.unknown.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "errors": r.errors.iter().map(ToString::to_string).collect::<Vec<_>>(),
                "episodes": episodes,
            })
        })
        .collect();
    let doc = json!({
        "protocol": ctx.protocol,
        "dataset": ctx.dataset,
        "runs": runs,
    });
    String::from_utf8(crate::fsio::to_json_bytes(&doc, 2)).unwrap_or_default()
}
