//! `agrivln run` end to end: offline baselines, a VLM run against the test server (both
//! protocols), resume after a failure and after a kill, Ctrl-C, secrets, bad input.

use crate::common;
use crate::support;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use support::vlm_server::{Answer, FORWARD, Fault, Server};

fn agrivln(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.args(args)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY");
    for (k, v) in envs {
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

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// Every file under a folder, concatenated.
fn all_text(dir: &Path) -> String {
    let mut out = String::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.push_str(&all_text(&p));
        } else {
            out.push_str(&String::from_utf8_lossy(&std::fs::read(&p).unwrap()));
        }
    }
    out
}

#[test]
fn random_and_fixed_run_offline_and_evaluate() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let run = d.path().join("random");
    let o = agrivln(
        &[
            "run",
            s(&ds),
            "--method",
            "random",
            "--seed",
            "1",
            "--out",
            s(&run),
            "--headless",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stdout).contains("All"),
        "the eval table: {}",
        text(&o.stdout)
    );
    let preds = read(&run.join("farm_1/predict.json"));
    assert!(!preds.as_array().unwrap().is_empty());
    assert_eq!(
        read(&run.join("farm_1/run_status.json"))["status"],
        "finished"
    );
    assert_eq!(read(&run.join("farm_1/log.json"))[0]["time"], "0'0");
    assert!(
        !run.join("farm_1/token.json").exists(),
        "no token counts without a model"
    );
    // Seeded: a second run gives the same predictions.
    let again = d.path().join("random2");
    assert!(
        agrivln(
            &[
                "run",
                s(&ds),
                "--method",
                "random",
                "--seed",
                "1",
                "--out",
                s(&again),
                "--headless",
                "-q"
            ],
            &[]
        )
        .status
        .success()
    );
    assert_eq!(
        std::fs::read(run.join("farm_2/predict.json")).unwrap(),
        std::fs::read(again.join("farm_2/predict.json")).unwrap()
    );
    // Running again skips finished episodes.
    let o = agrivln(
        &[
            "run",
            s(&ds),
            "--method",
            "random",
            "--seed",
            "1",
            "--out",
            s(&run),
            "--headless",
        ],
        &[],
    );
    assert!(text(&o.stderr).contains("3 skipped"), "{}", text(&o.stderr));
    // eval reads the folder.
    let e = agrivln(&["eval", "--dataset", s(&ds), "--run", s(&run)], &[]);
    assert!(e.status.success(), "{}", text(&e.stderr));
    // Fixed: always forward, never stops → every step of every episode.
    let fixed = d.path().join("fixed");
    assert!(
        agrivln(
            &[
                "run",
                s(&ds),
                "--method",
                "fixed",
                "--out",
                s(&fixed),
                "--headless",
                "-q"
            ],
            &[]
        )
        .status
        .success()
    );
    let p = read(&fixed.join("farm_1/predict.json"));
    assert_eq!(p.as_array().unwrap().len(), 17); // 0'0 … 3'2: t < T_stop + 0.4
}

#[test]
fn a_vlm_run_against_the_test_server_writes_every_file() {
    for proto in ["ollama", "openai"] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        support::dataset::tiny(&ds);
        let srv = Server::start();
        let url = if proto == "ollama" {
            srv.ollama("qwen2.5vl:7b")
        } else {
            srv.openai("qwen")
        };
        let run = d.path().join("agrivln");
        let o = agrivln(
            &[
                "run",
                s(&ds),
                "--method",
                "agrivln",
                "--vlm",
                &url,
                "--out",
                s(&run),
                "--headless",
                "--concurrency",
                "2",
                "--episodes",
                "farm_*",
            ],
            &[("AGRIVLN_API_KEY", "sk-live-TOPSECRET")],
        );
        assert!(o.status.success(), "{proto}: {}", text(&o.stderr));
        assert!(!run.join("garden_1").exists(), "--episodes filters");
        let stl = read(&run.join("farm_1/STL.json"));
        assert_eq!(stl[1]["subtask"], "Stop when at the gate");
        let preds = read(&run.join("farm_1/predict.json"));
        assert_eq!(preds[0]["action"], "[FORWARD]");
        assert_eq!(preds[0]["raw_reply"], FORWARD);
        assert_eq!(preds[0]["judge"], "null");
        let log = read(&run.join("farm_1/log.json"));
        assert_eq!(log[1]["subtask_list"][0]["state"], "doing");
        assert_eq!(log[1]["time"], "0'2");
        let tok = read(&run.join("farm_1/token.json"));
        assert_eq!(tok[0]["token_prompt"], 1234);
        assert_eq!(tok[0]["place"], "farm");
        // The key went in the header and nowhere else.
        assert!(
            srv.requests
                .lock()
                .unwrap()
                .iter()
                .all(|r| r.header("authorization") == Some("Bearer sk-live-TOPSECRET"))
        );
        assert!(!all_text(&run).contains("TOPSECRET"));
        assert!(!text(&o.stderr).contains("TOPSECRET") && !text(&o.stdout).contains("TOPSECRET"));
        let e = agrivln(
            &[
                "eval",
                "--dataset",
                s(&ds),
                "--run",
                s(&run),
                "--format",
                "json",
            ],
            &[],
        );
        assert!(e.status.success());
        // --stl-from reuses the lists without asking the LLM.
        let before = srv.count();
        let run2 = d.path().join("again");
        let o = agrivln(
            &[
                "run",
                s(&ds),
                "--method",
                "agrivln",
                "--vlm",
                &url,
                "--out",
                s(&run2),
                "--headless",
                "-q",
                "--episodes",
                "farm_1",
                "--stl-from",
                s(&run),
            ],
            &[],
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let steps = read(&run2.join("farm_1/predict.json"))
            .as_array()
            .unwrap()
            .len();
        assert_eq!(srv.count() - before, steps, "no subtask-list request");
    }
}

#[test]
fn a_failed_step_is_marked_and_resume_continues_from_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    // STL, 4 good steps, then a cut stream.
    srv.script([
        Answer::ok(support::vlm_server::STL_REPLY),
        Answer::ok(FORWARD),
        Answer::ok(FORWARD),
        Answer::ok(FORWARD),
        Answer::ok(FORWARD),
        Answer::fault(Fault::Cut),
    ]);
    let run = d.path().join("r");
    let args = [
        "run",
        s(&ds),
        "--method",
        "agrivln",
        "--vlm",
        &srv.ollama("m"),
        "--out",
        s(&run),
        "--headless",
        "-q",
        "--episodes",
        "farm_1",
    ];
    let o = agrivln(&args, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("broke off"), "{}", text(&o.stderr));
    let st = read(&run.join("farm_1/run_status.json"));
    assert_eq!(st["status"], "failed");
    let p = read(&run.join("farm_1/predict.json"));
    assert_eq!(p.as_array().unwrap().len(), 5);
    assert!(p[4]["action"].is_null() && p[4]["error"].as_str().unwrap().contains("broke off"));
    // Without --resume the partial folder is refused.
    let o = agrivln(&args, &[]);
    assert!(text(&o.stderr).contains("--resume"), "{}", text(&o.stderr));
    let mut resume = args.to_vec();
    resume.push("--resume");
    let o = agrivln(&resume, &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let p = read(&run.join("farm_1/predict.json"));
    let keys: Vec<&str> = p
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["time"].as_str().unwrap())
        .collect();
    assert_eq!(keys.len(), 17, "{keys:?}");
    assert!(
        p.as_array()
            .unwrap()
            .iter()
            .all(|e| e.get("error").is_none() && e["action"] == "[FORWARD]")
    );
    assert_eq!(
        read(&run.join("farm_1/log.json")).as_array().unwrap().len(),
        18
    );
    assert_eq!(
        read(&run.join("farm_1/token.json"))
            .as_array()
            .unwrap()
            .len(),
        17
    );
    assert_eq!(
        read(&run.join("farm_1/run_status.json"))["status"],
        "finished"
    );
}

fn slow_server(ms: u64) -> Server {
    let srv = Server::start();
    srv.set_default(move |r| {
        let mut a = support::vlm_server::default_answer(r);
        a.delay = Duration::from_millis(ms);
        a
    });
    srv
}

fn wait_for_steps(file: &Path, n: usize, limit: Duration) {
    let t = Instant::now();
    while t.elapsed() < limit {
        if let Ok(b) = std::fs::read(file)
            && let Ok(v) = serde_json::from_slice::<serde_json::Value>(&b)
            && v.as_array().is_some_and(|a| a.len() >= n)
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("{} never reached {n} steps", file.display());
}

#[test]
fn resume_after_a_kill_and_after_ctrl_c() {
    for signal in ["-KILL", "-INT"] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        support::dataset::tiny(&ds);
        let srv = slow_server(60);
        let run = d.path().join("r");
        let args = [
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &srv.openai("m"),
            "--out",
            s(&run),
            "--headless",
            "-q",
            "--episodes",
            "farm_2",
        ];
        let child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for_steps(&run.join("farm_2/predict.json"), 4, Duration::from_secs(20));
        Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        let out = child.wait_with_output().unwrap();
        if signal == "-INT" {
            assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
            assert!(
                text(&out.stderr).contains("--resume"),
                "{}",
                text(&out.stderr)
            );
            // Stopped by Ctrl-C, and saying so (a killed process leaves "running").
            assert_eq!(
                read(&run.join("farm_2/run_status.json"))["status"],
                "stopped"
            );
        }
        // Whatever is on disk parses, and the files agree.
        let n = read(&run.join("farm_2/predict.json"))
            .as_array()
            .unwrap()
            .len();
        assert!((4..27).contains(&n), "{n}");
        let mut resume = args.to_vec();
        resume.push("--resume");
        let o = agrivln(&resume, &[]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let p = read(&run.join("farm_2/predict.json"));
        let keys: Vec<String> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["time"].as_str().unwrap().to_string())
            .collect();
        let want: Vec<String> = agrivln_core::episode::episode::step_keys(4.0)
            .iter()
            .map(|k| k.to_string())
            .collect();
        assert_eq!(keys, want, "{signal}: every step exactly once");
        assert_eq!(
            read(&run.join("farm_2/log.json")).as_array().unwrap().len(),
            want.len() + 1
        );
    }
}

#[test]
fn bad_input_is_one_clear_sentence() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let out = d.path().join("r");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--method", "agrivln", "--vlm", "localhost:11434/qwen"],
            "not a model address",
        ),
        (vec!["--method", "agrivln"], "needs a model server"),
        (vec![], "pass --method random"),
        (vec!["--method", "mde-matrix"], "needs depth"),
        (vec!["--method", "replay"], "--replay RUN"),
        (vec!["--method", "random", "--shard", "3/2"], "K/N"),
        (
            vec!["--method", "random", "--episodes", "nothing_*"],
            "no episode",
        ),
    ];
    for (extra, want) in cases {
        let mut args = vec!["run", s(&ds), "--out", s(&out), "--headless"];
        args.extend(extra.iter().copied());
        let o = agrivln(&args, &[]);
        let err = text(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(if want == "K/N" { 2 } else { 1 }),
            "{args:?}: {err}"
        );
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn an_unreachable_server_or_unknown_model_stops_the_batch() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("ollama://127.0.0.1:{port}/qwen");
    let o = agrivln(
        &[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--out",
            s(&d.path().join("a")),
            "--headless",
            "-q",
            "--retries",
            "1",
        ],
        &[],
    );
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("cannot reach")
            && err.contains(&format!("127.0.0.1:{port}"))
            && err.contains("after 2 tries"),
        "{err}"
    );
    let srv = Server::start();
    srv.set_default(|_| Answer::fault(Fault::UnknownModel));
    let o = agrivln(
        &[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &srv.ollama("nosuch:1b"),
            "--out",
            s(&d.path().join("b")),
            "--headless",
            "-q",
        ],
        &[],
    );
    let err = text(&o.stderr);
    assert!(
        err.contains("model \"nosuch:1b\" not found") && err.contains("stopped"),
        "{err}"
    );
    assert!(
        srv.count() <= 3,
        "the batch stops instead of failing every episode: {}",
        srv.count()
    );
}

#[test]
fn the_offline_default_runs_depth_rule_on_the_shipped_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("depth-rule");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .env("AGRIVLN_CACHE", dir.path().join("cache"))
        .arg("run")
        .arg(root.join("episodes"))
        .args(["--headless", "--episodes", "garden_*", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let preds = agrivln_core::run::EpisodeRun::load(&out.join("garden_1")).unwrap();
    let (ds, _) =
        agrivln_core::episode::Dataset::discover(&root.join("episodes/garden_1")).unwrap();
    let ep = ds.load_all().remove(0).unwrap().0;
    // depth-rule (the default with exact depth) acted at every step of the episode or stopped.
    let n = preds.predictions().len();
    assert!(n > 0 && n <= ep.step_keys().len());
    assert!(
        preds
            .predictions()
            .iter()
            .all(|p| p.parsed_action().is_some())
    );
    // It walks up to the target and stops in front of it: a success by the A2A protocol.
    let last = preds.predictions().last().unwrap();
    assert_eq!(last.action.as_deref(), Some("[STOP]"));
    let ev = agrivln_eval::evaluate_run(
        &[ep],
        &agrivln_core::run::RunDir::new(&out),
        &agrivln_eval::EvalOptions::default(),
    );
    assert_eq!(ev.scores[0].sr, 1, "{:?}", ev.scores[0]);
}
