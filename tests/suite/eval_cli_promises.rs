//! `agrivln eval` promises made in docs/commands.md, through the binary: `--protocol strict` (the
//! table and the evaluate.json it writes), `--agreement` between two runs, and info.json's
//! `subtask_count` / numeric `complexity` overriding the complexity split.

use crate::common;

use std::path::Path;

use common::{agrivln, fixture_copy, stderr, stdout};
use serde_json::{Value, json};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn write(p: &Path, v: &Value) {
    std::fs::write(p, serde_json::to_vec_pretty(v).unwrap()).unwrap();
}

/// `eval -f json --ci none` of one run; the per-episode values by id.
fn eval_json(ds: &Path, run: &Path, extra: &[&str]) -> (Value, Vec<(String, Value)>) {
    let mut args = vec![
        "eval",
        "-d",
        s(ds),
        "-r",
        s(run),
        "-f",
        "json",
        "--ci",
        "none",
    ];
    args.extend_from_slice(extra);
    let o = agrivln(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let eps = v["runs"][0]["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["episode_id"].as_str().unwrap().to_string(), e.clone()))
        .collect();
    (v, eps)
}

fn episode<'a>(eps: &'a [(String, Value)], id: &str) -> &'a Value {
    &eps.iter().find(|(i, _)| i == id).unwrap().1
}

#[test]
fn strict_protocol_from_the_cli_scores_and_writes_the_quirks_fixed() {
    let d = fixture_copy();
    let ds = d.path().join("dataset");
    let run = d.path().join("runs/demo-run");
    let (a2a, a2a_eps) = eval_json(&ds, &run, &[]);
    let (strict, strict_eps) = eval_json(&ds, &run, &["--protocol", "strict", "--write-evaluate"]);
    assert_eq!(
        (a2a["protocol"].as_str(), strict["protocol"].as_str()),
        (Some("a2a"), Some("strict"))
    );

    // Every episode of the fixture, against what docs/commands.md ("Protocols") promises
    // for it (tests/fixtures/a2a/README.md works each one by hand). Distances are computed
    // here from the fixture's files with the documented rules, not copied from a run.
    let ep = |id: &str| (episode(&a2a_eps, id), episode(&strict_eps, id));
    let labels = |id: &str| read(&ds.join(id).join("label.json"));
    let length = |id: &str| {
        read(&ds.join(id).join("info.json"))["length"]
            .as_f64()
            .unwrap()
    };
    let preds = |id: &str| -> Vec<(f64, String)> {
        actions(&run, id)
            .into_iter()
            .map(|(t, a)| {
                let (s, d) = t.split_once('\'').unwrap();
                (
                    s.parse::<f64>().unwrap() + d.parse::<f64>().unwrap() / 10.0,
                    a,
                )
            })
            .collect()
    };
    let label_stop = |id: &str| {
        labels(id)
            .as_array()
            .unwrap()
            .iter()
            .find(|l| l["action"] == "[STOP]")
            .unwrap()["time_range"][0]
            .as_f64()
            .unwrap()
    };
    let close = |a: &Value, b: f64, what: &str| {
        let a = a.as_f64().unwrap_or_else(|| panic!("{what}: {a}"));
        assert!((a - b).abs() < 5e-3, "{what}: {a}, expected {b}");
    };
    const STEP_S: f64 = 0.2;
    const DEFAULT_SPEED: f64 = 1.3;

    // farm_1 stops inside the scan's span and forest_2 deviates: strict changes neither.
    for id in ["farm_1", "forest_2"] {
        let (a, st) = ep(id);
        for k in ["type", "SR", "NE", "ISR", "stop_t", "label_stop_time"] {
            assert_eq!(a[k], st[k], "{id}: {k} differs between a2a and strict");
        }
    }

    // greenhouse_1 never stops: a2a scores NE 0 (quirk 2); strict settles at the last
    // prediction at or before the label stop and adds one step of walking for each FORWARD
    // at or after it (length -1: the default speed), and it is never a success.
    let (a, st) = ep("greenhouse_1");
    assert_eq!(
        (a["type"].as_str(), a["NE"].as_f64()),
        (Some("no_stop"), Some(0.0))
    );
    let t_stop = label_stop("greenhouse_1");
    let past = preds("greenhouse_1")
        .iter()
        .filter(|(t, a)| *t >= t_stop - 1e-9 && a == "[FORWARD]")
        .count();
    assert!(past > 0, "the fixture walks past its label stop");
    assert_eq!(st["type"], "no_stop");
    assert_eq!(st["SR"], 0);
    close(&st["stop_t"], t_stop, "greenhouse_1 strict stop_t");
    close(
        &st["NE"],
        past as f64 * STEP_S * DEFAULT_SPEED,
        "greenhouse_1 strict NE",
    );

    // mountain_1 stops before 2.0 s: a2a never sees it (quirk 1); strict scores that stop,
    // NE the share of the forward path still ahead of it (all its labels are FORWARD then
    // STOP), and the stop far from the goal fails.
    let (a, st) = ep("mountain_1");
    assert_eq!(
        (a["type"].as_str(), &a["NE"]),
        (Some("no_stop"), &json!(0.0))
    );
    let first_stop = preds("mountain_1")
        .into_iter()
        .find(|(_, a)| a == "[STOP]")
        .unwrap()
        .0;
    assert!(first_stop < 2.0, "the fixture stops before the scan starts");
    let t_stop = label_stop("mountain_1");
    assert_eq!(st["type"], "valid_stop");
    close(&st["stop_t"], first_stop, "mountain_1 strict stop_t");
    close(
        &st["NE"],
        length("mountain_1") * (t_stop - first_stop) / t_stop,
        "mountain_1 strict NE",
    );
    assert_eq!(st["SR"], 0);
    assert_eq!(st["ISR"], json!([0, 2]));

    // garden_1's run folder is missing: a2a scores NE 0 with ISR [-1, 0] (quirk 7); strict
    // settles at 0 s, so NE is the whole path, and writes ISR [0, 0].
    let (a, st) = ep("garden_1");
    assert_eq!(
        (a["type"].as_str(), &a["ISR"]),
        (Some("no_stop"), &json!([-1, 0]))
    );
    assert_eq!(a["NE"].as_f64(), Some(0.0));
    assert_eq!(st["type"], "no_stop");
    close(&st["stop_t"], 0.0, "garden_1 strict stop_t");
    close(&st["NE"], length("garden_1"), "garden_1 strict NE");
    assert_eq!((&st["SR"], &st["ISR"]), (&json!(0), &json!([0, 0])));

    // Every episode of the dataset was scored by both, and mean NE moves with the fixes.
    assert_eq!(a2a_eps.len(), 5);
    assert_eq!(strict_eps.len(), 5);
    let mean = |v: &Value| v["runs"][0]["aggregates"]["all"]["NE"].as_f64().unwrap();
    let sum: f64 = strict_eps
        .iter()
        .map(|(_, e)| e["NE"].as_f64().unwrap())
        .sum();
    close(
        &strict["runs"][0]["aggregates"]["all"]["NE"],
        sum / 5.0,
        "strict mean NE",
    );
    assert!(mean(&strict) > mean(&a2a));

    // --write-evaluate wrote the strict verdict, not the reference's, into every episode.
    for (id, e) in &strict_eps {
        if e["missing"] == true {
            continue;
        }
        let file = read(&run.join(id).join("evaluate.json"));
        for k in ["SR", "NE", "ISR", "stop_t", "type", "label_stop_time"] {
            assert_eq!(file[k], e[k], "{id}: evaluate.json {k}: {file}");
        }
    }
    assert_eq!(
        read(&run.join("greenhouse_1/evaluate.json"))["NE"],
        episode(&strict_eps, "greenhouse_1")["NE"]
    );
    // And a2a writes the reference's back.
    let (_, _) = eval_json(&ds, &run, &["--write-evaluate"]);
    assert_eq!(
        read(&run.join("greenhouse_1/evaluate.json"))["NE"],
        json!(0)
    );
}

/// Per-step actions of a run's episode, by time.
fn actions(run: &Path, id: &str) -> Vec<(String, String)> {
    read(&run.join(id).join("predict.json"))
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["time"].as_str().unwrap().to_string(),
                p["action"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect()
}

#[test]
fn agreement_between_two_runs_counts_steps_and_kappa() {
    let d = fixture_copy();
    let a = d.path().join("runs/demo-run");
    let b = d.path().join("runs/other");
    common::copy_dir(&a, &b);
    // Change every third step of farm_1 in B to another action, and cut forest_2 short.
    let mut preds = read(&b.join("farm_1/predict.json"));
    for (i, p) in preds.as_array_mut().unwrap().iter_mut().enumerate() {
        if i % 3 == 0 {
            let new = if p["action"] == "[FORWARD]" {
                "[LEFT ROTATE]"
            } else {
                "[FORWARD]"
            };
            p["action"] = json!(new);
        }
    }
    write(&b.join("farm_1/predict.json"), &preds);
    let mut short = read(&b.join("forest_2/predict.json"));
    short.as_array_mut().unwrap().truncate(5);
    write(&b.join("forest_2/predict.json"), &short);

    // What the output must say, counted here: steps both runs have, equal actions, kappa.
    let mut both = 0usize;
    let mut equal = 0usize;
    let mut pairs = Vec::new();
    for id in [
        "farm_1",
        "forest_2",
        "greenhouse_1",
        "mountain_1",
        "village_9",
    ] {
        let (x, y) = (actions(&a, id), actions(&b, id));
        for (t, act) in &x {
            if let Some((_, other)) = y.iter().find(|(u, _)| u == t) {
                both += 1;
                equal += (act == other) as usize;
                pairs.push((act.clone(), other.clone()));
            }
        }
    }
    let labels: std::collections::BTreeSet<&String> =
        pairs.iter().flat_map(|(x, y)| [x, y]).collect();
    let n = pairs.len() as f64;
    let po = equal as f64 / n;
    let pe: f64 = labels
        .iter()
        .map(|l| {
            let pa = pairs.iter().filter(|(x, _)| x == *l).count() as f64 / n;
            let pb = pairs.iter().filter(|(_, y)| y == *l).count() as f64 / n;
            pa * pb
        })
        .sum();
    let kappa = (po - pe) / (1.0 - pe);

    let o = agrivln(&["eval", "--agreement", s(&a), s(&b)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains(&format!("5 episodes, {both} common steps")),
        "{both} steps in both: {out}"
    );
    assert!(
        out.contains(&format!("agreement {po:.3} · Cohen's kappa {kappa:.3}")),
        "{equal}/{both} equal, kappa {kappa:.3}: {out}"
    );
    // The confusion table, rows A, columns B, in the order of its header.
    let order = ["[FORWARD]", "[LEFT ROTATE]", "[RIGHT ROTATE]", "[STOP]"];
    for row in order {
        let line = out
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("no row {row}: {out}"));
        let cells: Vec<usize> = line[row.len()..]
            .split_whitespace()
            .map(|c| c.parse().unwrap())
            .collect();
        let want: Vec<usize> = order
            .iter()
            .map(|col| pairs.iter().filter(|(x, y)| x == row && y == col).count())
            .chain([pairs
                .iter()
                .filter(|(x, y)| x == row && !order.contains(&y.as_str()))
                .count()])
            .collect();
        assert_eq!(cells, want, "row {row}: {out}");
    }
    // Agreeing with itself is total.
    let o = agrivln(&["eval", "--agreement", s(&a), s(&a)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("agreement 1.000 · Cohen's kappa 1.000"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn info_subtask_count_and_numeric_complexity_override_the_labels() {
    let d = fixture_copy();
    let ds = d.path().join("dataset");
    let run = d.path().join("runs/demo-run");
    let (_, before) = eval_json(&ds, &run, &[]);
    let complexity = |eps: &[(String, Value)], id: &str| {
        episode(eps, id)["complexity"].as_str().unwrap().to_string()
    };
    let subtasks =
        |eps: &[(String, Value)], id: &str| episode(eps, id)["subtasks"].as_u64().unwrap();
    // From the labels: farm_1 low (2), greenhouse_1 high (4).
    assert_eq!(
        (
            complexity(&before, "farm_1").as_str(),
            subtasks(&before, "farm_1")
        ),
        ("low", 2)
    );
    assert_eq!(complexity(&before, "greenhouse_1"), "high");

    let set = |id: &str, k: &str, v: Value| {
        let p = ds.join(id).join("info.json");
        let mut info = read(&p);
        info[k] = v;
        write(&p, &info);
    };
    set("farm_1", "subtask_count", json!(3));
    set("greenhouse_1", "complexity", json!(1));
    // A word is not a count: mountain_1 keeps what its labels say.
    set("mountain_1", "complexity", json!("high"));
    let (v, after) = eval_json(&ds, &run, &[]);
    assert_eq!(
        (
            complexity(&after, "farm_1").as_str(),
            subtasks(&after, "farm_1")
        ),
        ("high", 3)
    );
    assert_eq!(
        (
            complexity(&after, "greenhouse_1").as_str(),
            subtasks(&after, "greenhouse_1")
        ),
        ("low", 1)
    );
    assert_eq!(
        complexity(&after, "mountain_1"),
        complexity(&before, "mountain_1")
    );
    // The split tables follow: farm_1 moved to high, greenhouse_1 to low.
    let agg = &v["runs"][0]["aggregates"];
    let count = |eps: &[(String, Value)], c: &str| {
        eps.iter().filter(|(_, e)| e["complexity"] == c).count() as u64
    };
    assert_eq!(
        agg["low"]["episodes"].as_u64().unwrap(),
        count(&after, "low")
    );
    assert_eq!(
        agg["high"]["episodes"].as_u64().unwrap(),
        count(&after, "high")
    );
    assert_eq!(count(&after, "high"), count(&before, "high"));
    assert_ne!(
        agg["high"]["SR"],
        json!(null),
        "the high split is scored: {agg}"
    );
}

/// Sets `time_range` of label entry `i` of an episode.
fn set_range(ds: &Path, id: &str, i: usize, range: [f64; 2]) {
    let p = ds.join(id).join("label.json");
    let mut labels = read(&p);
    labels[i]["time_range"] = json!(range);
    write(&p, &labels);
}

#[test]
fn errors_check_reports_in_a_scored_dataset_fail_eval_and_warnings_do_not() {
    let d = fixture_copy();
    let ds = d.path().join("dataset");
    let run = d.path().join("runs/demo-run");
    // Overlapping segments and an empty instruction: `check` refuses both, yet the episodes
    // can be scored as the reference scores them.
    set_range(&ds, "farm_1", 1, [5.8, 7.0]);
    let info = ds.join("forest_2/info.json");
    let mut v = read(&info);
    v["instruction"] = json!("");
    write(&info, &v);
    let o = agrivln(&["check", s(&ds)]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));

    let o = agrivln(&["eval", "-d", s(&ds), "-r", s(&run), "--ci", "none"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.lines()
            .any(|l| l.starts_with("error: ") && l.contains("farm_1") && l.contains("overlaps")),
        "{e}"
    );
    assert!(
        e.lines()
            .any(|l| l.starts_with("error: ") && l.contains("forest_2") && l.contains("empty")),
        "{e}"
    );
    let last = e.lines().last().unwrap();
    assert!(
        last.starts_with(&format!("error: {}: 2 errors in the dataset", s(&ds)))
            && last.contains("agrivln check"),
        "{e}"
    );
    // The table is still printed, and so are the files --write-evaluate asks for.
    assert!(stdout(&o).contains("demo-run │"), "{}", stdout(&o));
    let o = agrivln(&[
        "eval",
        "-d",
        s(&ds),
        "-r",
        s(&run),
        "--ci",
        "none",
        "--write-evaluate",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(run.join("farm_1/evaluate.json").is_file());
    assert!(stderr(&o).contains("wrote evaluate.json"), "{}", stderr(&o));

    // A warning alone (labels that start after 0 s) keeps the exit status 0.
    let d = fixture_copy();
    let ds = d.path().join("dataset");
    set_range(&ds, "farm_1", 0, [0.2, 6.0]);
    let o = agrivln(&[
        "eval",
        "-d",
        s(&ds),
        "-r",
        s(&d.path().join("runs/demo-run")),
        "--ci",
        "none",
    ]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.lines()
            .any(|l| l.starts_with("warning: ") && l.contains("not 0")),
        "{e}"
    );
    assert!(!e.contains("error"), "{e}");
}

/// Writes one dataset episode (`DS/id`) and its run folder (`RUN/id`) under `root`; a
/// `Value::Null` file is not written.
fn edge_episode(root: &Path, id: &str, labels: &str, info: Value, run_files: &[(&str, Value)]) {
    let ep = root.join("dataset").join(id);
    let dir = root.join("run").join(id);
    std::fs::create_dir_all(&ep).unwrap();
    std::fs::create_dir_all(&dir).unwrap();
    // Written as text: what matters is how the times are spelt.
    std::fs::write(ep.join("label.json"), labels).unwrap();
    write(&ep.join("info.json"), &info);
    for (name, v) in run_files {
        if !v.is_null() {
            write(&dir.join(name), v);
        }
    }
}

/// Predictions at the given keys with the given actions (`None`: a null action).
fn preds_at(keys: &[String], actions: &[Option<&str>]) -> Value {
    Value::Array(
        keys.iter()
            .zip(actions)
            .map(|(k, a)| json!({"time": k, "action": a, "thought": "t", "state": null, "judge": "null"}))
            .collect(),
    )
}

/// Step keys `0'0, 0'2, …`, `n` of them.
fn step_keys(n: usize) -> Vec<String> {
    (0..n)
        .map(|s| format!("{}'{}", s * 2 / 10, s * 2 % 10))
        .collect()
}

fn stl(n: usize) -> Value {
    Value::Array(
        (1..=n)
            .map(|k| json!({"step": k, "subtask": "go", "start_condition": "a", "end_condition": "b"}))
            .collect(),
    )
}

/// A log with `n` entries at `keys`, subtask k done from entry `done_from[k]` on.
fn log_at(keys: &[String], done_from: &[usize]) -> Value {
    Value::Array(
        keys.iter()
            .enumerate()
            .map(|(i, k)| {
                let list: Vec<Value> = done_from
                    .iter()
                    .enumerate()
                    .map(|(s, &from)| json!({"step": s + 1, "state": if i >= from { "done" } else { "doing" }}))
                    .collect();
                json!({"time": k, "subtask_list": list})
            })
            .collect(),
    )
}

/// `eval --write-evaluate` of `root/run` against `root/dataset`: the JSON report's episodes.
fn eval_written(root: &Path, protocol: &str) -> Vec<(String, Value)> {
    let (_, eps) = eval_json(
        &root.join("dataset"),
        &root.join("run"),
        &["--write-evaluate", "--protocol", protocol],
    );
    eps
}

fn judges(root: &Path, id: &str) -> Vec<String> {
    read(&root.join("run").join(id).join("predict.json"))
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["judge"].as_str().unwrap().to_string())
        .collect()
}

const INFO: &str = "Walk to the end of the row.";

#[test]
fn a_null_action_in_a_leading_wait_is_right_as_the_reference_judges_it() {
    // mde_agrivln/evaluate.py, judge_predictions: in a [WAIT] segment the prediction is
    // right when `pred_action == prev_action or pred_action == next_action`, and the first
    // segment's prev_action is None, so a null action (JSON null, None) is right there.
    let d = tempfile::tempdir().unwrap();
    let labels = r#"[{"action": "[WAIT]", "time_range": [0.0, 3.0]},
        {"action": "[FORWARD]", "time_range": [3.0, 8.0]},
        {"action": "[STOP]", "time_range": [8.0, 9.0]}]"#;
    let mut actions = vec![None; 15];
    actions.extend(vec![Some("[FORWARD]"); 25]);
    actions.push(Some("[STOP]"));
    let keys = step_keys(41);
    edge_episode(
        d.path(),
        "farm_1",
        labels,
        json!({"instruction": INFO, "length": 6.5}),
        &[
            ("predict.json", preds_at(&keys, &actions)),
            ("STL.json", stl(2)),
            ("log.json", log_at(&step_keys(42), &[20, 30])),
        ],
    );
    let eps = eval_written(d.path(), "a2a");
    // The window at 2.0 s holds 11 right predictions: no deviation; the stop at 8.0 is
    // seen, NE 0 and a success (the reference's values).
    let e = episode(&eps, "farm_1");
    assert_eq!(
        (&e["type"], &e["stop_t"], &e["SR"], &e["NE"], &e["ISR"]),
        (
            &json!("valid_stop"),
            &json!(8.0),
            &json!(1),
            &json!(0.0),
            &json!([2, 2])
        ),
        "{e}"
    );
    let j = judges(d.path(), "farm_1");
    assert!(j.iter().all(|j| j == "True"), "{j:?}");
    // Strict judges a null action wrong everywhere: the first window deviates.
    let eps = eval_written(d.path(), "strict");
    let e = episode(&eps, "farm_1");
    assert_eq!(
        (&e["type"], &e["SR"]),
        (&json!("deviation"), &json!(0)),
        "{e}"
    );
    let j = judges(d.path(), "farm_1");
    assert!(j[..15].iter().all(|j| j == "False"), "{j:?}");
}

#[test]
fn an_empty_stl_on_a_no_stop_writes_isr_minus_one_as_the_reference_does() {
    // evaluate.py: `if type == 'no_stop': done = total - 1`, with total = len(STL) = 0.
    let d = tempfile::tempdir().unwrap();
    let labels = r#"[{"action": "[FORWARD]", "time_range": [0.0, 5.0]},
        {"action": "[STOP]", "time_range": [5.0, 6.0]}]"#;
    let keys = step_keys(30);
    edge_episode(
        d.path(),
        "farm_1",
        labels,
        json!({"instruction": INFO, "length": 6.5}),
        &[
            ("predict.json", preds_at(&keys, &[Some("[FORWARD]"); 30])),
            ("STL.json", json!([])),
            ("log.json", log_at(&step_keys(31), &[])),
        ],
    );
    let eps = eval_written(d.path(), "a2a");
    assert_eq!(episode(&eps, "farm_1")["ISR"], json!([-1, 0]));
    let file = read(&d.path().join("run/farm_1/evaluate.json"));
    assert_eq!(
        (&file["type"], &file["ISR"]),
        (&json!("no_stop"), &json!([-1, 0]))
    );
    // Strict does not count below zero.
    let eps = eval_written(d.path(), "strict");
    assert_eq!(episode(&eps, "farm_1")["ISR"], json!([0, 0]));
}

#[test]
fn label_times_are_written_back_as_the_reference_read_them() {
    // evaluate.py writes `label_stop_time` (and a no_stop's `stop_t`) as json.load read it
    // from label.json: an int stays an int; floats are printed by Python's repr.
    let d = tempfile::tempdir().unwrap();
    let keys = step_keys(30);
    let forward = preds_at(&keys, &[Some("[FORWARD]"); 30]);
    let run = |preds: &Value| {
        vec![
            ("predict.json", preds.clone()),
            ("STL.json", stl(2)),
            ("log.json", log_at(&step_keys(31), &[5, 100])),
        ]
    };
    edge_episode(
        d.path(),
        "farm_1",
        r#"[{"action": "[FORWARD]", "time_range": [0, 5]}, {"action": "[STOP]", "time_range": [5, 6]}]"#,
        json!({"instruction": INFO, "length": 7}),
        &run(&forward),
    );
    edge_episode(
        d.path(),
        "farm_2",
        r#"[{"action": "[FORWARD]", "time_range": [0, 1e-09]}, {"action": "[STOP]", "time_range": [1e-09, 5.0]}]"#,
        json!({"instruction": INFO, "length": 1e-9}),
        &run(&forward),
    );
    let _ = eval_written(d.path(), "a2a");
    let text = |id: &str| {
        std::fs::read_to_string(d.path().join("run").join(id).join("evaluate.json")).unwrap()
    };
    let want = |id: &str, t: &str, length: &str| {
        format!(
            "{{\n   \"exp\": \"run\",\n   \"episode_id\": \"{id}\",\n   \"SR\": 0,\n   \"NE\": 0,\n   \"ISR\": [\n      1,\n      2\n   ],\n   \"stop_t\": {t},\n   \"type\": \"no_stop\",\n   \"path_length\": {length},\n   \"label_stop_time\": {t}\n}}\n"
        )
    };
    assert_eq!(text("farm_1"), want("farm_1", "5", "7"));
    assert_eq!(text("farm_2"), want("farm_2", "1e-09", "1e-09"));
}

#[test]
fn time_keys_in_unicode_digits_are_read_as_python_int_reads_them() {
    // evaluate.py turns "a'b" into int(a) + int(b) / 10, and int() reads any Unicode decimal
    // digit, surrounding whitespace and underscores between digits.
    let d = tempfile::tempdir().unwrap();
    let labels = r#"[{"action": "[FORWARD]", "time_range": [0.0, 3.0]},
        {"action": "[LEFT ROTATE]", "time_range": [3.0, 4.0]},
        {"action": "[FORWARD]", "time_range": [4.0, 6.0]},
        {"action": "[STOP]", "time_range": [6.0, 7.0]}]"#;
    let shift = |zero: u32| {
        move |k: &String| -> String {
            k.chars()
                .map(|c| match c.to_digit(10) {
                    Some(v) => char::from_u32(zero + v).unwrap(),
                    None => c,
                })
                .collect()
        }
    };
    // Arabic-Indic predictions that stop at ٣'٠ (3.0 s); a log in full-width digits, with
    // ideographic spaces, whose entry at ３'０ has one subtask of three done.
    let keys: Vec<String> = step_keys(16).iter().map(shift(0x660)).collect();
    let mut actions = vec![Some("[FORWARD]"); 15];
    actions.push(Some("[STOP]"));
    let log_keys: Vec<String> = step_keys(17)
        .iter()
        .map(shift(0xFF10))
        .map(|k| format!("\u{3000}{k}\u{3000}"))
        .collect();
    edge_episode(
        d.path(),
        "farm_1",
        labels,
        json!({"instruction": INFO, "length": 6.5}),
        &[
            ("predict.json", preds_at(&keys, &actions)),
            ("STL.json", stl(3)),
            ("log.json", log_at(&log_keys, &[15, 100, 100])),
        ],
    );
    let eps = eval_written(d.path(), "a2a");
    // t1 = 2.0 s of forward after 3.0, t2 = 5.0 s: NE = 0.4 × 6.5 = 2.6, not a success.
    let e = episode(&eps, "farm_1");
    assert_eq!(
        (&e["type"], &e["stop_t"], &e["SR"], &e["NE"], &e["ISR"]),
        (
            &json!("valid_stop"),
            &json!(3.0),
            &json!(0),
            &json!(2.6),
            &json!([1, 3])
        ),
        "{e}"
    );
    let j = judges(d.path(), "farm_1");
    assert!(j[..15].iter().all(|j| j == "True"), "{j:?}");
}
