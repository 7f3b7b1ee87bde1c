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

#[test]
fn marks_give_label_free_episodes_object_verdicts() {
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
    let misalign = |extra: &[&str]| -> serde_json::Value {
        let mut a = vec![
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&run),
            "--depth-dir",
            s(&depth),
            "--format",
            "json",
            "--limit",
            "0",
            "--all",
            "--quiet",
        ];
        a.extend_from_slice(extra);
        serde_json::from_str(&ok(&agrivln(&a, &cache))).unwrap()
    };
    let verdicts = |v: &serde_json::Value| -> Vec<(String, String)> {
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
    };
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
                s(&ds),
                "farm_1",
                t,
                "the crate",
                "--cells",
                &cell,
                &next,
            ],
            &cache,
        );
        assert!(String::from_utf8_lossy(&said.stderr).contains("the crate marked at"));
        ok(&said);
    }
    let file = ds.join(".agrivln-marks/farm_1.json");
    assert!(file.is_file());
    // The dataset reads as before: the marks folder is hidden.
    ok(&agrivln(&["check", s(&ds)], &cache));
    let listed = ok(&agrivln(&["marks", "list", s(&ds)], &cache));
    assert_eq!(listed.lines().count(), 2, "{listed}");
    assert!(listed.contains(&format!("({cell})")), "{listed}");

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
            s(&ds),
            "farm_1",
            "0'2",
            "the crate",
            "--box",
            &bx,
        ],
        &cache,
    ));
    assert_eq!(
        verdicts(&misalign(&[])),
        [
            ("0'0".to_string(), "consistent".to_string()),
            ("0'2".to_string(), "consistent".to_string())
        ]
    );
    ok(&agrivln(
        &["marks", "remove", s(&ds), "farm_1", "0'2", "the crate"],
        &cache,
    ));

    // Bad input: one sentence naming the file and the entry, and a non-zero exit.
    let e = err(&agrivln(
        &[
            "marks",
            "add",
            s(&ds),
            "farm_1",
            "0'0",
            "the crate",
            "--cells",
            "0,3",
        ],
        &cache,
    ));
    assert!(e.contains("counts from 0"), "{e}");
    let e = err(&agrivln(
        &[
            "marks",
            "add",
            s(&ds),
            "farm_1",
            "99'9",
            "the crate",
            "--cells",
            "1,3",
        ],
        &cache,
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
        s(&ds),
        "--run",
        s(&run),
        "--depth-dir",
        s(&depth),
        "--quiet",
    ];
    let e = err(&agrivln(&args, &cache));
    assert!(
        e.contains("farm_1.json") && e.contains("marks[0]") && e.contains("count from 1"),
        "{e}"
    );
    with_cell(serde_json::json!([40, 3]));
    let e = err(&agrivln(&args, &cache));
    assert!(e.contains("outside the 16×9 matrix"), "{e}");
    std::fs::write(
        &file,
        b"{\"format\": \"something else\", \"episode\": \"farm_1\", \"marks\": []}",
    )
    .unwrap();
    let e = err(&agrivln(&["marks", "list", s(&ds)], &cache));
    assert!(e.contains("not an agrivln marks file"), "{e}");
}
