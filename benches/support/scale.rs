//! An A2A-sized tree: `dataset/` with info and labels, and `runs/scale-run/` with STL, log,
//! predict and token files of realistic size, deterministic.

use std::fs;
use std::path::Path;

use agrivln_core::episode::{Action, Place, TimeKey};
use serde_json::json;

/// A tiny deterministic generator (splitmix64), so every tree is the same.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

const THOUGHT: &str = "The robot is on the path between the rows. The target described in the subtask is still some distance ahead: the depth matrix shows the centre columns at several metres, so it has not been reached yet. Seeing the object is not reaching it, so the subtask stays in doing and the robot keeps moving along the path.";

/// Writes `episodes` episodes of `steps` steps (at least 3: the stop needs a step before it
/// and the 0.4 s after it) under `root`.
pub fn write_tree(root: &Path, episodes: usize, steps: usize) {
    assert!(
        steps >= 3,
        "an episode of the scale tree needs at least 3 steps"
    );
    let mut rng = Rng(7);
    for n in 0..episodes {
        let place = Place::ALL[n % 6];
        let id = format!("{place}_{}", n / 6 + 1);
        let ep_dir = root.join("dataset").join(&id);
        let run_dir = root.join("runs/scale-run").join(&id);
        fs::create_dir_all(&ep_dir).unwrap();
        fs::create_dir_all(&run_dir).unwrap();
        // Steps cover t < T_stop + 0.4, so T_stop = (steps - 2) × 0.2.
        let t_stop = (steps as f64 - 2.0) * 0.2;
        // The turn ends at least 0.2 s before the stop: a turn drawn past it on a short
        // episode made a segment end before it began. Below 38 steps the turn is pulled
        // in; from 39 steps on (every bench) the tree is as it always was.
        let turn = (2.0 + rng.below(40) as f64 * 0.1).min(t_stop - 1.4);
        let mut labels = vec![json!({"action": "[FORWARD]", "time_range": [0.0, turn]})];
        let mut subtasks = 2;
        if n % 2 == 1 && turn >= 0.2 {
            labels.push(json!({"action": "[LEFT ROTATE]", "time_range": [turn, turn + 1.2]}));
            labels.push(json!({"action": "[FORWARD]", "time_range": [turn + 1.2, t_stop]}));
            subtasks = 3;
        } else {
            labels[0]["time_range"][1] = json!(t_stop);
        }
        labels.push(json!({"action": "[STOP]", "time_range": [t_stop, t_stop + 1.0]}));
        write(&ep_dir.join("label.json"), &json!(labels));
        write(
            &ep_dir.join("info.json"),
            &json!({"instruction": "Walk along the path and stop near the target.", "length": t_stop * 1.3}),
        );
        let stl: Vec<_> = (1..=subtasks)
            .map(|k| json!({"step": k, "subtask": "Move along the path", "start_condition": "always", "end_condition": "Stop when close"}))
            .collect();
        write(&run_dir.join("STL.json"), &json!(stl));
        let mut preds = Vec::with_capacity(steps);
        let mut log = vec![
            json!({"time": "0'0", "subtask_list": (1..=subtasks).map(|k| json!({"step": k, "state": "pending"})).collect::<Vec<_>>()}),
        ];
        let mut tokens = Vec::with_capacity(steps);
        let stop_at = steps - 1 - rng.below(steps as u64 / 2) as usize;
        for i in 0..steps {
            let key = TimeKey::from_step(i);
            let action = match rng.below(10) {
                _ if i >= stop_at => Action::Stop,
                0 => Action::LeftRotate,
                1 => Action::RightRotate,
                _ => Action::Forward,
            };
            preds.push(
                json!({"time": key.to_string(), "action": action.as_str(), "thought": THOUGHT,
                              "state": "Subtask NO.1 keeps state of doing.", "judge": "null"}),
            );
            log.push(json!({"time": key.next_step().to_string(), "subtask_list": (1..=subtasks).map(|k| json!({"step": k, "state": if k == 1 { "doing" } else { "pending" }})).collect::<Vec<_>>()}));
            tokens.push(json!({"place": place.as_str(), "time": key.to_string(),
                               "token_prompt": 2000 + rng.below(400), "token_completion": 150 + rng.below(100)}));
        }
        write(&run_dir.join("predict.json"), &json!(preds));
        write(&run_dir.join("log.json"), &json!(log));
        write(&run_dir.join("token.json"), &json!(tokens));
    }
}

fn write(path: &Path, v: &serde_json::Value) {
    fs::write(path, serde_json::to_vec_pretty(v).unwrap()).unwrap();
}
