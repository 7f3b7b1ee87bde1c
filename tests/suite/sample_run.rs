//! The shipped sample run (`sample-runs/depth-rule`) is what the current code makes: it is
//! regenerated into a temporary folder and compared file by file, so a change to the
//! depth-rule baseline, the runner or the run files can never leave it stale silently. It
//! also passes `check` and `eval` as shipped. (A `.gitignore` rule that kept it out of the
//! repository would fail the comparison in a fresh clone: the shipped folder would be empty.)

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The command that makes the sample run (README, "Sample run").
const REGENERATE: &str = "rm -r sample-runs/depth-rule && \
    agrivln run episodes --headless --method depth-rule --out sample-runs/depth-rule";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn shipped() -> PathBuf {
    root().join("sample-runs/depth-rule")
}

fn agrivln(args: &[&str]) -> std::process::Output {
    common::isolate(&mut Command::new(env!("CARGO_BIN_EXE_agrivln")))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run agrivln")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// run_status.json without `written_by`, the machine and job that ran the episode (the
/// shipped files name none; a fresh run names this one).
fn status_without_writers(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("run_status.json is JSON");
    v.as_object_mut().unwrap().remove("written_by");
    v
}

/// run.json without its start time, the one field that differs between two runs.
fn manifest_without_time(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("run.json is JSON");
    let removed = v.as_object_mut().unwrap().remove("started");
    assert!(removed.is_some(), "run.json records its start time");
    v
}

#[test]
fn shipped_sample_run_is_what_the_code_makes() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("depth-rule");
    let o = agrivln(&[
        "run",
        "episodes",
        "--headless",
        "--method",
        "depth-rule",
        "--out",
        s(&out),
    ]);
    assert!(
        o.status.success(),
        "the sample run's command failed: {}",
        common::stderr(&o)
    );

    let fresh = common::files(&out);
    let kept = common::files(&shipped());
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&kept),
        names(&fresh),
        "sample-runs/depth-rule holds other files than the run makes; regenerate it: {REGENERATE}"
    );
    // Predictions, logs, subtask lists and statuses byte for byte.
    let mut compared = 0;
    for ((name, want), (_, got)) in fresh.iter().zip(&kept) {
        if name == "run.json" {
            assert_eq!(
                manifest_without_time(got),
                manifest_without_time(want),
                "sample-runs/depth-rule/run.json is stale; regenerate it: {REGENERATE}"
            );
        } else if name.ends_with("run_status.json") {
            assert_eq!(
                status_without_writers(got),
                status_without_writers(want),
                "sample-runs/depth-rule/{name} is stale; regenerate it: {REGENERATE}"
            );
            // `want` is the fresh run's file (the pairs are fresh, shipped).
            let fresh: serde_json::Value = serde_json::from_slice(want).unwrap();
            assert_eq!(
                fresh["written_by"][0]["host"],
                agrivln_core::process::host_name().as_str(),
                "{name} names the machine that ran it"
            );
        } else {
            assert!(
                got == want,
                "sample-runs/depth-rule/{name} differs from what the code makes; regenerate it: {REGENERATE}"
            );
        }
        compared += 1;
    }
    // Six episodes, four files each, and the manifest.
    assert_eq!(compared, 6 * 4 + 1);
    // Nothing of the machine that made it: no absolute path of the checkout or of the
    // output folder (given here as an absolute path), in the shipped files or in what the
    // run just wrote. (Pids are only in episode locks, which a finished run removes, the
    // file list above would show one; the host name is in run_status.json's `written_by`,
    // left out of the comparison above.)
    for (name, bytes) in kept.iter().chain(&fresh) {
        let text = String::from_utf8_lossy(bytes);
        for machine in [env!("CARGO_MANIFEST_DIR"), s(d.path())] {
            assert!(
                !text.contains(machine),
                "sample-runs/depth-rule/{name} holds the path {machine}"
            );
        }
    }
    assert!(kept.iter().any(|(n, _)| n.ends_with("predict.json")));
    assert!(kept.iter().any(|(n, _)| n.ends_with("log.json")));
}

#[test]
fn shipped_sample_run_is_scored_by_eval() {
    let o = agrivln(&[
        "eval",
        "--dataset",
        "episodes",
        "--run",
        "sample-runs/depth-rule",
        "--format",
        "json",
        "--ci",
        "none",
    ]);
    assert!(
        o.status.success(),
        "eval of the sample run failed: {}",
        common::stderr(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("eval --format json");
    let all = &v["runs"][0]["aggregates"]["all"];
    assert_eq!(v["runs"][0]["name"], "depth-rule");
    // Every shipped episode is there and stopped: none missing, none failed.
    assert_eq!(all["episodes"], 6);
    assert_eq!(all["missing"], 0);
    assert_eq!(all["failed_episodes"], 0);
    assert_eq!(all["valid_stop"], 6);
    // The README's figure for the baseline on the shipped episodes: five of six succeed.
    let sr = all["SR"].as_f64().unwrap();
    assert!((sr - 5.0 / 6.0).abs() < 1e-9, "SR {sr}");

    // The plain table, as a user types it.
    let o = agrivln(&[
        "eval",
        "--dataset",
        "episodes",
        "--run",
        "sample-runs/depth-rule",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("depth-rule"));
}

#[test]
fn shipped_sample_run_passes_check() {
    let o = agrivln(&["check", "episodes", "--run", "sample-runs/depth-rule"]);
    assert!(
        o.status.success(),
        "check of the sample run failed: {}{}",
        common::stdout(&o),
        common::stderr(&o)
    );
    let text = format!("{}{}", common::stdout(&o), common::stderr(&o));
    assert!(text.contains(" 0 errors"), "{text}");
}
