//! Live runs through the binary in a real terminal (a detached tmux session on a private
//! socket; docs/commands.md, "Live runs"): `x` stops part-way and leaves predict.json, log.json and
//! token.json agreeing with each other, with nothing half-written, and `R` continues from
//! there; a depth method (mde-matrix) runs live and sends each frame's matrix. Against the
//! scripted chat server of tests/support. Skipped (passes with a note) without tmux.

use crate::common;
use crate::support;

use std::path::Path;
use std::process::Command;
use std::thread::sleep;
use std::time::{Duration, Instant};

use agrivln_core::run::EpisodeRun;
use support::vlm_server::{Answer, FORWARD, STL_REPLY, Server};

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
    fn wait(&self, session: &str, what: &str, done: impl Fn(&str) -> bool) -> String {
        let start = Instant::now();
        loop {
            let pane = self.run(&["capture-pane", "-p", "-t", session]);
            if done(&pane) {
                return pane;
            }
            assert!(start.elapsed() < Duration::from_secs(30), "{what}: {pane}");
            sleep(Duration::from_millis(50));
        }
    }
    fn keys(&self, session: &str, k: &str) {
        self.run(&["send-keys", "-t", session, k]);
    }
    /// Starts `agrivln ARGS` (live: no --headless) in a new session.
    fn start(&self, name: &str, args: &[&str]) -> String {
        let session = format!("v16-live-{}-{name}", std::process::id());
        let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
        let cmd = format!(
            "{} '{}' {} --protocol halfblocks; echo EXITED-$?; sleep 30",
            common::isolated_env_prefix(),
            env!("CARGO_BIN_EXE_agrivln"),
            quoted.join(" ")
        );
        self.run(&[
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
    }
}

fn tmux_here() -> bool {
    crate::common::tmux_or_skip("the live-run terminal tests")
}

fn saved(dir: &Path) -> usize {
    EpisodeRun::load(dir).map_or(0, |r| r.predictions().len())
}

fn wait_saved(dir: &Path, n: usize) {
    let start = Instant::now();
    while saved(dir) < n {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "step {n} never saved"
        );
        sleep(Duration::from_millis(20));
    }
}

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// predict.json, log.json and token.json of an episode agree: one prediction and one token
/// entry per step, in time order, and the log one entry ahead (the state before each step
/// and after the last). Returns the step count.
fn consistent(ep: &Path) -> usize {
    let preds = read(&ep.join("predict.json"));
    let preds = preds.as_array().unwrap();
    for (i, p) in preds.iter().enumerate() {
        assert_eq!(
            p["time"],
            agrivln_core::episode::TimeKey::from_step(i).to_string(),
            "predict.json step {i}"
        );
    }
    let tokens = read(&ep.join("token.json"));
    let tokens = tokens.as_array().unwrap();
    assert_eq!(tokens.len(), preds.len(), "token.json");
    for (p, t) in preds.iter().zip(tokens) {
        assert_eq!(p["time"], t["time"], "token.json");
    }
    let log = read(&ep.join("log.json"));
    let log = log.as_array().unwrap();
    assert_eq!(log.len(), preds.len() + 1, "log.json");
    for (i, l) in log.iter().enumerate() {
        assert_eq!(
            l["time"],
            agrivln_core::episode::TimeKey::from_step(i).to_string(),
            "log.json {i}"
        );
    }
    // Nothing half-written left beside them, and no lock: each caller looks once the run
    // has said it stopped or finished, when the lock must already be gone.
    let names: Vec<String> = std::fs::read_dir(ep)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| n.ends_with(".json") && !n.starts_with('.')),
        "{names:?}"
    );
    preds.len()
}

fn slow_server() -> Server {
    let srv = Server::start();
    // 150 ms of "model time" per step, so a stop lands mid-episode.
    srv.set_default(|r| {
        if r.text().contains("<instruction>") {
            Answer::ok(STL_REPLY)
        } else {
            Answer {
                delay: Duration::from_millis(150),
                ..Answer::ok(FORWARD)
            }
        }
    });
    srv
}

/// farm_1 of the tiny dataset run live in a tmux session (`R` pressed) against a slow
/// server, returned once three steps are saved: the terminal, the server, the session and
/// the episode's run folder.
fn farm_1_live(dir: &Path, name: &str) -> (Tmux, Server, String, std::path::PathBuf) {
    let ds = dir.join("ds");
    support::dataset::tiny(&ds);
    let out = dir.join("live");
    let farm = out.join("farm_1");
    let srv = slow_server();
    let t = Tmux {
        sock: dir.join("tmux.sock").to_str().unwrap().to_string(),
    };
    let url = srv.ollama("m");
    let session = t.start(
        name,
        &[
            "run",
            ds.to_str().unwrap(),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--out",
            out.to_str().unwrap(),
            "--episodes",
            "farm_1",
        ],
    );
    t.wait(&session, "the browser", |p| p.contains("farm_1"));
    t.keys(&session, "R");
    wait_saved(&farm, 3);
    (t, srv, session, farm)
}

#[test]
fn a_live_stop_leaves_the_files_consistent_and_r_continues() {
    if !tmux_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (t, srv, session, farm) = farm_1_live(dir.path(), "stop");
    t.keys(&session, "x");
    // The status line's own word for the end of the stop: the subtask panel says
    // "until stopped" all along, so "stopped" alone would match before `x` did anything.
    t.wait(&session, "the stop on the status line", |p| {
        p.contains("stopped; start again to continue")
    });
    let at_stop = consistent(&farm);
    // Stopped means stopped: no further call, no further step.
    let calls = srv.count();
    sleep(Duration::from_millis(600));
    assert_eq!(srv.count(), calls, "no model call after the stop");
    assert_eq!(consistent(&farm), at_stop);
    assert!((3..17).contains(&at_stop), "{at_stop} of 17 steps");

    // R continues from the last saved step and finishes the episode.
    t.keys(&session, "R");
    t.wait(&session, "the end of the episode", |p| {
        p.contains("finished")
    });
    wait_saved(&farm, 17);
    assert_eq!(consistent(&farm), 17);
    assert_eq!(read(&farm.join("run_status.json"))["status"], "finished");
    t.keys(&session, "q");
    let pane = t.wait(&session, "the exit", |p| p.contains("EXITED-"));
    assert!(pane.contains("EXITED-0"), "{pane}");
    t.run(&["kill-server"]);
    assert!(
        !farm.join(".agrivln.lock").exists(),
        "the lock outlived the run"
    );
    // One request per step (and one subtask list): the stop dropped nothing it had saved
    // and repeated no step.
    let steps = srv
        .requests
        .lock()
        .unwrap()
        .iter()
        .filter(|r| !r.text().contains("<instruction>"))
        .count();
    assert!(
        (17..=18).contains(&steps),
        "{steps} step requests for 17 steps"
    );
}

#[test]
fn a_depth_method_runs_live_and_sends_each_frames_matrix() {
    if !tmux_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    support::dataset::tiny(&ds);
    // Depth for every frame of garden_1 (12 steps), different per frame.
    let depth = dir.path().join("depth");
    let (set, _) = agrivln_core::episode::Dataset::discover(&ds).unwrap();
    let garden = set
        .load_all()
        .into_iter()
        .map(|r| r.unwrap().0)
        .find(|e| e.id.to_string() == "garden_1")
        .unwrap();
    let keys = garden.step_keys();
    for (i, k) in keys.iter().enumerate() {
        let d = ndarray::Array2::from_shape_fn((360, 640), |(y, x)| {
            0.5 + y as f32 * 0.02 + x as f32 * 0.003 + i as f32 * 0.25
        });
        let p = depth.join("garden_1").join(format!("frame_{k}.npz"));
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        agrivln_depth::npz::write_depth(&p, &d).unwrap();
    }
    let out = dir.path().join("live-matrix");
    let srv = Server::start();
    let t = Tmux {
        sock: dir.path().join("tmux.sock").to_str().unwrap().to_string(),
    };
    let url = srv.ollama("m");
    let session = t.start(
        "depth",
        &[
            "run",
            ds.to_str().unwrap(),
            "--method",
            "mde-matrix",
            "--estimator",
            "cache",
            "--depth-dir",
            depth.to_str().unwrap(),
            "--units",
            "metres",
            "--vlm",
            &url,
            "--out",
            out.to_str().unwrap(),
            "--episodes",
            "garden_1",
        ],
    );
    t.wait(&session, "the browser", |p| p.contains("garden_1"));
    t.keys(&session, "R");
    t.wait(&session, "the end of the episode", |p| {
        p.contains("finished")
    });
    let ep = out.join("garden_1");
    wait_saved(&ep, keys.len());
    assert_eq!(consistent(&ep), keys.len());
    t.keys(&session, "q");
    let pane = t.wait(&session, "the exit", |p| p.contains("EXITED-"));
    assert!(pane.contains("EXITED-0"), "{pane}");
    t.run(&["kill-server"]);
    // Every step's request carries that frame's matrix, as `agrivln depth matrix` prints it.
    let steps: Vec<String> = srv
        .requests
        .lock()
        .unwrap()
        .iter()
        .map(|r| r.text())
        .filter(|t| !t.contains("<instruction>"))
        .collect();
    assert_eq!(steps.len(), keys.len());
    for (i, k) in keys.iter().enumerate() {
        let npz = depth.join("garden_1").join(format!("frame_{k}.npz"));
        let o = common::agrivln(&["depth", "matrix", npz.to_str().unwrap()]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        // The request is JSON: the matrix's line breaks are escaped there.
        let want = serde_json::to_string(common::stdout(&o).trim_end()).unwrap();
        let want = want.trim_matches('"');
        assert!(steps[i].contains(want), "step {i} ({k}) lacks its matrix");
    }
}

/// The pid of the agrivln process running in a session's pane (a child of its shell).
fn agrivln_in(t: &Tmux, session: &str) -> u32 {
    let shell: u32 = t
        .run(&["list-panes", "-t", session, "-F", "#{pane_pid}"])
        .trim()
        .parse()
        .unwrap();
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .find(|pid| {
            std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|st| {
                st.rsplit(')')
                    .next()
                    .and_then(|r| r.split_whitespace().nth(1))
                    == Some(&shell.to_string())
            })
        })
        .expect("agrivln under the pane's shell")
}

#[test]
fn sigterm_closes_the_live_viewer_and_stops_the_run_as_x_does() {
    if !tmux_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (t, _srv, session, farm) = farm_1_live(dir.path(), "term");
    let pid = agrivln_in(&t, &session);
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let pane = t.wait(&session, "the exit", |p| p.contains("EXITED-"));
    t.run(&["kill-server"]);
    assert!(pane.contains("EXITED-143"), "{pane}");
    // The terminal was given back before the closing lines were written.
    assert!(
        pane.contains("SIGTERM (scancel, a time limit or preemption): closing agrivln run")
            && pane.contains("run again with --resume to continue"),
        "{pane}"
    );
    let at_stop = consistent(&farm);
    assert!((3..17).contains(&at_stop), "{at_stop} of 17 steps");
    assert_eq!(read(&farm.join("run_status.json"))["status"], "stopped");
    assert!(
        !farm.join(".agrivln.lock").exists(),
        "the lock outlived the run"
    );
}
