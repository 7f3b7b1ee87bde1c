//! Text from a model or a dataset is untrusted: a thought that is a spreadsheet formula,
//! escape sequences that would retitle the window or write the clipboard (OSC 52), in a
//! thought or a folder name. Each case runs the real binary on files built in a temporary
//! folder and reads what reaches stdout, stderr and the CSV.

use crate::common;

use std::path::Path;

use agrivln_core::episode::Place;
use agrivln_synth::writer::{WriteOptions, write_episode};
use agrivln_synth::{SynthEpisode, SynthSpec};
use serde_json::json;

/// The clipboard write a hostile reply would carry.
const OSC52: &str = "\u{1b}]52;c;ZWNobyBoaQ==\u{7}";
const ESC: u8 = 0x1b;

use crate::common::agrivln_in_cache as agrivln;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn no_esc(what: &str, bytes: &[u8]) {
    assert!(
        !bytes.contains(&ESC),
        "{what} holds an ESC byte: {}",
        String::from_utf8_lossy(bytes)
    );
}

/// A synthetic farm_1 (read against its exact depth) and a run of it whose first steps
/// hold `thoughts`, each with a claim no cell holds (97 m), so each is a case.
fn synthetic_run(root: &Path, thoughts: &[&str]) -> (std::path::PathBuf, std::path::PathBuf) {
    let ds = root.join("ds");
    let ep = SynthEpisode::generate(SynthSpec::derive(4, Place::Farm, 1)).unwrap();
    let opts = WriteOptions {
        frame_size: (320, 180),
        ..WriteOptions::default()
    };
    write_episode(&ds.join("farm_1"), &ep, &opts, &|| {}).unwrap();
    let run = root.join("run");
    std::fs::create_dir_all(run.join("farm_1")).unwrap();
    let preds: Vec<_> = thoughts
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let key = agrivln_core::episode::TimeKey::from_step(i).to_string();
            json!({"time": key, "action": "[FORWARD]", "thought": t, "state": null, "judge": "null"})
        })
        .collect();
    std::fs::write(
        run.join("farm_1/predict.json"),
        serde_json::to_string(&preds).unwrap(),
    )
    .unwrap();
    (ds, run)
}

#[test]
fn hostile_thoughts_reach_neither_a_spreadsheet_nor_the_terminal_as_code() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("cache");
    let formula = "=HYPERLINK(\"http://x\",\"y\") the post is 97 m ahead.";
    let osc = format!("{OSC52}The post is 97 m ahead, and {OSC52}the crate too.");
    let (ds, run) = synthetic_run(d.path(), &[formula, &osc]);
    let base = ["misalign", "--dataset", s(&ds), "--run", s(&run), "--quiet"];

    // CSV: the formula clause is a text cell a spreadsheet shows as text.
    let o = agrivln(
        &[&base[..], &["--format", "csv", "--limit", "0"]].concat(),
        &cache,
    );
    let csv = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(
        csv.contains(",\"'=HYPERLINK(\"\"http://x\"\",\"\"y\"\")"),
        "{csv}"
    );
    assert!(!csv.contains(",=HYPERLINK"), "{csv}");

    // Table and Markdown: the escape sequence is shown, not sent.
    for format in ["table", "markdown"] {
        let o = agrivln(&[&base[..], &["--format", format]].concat(), &cache);
        assert!(o.status.success(), "{}", common::stderr(&o));
        no_esc(format, &o.stdout);
        no_esc(format, &o.stderr);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("␛]52;c;ZWNobyBoaQ==␇"), "{format}: {out}");
    }

    // JSON stays exact: the clause holds the sequence as the model wrote it, escaped by
    // JSON itself.
    let o = agrivln(
        &[&base[..], &["--format", "json", "--limit", "0"]].concat(),
        &cache,
    );
    no_esc("json", &o.stdout);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let clauses: Vec<&str> = v["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["clause"].as_str())
        .collect();
    assert!(clauses.iter().any(|c| c.contains(OSC52)), "{clauses:?}");
}

#[test]
fn hostile_folder_names_are_shown_not_sent_by_check_and_eval() {
    let d = tempfile::tempdir().unwrap();
    let cache = d.path().join("cache");
    let fixture = common::fixture();
    // A run folder whose name retitles the window: `check` quotes its path, `eval` names
    // the run by it.
    let run = d.path().join(format!("run\u{1b}]0;owned\u{7}{OSC52}"));
    common::copy_dir(&fixture.join("runs/demo-run"), &run);
    std::fs::write(
        run.join("farm_1/predict.json"),
        r#"[{"time": "0'0", "action": "[JUMP]", "thought": "x", "judge": "null"}]"#,
    )
    .unwrap();
    let dataset = fixture.join("dataset");

    let o = agrivln(&["check", s(&dataset), "--run", s(&run)], &cache);
    no_esc("check stdout", &o.stdout);
    no_esc("check stderr", &o.stderr);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("run␛]0;owned␇␛]52;c;"), "{out}");

    for format in ["table", "markdown"] {
        let o = agrivln(
            &[
                "eval",
                "--dataset",
                s(&dataset),
                "--run",
                s(&run),
                "--format",
                format,
            ],
            &cache,
        );
        no_esc("eval stdout", &o.stdout);
        no_esc("eval stderr", &o.stderr);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("run␛]0;owned␇"), "{format}: {out}");
    }
}

/// The viewer draws a thought, its state sentence, a subtask and the instruction with
/// their control characters visible: the drawing library would drop ESC and BEL silently,
/// leaving `]52;c;…` as if it were the model's words.
#[test]
fn the_viewer_shows_control_characters_in_model_and_dataset_text() {
    use crate::tui_support::{self, Harness};
    use ratatui::crossterm::event::KeyCode;

    let tmp = tempfile::tempdir().unwrap();
    tui_support::write_fixture(tmp.path());
    let ep = tmp.path().join("runs/good-run/farm_1");
    let path = ep.join("predict.json");
    let mut preds: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    preds[0]["thought"] = json!(format!("{OSC52}The post is ahead.\r\nSecond line."));
    preds[0]["state"] = json!("Subtask NO.1 \u{1b}[2J keeps state of doing.");
    std::fs::write(&path, serde_json::to_vec(&preds).unwrap()).unwrap();
    let stl = ep.join("STL.json");
    let text = std::fs::read_to_string(&stl)
        .unwrap()
        .replace("Walk forward along the crop row", "Walk\\u0007 forward");
    std::fs::write(&stl, text).unwrap();

    let mut h = Harness::new(
        &tui_support::args(
            &tmp.path().join("dataset"),
            &[tmp.path().join("runs/good-run")],
            None,
        ),
        160,
        50,
    );
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("␛]52;c;ZWNobyBoaQ==␇The post is ahead."), "{s}");
    assert!(s.contains("Second line."), "{s}");
    assert!(!s.contains('␍'), "a CRLF is a line end: {s}");
    assert!(s.contains("Subtask NO.1 ␛[2J keeps"), "{s}");
    assert!(s.contains("Walk␇ forward"), "{s}");
}

/// A `|` in a clause would end its Markdown cell and shift the rest of the row.
#[test]
fn a_bar_in_a_thought_stays_inside_its_markdown_cell() {
    let d = tempfile::tempdir().unwrap();
    let (ds, run) = synthetic_run(d.path(), &["left | right: the post is 97 m ahead."]);
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&run),
            "--quiet",
            "--format",
            "markdown",
        ],
        &d.path().join("cache"),
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.contains("97 m ahead"))
        .unwrap_or_else(|| panic!("{out}"));
    let row = lines[at];
    // The cases table's own rule line, above its first row.
    let head = lines[..at]
        .iter()
        .rev()
        .find(|l| l.starts_with("| -"))
        .unwrap();
    let cells = |l: &str| l.replace("\\|", "").matches('|').count();
    assert!(row.contains("left \\| right"), "{row}");
    assert_eq!(cells(row), cells(head), "{head}\n{row}");
}

/// A thought of 1.2 MB repeating one claim: every claim is read (the time is the
/// `extract one long thought` bench's, benches/misalign.rs).
#[test]
fn a_megabyte_thought_is_read_whole() {
    let d = tempfile::tempdir().unwrap();
    let thought = "The post is 97 m ahead. ".repeat(50_000);
    let (ds, run) = synthetic_run(d.path(), &[&thought]);
    let o = agrivln(
        &[
            "misalign",
            "--dataset",
            s(&ds),
            "--run",
            s(&run),
            "--quiet",
            "--format",
            "json",
            "--limit",
            "0",
        ],
        &d.path().join("cache"),
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cases"].as_array().unwrap().len(), 50_000);
}
