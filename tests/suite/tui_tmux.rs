//! Smoke test in a real terminal: starts `agrivln view` in a detached tmux session, sends
//! keys, reads the pane. Skipped (passes with a note) when tmux is not installed.

use crate::common;
use crate::tui_support;

use std::process::Command;
use std::thread::sleep;
use std::time::{Duration, Instant};

fn tmux(args: &[&str]) -> String {
    let o = Command::new("tmux").args(args).output().expect("run tmux");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn view_runs_in_tmux() {
    if !crate::common::tmux_or_skip("the terminal smoke test") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    tui_support::write_fixture(dir.path());
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let session = format!("agrivln-test-{}", std::process::id());
    let cmd = format!(
        "{} '{bin}' view '{}' --run '{}' --depth '{}' --protocol halfblocks; echo EXITED-$?; sleep 30",
        common::isolated_env_prefix(),
        dir.path().join("dataset").display(),
        dir.path().join("runs/good-run").display(),
        dir.path().join("depth").display(),
    );
    // A private server socket keeps the test away from the user's tmux.
    let sock = dir.path().join("tmux.sock");
    let sock = sock.to_str().unwrap();
    let t = |args: &[&str]| {
        let mut v = vec!["-S", sock];
        v.extend_from_slice(args);
        tmux(&v)
    };
    t(&[
        "new-session",
        "-d",
        "-s",
        &session,
        "-x",
        "120",
        "-y",
        "40",
        &cmd,
    ]);
    let wait = |text: &str| {
        let start = Instant::now();
        loop {
            let pane = t(&["capture-pane", "-p", "-t", &session]);
            if pane.contains(text) || start.elapsed() > Duration::from_secs(20) {
                return pane;
            }
            sleep(Duration::from_millis(100));
        }
    };
    let pane = wait("farm_1");
    assert!(
        pane.contains("garden_2") && pane.contains("good-run"),
        "browser: {pane}"
    );
    t(&["send-keys", "-t", &session, "Enter"]);
    let pane = wait("depth matrix");
    assert!(pane.contains("0'0"), "episode view: {pane}");
    t(&["send-keys", "-t", &session, "l", "l"]);
    let pane = wait("0'4");
    assert!(pane.contains("0'4"), "stepped twice: {pane}");
    t(&["send-keys", "-t", &session, "?"]);
    // Wait for the overlay's body, not its title: a capture can land mid-draw.
    let pane = wait("next frame");
    assert!(pane.contains("keys ·"), "help: {pane}");
    t(&["send-keys", "-t", &session, "Escape"]);
    // An Escape followed at once by q reads as Alt-q: let the overlay close first.
    let start = Instant::now();
    while t(&["capture-pane", "-p", "-t", &session]).contains("next frame")
        && start.elapsed() < Duration::from_secs(20)
    {
        sleep(Duration::from_millis(50));
    }
    t(&["send-keys", "-t", &session, "q"]);
    let pane = wait("EXITED-");
    assert!(pane.contains("EXITED-0"), "quits cleanly: {pane}");
    t(&["kill-server"]);
}

/// Plain `agrivln` in the repository opens the shipped episodes with the shipped sample
/// run, on the first episode: the timeline against the labels and a thought.
#[test]
fn plain_agrivln_opens_the_sample_run() {
    if !crate::common::tmux_or_skip("the first-look test") {
        return;
    }
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let session = format!("agrivln-first-{}", std::process::id());
    let cmd = format!(
        "cd '{root}' && {} '{bin}'; echo EXITED-$?; sleep 30",
        common::isolated_env_prefix(),
    );
    let sock = dir.path().join("tmux.sock");
    let sock = sock.to_str().unwrap();
    let t = |args: &[&str]| {
        let mut v = vec!["-S", sock];
        v.extend_from_slice(args);
        tmux(&v)
    };
    t(&[
        "new-session",
        "-d",
        "-s",
        &session,
        "-x",
        "200",
        "-y",
        "60",
        &cmd,
    ]);
    let start = Instant::now();
    let mut pane = String::new();
    while start.elapsed() < Duration::from_secs(30) {
        pane = t(&["capture-pane", "-p", "-t", &session]);
        if pane.contains("nearest in the band ahead") || pane.contains("EXITED-") {
            break;
        }
        sleep(Duration::from_millis(100));
    }
    t(&["send-keys", "-t", &session, "q"]);
    t(&["kill-server"]);
    assert!(
        pane.contains("farm_1") && pane.contains("depth-rule"),
        "the first screen names the episode and the sample run: {pane}"
    );
    assert!(
        pane.contains("nearest in the band ahead"),
        "the first screen shows the sample run's thought: {pane}"
    );
}
