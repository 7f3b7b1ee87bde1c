//! Object marks on an episode without label maps (as real A2A episodes are): a person marks
//! where the crate is with `agrivln marks add`, and `misalign` then checks the claims about
//! the crate against those cells; bad marks are one sentence naming the file and the entry.

use std::path::Path;
use std::process::Output;

use agrivln_claims::sparse::matrix;
use agrivln_depth::MatrixSize;

use crate::common::agrivln_in_cache as agrivln;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(o: &Output) -> String {
    assert!(
        !o.status.success(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Two cells of the frame's matrix with values no other cell prints, apart from each other.
fn two_unique_cells(m: &[Vec<f64>]) -> ((usize, usize), (usize, usize)) {
    let count = |v: f64| m.iter().flatten().filter(|&&x| x == v).count();
    let mut found: Vec<(usize, usize)> = Vec::new();
    for (r, row) in m.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let far = found
                .iter()
                .all(|&(r0, c0)| r0.abs_diff(r) + c0.abs_diff(c) > 4);
            if count(v) == 1 && v < 50.0 && far && (v * 10.0).fract() != 0.0 {
                found.push((r, c));
            }
        }
    }
    assert!(found.len() >= 2, "no two unique values in {m:?}");
    (found[0], found[found.len() - 1])
}

/// A synthetic farm episode made label-free (no recipe in info.json, as on the real
/// benchmark), its exact depth as an npz folder, and a run whose two steps name the crate:
/// at 0'0 with the value of one cell, at 0'2 (the same picture) with the value of another.
struct LabelFree {
    _d: tempfile::TempDir,
    ds: std::path::PathBuf,
    depth: std::path::PathBuf,
    cache: std::path::PathBuf,
    run: std::path::PathBuf,
    m: Vec<Vec<f64>>,
    crate_at: (usize, usize),
    elsewhere: (usize, usize),
    on: f64,
}

fn label_free() -> LabelFree {
    let d = tempfile::tempdir().unwrap();
    let (ds, depth, cache) = (
        d.path().join("ds"),
        d.path().join("depth"),
        d.path().join("c"),
    );
    ok(&agrivln(
        &[
            "synth",
            "--out",
            s(&ds),
            "--scenes",
            "farm",
            "--depth",
            s(&depth),
        ],
        &cache,
    ));
    // As on the real benchmark: no recipe, so no label maps.
    let info = ds.join("farm_1/info.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&info).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("synth");
    std::fs::write(&info, serde_json::to_vec_pretty(&v).unwrap()).unwrap();

    let m = matrix(&depth.join("farm_1/frame_0'0.npz"), MatrixSize::DEFAULT)
        .unwrap()
        .values;
    let (crate_at, elsewhere) = two_unique_cells(&m);
    let (on, off) = (m[crate_at.0][crate_at.1], m[elsewhere.0][elsewhere.1]);
    let run = d.path().join("run");
    std::fs::create_dir_all(run.join("farm_1")).unwrap();
    let preds = serde_json::json!([
        {"time": "0'0", "action": "[FORWARD]", "judge": "null",
         "thought": format!("The crate is {on} m away.")},
        {"time": "0'2", "action": "[FORWARD]", "judge": "null",
         "thought": format!("The crate is {off} m away.")},
    ]);
    std::fs::write(run.join("farm_1/predict.json"), preds.to_string()).unwrap();
    // The second step's thought cites a cell of frame 0'0's matrix, so read it there too.
    std::fs::copy(
        depth.join("farm_1/frame_0'0.npz"),
        depth.join("farm_1/frame_0'2.npz"),
    )
    .unwrap();
    LabelFree {
        _d: d,
        ds,
        depth,
        cache,
        run,
        m,
        crate_at,
        elsewhere,
        on,
    }
}

fn misalign_json(t: &LabelFree, extra: &[&str]) -> serde_json::Value {
    let mut a = vec![
        "misalign",
        "--dataset",
        s(&t.ds),
        "--run",
        s(&t.run),
        "--depth-dir",
        s(&t.depth),
        "--format",
        "json",
        "--limit",
        "0",
        "--all",
        "--quiet",
    ];
    a.extend_from_slice(extra);
    serde_json::from_str(&ok(&agrivln(&a, &t.cache))).unwrap()
}

fn verdicts(v: &serde_json::Value) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["time"].as_str().unwrap().to_string(),
                c["verdict"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn marks_give_label_free_episodes_object_verdicts() {
    let t = label_free();
    let LabelFree {
        ds,
        depth,
        cache,
        run,
        m,
        crate_at,
        elsewhere,
        on,
        ..
    } = &t;
    let (crate_at, elsewhere, on) = (*crate_at, *elsewhere, *on);
    let misalign = |extra: &[&str]| misalign_json(&t, extra);
    // Without marks nothing can say where the crate is.
    let none = misalign(&[]);
    assert!(
        verdicts(&none).iter().all(|(_, v)| v != "object_mismatch"),
        "{none:#}"
    );

    // Mark the crate on frame 0'0 (and 0'2, the same picture) at its cell and a neighbour.
    let cell = format!("{},{}", crate_at.0 + 1, crate_at.1 + 1);
    let next = format!("{},{}", crate_at.0 + 1, crate_at.1.max(1));
    for t in ["0'0", "0'2"] {
        let said = agrivln(
            &[
                "marks",
                "add",
                s(ds),
                "farm_1",
                t,
                "the crate",
                "--cells",
                &cell,
                &next,
            ],
            cache,
        );
        assert!(String::from_utf8_lossy(&said.stderr).contains("the crate marked at"));
        ok(&said);
    }
    let file = ds.join(".agrivln-marks/farm_1.json");
    assert!(file.is_file());
    // The dataset reads as before: the marks folder is hidden.
    ok(&agrivln(&["check", s(ds)], cache));
    let listed = ok(&agrivln(&["marks", "list", s(ds)], cache));
    assert_eq!(listed.lines().count(), 2, "{listed}");
    assert!(listed.contains(&format!("({cell})")), "{listed}");

    // The viewer and the figures read claims through `find_episode`: the same marks apply.
    let (dataset, _) = agrivln_core::episode::Dataset::discover(ds).unwrap();
    let (ep, _) =
        agrivln_core::episode::Episode::load(dataset.episodes[0].id, &dataset.episodes[0].dir)
            .unwrap();
    let source = agrivln_claims::source::MatrixSource::npz(depth, MatrixSize::DEFAULT).unwrap();
    let found = agrivln_claims::finder::find_episode(&ep, &run.join("farm_1"), &source)
        .unwrap()
        .unwrap();
    let seen: Vec<(&str, agrivln_claims::Verdict)> = found
        .claimed
        .iter()
        .map(|st| (st.time.as_str(), st.findings[0].verdict))
        .collect();
    assert_eq!(
        seen,
        [
            ("0'0", agrivln_claims::Verdict::Consistent),
            ("0'2", agrivln_claims::Verdict::ObjectMismatch)
        ]
    );
    let marked = misalign(&[]);
    assert_eq!(
        verdicts(&marked),
        [
            ("0'0".to_string(), "consistent".to_string()),
            ("0'2".to_string(), "object_mismatch".to_string())
        ],
        "{marked:#}"
    );
    let case = marked["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["verdict"] == "object_mismatch")
        .unwrap();
    let nearest = on.min(m[crate_at.0][crate_at.1.max(1) - 1]);
    assert_eq!(
        case["truth"]["true_distance"].as_f64(),
        Some(nearest),
        "{case:#}"
    );

    // A box in fractions of the frame marks the cells whose sample lies inside it.
    let (r, c) = elsewhere;
    let bx = format!(
        "{},{},{},{}",
        c as f64 / 16.0,
        r as f64 / 9.0,
        (c as f64 + 1.0) / 16.0,
        (r as f64 + 1.0) / 9.0
    );
    ok(&agrivln(
        &[
            "marks",
            "add",
            s(ds),
            "farm_1",
            "0'2",
            "the crate",
            "--box",
            &bx,
        ],
        cache,
    ));
    assert_eq!(
        verdicts(&misalign(&[])),
        [
            ("0'0".to_string(), "consistent".to_string()),
            ("0'2".to_string(), "consistent".to_string())
        ]
    );
    ok(&agrivln(
        &["marks", "remove", s(ds), "farm_1", "0'2", "the crate"],
        cache,
    ));

    // Bad input: one sentence naming the file and the entry, and a non-zero exit.
    let e = err(&agrivln(
        &[
            "marks",
            "add",
            s(ds),
            "farm_1",
            "0'0",
            "the crate",
            "--cells",
            "0,3",
        ],
        cache,
    ));
    assert!(e.contains("counts from 0"), "{e}");
    let e = err(&agrivln(
        &[
            "marks",
            "add",
            s(ds),
            "farm_1",
            "99'9",
            "the crate",
            "--cells",
            "1,3",
        ],
        cache,
    ));
    assert!(e.contains("has no frame at 99'9"), "{e}");
    let good: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    let with_cell = |cell: serde_json::Value| {
        let mut v = good.clone();
        v["marks"][0]["cells"][0] = cell;
        std::fs::write(&file, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    };
    with_cell(serde_json::json!([0, 3]));
    let args = [
        "misalign",
        "--dataset",
        s(ds),
        "--run",
        s(run),
        "--depth-dir",
        s(depth),
        "--quiet",
    ];
    let e = err(&agrivln(&args, cache));
    assert!(
        e.contains("farm_1.json") && e.contains("marks[0]") && e.contains("count from 1"),
        "{e}"
    );
    with_cell(serde_json::json!([40, 3]));
    let e = err(&agrivln(&args, cache));
    assert!(e.contains("outside the 16×9 matrix"), "{e}");
    std::fs::write(
        &file,
        b"{\"format\": \"something else\", \"episode\": \"farm_1\", \"marks\": []}",
    )
    .unwrap();
    let e = err(&agrivln(&["marks", "list", s(ds)], cache));
    assert!(e.contains("not an agrivln marks file"), "{e}");
    // The smallest broken file: empty. One sentence, and what to do.
    std::fs::write(&file, b"").unwrap();
    let e = err(&agrivln(&["marks", "list", s(ds)], cache));
    assert!(
        e.contains("farm_1.json") && e.contains("mend it, or remove it") && e.lines().count() == 1,
        "{e}"
    );
}

#[test]
fn a_grounder_is_asked_once_per_object_and_frame_and_a_persons_mark_wins() {
    use crate::support::vlm_server::{Answer, Fault, Server};
    let t = label_free();
    let frame = std::fs::read(agrivln_core::episode::episode::frame_path(
        &t.ds.join("farm_1"),
        "0'0".parse().unwrap(),
    ))
    .unwrap();
    let head = agrivln_core::jpeg::probe(&frame).unwrap();
    let (w, h) = (f64::from(head.width), f64::from(head.height));
    let (r, c) = t.crate_at;
    // Qwen2.5-VL's way: a fenced list of bbox_2d in pixels of the frame as sent.
    let reply = format!(
        "```json\n[{{\"bbox_2d\": [{}, {}, {}, {}], \"label\": \"crate\"}}]\n```",
        (c as f64 * w / 16.0).round(),
        (r as f64 * h / 9.0).round(),
        ((c as f64 + 1.0) * w / 16.0).round(),
        ((r as f64 + 1.0) * h / 9.0).round()
    );
    let srv = Server::start();
    srv.set_default(move |q| {
        assert!(q.text().contains("Locate the crate"), "{}", q.text());
        assert!(q.text().contains("images") || q.text().contains("image_url"));
        Answer::ok(&reply)
    });
    let g = srv.ollama("qwen2.5vl");
    let v = misalign_json(&t, &["--grounder", &g]);
    assert_eq!(
        verdicts(&v),
        [
            ("0'0".to_string(), "consistent".to_string()),
            ("0'2".to_string(), "object_mismatch".to_string())
        ],
        "{v:#}"
    );
    assert_eq!(srv.count(), 2, "one question per object and frame");
    let by = &v["summaries"][0]["summary"]["object_truth"]["grounder qwen2.5vl"];
    assert_eq!(by["checked"], 2, "{v:#}");
    assert_eq!(by["object_mismatches"], 1, "{v:#}");
    // Asked once: the answers are kept.
    assert_eq!(
        verdicts(&misalign_json(&t, &["--grounder", &g])),
        verdicts(&v)
    );
    assert_eq!(srv.count(), 2);
    // A person's mark of the same object and frame wins over the model's.
    let (r2, c2) = t.elsewhere;
    ok(&agrivln(
        &[
            "marks",
            "add",
            s(&t.ds),
            "farm_1",
            "0'2",
            "the crate",
            "--cells",
            &format!("{},{}", r2 + 1, c2 + 1),
        ],
        &t.cache,
    ));
    let v = misalign_json(&t, &["--grounder", &g]);
    assert_eq!(
        verdicts(&v),
        [
            ("0'0".to_string(), "consistent".to_string()),
            ("0'2".to_string(), "consistent".to_string())
        ]
    );
    let truth = &v["summaries"][0]["summary"]["object_truth"];
    assert_eq!(truth["human marks"]["checked"], 1, "{v:#}");
    assert_eq!(truth["grounder qwen2.5vl"]["checked"], 1, "{v:#}");

    // An answer without a box is said and not kept; an unknown model stops the command.
    let other = Server::start();
    other.set_default(|_| Answer::ok("Somewhere on the left, I think."));
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&t.ds),
            "--run",
            s(&t.run),
            "--depth-dir",
            s(&t.depth),
            "--grounder",
            &other.ollama("llava"),
        ],
        &t.cache,
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && e.contains("holds no box"), "{e}");
    let missing = Server::start();
    missing.set_default(|_| Answer::fault(Fault::UnknownModel));
    let e = err(&agrivln(
        &[
            "misalign",
            "--dataset",
            s(&t.ds),
            "--run",
            s(&t.run),
            "--depth-dir",
            s(&t.depth),
            "--grounder",
            &missing.ollama("nope"),
            "--quiet",
        ],
        &t.cache,
    ));
    assert!(e.contains("the grounder") && e.lines().count() == 1, "{e}");
}

/// A grounder that stalls on one question: the question is given up after
/// `--grounder-timeout`, said in one line, and asked again on the next pass; the answer that
/// did come is kept, and not asked again.
#[test]
fn a_stalling_grounder_costs_its_timeout_and_keeps_the_answers_it_gave() {
    use crate::support::vlm_server::{Answer, Fault, Server};
    use std::time::Duration;
    let t = label_free();
    let srv = Server::start();
    srv.script([
        Answer::ok(r#"{"box": [0, 0, 10, 10]}"#),
        Answer::fault(Fault::SlowFirstByte(Duration::from_secs(600))),
    ]);
    srv.set_default(|_| Answer::ok(r#"{"box": [0, 0, 10, 10]}"#));
    let g = srv.ollama("slow");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "misalign",
            "--dataset",
            s(&t.ds),
            "--run",
            s(&t.run),
            "--depth-dir",
            s(&t.depth),
            "--grounder",
            &g,
            "--grounder-timeout",
            "2",
        ];
        a.extend_from_slice(extra);
        a.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let a = args(&[]);
    let o = agrivln(&a.iter().map(String::as_str).collect::<Vec<_>>(), &t.cache);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    let warned: Vec<&str> = e
        .lines()
        .filter(|l| l.contains("asked again next time"))
        .collect();
    assert_eq!(warned.len(), 1, "{e}");
    let kept = t.ds.join(".agrivln-marks/grounded/slow/farm_1.json");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&kept).unwrap()).unwrap();
    assert_eq!(v["marks"].as_array().unwrap().len(), 1, "{v:#}");
    // The next pass asks only the question that got no answer.
    let before = srv.count();
    let o = agrivln(&a.iter().map(String::as_str).collect::<Vec<_>>(), &t.cache);
    assert!(o.status.success());
    assert_eq!(srv.count(), before + 1);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&kept).unwrap()).unwrap();
    assert_eq!(v["marks"].as_array().unwrap().len(), 2, "{v:#}");
}

/// Killed while a grounder question stalls: the answers that came before are on disk, whole.
#[test]
fn a_pass_killed_midway_keeps_the_grounders_answers_it_got() {
    use crate::support::vlm_server::{Answer, Fault, Server};
    use std::time::{Duration, Instant};
    let t = label_free();
    let srv = Server::start();
    srv.script([
        Answer::ok(r#"{"box": [0, 0, 10, 10]}"#),
        Answer::fault(Fault::SlowFirstByte(Duration::from_secs(600))),
    ]);
    let mut child = crate::common::isolate(&mut std::process::Command::new(env!(
        "CARGO_BIN_EXE_agrivln"
    )))
    .args([
        "misalign",
        "--dataset",
        s(&t.ds),
        "--run",
        s(&t.run),
        "--depth-dir",
        s(&t.depth),
        "--grounder",
        &srv.ollama("slow"),
        "--grounder-timeout",
        "600",
        "--quiet",
    ])
    .env("AGRIVLN_CACHE", &t.cache)
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::null())
    .spawn()
    .unwrap();
    let kept = t.ds.join(".agrivln-marks/grounded/slow/farm_1.json");
    let start = Instant::now();
    while !(kept.is_file() && srv.count() >= 2) && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(
        kept.is_file(),
        "the first answer was not written while the second stalled"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&kept).unwrap()).unwrap();
    assert_eq!(v["marks"].as_array().unwrap().len(), 1, "{v:#}");
}
