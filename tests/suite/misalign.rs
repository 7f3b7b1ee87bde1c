//! `agrivln misalign` end to end: synthetic episodes with distractors, a scripted VLM on
//! 127.0.0.1 that answers with thoughts citing the distractor's depth while naming the
//! target (and stopping there), and one citing the target's own cells; then the finder on
//! both runs, and its refusals of bad input.

use crate::common;
use crate::support;

use std::collections::HashMap;
use std::path::Path;
use std::process::Output;
use std::sync::Arc;

use agrivln_claims::FrameTruth;
use agrivln_claims::labels::build;
use agrivln_claims::source::MatrixSource;
use agrivln_core::episode::{Dataset, Episode, Place};
use agrivln_depth::MatrixSize;
use agrivln_synth::writer::{WriteOptions, write_episode};
use agrivln_synth::{GroundTruth, SynthEpisode, SynthSpec};
use support::vlm_server::{Answer, STL_REPLY, Server};

use crate::common::agrivln_in_cache as agrivln;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn reply(thought: &str, action: &str) -> String {
    format!(
        "<thought>{thought}</thought><action>{action}</action><state>Subtask NO.1 keeps state of doing.</state>"
    )
}

/// What the scripted model says at one step, keyed by the matrix text of its prompt.
struct Script {
    /// Matrix text → (reply of the distractor run, reply of the true-cells run).
    by_matrix: HashMap<String, (String, String)>,
    /// Steps where the distractor run stops while it cites a distractor.
    stops: usize,
}

/// A distractor's cell value that no target cell prints, if the frame has one.
fn distractor_value(m: &[Vec<f64>], t: &FrameTruth) -> Option<f64> {
    let class_at = |r: usize, c: usize| &t.objects[t.cells[r][c] as usize];
    let mut target_values = Vec::new();
    let mut found = None;
    for (r, row) in m.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let o = class_at(r, c);
            if o.target {
                target_values.push(v);
            } else if matches!(o.class.as_str(), "plant" | "post" | "crate") && found.is_none() {
                found = Some(v);
            }
        }
    }
    found.filter(|v| !target_values.contains(v))
}

/// The nearest value among the target's cells.
fn target_value(m: &[Vec<f64>], t: &FrameTruth) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (r, row) in m.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            if t.objects[t.cells[r][c] as usize].target {
                best = Some(best.map_or(v, |b| b.min(v)));
            }
        }
    }
    best
}

fn script(ds: &Path, cache: &Path) -> Script {
    let (dataset, _) = Dataset::discover(ds).unwrap();
    let source = MatrixSource::synthetic(MatrixSize::DEFAULT);
    let mut by_matrix = HashMap::new();
    let mut stops = 0;
    for e in &dataset.episodes {
        let (ep, _) = Episode::load(e.id, &e.dir).unwrap();
        let gt = GroundTruth::open_with_cache(&ep.dir, cache).unwrap();
        let target = gt.episode().text.target.clone();
        for key in ep.step_keys() {
            let depth = source.depth(&ep, key, Some(&gt)).unwrap();
            let m = source.matrix(&depth).unwrap();
            let truth = build(
                &gt.labels(key).unwrap(),
                &depth.data,
                m.rows(),
                m.cols(),
                &target,
            );
            let walk = "Walking on along the way.";
            let honest = match target_value(&m.values, &truth) {
                Some(v) => format!(
                    "The closest depth value I trust is approximately {v} meters: that is my target, {target}."
                ),
                None => walk.to_string(),
            };
            let t = key.seconds();
            let misled = match distractor_value(&m.values, &truth) {
                Some(v) => {
                    let early = t >= 2.0 && t < ep.stop_time() - 0.3;
                    stops += usize::from(early);
                    reply(
                        &format!(
                            "The closest depth value is approximately {v} meters: that is my target, {target}, so I have arrived."
                        ),
                        if early { "[STOP]" } else { "[FORWARD]" },
                    )
                }
                None => reply(walk, "[FORWARD]"),
            };
            let action = if t >= ep.stop_time() {
                "[STOP]"
            } else {
                "[FORWARD]"
            };
            by_matrix.insert(m.to_prompt_text(), (misled, reply(&honest, action)));
        }
    }
    Script { by_matrix, stops }
}

fn serve(script: Arc<Script>, misled: bool) -> Server {
    let srv = Server::start();
    srv.set_default(move |r| {
        let text = r.text();
        if text.contains("<instruction>") {
            return Answer::ok(STL_REPLY);
        }
        for (m, (a, b)) in &script.by_matrix {
            // The body is JSON: the prompt's newlines are escaped there.
            if text.contains(
                &serde_json::to_string(m)
                    .unwrap()
                    .trim_matches('"')
                    .to_string(),
            ) {
                return Answer::ok(if misled { a } else { b });
            }
        }
        Answer::ok(&reply("No matrix I know.", "[FORWARD]"))
    });
    srv
}

fn run(ds: &Path, out: &Path, srv: &Server, cache: &Path) {
    let o = agrivln(
        &[
            "run",
            s(ds),
            "--method",
            "mde-matrix",
            "--estimator",
            "ground-truth",
            "--vlm",
            &srv.ollama("m"),
            "--headless",
            "--quiet",
            "--out",
            s(out),
        ],
        cache,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn misalign(args: &[&str], cache: &Path) -> (serde_json::Value, Output) {
    let mut all = vec!["misalign", "--format", "json", "--limit", "0", "--quiet"];
    all.extend_from_slice(args);
    let o = agrivln(&all, cache);
    let v = serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null);
    (v, o)
}

#[test]
fn finds_the_distractor_claims_and_ranks_the_premature_stop_first() {
    let d = tempfile::tempdir().unwrap();
    let (ds, cache) = (d.path().join("ds"), d.path().join("cache"));
    for (place, i) in [(Place::Farm, 1), (Place::Village, 1)] {
        let spec = SynthSpec {
            distractors: true,
            ..SynthSpec::derive(4, place, i)
        };
        let ep = SynthEpisode::generate(spec).unwrap();
        let opts = WriteOptions {
            frame_size: (320, 180),
            ..WriteOptions::default()
        };
        write_episode(&ds.join(format!("{place}_{i}")), &ep, &opts, &|| {}).unwrap();
    }
    let script = Arc::new(script(&ds, &cache));
    assert!(script.stops > 0, "no step sees a distractor early enough");

    let misled = d.path().join("misled");
    run(&ds, &misled, &serve(script.clone(), true), &cache);
    let (v, o) = misalign(&["--dataset", s(&ds), "--run", s(&misled)], &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cases = v["cases"].as_array().unwrap();
    assert!(!cases.is_empty(), "{v:#}");
    let first = &cases[0];
    assert_eq!(first["verdict"], "object_mismatch", "{first:#}");
    assert_eq!(
        first["tier"], "STOP that failed the episode, after mismatch",
        "{first:#}"
    );
    assert_eq!(first["episode_sr"], 0, "{first:#}");
    assert_eq!(first["action"], "[STOP]");
    assert_eq!(first["stop"], "premature");
    // The cited cells show a distractor, and the claim is far from the target's distance.
    let cited = first["actual_objects"].as_str().unwrap();
    assert!(
        ["plant", "post", "crate"].iter().any(|c| cited.contains(c)),
        "{first:#}"
    );
    assert!(first["truth"]["error"].as_f64().unwrap() > 0.0);
    // Every claim citing a distractor value is an object mismatch.
    let all = &v["summaries"][0]["summary"];
    assert!(
        all["verdicts"]["object_mismatch"].as_u64().unwrap() > 0,
        "{all:#}"
    );
    assert!(all["premature_stops_after_mismatch"].as_u64().unwrap() > 0);
    let misled_error = all["mean_distance_error"].as_f64().unwrap();
    assert!(misled_error > 0.0);
    for c in cases {
        if c["clause"].as_str().unwrap().contains("so I have arrived") {
            assert_eq!(c["verdict"], "object_mismatch", "{c:#}");
        }
    }

    let honest = d.path().join("honest");
    run(&ds, &honest, &serve(script, false), &cache);
    let (v, o) = misalign(&["--dataset", s(&ds), "--run", s(&honest)], &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let all = &v["summaries"][0]["summary"];
    assert!(all["claims"].as_u64().unwrap() > 0, "{all:#}");
    assert_eq!(all["verdicts"]["object_mismatch"], 0, "{v:#}");
    assert_eq!(all["verdicts"]["region_mismatch"], 0, "{v:#}");
    assert_eq!(all["verdicts"]["consistent"], all["claims"], "{v:#}");
    let (v, _) = misalign(&["--dataset", s(&ds), "--run", s(&honest), "--all"], &cache);
    let listed = v["cases"].as_array().unwrap();
    assert_eq!(Some(listed.len() as u64), all["claims"].as_u64());
    assert!(listed.iter().all(|c| c["verdict"] == "consistent"), "{v:#}");
    // The nearest target cell is a sampling step from the target's nearest pixel (cells
    // are 40 px apart): small, and far below the error of the distractor claims.
    let honest_error = all["mean_distance_error"].as_f64().unwrap();
    assert!(
        honest_error < 0.25 && honest_error < misled_error / 2.0,
        "{honest_error} vs {misled_error}"
    );

    // The text table says the same in a form people read.
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&misled),
            "--quiet",
            "--limit",
            "3",
        ],
        &cache,
    );
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("object mismatch:"), "{table}");
    assert!(table.contains("[STOP] vs [FORWARD]"), "{table}");

    // --explain says, for the worst case, what was read and why the verdict followed.
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&misled),
            "--quiet",
            "--limit",
            "1",
            "--explain",
        ],
        &cache,
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let block = text.split("#1 ").nth(1).unwrap_or_else(|| panic!("{text}"));
    assert!(
        block.contains("object mismatch (STOP that failed the episode"),
        "{block}"
    );
    assert!(
        block.contains("a depth because of a length unit"),
        "{block}"
    );
    assert!(block.contains("read in its own clause"), "{block}");
    assert!(
        block.contains("none of the cited cells shows it"),
        "{block}"
    );
    // --all lists the consistent claims too: every claim of the run, each once.
    let (v, _) = misalign(&["--dataset", s(&ds), "--run", s(&misled), "--all"], &cache);
    let listed = v["cases"].as_array().unwrap();
    let claims = v["summaries"][0]["summary"]["claims"].as_u64().unwrap();
    assert_eq!(listed.len() as u64, claims, "{v:#}");
    assert_eq!(
        v["cases_total"].as_u64().unwrap() as usize,
        listed
            .iter()
            .filter(|c| c["verdict"] != "consistent")
            .count()
    );
    // Cells count from 1, row first, as the table prints them.
    let cell = &listed[0]["cells"][0];
    assert!(cell["row"].as_u64().unwrap() >= 1 && cell["col"].as_u64().unwrap() >= 1);

    // The CSV a script reads: every number in a column of its own, units in the header.
    let (v, _) = misalign(&["--dataset", s(&ds), "--run", s(&misled)], &cache);
    let all = &v["summaries"][0]["summary"];
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&misled),
            "--quiet",
            "--format",
            "csv",
        ],
        &cache,
    );
    let csv = String::from_utf8_lossy(&o.stdout).into_owned();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines
        .find(|l| l.contains(",all,"))
        .unwrap()
        .split(',')
        .collect();
    assert_eq!(head.len(), row.len(), "{csv}");
    let col = |name: &str| -> f64 {
        let i = head
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name}: {head:?}"));
        row[i]
            .parse()
            .unwrap_or_else(|_| panic!("{name} = {:?} is no number", row[i]))
    };
    for (i, h) in head.iter().enumerate().skip(2) {
        assert!(row[i].parse::<f64>().is_ok(), "{h} = {:?}", row[i]);
    }
    let claims = all["claims"].as_f64().unwrap();
    let object = all["verdicts"]["object_mismatch"].as_f64().unwrap();
    assert_eq!(col("claims"), claims);
    assert_eq!(col("object mism."), object);
    assert!(
        (col("object mism. (%)") - 100.0 * object / claims).abs() < 0.051,
        "{csv}"
    );
    assert!(
        (col("distance error (m)") - all["mean_distance_error"].as_f64().unwrap()).abs() < 5e-4,
        "{csv}"
    );
}

#[test]
fn bad_input_gets_one_sentence() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("cache");
    let fixture = common::fixture();
    // The committed fixture is not synthetic and its run has no run.json.
    let (_, o) = misalign(
        &[
            "--dataset",
            s(&fixture.join("dataset")),
            "--run",
            s(&fixture.join("runs/demo-run")),
        ],
        &cache,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("run.json: not found") && err.contains("--depth-dir"),
        "{err}"
    );
    // A depth folder that is not there.
    let (_, o) = misalign(
        &[
            "--dataset",
            s(&fixture.join("dataset")),
            "--run",
            s(&fixture.join("runs/demo-run")),
            "--depth-dir",
            s(&d.path().join("nowhere")),
        ],
        &cache,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("nowhere") && err.contains("does not exist"),
        "{err}"
    );
    // A depth folder that lacks a frame a claim needs: one error line naming the file,
    // exit status 1.
    let depth = d.path().join("depth");
    std::fs::create_dir_all(depth.join("farm_1")).unwrap();
    std::fs::write(depth.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    let claimed = d.path().join("claimed");
    std::fs::create_dir_all(claimed.join("farm_1")).unwrap();
    std::fs::write(
        claimed.join("farm_1/predict.json"),
        r#"[{"time": "0'0", "action": "[FORWARD]", "thought": "The box is 1.2 m ahead.", "judge": "null"}]"#,
    )
    .unwrap();
    let (_, o) = misalign(
        &[
            "--dataset",
            s(&fixture.join("dataset")),
            "--run",
            s(&claimed),
            "--depth-dir",
            s(&depth),
            "--episodes",
            "farm_1",
        ],
        &cache,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("farm_1") && err.contains(".npz"), "{err}");
    // A run given as a file.
    let (_, o) = misalign(
        &[
            "--dataset",
            s(&fixture.join("dataset")),
            "--run",
            s(&fixture.join("dataset/farm_1/info.json")),
            "--depth-dir",
            s(&depth),
        ],
        &cache,
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("run folder not found"));
}

#[test]
fn a_run_without_claims_says_so() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("cache");
    let fixture = common::fixture();
    let depth = d.path().join("depth");
    // Episode folders without a frame: no claim ever asks for one.
    std::fs::create_dir_all(depth.join("farm_1")).unwrap();
    std::fs::create_dir_all(depth.join("forest_2")).unwrap();
    std::fs::write(depth.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    let quiet = d.path().join("quiet");
    for id in ["farm_1", "forest_2"] {
        std::fs::create_dir_all(quiet.join(id)).unwrap();
        std::fs::write(
            quiet.join(id).join("predict.json"),
            r#"[{"time": "0'0", "action": "[FORWARD]", "thought": "The road goes on.", "judge": "null"},
                {"time": "0'2", "action": "[FORWARD]", "judge": "null"}]"#,
        )
        .unwrap();
    }
    let dataset = fixture.join("dataset");
    let base = [
        "--dataset",
        s(&dataset),
        "--run",
        s(&quiet),
        "--depth-dir",
        s(&depth),
        "--episodes",
        "farm_1",
        "--episodes",
        "forest_2",
    ];
    for format in ["table", "markdown"] {
        let mut args = vec!["misalign", "--quiet", "--format", format];
        args.extend(base);
        let o = agrivln(&args, &cache);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            out.contains("no depth claims found in 4 steps of 2 episodes"),
            "{format}: {out}"
        );
        assert!(!out.contains("consistent with"), "{format}: {out}");
    }
    // JSON keeps its shape: the counts, and no cases.
    let (v, o) = misalign(&base, &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let all = &v["summaries"][0]["summary"];
    assert_eq!(
        (all["claims"].as_u64(), all["steps"].as_u64()),
        (Some(0), Some(4)),
        "{v:#}"
    );
    assert_eq!(v["cases"], serde_json::json!([]), "{v:#}");
}

/// A run that read its depth from an npz folder, on synthetic episodes, is checked against
/// the label maps as a ground-truth run is: with the exact depth saved as npz, the two
/// readings find the same claims with the same verdicts, an object mismatch among them.
#[test]
fn a_run_from_an_npz_folder_on_synthetic_episodes_is_checked_against_the_label_maps() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("cache");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dataset = root.join("episodes");
    let ep_dir = dataset.join("farm_1");
    let gt = agrivln_synth::GroundTruth::open_with_cache(&ep_dir, &cache).unwrap();
    let key: agrivln_core::episode::TimeKey = "0'0".parse().unwrap();
    let exact = gt.depth(key).unwrap();
    let depth = d.path().join("depth");
    std::fs::create_dir_all(depth.join("farm_1")).unwrap();
    agrivln_depth::npz::write_depth(&depth.join("farm_1/frame_0'0.npz"), &exact).unwrap();
    std::fs::write(depth.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    let m = MatrixSource::synthetic(agrivln_depth::MatrixSize::DEFAULT)
        .matrix(&agrivln_depth::DepthFrame {
            data: exact,
            float64: None,
            units: agrivln_depth::Units::Metres,
        })
        .unwrap();
    // The bottom row shows the ground; the thought pins its value on the sky.
    let v = m.values[8][8];
    let run = d.path().join("run");
    std::fs::create_dir_all(run.join("farm_1")).unwrap();
    let preds = serde_json::json!([{"time": "0'0", "action": "[FORWARD]", "judge": "null",
        "thought": format!("The sky straight ahead is {v:.2} m away.")}]);
    std::fs::write(run.join("farm_1/predict.json"), preds.to_string()).unwrap();
    let base = [
        "--dataset",
        s(&dataset),
        "--run",
        s(&run),
        "--episodes",
        "farm_1",
    ];
    let (truth, o) = misalign(&base, &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut with_npz = base.to_vec();
    with_npz.extend(["--depth-dir", s(&depth)]);
    let (npz, o) = misalign(&with_npz, &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(truth["cases"][0]["verdict"], "object_mismatch", "{truth:#}");
    assert_eq!(npz["cases"], truth["cases"], "{npz:#}");
}

/// The finder keeps a summary of the frames it read (matrix and frame truth), one file per
/// episode in the ground-truth cache: a second pass reads it instead of the depth and label
/// maps and finds the same, and a damaged or foreign summary is built again rather than
/// believed.
#[test]
fn an_episode_summary_is_kept_read_back_and_rebuilt_when_damaged() {
    let d = tempfile::tempdir().unwrap();
    let (ds, cache) = (d.path().join("ds"), d.path().join("cache"));
    let o = agrivln(&["synth", "--out", s(&ds), "--scenes", "farm"], &cache);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = d.path().join("run");
    std::fs::create_dir_all(run.join("farm_1")).unwrap();
    let preds = serde_json::json!([
        {"time": "0'0", "action": "[FORWARD]", "judge": "null",
         "thought": "The crop row on the left is 1.2 m away, the sky 80 m."},
        {"time": "0'2", "action": "[FORWARD]", "judge": "null",
         "thought": "The path ahead is about 3 m long."},
    ]);
    std::fs::write(run.join("farm_1/predict.json"), preds.to_string()).unwrap();
    let first = misalign(&["--dataset", s(&ds), "--run", s(&run), "--all"], &cache);
    assert!(
        first.1.status.success(),
        "{}",
        String::from_utf8_lossy(&first.1.stderr)
    );
    let summaries: Vec<std::path::PathBuf> = walk(&cache)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains("claims-16x9."))
        .collect();
    assert_eq!(summaries.len(), 1, "one summary per episode: {summaries:?}");
    let summary = &summaries[0];
    let whole = std::fs::read(summary).unwrap();
    // A killed writer's leftover in the episode's cache folder: a pass that only reads
    // (everything is summarised) does not list the folder, the next write sweeps it.
    let tag = &agrivln_core::process::me().tag;
    let dead =
        agrivln_core::fsio::temp_name_of(&summary.with_file_name("frame_9'0.npz"), 4194305, tag);
    std::fs::write(&dead, b"left").unwrap();
    // Read back, with the label maps gone: the same findings, and no label map rendered
    // again (the summary stood in for them).
    let labels: Vec<std::path::PathBuf> = walk(&cache)
        .into_iter()
        .filter(|p| p.to_string_lossy().ends_with(".labels.png"))
        .collect();
    assert_eq!(labels.len(), 2, "{labels:?}");
    for p in &labels {
        std::fs::remove_file(p).unwrap();
    }
    let again = misalign(&["--dataset", s(&ds), "--run", s(&run), "--all"], &cache);
    assert_eq!(again.0, first.0);
    assert!(
        labels.iter().all(|p| !p.exists()),
        "the summary was not read"
    );
    assert!(dead.exists(), "a reading pass swept the folder");
    // Damaged (cut short, or one byte changed in a count): built again, same findings,
    // from the label maps, which were rendered again for it.
    for damaged in [whole[..whole.len() / 2].to_vec(), {
        let mut b = whole.clone();
        b[20] ^= 0x40;
        b
    }] {
        std::fs::write(summary, &damaged).unwrap();
        for p in &labels {
            let _ = std::fs::remove_file(p);
        }
        let rebuilt = misalign(&["--dataset", s(&ds), "--run", s(&run), "--all"], &cache);
        assert_eq!(rebuilt.0, first.0);
        assert_eq!(
            std::fs::read(summary).unwrap(),
            whole,
            "written whole again"
        );
        let rendered = labels.iter().filter(|p| p.exists()).count();
        assert_eq!(rendered, 2, "{labels:?}");
        assert!(!dead.exists(), "the writing pass left a dead writer's file");
    }
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}
