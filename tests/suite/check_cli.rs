//! `agrivln check` on good and broken datasets and runs.

use crate::common;

use common::*;

#[test]
fn a_complete_dataset_and_run_pass() {
    let dir = fixture_copy();
    let ds = dir.path().join("dataset");
    add_frames(&ds);
    let o = agrivln(&["check", ds.to_str().unwrap()]);
    let out = stdout(&o);
    assert!(o.status.success(), "{out}");
    // 5 episodes: frames for steps t < T_stop + 0.4 (32 + 42 + 52 + 22 + 42).
    assert_eq!(
        out.lines().last().unwrap(),
        "checked 5 episodes, 190 frames: 0 errors, 0 warnings"
    );

    // The fixture run: village_9 is not in the dataset (an error), and several files are
    // missing or odd (warnings).
    let run = dir.path().join("runs/demo-run");
    let o = agrivln(&[
        "check",
        ds.to_str().unwrap(),
        "--run",
        run.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("village_9: episode village_9 is not in the dataset"),
        "{out}"
    );
    assert!(
        out.contains("forest_2/predict.json: entry 26: unknown action \"[JUMP]\""),
        "{out}"
    );
    assert!(!out.contains("forest_2/token.json"));
    assert!(
        out.contains("greenhouse_1/token.json: entry 1: token count is null"),
        "{out}"
    );
    assert!(out.contains("village_9/STL.json: missing"), "{out}");
    assert!(
        out.lines()
            .last()
            .unwrap()
            .starts_with("checked 5 episodes, 190 frames, 1 run (5 episode folders): 1 error, "),
        "{out}"
    );
}

#[test]
fn every_problem_is_reported_with_file_and_entry() {
    let dir = fixture_copy();
    let ds = dir.path().join("dataset");
    add_frames(&ds);
    let w = |p: &str, s: &str| std::fs::write(ds.join(p), s).unwrap();
    w(
        "farm_1/label.json",
        r#"[{"action": "[FORWARD]", "time_range": [0, 3.0]},
        {"action": "[JUMP]", "time_range": [3.2, 4.0]},
        {"action": "[LEFT ROTATE]", "time_range": [3.9, 6.0]},
        {"action": "[STOP]", "time_range": [6.0, 7.0]}]"#,
    );
    w("forest_2/info.json", r#"{"length": 3}"#);
    w(
        "garden_1/label.json",
        "[{\"action\": \"[FORWARD]\",\n \"time_range\": [0, 4.0]},,]",
    );
    w(
        "greenhouse_1/label.json",
        r#"[{"action": "[FORWARD]", "time_range": [0, 3.0]}]"#,
    );
    std::fs::remove_file(ds.join("mountain_1/frames/frame_3'0.jpg")).unwrap();
    std::fs::remove_file(ds.join("mountain_1/frames/frame_3'2.jpg")).unwrap();
    std::fs::remove_file(ds.join("mountain_1/frames/frame_7'0.jpg")).unwrap();
    w("mountain_1/frames/frame_4'0.jpg", "not a picture");
    let good = jpeg(1280, 720);
    w("mountain_1/frames/frame_5'0.jpg", "");
    std::fs::write(
        ds.join("mountain_1/frames/frame_6'0.jpg"),
        &good[..good.len() / 2],
    )
    .unwrap();
    std::fs::write(ds.join("mountain_1/frames/frame_6'2.jpg"), jpeg(640, 360)).unwrap();
    std::fs::create_dir(ds.join("notes")).unwrap();

    let o = agrivln(&["check", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let out = stdout(&o);
    let has = |s: &str| assert!(out.contains(s), "missing {s:?} in:\n{out}");
    has("farm_1/label.json: entry 1: unknown action \"[JUMP]\"");
    has(
        "farm_1/label.json: entry 1: gap before this segment: entry 0 ends at 3 but this one starts at 3.2",
    );
    has(
        "farm_1/label.json: entry 2: overlaps the previous segment: entry 1 ends at 4 but this one starts at 3.9",
    );
    has("forest_2/info.json: missing \"instruction\"");
    has("garden_1/label.json: malformed JSON at line 2, column");
    has("greenhouse_1/label.json: no [STOP] segment");
    has("mountain_1/frames/frame_3'0.jpg: 2 frames missing, 3'0 to 3'2");
    has("mountain_1/frames/frame_7'0.jpg: frame missing");
    has("mountain_1/frames/frame_4'0.jpg: unreadable frame: not a JPEG file");
    has("mountain_1/frames/frame_5'0.jpg: unreadable frame");
    has("mountain_1/frames/frame_6'0.jpg: unreadable frame: truncated JPEG");
    has("warning: ");
    has("mountain_1/frames/frame_6'2.jpg: frame is 640×360, A2A frames are 1280×720");
    has("notes: skipped: \"notes\" is not an episode name");
    let summary = out.lines().last().unwrap();
    assert!(summary.ends_with(": 11 errors, 2 warnings"), "{summary}");
    let q = agrivln(&["check", "--quiet", ds.to_str().unwrap()]);
    assert!(!stdout(&q).contains("warning:"));
}

#[test]
fn decode_catches_what_markers_miss() {
    let dir = fixture_copy();
    let ds = dir.path().join("dataset/farm_1");
    add_frames(&dir.path().join("dataset"));
    // Valid markers and size, but a corrupt Huffman table.
    let mut bytes = jpeg(1280, 720);
    let p = bytes.windows(2).position(|w| w == [0xFF, 0xC4]).unwrap();
    for b in &mut bytes[p + 5..p + 21] {
        *b = 0xFF;
    }
    std::fs::write(ds.join("frames/frame_1'0.jpg"), &bytes).unwrap();
    let o = agrivln(&["check", ds.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stdout(&o));
    let o = agrivln(&["check", "--decode", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(
        stdout(&o).contains("frame_1'0.jpg: unreadable frame: cannot be decoded"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn not_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let o = agrivln(&["check", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("is not an A2A dataset") && e.contains("farm_1"),
        "{e}"
    );
    let o = agrivln(&["check", "/no/such/place"]);
    assert!(
        stderr(&o).contains("dataset folder not found"),
        "{}",
        stderr(&o)
    );
}

/// A run_status.json whose fields have the wrong shape (a hand edit, another tool) is
/// named by `check --run` with the field, as the runner would meet it, not only broken
/// JSON.
#[test]
fn a_status_file_of_the_wrong_shape_is_named_with_its_field() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    crate::support::dataset::tiny(&ds);
    let run = d.path().join("r");
    let o = agrivln(&[
        "run",
        ds.to_str().unwrap(),
        "--method",
        "fixed",
        "--out",
        run.to_str().unwrap(),
        "--headless",
        "-q",
    ]);
    assert!(o.status.success());
    let p = run.join("farm_1/run_status.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    v["written_by"] = "node1".into();
    std::fs::write(&p, v.to_string()).unwrap();
    let o = agrivln(&[
        "check",
        ds.to_str().unwrap(),
        "--run",
        run.to_str().unwrap(),
    ]);
    let out = stdout(&o);
    assert!(!o.status.success(), "{out}");
    let line = out
        .lines()
        .find(|l| l.contains("farm_1/run_status.json"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("field `written_by`"), "{line}");
}
