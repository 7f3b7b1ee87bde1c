//! The evaluator over the committed fixture, with every value worked out by hand
//! (tests/fixtures/a2a/README.md explains each episode).

use crate::common;

use agrivln_core::episode::Dataset;
use agrivln_core::run::{RunDir, StopType};
use agrivln_eval::{EvalOptions, Protocol, RunEvaluation, evaluate_run};
use common::*;
use serde_json::{Value, json};

fn evaluate(protocol: Protocol) -> RunEvaluation {
    let root = fixture();
    let (ds, _) = Dataset::discover(&root.join("dataset")).unwrap();
    let episodes: Vec<_> = ds.load_all().into_iter().map(|r| r.unwrap().0).collect();
    let run = RunDir::open(&root.join("runs/demo-run")).unwrap();
    evaluate_run(
        &episodes,
        &run,
        &EvalOptions {
            protocol,
            ..Default::default()
        },
    )
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn reference_protocol_per_episode() {
    let ev = evaluate(Protocol::A2a);
    type Row = (String, StopType, f64, u8, f64, (i64, usize));
    let got: Vec<Row> = ev
        .scores
        .iter()
        .map(|s| (s.id.to_string(), s.kind, s.stop_t, s.sr, s.ne, s.isr))
        .collect();
    let want = vec![
        (
            "farm_1".to_string(),
            StopType::ValidStop,
            5.0,
            1,
            1.3,
            (2, 2),
        ),
        (
            "greenhouse_1".to_string(),
            StopType::NoStop,
            8.0,
            0,
            0.0,
            (2, 3),
        ),
        (
            "forest_2".to_string(),
            StopType::Deviation,
            5.0,
            0,
            4.75,
            (1, 3),
        ),
        (
            "mountain_1".to_string(),
            StopType::NoStop,
            8.0,
            0,
            0.0,
            (1, 2),
        ),
        // No folder, so no subtasks: no_stop's total − 1 is -1, as for an empty STL.json.
        (
            "garden_1".to_string(),
            StopType::NoStop,
            4.0,
            0,
            0.0,
            (-1, 0),
        ),
    ];
    assert_eq!(got, want);
    assert_eq!(
        ev.missing
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>(),
        ["garden_1"]
    );
    assert_eq!(
        ev.unknown
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>(),
        ["village_9"]
    );
    // forest_2 has a null action at 5'0 and "[JUMP]" at 5'2: both judged False.
    let forest = &ev.scores[2];
    assert!(forest.judges[..25].iter().all(|&j| j));
    assert!(!forest.judges[25] && !forest.judges[26]);
}

#[test]
fn reference_protocol_aggregates() {
    let ev = evaluate(Protocol::A2a);
    let low = ev.splits.low.as_ref().unwrap();
    let high = ev.splits.high.as_ref().unwrap();
    let all = ev.splits.all.as_ref().unwrap();
    assert_eq!((low.episodes, high.episodes, all.episodes), (3, 2, 5));
    assert!(close(low.sr, 1.0 / 3.0) && close(low.ne, 1.3 / 3.0) && close(low.isr, 0.5));
    assert!(close(high.sr, 0.0) && close(high.ne, 2.375) && close(high.isr, 0.5));
    assert!(close(all.sr, 0.2) && close(all.ne, 1.21) && close(all.isr, 0.5));
    // Tokens pooled over the episodes that have token.json, outliers dropped by Tukey's fences:
    // low: prompts [1000, 1200, 1100, 5000] → 5000 dropped → 1100; completions → 142.5.
    assert_eq!((low.tu_p, low.tu_c), (Some(1100.0), Some(142.5)));
    // high: prompts [1300, 1400]; completions [180] (the null count is left out).
    assert_eq!((high.tu_p, high.tu_c), (Some(1350.0), Some(180.0)));
    assert_eq!((all.tu_p, all.tu_c), (Some(1200.0), Some(150.0)));
    assert_eq!(
        (all.valid_stop, all.deviation, all.no_stop, all.missing),
        (1, 1, 3, 1)
    );
    let forest = ev.splits.scene("forest".parse().unwrap()).unwrap();
    assert_eq!((forest.tu_p, forest.ne), (None, 4.75));
}

#[test]
fn strict_protocol_fixes_the_quirks() {
    let ev = evaluate(Protocol::Strict);
    let got: Vec<(StopType, f64, u8, f64)> = ev
        .scores
        .iter()
        .map(|s| (s.kind, s.stop_t, s.sr, s.ne))
        .collect();
    assert_eq!(
        got,
        vec![
            (StopType::ValidStop, 5.0, 1, 1.3),
            // Never stops: reaches 8.0, then two FORWARD steps past the stop at 1.3 m/s.
            (StopType::NoStop, 8.0, 0, 0.52),
            (StopType::Deviation, 5.0, 0, 4.75),
            // The STOP at 1.8 s is seen: 6.2 of 8 s forward left of 10.4 m.
            (StopType::ValidStop, 1.8, 0, 8.06),
            // No run folder: the whole 5.2 m path is ahead.
            (StopType::NoStop, 0.0, 0, 5.2),
        ]
    );
    assert_eq!(ev.scores[3].isr, (0, 2));
    assert!(close(ev.splits.all.as_ref().unwrap().ne, 19.83 / 5.0));
}

#[test]
fn write_evaluate_writes_reference_files_and_judges() {
    let dir = fixture_copy();
    let ds = dir.path().join("dataset");
    let run = dir.path().join("runs/demo-run");
    let out = agrivln(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--run",
        run.to_str().unwrap(),
        "--write-evaluate",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let read = |p: &str| -> Value {
        serde_json::from_slice(&std::fs::read(run.join(p)).unwrap()).unwrap()
    };
    assert_eq!(
        read("farm_1/evaluate.json"),
        json!({"exp": "demo-run", "episode_id": "farm_1", "SR": 1, "NE": 1.3, "ISR": [2, 2],
               "stop_t": 5.0, "type": "valid_stop", "path_length": 7.8, "label_stop_time": 6.0})
    );
    let gh = read("greenhouse_1/evaluate.json");
    assert_eq!(
        gh,
        json!({"exp": "demo-run", "episode_id": "greenhouse_1", "SR": 0, "NE": 0, "ISR": [2, 3],
               "stop_t": 8.0, "type": "no_stop", "path_length": -1, "label_stop_time": 8.0})
    );
    let keys: Vec<String> = gh.as_object().unwrap().keys().cloned().collect();
    assert_eq!(
        keys,
        [
            "exp",
            "episode_id",
            "SR",
            "NE",
            "ISR",
            "stop_t",
            "type",
            "path_length",
            "label_stop_time"
        ]
    );
    let preds = read("farm_1/predict.json");
    assert_eq!(preds[0]["judge"], "True");
    assert_eq!(
        preds[3]["raw_reply"], "<thought>x</thought><action>[FORWARD]</action>",
        "extra fields kept"
    );
    let forest = read("forest_2/predict.json");
    assert_eq!(forest[25]["judge"], "False");
    assert_eq!(forest[25]["action"], Value::Null);
    assert_eq!(forest[26]["action"], "[JUMP]");
    assert!(
        !run.join("garden_1").exists(),
        "nothing is written for a missing episode"
    );
    let err = stderr(&out);
    assert!(err.contains("scored as failures: garden_1"), "{err}");
    assert!(
        err.contains("not in the dataset, not scored: village_9"),
        "{err}"
    );
}

#[test]
fn table_looks_like_the_paper() {
    let root = fixture();
    let out = agrivln(&[
        "eval",
        "-d",
        root.join("dataset").to_str().unwrap(),
        "-r",
        root.join("runs/demo-run").to_str().unwrap(),
        "--ci",
        "none",
    ]);
    assert!(out.status.success());
    let text = stdout(&out);
    // What made the run comes first: this one, from the reference tools, has no run.json.
    assert!(
        text.starts_with(
            "demo-run: no run.json (the reference tools and older agrivln builds write none)"
        ),
        "{text}"
    );
    let lines: Vec<&str> = text.lines().skip(2).collect();
    assert!(
        lines[0].contains("Low complexity (3)")
            && lines[0].contains("High complexity (2)")
            && lines[0].contains("All (5)")
    );
    assert!(lines[1].starts_with("Run") && lines[1].matches("TU_p").count() == 3);
    let row = lines.iter().find(|l| l.starts_with("demo-run ")).unwrap();
    let cells: Vec<&str> = row.split_whitespace().filter(|c| *c != "│").collect();
    assert_eq!(
        cells,
        [
            "demo-run", "0.33", "0.43‡", "1,100", "143", "0.00", "2.38‡", "1,350", "180", "0.20",
            "1.21‡", "1,200", "150"
        ],
        "the paper's cells; ‡ on every NE that counts no-stop episodes as 0 m"
    );
    assert!(text.contains("By scene"));
    assert!(
        text.contains("‡: NE counts episodes with no stop seen as 0 m")
            && text.contains("demo-run (3 of 5)"),
        "{text}"
    );
    let outcomes = lines
        .iter()
        .position(|l| l.starts_with("Outcomes"))
        .unwrap();
    let row: Vec<&str> = lines[outcomes + 2]
        .split_whitespace()
        .filter(|c| *c != "│")
        .collect();
    assert_eq!(
        row,
        ["demo-run", "1", "1", "2", "1", "1", "1", "(1", "step)"],
        "stop, deviation, no_stop, missing, ref. fails, failed steps (disjoint: missing only as missing)"
    );
    assert!(
        !text.contains("percentile-bootstrap"),
        "--ci none shows no interval note"
    );
}

#[test]
fn other_formats() {
    let root = fixture();
    let ds = root.join("dataset");
    let run = root.join("runs/demo-run");
    // A second run with the same files under another name.
    let copy = tempfile::tempdir().unwrap();
    let twin = copy.path().join("demo-twin");
    copy_dir(&run, &twin);
    let fmt = |f: &str| {
        let o = agrivln(&[
            "eval",
            "-d",
            ds.to_str().unwrap(),
            "-r",
            run.to_str().unwrap(),
            "-r",
            twin.to_str().unwrap(),
            "--format",
            f,
            "--ci",
            "none",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let csv = fmt("csv");
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "run,split,episodes,SR,NE,ISR,TU_p,TU_c,valid_stop,deviation,no_stop,missing,\
SR_lo,SR_hi,NE_lo,NE_hi,ISR_lo,ISR_hi,failed_episodes,failed_steps,\
baseline,paired,dSR,dSR_lo,dSR_hi,p_SR,dNE,dNE_lo,dNE_hi,p_NE,dISR,dISR_lo,dISR_hi,p_ISR"
    );
    assert_eq!(
        lines.next().unwrap(),
        "demo-run,low,3,0.3333,0.4333,0.5000,1100.0000,142.5000,1,0,2,1,,,,,,,0,0,,,,,,,,,,,,,,"
    );
    assert!(
        csv.contains("demo-run,forest,1,0.0000,4.7500,0.3333,,,0,1,0,0,"),
        "{csv}"
    );
    let latex = fmt("latex");
    assert!(
        latex.contains("\\toprule")
            && latex.contains("\\bottomrule")
            && latex.contains("\\cmidrule(lr){2-5}")
    );
    assert!(
        latex.contains("demo-run & 0.33 & 0.43$^{\\ddagger}$ & 1{,}100 & 143"),
        "{latex}"
    );
    let tabular = &latex[..latex.find("\\bottomrule").unwrap()];
    assert_eq!(
        tabular.matches("\\\\\n").count(),
        4,
        "two header rows and two runs: {latex}"
    );
    assert!(
        latex.contains("$^{\\ddagger}$") && latex.contains("$\\ddagger$: NE counts"),
        "{latex}"
    );
    assert!(!latex.contains("\\textbf"), "tied runs are not set in bold");
    assert!(
        latex.contains("demo-run: stops 1, deviations 1, no-stops 2, missing 1, failed steps 1 (in 1 episodes)."),
        "{latex}"
    );
    let md = fmt("markdown");
    assert!(md.contains("| Run | Low complexity (3) SR |"), "{md}");
    let json: Value = serde_json::from_str(&fmt("json")).unwrap();
    assert_eq!(json["protocol"], "a2a");
    assert_eq!(json["runs"].as_array().unwrap().len(), 2);
    let r = &json["runs"][0];
    assert_eq!(r["aggregates"]["all"]["SR"], 0.2);
    assert_eq!(r["episodes"][2]["episode_id"], "forest_2");
    assert_eq!(r["episodes"][2]["type"], "deviation");
    assert_eq!(
        r["episodes"][0]["TU_p"], 2075.0,
        "per-episode means are untrimmed"
    );
    assert_eq!(r["missing_episodes"], json!(["garden_1"]));
}

#[test]
fn bad_inputs_get_one_clear_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let o = agrivln(&[
        "eval",
        "-d",
        dir.path().to_str().unwrap(),
        "-r",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.starts_with("error: ") && e.contains("is not an A2A dataset"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");

    let root = fixture();
    let o = agrivln(&[
        "eval",
        "-d",
        root.join("dataset").to_str().unwrap(),
        "-r",
        "/nonexistent/run",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("/nonexistent/run: run folder not found"),
        "{}",
        stderr(&o)
    );

    // A corrupt predict.json: named with line and column, the episode scored as a failure,
    // and a non-zero exit after the table.
    let copy = fixture_copy();
    let p = copy.path().join("runs/demo-run/farm_1/predict.json");
    std::fs::write(&p, "[\n {\"time\": \"0'0\", \"action\": \n").unwrap();
    let o = agrivln(&[
        "eval",
        "-d",
        copy.path().join("dataset").to_str().unwrap(),
        "-r",
        copy.path().join("runs/demo-run").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("farm_1/predict.json: malformed JSON at line 3, column 1"),
        "{e}"
    );
    assert!(
        stdout(&o).contains("demo-run"),
        "the table is still printed"
    );

    // Wrong types name the field.
    std::fs::write(&p, r#"[{"time": "0'0", "action": 5}]"#).unwrap();
    let o = agrivln(&[
        "eval",
        "-d",
        copy.path().join("dataset").to_str().unwrap(),
        "-r",
        copy.path().join("runs/demo-run").to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("field `[0].action`"), "{}", stderr(&o));

    // A label without a STOP stops the evaluation with the file named.
    std::fs::write(
        copy.path().join("dataset/farm_1/label.json"),
        r#"[{"action": "[FORWARD]", "time_range": [0, 5]}]"#,
    )
    .unwrap();
    let o = agrivln(&[
        "eval",
        "-d",
        copy.path().join("dataset").to_str().unwrap(),
        "-r",
        copy.path().join("runs/demo-run").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("farm_1/label.json: no [STOP] segment"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn evaluates_one_episode_folder_directly() {
    let root = fixture();
    let o = agrivln(&[
        "eval",
        "-d",
        root.join("dataset/farm_1").to_str().unwrap(),
        "-r",
        root.join("runs/demo-run").to_str().unwrap(),
        "-f",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["runs"][0]["episodes"].as_array().unwrap().len(), 1);
    assert_eq!(v["runs"][0]["aggregates"]["all"]["SR"], 1.0);
}

#[test]
fn a_wrong_judge_in_a_judged_file_is_corrected_in_place() {
    let dir = fixture_copy();
    let ds = dir.path().join("dataset");
    let run = dir.path().join("runs/demo-run");
    let eval = || {
        let out = agrivln(&[
            "eval",
            "--dataset",
            ds.to_str().unwrap(),
            "--run",
            run.to_str().unwrap(),
            "--write-evaluate",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
    };
    eval();
    let path = run.join("farm_1/predict.json");
    let judged = std::fs::read_to_string(&path).unwrap();
    // Every judge already set, one of them wrong: the raw path for unjudged files is not
    // taken, and only that judge may change.
    let first = judged.find("\"judge\": \"True\"").expect("a True judge");
    let mut wrong = judged.clone();
    wrong.replace_range(first..first + 15, "\"judge\": \"False\"");
    std::fs::write(&path, &wrong).unwrap();
    eval();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), judged);
}

#[test]
fn the_table_fits_120_columns_unless_asked_wide() {
    let root = fixture();
    let args = |extra: &[&str]| {
        let mut a = vec![
            "eval",
            "-d",
            root.join("dataset").to_str().unwrap(),
            "-r",
            root.join("runs/demo-run").to_str().unwrap(),
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let out = agrivln(&a);
        assert!(out.status.success());
        stdout(&out)
    };
    let widest = |t: &str| {
        t.lines()
            .map(|l| l.trim_end().chars().count())
            .max()
            .unwrap()
    };
    let fit = run(&[]);
    assert!(widest(&fit) <= 120, "{fit}");
    // Every split is there, stacked: the intervals make the three comparison groups too
    // wide for one block.
    for title in [
        "Low complexity (3)",
        "High complexity (2)",
        "All (5)",
        "farm (",
        "Outcomes",
    ] {
        assert!(fit.contains(title), "{title}: {fit}");
    }
    assert!(
        !fit.lines()
            .any(|l| l.contains("Low complexity") && l.contains("All (5)")),
        "{fit}"
    );
    // Each block keeps its header rows and the run's row.
    assert_eq!(
        fit.lines().filter(|l| l.starts_with("demo-run ")).count(),
        fit.lines()
            .filter(|l| l.starts_with("Run ")
                || l.starts_with("By scene")
                || l.starts_with("Outcomes"))
            .count()
    );
    let wide = run(&["--wide"]);
    assert!(widest(&wide) > 120, "{wide}");
    assert!(
        wide.lines()
            .any(|l| l.contains("Low complexity") && l.contains("All (5)")),
        "{wide}"
    );
    // The same numbers either way.
    let cells = |t: &str| -> Vec<String> {
        let mut v: Vec<String> = t
            .lines()
            .filter(|l| l.starts_with("demo-run "))
            .flat_map(|l| {
                l.split_whitespace()
                    .skip(1)
                    .filter(|c| *c != "│")
                    .map(String::from)
                    .collect::<Vec<_>>()
            })
            .collect();
        v.sort();
        v
    };
    assert_eq!(cells(&fit), cells(&wide));
}
