//! Who wrote each episode (docs/a2a-format.md, run_status.json's `written_by`): `agrivln
//! run` records the host, the Slurm job and the endpoint of the lane that ran it, through
//! the binary against two scripted servers (real HTTP on 127.0.0.1); a resumed episode names
//! both jobs; `agrivln eval` sums them up in one line under the manifest line; the viewer
//! shows them with the episode's metrics.

use crate::common;
use crate::support;
use crate::tui_support;

use std::path::Path;
use std::process::Output;

use ratatui::crossterm::event::KeyCode;
use serde_json::Value;
use support::vlm_server::{Answer, FORWARD, Fault, STL_REPLY, Server};

fn agrivln(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.args(args)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .env_remove("SLURM_JOB_ID")
        .env_remove("SLURM_ARRAY_JOB_ID")
        .env_remove("SLURM_ARRAY_TASK_ID");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run agrivln")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// A server whose step replies say which one it is.
fn server(tag: &'static str) -> Server {
    let srv = Server::start();
    srv.set_default(move |r| {
        if r.text().contains("<instruction>") {
            Answer::ok(STL_REPLY)
        } else {
            Answer::ok(&FORWARD.replace("The path ahead is clear.", &format!("Served by {tag}.")))
        }
    });
    srv
}

#[test]
fn each_episode_names_the_host_job_and_endpoint_that_wrote_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let (a, b) = (server("A"), server("B"));
    let out = d.path().join("run");
    let slurm = [
        ("SLURM_JOB_ID", "79"),
        ("SLURM_ARRAY_JOB_ID", "77"),
        ("SLURM_ARRAY_TASK_ID", "2"),
    ];
    let o = agrivln(
        &[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &a.ollama("m"),
            "--vlm",
            &b.ollama("m"),
            "--out",
            s(&out),
            "--headless",
            "-q",
        ],
        &slurm,
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    // The endpoints in run.json's form, in --vlm order.
    let manifest = read(&out.join("run.json"));
    let endpoints: Vec<String> = manifest["models"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["endpoint"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(endpoints.len(), 2);
    let host = agrivln_core::process::host_name();
    let mut used = Vec::new();
    for e in ["farm_1", "farm_2", "garden_1"] {
        let preds = read(&out.join(e).join("predict.json"));
        let thoughts: Vec<&str> = preds
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["thought"].as_str().unwrap_or(""))
            .collect();
        // Every step of an episode goes to its lane's server.
        let lane = if thoughts.iter().all(|t| t.contains("Served by A")) {
            0
        } else {
            assert!(
                thoughts.iter().all(|t| t.contains("Served by B")),
                "{e}: {thoughts:?}"
            );
            1
        };
        let status = read(&out.join(e).join("run_status.json"));
        assert_eq!(
            status["written_by"],
            serde_json::json!([{"host": host, "job": "77_2", "endpoint": endpoints[lane]}]),
            "{e}"
        );
        used.push(endpoints[lane].clone());
    }
    let o = agrivln(&["eval", "-d", s(&ds), "-r", s(&out), "--ci", "none"], &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = text(&o.stdout);
    let line = table
        .lines()
        .find(|l| l.starts_with("run: written on"))
        .unwrap_or_else(|| panic!("no written-on line:\n{table}"));
    assert!(
        line.starts_with(&format!(
            "run: written on {host} (3 episodes); job 77_2; endpoint"
        )),
        "{line}"
    );
    for e in &used {
        assert!(line.contains(e.as_str()), "{e} in {line}");
    }
}

#[test]
fn a_resumed_episode_names_both_jobs_in_order() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    // The subtask list, one step, then a server error on the second step.
    srv.script([
        Answer::ok(STL_REPLY),
        Answer::ok(FORWARD),
        Answer::fault(Fault::Status500),
    ]);
    let out = d.path().join("run");
    let url = srv.ollama("m");
    let run = |job: &str, resume: bool| {
        let mut args = vec![
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--episodes",
            "farm_1",
            "--retries",
            "0",
            "--out",
            s(&out),
            "--headless",
            "-q",
        ];
        if resume {
            args.push("--resume");
        }
        agrivln(&args, &[("SLURM_JOB_ID", job)])
    };
    let o = run("100", false);
    let status = read(&out.join("farm_1/run_status.json"));
    assert_eq!(status["status"], "failed", "{}", text(&o.stderr));
    assert_eq!(status["written_by"].as_array().unwrap().len(), 1);
    let o = run("101", true);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let status = read(&out.join("farm_1/run_status.json"));
    assert_eq!(status["status"], "finished");
    let jobs: Vec<&str> = status["written_by"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["job"].as_str().unwrap())
        .collect();
    assert_eq!(jobs, ["100", "101"]);
    let o = agrivln(
        &[
            "eval",
            "-d",
            s(&ds),
            "-r",
            s(&out),
            "--ci",
            "none",
            "-f",
            "markdown",
        ],
        &[],
    );
    let table = text(&o.stdout);
    assert!(
        table.contains("; jobs 100, 101; endpoint http://"),
        "{table}"
    );
}

#[test]
fn the_viewer_shows_who_wrote_the_episode() {
    let d = tempfile::tempdir().unwrap();
    tui_support::write_fixture(d.path());
    let run = d.path().join("runs/good-run");
    let status = serde_json::json!({
        "status": "finished", "method": "agrivln", "steps": 26, "steps_total": 26,
        "calls": 26, "calls_saved": 0, "retries": 0,
        "written_by": [
            {"host": "node1", "job": "77_1", "endpoint": "http://gpu1:11434"},
            {"host": "node2", "job": "78_3", "endpoint": "http://gpu2:11434"},
        ],
    });
    std::fs::write(
        run.join("farm_1/run_status.json"),
        serde_json::to_vec(&status).unwrap(),
    )
    .unwrap();
    let mut h = tui_support::Harness::new(
        &tui_support::args(&d.path().join("dataset"), &[run], None),
        200,
        48,
    );
    h.key(KeyCode::Enter);
    // The metrics panel zoomed (the last of the `z` cycle), so the line is not wrapped.
    h.keys("zzzzzzz");
    let screen = h.screen();
    assert!(screen.contains("metrics"), "{screen}");
    assert!(
        screen.contains(
            "written on node1 · job 77_1 · http://gpu1:11434, then node2 · job 78_3 · http://gpu2:11434"
        ),
        "{screen}"
    );
}
