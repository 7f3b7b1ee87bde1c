//! Annotation survives SIGKILL (docs/commands.md, `agrivln annotate`: "Quitting or a crash loses
//! nothing"): the binary in a real terminal (a detached tmux session on a private socket),
//! killed with SIGKILL while it saves a step, loses at most that step; the same command then
//! resumes after the last saved step and the folder ends consistent. Skipped (passes with a
//! note) when tmux is not installed.

use crate::common;
use crate::support;

use std::path::Path;
use std::process::Command;
use std::thread::sleep;
use std::time::{Duration, Instant};

use agrivln_core::run::EpisodeRun;

struct Tmux {
    sock: String,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> String {
        let o = Command::new("tmux")
            .arg("-S")
            .arg(&self.sock)
            .args(args)
            .output()
            .expect("run tmux");
        String::from_utf8_lossy(&o.stdout).into_owned()
    }
    fn pane(&self, session: &str) -> String {
        self.run(&["capture-pane", "-p", "-t", session])
    }
    fn wait(&self, session: &str, text: &str) -> String {
        let start = Instant::now();
        loop {
            let pane = self.pane(session);
            if pane.contains(text) {
                return pane;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "no {text:?} on screen: {pane}"
            );
            sleep(Duration::from_millis(50));
        }
    }
}

fn saved(dir: &Path) -> usize {
    EpisodeRun::load(dir).map_or(0, |r| r.predictions().len())
}

fn wait_saved(dir: &Path, n: usize) {
    let start = Instant::now();
    while saved(dir) < n {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "step {n} never saved"
        );
        sleep(Duration::from_millis(20));
    }
}

/// The pid of the agrivln process in the session's pane (the pane runs it through `exec`).
fn pane_pid(t: &Tmux, session: &str) -> u32 {
    let pid: u32 = t
        .run(&["display-message", "-p", "-t", session, "#{pane_pid}"])
        .trim()
        .parse()
        .unwrap();
    let comm = std::fs::read_to_string(format!("/proc/{pid}/comm")).unwrap();
    assert_eq!(comm.trim(), "agrivln", "pane runs {comm}");
    pid
}

#[test]
fn sigkill_mid_session_loses_at_most_the_step_in_flight_and_resumes() {
    if !crate::common::tmux_or_skip("the annotation kill test") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    support::dataset::tiny(&ds);
    let out = dir.path().join("human");
    let farm = out.join("farm_1");
    let t = Tmux {
        sock: dir.path().join("tmux.sock").to_str().unwrap().to_string(),
    };
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let cmd = format!(
        "exec {} '{bin}' annotate '{}' --annotator ana --out '{}' --episodes 'farm_1' --protocol halfblocks",
        common::isolated_env_prefix(),
        ds.display(),
        out.display(),
    );
    let start = |name: &str| {
        let session = format!("v16-annotate-{}-{name}", std::process::id());
        t.run(&[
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
        session
    };

    let first = start("a");
    t.wait(&first, "farm_1");
    for n in 1..=5 {
        t.run(&["send-keys", "-t", &first, "w"]);
        wait_saved(&farm, n);
    }
    // A sixth step, and SIGKILL in the middle of saving it. A save writes STL.json, log.json,
    // token.json and then predict.json (crates/agent/src/annotate/session.rs, `save`): the
    // process is stopped (SIGSTOP) as soon as log.json holds the sixth step, so the key has
    // been read and the save has begun, and predict.json may or may not be written yet; it
    // is killed while stopped. Killing right after the key press instead usually landed
    // before the key was read, which tests nothing.
    let pid = pane_pid(&t, &first);
    let signal = |sig: &str| {
        let ok = Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap();
        assert!(ok.success(), "kill {sig} {pid}");
    };
    let log_entries = || {
        std::fs::read(farm.join("log.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .and_then(|v| v.as_array().map(Vec::len))
            .unwrap_or(0)
    };
    assert_eq!(log_entries(), 6, "five steps and the log one ahead");
    t.run(&["send-keys", "-t", &first, "a"]);
    let pressed = Instant::now();
    while log_entries() < 7 {
        assert!(
            pressed.elapsed() < Duration::from_secs(20),
            "the sixth step's save never began"
        );
        std::hint::spin_loop();
    }
    signal("-STOP");
    let saved_when_stopped = saved(&farm);
    assert!(
        saved_when_stopped == 5 || saved_when_stopped == 6,
        "{saved_when_stopped} steps in predict.json mid-save"
    );
    signal("-KILL");
    let gone = Instant::now();
    while std::path::Path::new(&format!("/proc/{pid}")).exists()
        && gone.elapsed() < Duration::from_secs(10)
    {
        sleep(Duration::from_millis(20));
    }
    t.run(&["kill-session", "-t", &first]);

    // Whatever was saved reads back as one consistent episode: what predict.json held when
    // the process was stopped, five or six steps.
    let run = EpisodeRun::load(&farm).unwrap();
    let kept = run.predictions().len();
    assert_eq!(kept, saved_when_stopped, "steps after the kill");
    let actions: Vec<&str> = run
        .predictions()
        .iter()
        .map(|p| p.action.as_deref().unwrap_or(""))
        .collect();
    assert_eq!(actions[..5], ["[FORWARD]"; 5]);

    // The same command resumes after the last saved step.
    let second = start("b");
    let resume_at = agrivln_core::episode::TimeKey::from_step(kept).to_string();
    // Waited for on the step list, the last thing drawn: the header alone can be caught
    // while the rest of the screen is still being painted.
    let pane = t.wait(&second, &format!("entered {kept} steps"));
    // The header shows the time, never a count of the episode's frames (that would hint at
    // the label stop); the step list says how many steps are entered.
    assert!(pane.contains(&format!("farm_1 {resume_at}")), "{pane}");
    assert!(!pane.contains("step 1/"), "{pane}");
    t.run(&["send-keys", "-t", &second, "d"]);
    wait_saved(&farm, kept + 1);
    t.run(&["send-keys", "-t", &second, "w"]);
    wait_saved(&farm, kept + 2);
    t.run(&["send-keys", "-t", &second, "q"]);
    let quit = Instant::now();
    while t.run(&["list-sessions"]).contains(&second) && quit.elapsed() < Duration::from_secs(10) {
        sleep(Duration::from_millis(50));
    }
    t.run(&["kill-server"]);

    let run = EpisodeRun::load(&farm).unwrap();
    let preds = run.predictions();
    assert_eq!(preds.len(), kept + 2);
    for (i, p) in preds.iter().enumerate() {
        assert_eq!(
            p.time,
            agrivln_core::episode::TimeKey::from_step(i).to_string()
        );
    }
    assert_eq!(preds[kept].action.as_deref(), Some("[RIGHT ROTATE]"));
    assert_eq!(preds[kept + 1].action.as_deref(), Some("[FORWARD]"));
    // The other files keep pace: one token entry per step, the log one ahead.
    assert_eq!(run.tokens.as_ref().map(Vec::len), Some(kept + 2));
    let log: serde_json::Value =
        serde_json::from_slice(&std::fs::read(farm.join("log.json")).unwrap()).unwrap();
    assert_eq!(log.as_array().unwrap().len(), kept + 3, "{log}");
    // And eval reads it as a run.
    let o = common::agrivln(&[
        "eval",
        "-d",
        ds.to_str().unwrap(),
        "-r",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
}
