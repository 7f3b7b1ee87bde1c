//! Run folders that lie, clash or are shared: `agrivln run` decides from the files what is
//! finished, refuses to mix methods in one folder, never runs an episode twice when two
//! processes share a folder, refuses template sets a method cannot use, and never writes a
//! run inside the dataset. Every refusal is one sentence naming the file, with a non-zero
//! exit and no panic.

use crate::support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use support::vlm_server::Server;

struct Env {
    dir: tempfile::TempDir,
}

impl Env {
    fn new() -> Env {
        let dir = tempfile::tempdir().unwrap();
        support::dataset::tiny(&dir.path().join("ds"));
        Env { dir }
    }
    fn ds(&self) -> PathBuf {
        self.dir.path().join("ds")
    }
    fn path(&self, p: &str) -> PathBuf {
        self.dir.path().join(p)
    }
    fn cmd(&self) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
        c.env("AGRIVLN_CACHE", self.path("cache"))
            .env("HOME", self.path("home"))
            .env("XDG_CONFIG_HOME", self.path("home/.config"))
            .env_remove("AGRIVLN_API_KEY")
            .env_remove("OPENAI_API_KEY")
            .env_remove("RUST_BACKTRACE");
        c
    }
    fn run(&self, args: &[&str]) -> Output {
        self.cmd()
            .arg("run")
            .arg(self.ds())
            .args(["--headless", "-q"])
            .args(args)
            .output()
            .unwrap()
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn len(p: &Path) -> usize {
    json(p).as_array().map_or(0, Vec::len)
}

/// A clean refusal: a non-zero exit that is not a panic (101) or a signal, no panic text,
/// and one line of error naming `names`.
fn refused(o: &Output, names: &[&str]) -> String {
    let e = err(o);
    assert!(
        matches!(o.status.code(), Some(c) if c != 0 && c != 101),
        "exit {:?}: {e}",
        o.status
    );
    assert!(
        !e.contains("panicked") && !e.contains("RUST_BACKTRACE"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "one sentence: {e}");
    for n in names {
        assert!(e.contains(n), "{n:?} not in: {e}");
    }
    e
}

fn succeeded(o: &Output) -> String {
    let e = err(o);
    assert!(o.status.success(), "exit {:?}: {e}", o.status);
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// Exit status 3: nothing failed, but episodes were left to other processes.
fn left_to_others(o: &Output) -> String {
    let e = err(o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

// ---- item: resume decides from the files ----

#[test]
fn a_finished_episode_whose_predictions_are_gone_is_run_again() {
    let env = Env::new();
    let run = env.path("r");
    let args = [
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ];
    succeeded(&env.run(&args));
    let predict = run.join("farm_1/predict.json");
    let steps = len(&predict);
    assert!(steps > 5);
    assert_eq!(
        json(&run.join("farm_1/run_status.json"))["status"],
        "finished"
    );
    for damage in ["delete", "empty"] {
        match damage {
            "delete" => std::fs::remove_file(&predict).unwrap(),
            _ => std::fs::write(&predict, "[]").unwrap(),
        }
        // Without --resume: refused, naming the file and the fix.
        let o = env.run(&args);
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(e.contains("predict.json") && e.contains("--resume"), "{e}");
        assert!(!e.contains("panicked"), "{e}");
        // With it: run again, and the summary says so.
        let mut resume = args.to_vec();
        resume.push("--resume");
        let e = succeeded(&env.run(&resume));
        assert!(
            e.contains("predict.json") && e.contains("run again from 0'0"),
            "{damage}: {e}"
        );
        assert_eq!(len(&predict), steps, "{damage}");
        assert_eq!(len(&run.join("farm_1/log.json")), steps + 1);
    }
}

#[test]
fn a_short_log_makes_resume_go_on_from_the_last_good_step() {
    let env = Env::new();
    let run = env.path("r");
    let args = [
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ];
    succeeded(&env.run(&args));
    let dir = run.join("farm_1");
    let before = json(&dir.join("predict.json"));
    let steps = before.as_array().unwrap().len();
    // Keep the first 4 log entries: steps 0..3 are vouched for, the rest is redone.
    let mut log = json(&dir.join("log.json"));
    log.as_array_mut().unwrap().truncate(4);
    std::fs::write(dir.join("log.json"), log.to_string()).unwrap();
    let mut resume = args.to_vec();
    resume.push("--resume");
    let e = succeeded(&env.run(&resume));
    assert!(
        e.contains("log.json")
            && e.contains("run again from 0'6")
            && e.contains("1 from their last good step"),
        "{e}"
    );
    let after = json(&dir.join("predict.json"));
    assert_eq!(after.as_array().unwrap().len(), steps);
    assert_eq!(
        after.as_array().unwrap()[..3],
        before.as_array().unwrap()[..3]
    );
    assert_eq!(len(&dir.join("log.json")), steps + 1);
    // An intact run is just skipped.
    let e = succeeded(&env.run(&resume));
    assert!(!e.contains("run again"), "{e}");
}

#[test]
fn an_early_exit_episode_stays_finished() {
    let env = Env::new();
    let run = env.path("r");
    let args = [
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ];
    let mut early = args.to_vec();
    early.push("--early-exit");
    succeeded(&env.run(&early));
    let st = json(&run.join("farm_1/run_status.json"));
    assert_eq!(st["status"], "early_exit");
    let before = std::fs::read(run.join("farm_1/predict.json")).unwrap();
    let steps = len(&run.join("farm_1/predict.json"));
    assert!(steps < st["steps_total"].as_u64().unwrap() as usize);
    // Its files are short by design, not broken: skipped, with or without --early-exit.
    let e = succeeded(&env.run(&args));
    assert!(e.contains("1 skipped"), "{e}");
    assert_eq!(
        std::fs::read(run.join("farm_1/predict.json")).unwrap(),
        before
    );
}

#[test]
fn an_unreadable_predict_json_is_named_and_redone() {
    let env = Env::new();
    let run = env.path("r");
    let args = [
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "garden_1",
    ];
    succeeded(&env.run(&args));
    std::fs::write(run.join("garden_1/predict.json"), "[{\"time\": ").unwrap();
    let mut resume = args.to_vec();
    resume.push("--resume");
    let e = succeeded(&env.run(&resume));
    assert!(e.contains("garden_1/predict.json"), "{e}");
    assert!(len(&run.join("garden_1/predict.json")) > 0);
}

// ---- item: one method per folder, run.json ----

#[test]
fn another_method_cannot_continue_a_run() {
    let env = Env::new();
    let run = env.path("r");
    succeeded(&env.run(&[
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ]));
    let m = json(&run.join("run.json"));
    assert_eq!(m["method"], "fixed");
    assert_eq!(m["format"], 1);
    assert!(m["agrivln_version"].is_string() && m["started"].is_string());
    let before = std::fs::read(run.join("farm_1/predict.json")).unwrap();
    let o = env.run(&[
        "--method",
        "random",
        "--out",
        s(&run),
        "--resume",
        "--episodes",
        "farm_*",
    ]);
    refused(&o, &["run.json", "method", "\"fixed\"", "\"random\""]);
    assert_eq!(
        std::fs::read(run.join("farm_1/predict.json")).unwrap(),
        before
    );
    assert!(!run.join("farm_2").exists());
    // A random run with another seed is another run too.
    let r2 = env.path("r2");
    succeeded(&env.run(&[
        "--method",
        "random",
        "--seed",
        "1",
        "--out",
        s(&r2),
        "--episodes",
        "farm_1",
    ]));
    let o = env.run(&[
        "--method",
        "random",
        "--seed",
        "2",
        "--out",
        s(&r2),
        "--resume",
    ]);
    refused(&o, &["run.json", "seed"]);
}

#[test]
fn a_vlm_run_records_models_without_keys_and_prompts() {
    let env = Env::new();
    let srv = Server::start();
    let run = env.path("r");
    let o = env
        .cmd()
        .env("AGRIVLN_API_KEY", "sk-secret-value")
        .arg("run")
        .arg(env.ds())
        .args(["--headless", "-q", "--method", "agrivln", "--vlm"])
        .arg(srv.ollama("m1"))
        .args(["--out", s(&run), "--episodes", "garden_1"])
        .output()
        .unwrap();
    succeeded(&o);
    let text = std::fs::read_to_string(run.join("run.json")).unwrap();
    assert!(!text.contains("sk-secret-value"), "{text}");
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(m["representation"], "none");
    assert_eq!(m["models"][0]["model"], "m1");
    assert_eq!(m["models"][0]["api"], "ollama");
    assert!(
        m["prompts"]["user.txt"]
            .as_str()
            .unwrap()
            .starts_with("fnv1a64:")
    );
    let loaded = agrivln_core::run::RunManifest::load(&run).unwrap().unwrap();
    assert_eq!(loaded.method, "agrivln");
    // Another model, or a changed prompt, is refused.
    let o = env.run(&[
        "--method",
        "agrivln",
        "--vlm",
        &srv.ollama("m2"),
        "--out",
        s(&run),
        "--resume",
    ]);
    refused(&o, &["run.json", "models", "m2"]);
    std::fs::create_dir_all(env.path("p")).unwrap();
    std::fs::write(env.path("p/user.txt"), "List:\n{subtask_list}\n").unwrap();
    let o = env.run(&[
        "--method",
        "agrivln",
        "--vlm",
        &srv.ollama("m1"),
        "--prompts",
        s(&env.path("p")),
        "--out",
        s(&run),
        "--resume",
    ]);
    refused(&o, &["run.json", "prompts.user.txt"]);
}

#[test]
fn a_reference_run_folder_needs_adopt_and_still_checks() {
    let env = Env::new();
    // A folder as the reference tools leave it: episodes, no run.json, no run_status.json.
    let run = env.path("ref");
    succeeded(&env.run(&[
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ]));
    std::fs::remove_file(run.join("run.json")).unwrap();
    std::fs::remove_file(run.join("farm_1/run_status.json")).unwrap();
    let o = env.run(&["--method", "fixed", "--out", s(&run), "--resume"]);
    refused(&o, &["run.json", "--adopt", "farm_1"]);
    assert!(!run.join("run.json").exists());
    // eval and check read it unchanged.
    let o = env
        .cmd()
        .args(["eval", "--dataset", s(&env.ds()), "--run", s(&run)])
        .output()
        .unwrap();
    succeeded(&o);
    let o = env
        .cmd()
        .args(["check", s(&env.ds()), "--run", s(&run)])
        .output()
        .unwrap();
    succeeded(&o);
    // Adopted: run.json records this run, the finished episode is kept, the rest runs.
    let before = std::fs::read(run.join("farm_1/predict.json")).unwrap();
    succeeded(&env.run(&["--method", "fixed", "--out", s(&run), "--resume", "--adopt"]));
    assert_eq!(json(&run.join("run.json"))["adopted"], true);
    assert_eq!(
        std::fs::read(run.join("farm_1/predict.json")).unwrap(),
        before
    );
    assert!(run.join("farm_2/predict.json").is_file());
}

#[test]
fn check_run_reports_mixed_methods_and_broken_steps() {
    let env = Env::new();
    let run = env.path("r");
    succeeded(&env.run(&["--method", "fixed", "--out", s(&run)]));
    let check = || {
        env.cmd()
            .args(["check", s(&env.ds()), "--run", s(&run)])
            .output()
            .unwrap()
    };
    let o = check();
    let clean = String::from_utf8_lossy(&o.stdout).into_owned() + &err(&o);
    assert!(o.status.success(), "{clean}");
    // An episode that says another method ran it.
    let st = run.join("farm_2/run_status.json");
    let mut v = json(&st);
    v["method"] = "random".into();
    std::fs::write(&st, v.to_string()).unwrap();
    // A gap in predict.json and a short log.
    let p = run.join("garden_1/predict.json");
    let mut preds = json(&p);
    preds.as_array_mut().unwrap().drain(2..4);
    std::fs::write(&p, preds.to_string()).unwrap();
    let o = check();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &err(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("farm_2/run_status.json") && out.contains("run.json says \"fixed\""),
        "{out}"
    );
    assert!(
        out.contains("garden_1/predict.json") && out.contains("0'4 was expected"),
        "{out}"
    );
    assert!(
        out.contains("garden_1/log.json") && out.contains("entries for"),
        "{out}"
    );
    assert!(!out.contains("panicked"));
    // An episode an earlier agrivln let two methods write: model steps, then fixed ones.
    let p = run.join("farm_1/predict.json");
    let mut preds = json(&p);
    for e in preds.as_array_mut().unwrap().iter_mut().take(4) {
        e["thought"] = "The path is clear.".into();
    }
    std::fs::write(&p, preds.to_string()).unwrap();
    let o = check();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &err(&o);
    assert!(
        out.contains("farm_1/predict.json: entry 4") && out.contains("two methods"),
        "{out}"
    );
    // A run.json that is not JSON is named.
    std::fs::write(run.join("run.json"), "{").unwrap();
    let o = check();
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &err(&o);
    assert!(out.contains("run.json"), "{out}");
    let o = env.run(&["--method", "fixed", "--out", s(&run), "--resume"]);
    refused(&o, &["run.json"]);
}

// ---- item: episode locks ----

/// A lock of process `pid` on `host`, written as agrivln writes it: on this host with this
/// process's boot and PID namespace, so that the pid can be looked up here.
fn lock(dir: &Path, pid: u32, host: &str) {
    std::fs::create_dir_all(dir).unwrap();
    let me = &agrivln_core::process::me().scope;
    std::fs::write(
        dir.join(".agrivln.lock"),
        serde_json::json!({"pid": pid, "host": host, "since": "2026-01-01T00:00:00Z", "token": "t",
            "boot_id": me.boot_id, "pid_ns": me.pid_ns})
        .to_string(),
    )
    .unwrap();
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string()
}

#[test]
fn a_locked_episode_is_left_to_its_holder_and_dead_locks_are_taken_over() {
    let env = Env::new();
    let run = env.path("r");
    // farm_1 is held by a live process of this host (this test), farm_2 by a dead one.
    lock(&run.join("farm_1"), std::process::id(), &host());
    lock(&run.join("farm_2"), u32::MAX - 7, &host());
    let e = left_to_others(&env.run(&["--method", "fixed", "--out", s(&run)]));
    assert!(
        e.contains("farm_1") && e.contains(&format!("being run by pid {}", std::process::id())),
        "{e}"
    );
    assert!(e.contains("1 left to other processes"), "{e}");
    assert!(
        e.contains("1 episode is not finished by this process"),
        "the unfinished are listed at the end: {e}"
    );
    // The episode still running elsewhere is not scored as if it were whole.
    let o = env
        .cmd()
        .arg("run")
        .arg(env.ds())
        .args(["--headless", "--method", "fixed", "--out", s(&run)])
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        table.contains("farm (1)") && !table.contains("farm (2)"),
        "{table}"
    );
    assert!(!run.join("farm_1/predict.json").exists());
    assert!(run.join("farm_2/predict.json").is_file());
    assert!(
        run.join("farm_1/.agrivln.lock").exists(),
        "another's lock is left alone"
    );
    assert!(
        !run.join("farm_2/.agrivln.lock").exists(),
        "released when done"
    );
    assert!(!run.join("garden_1/.agrivln.lock").exists());
    // Another host's fresh lock: only --steal-locks takes it.
    lock(&run.join("farm_1"), 1, "other-host.example");
    let e = left_to_others(&env.run(&["--method", "fixed", "--out", s(&run)]));
    assert!(e.contains("--steal-locks"), "{e}");
    assert!(!run.join("farm_1/predict.json").exists());
    succeeded(&env.run(&["--method", "fixed", "--out", s(&run), "--steal-locks"]));
    assert!(run.join("farm_1/predict.json").is_file());
    assert!(!run.join("farm_1/.agrivln.lock").exists());
}

#[test]
fn two_processes_on_one_folder_never_run_an_episode_twice() {
    let env = Env::new();
    let srv = Server::start();
    srv.set_default(|r| {
        let mut a = support::vlm_server::default_answer(r);
        a.delay = Duration::from_millis(15);
        a
    });
    let run = env.path("r");
    let spawn = || {
        env.cmd()
            .arg("run")
            .arg(env.ds())
            .args(["--headless", "-q", "--method", "agrivln", "--vlm"])
            .arg(srv.ollama("m"))
            .args(["--out", s(&run)])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    // One may leave episodes to the other (exit status 3, each named), never fail one.
    for o in [&a, &b] {
        if o.status.code() == Some(3) {
            assert!(
                err(o).contains("not finished by this process"),
                "{}",
                err(o)
            );
        } else {
            succeeded(o);
        }
    }
    // Each episode: one subtask-list call and one call per step, made once.
    let mut needed = 0;
    for ep in ["farm_1", "farm_2", "garden_1"] {
        let st = json(&run.join(ep).join("run_status.json"));
        assert_eq!(st["status"], "finished", "{ep}");
        needed += 1 + len(&run.join(ep).join("predict.json"));
        assert!(!run.join(ep).join(".agrivln.lock").exists());
    }
    assert_eq!(srv.count(), needed, "{}\n{}", err(&a), err(&b));
}

// ---- item: prompt templates ----

fn prompts(env: &Env, files: &[(&str, &str)]) -> PathBuf {
    let d = env.path("prompts");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    for (n, t) in files {
        std::fs::write(d.join(n), t).unwrap();
    }
    d
}

#[test]
fn template_sets_a_method_cannot_use_are_refused_at_start() {
    let env = Env::new();
    let srv = Server::start();
    let run = env.path("r");
    let vlm = srv.ollama("m");
    let go = |p: &Path, method: &str, ds: &Path, extra: &[&str]| {
        env.cmd()
            .arg("run")
            .arg(ds)
            .args([
                "--headless",
                "-q",
                "--method",
                method,
                "--vlm",
                &vlm,
                "--prompts",
                s(p),
            ])
            .args(["--out", s(&run)])
            .args(extra)
            .output()
            .unwrap()
    };
    let ds = env.ds();
    let p = prompts(&env, &[("user.txt", "{subtask_list}\n{foo}\n")]);
    refused(
        &go(&p, "agrivln", &ds, &[]),
        &["prompts/user.txt", "unknown placeholder {foo}"],
    );
    let p = prompts(&env, &[("system.txt", "  \n")]);
    refused(
        &go(&p, "agrivln", &ds, &[]),
        &["prompts/system.txt", "empty"],
    );
    let p = prompts(&env, &[("user.txt", "Go on.\n")]);
    refused(
        &go(&p, "agrivln", &ds, &[]),
        &["prompts/user.txt", "{subtask_list}"],
    );
    let p = prompts(&env, &[("stl_user.txt", "Split it.\n")]);
    refused(
        &go(&p, "agrivln", &ds, &[]),
        &["prompts/stl_user.txt", "{instruction}"],
    );
    // mde-matrix needs the matrix in the user prompt (exact depth of the shipped episodes).
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let p = prompts(
        &env,
        &[(
            "user.txt",
            "<subtask_list>\n{subtask_list}\n</subtask_list>\n",
        )],
    );
    refused(
        &go(&p, "mde-matrix", &shipped, &["--estimator", "ground-truth"]),
        &["prompts/user.txt", "{depth_matrix}"],
    );
    assert_eq!(srv.count(), 0, "refused before any call");
    assert!(!run.exists(), "nothing written");
    // The same user.txt is fine for the frame-only method.
    let e = succeeded(&go(&p, "agrivln", &ds, &["--episodes", "garden_1"]));
    assert!(!e.contains("error"), "{e}");
}

// ---- item: --out inside the dataset ----

#[test]
fn a_run_folder_inside_the_dataset_is_refused() {
    let env = Env::new();
    let ds = env.ds();
    for out in [
        ds.clone(),
        ds.join("runs/new"),
        ds.join("farm_1"),
        env.path("ds/./x/../y"),
    ] {
        let o = env.run(&["--method", "fixed", "--out", s(&out)]);
        refused(&o, &["--out", "inside", s(&ds)]);
    }
    // Through a symbolic link to the dataset too.
    std::os::unix::fs::symlink(&ds, env.path("alias")).unwrap();
    let o = env.run(&["--method", "fixed", "--out", s(&env.path("alias/runs/a"))]);
    refused(&o, &["inside"]);
    assert!(!ds.join("runs").exists());
    // `..` that leaves the dataset is fine.
    let out = env.path("ds/runs/../../outside");
    succeeded(&env.run(&[
        "--method",
        "fixed",
        "--out",
        s(&out),
        "--episodes",
        "garden_1",
    ]));
    assert!(env.path("outside/garden_1/predict.json").is_file());
}

#[test]
fn ctrl_c_removes_the_locks_and_a_killed_runs_lock_is_taken_over() {
    for signal in ["-INT", "-KILL"] {
        let env = Env::new();
        let srv = Server::start();
        srv.set_default(|r| {
            let mut a = support::vlm_server::default_answer(r);
            a.delay = Duration::from_millis(60);
            a
        });
        let run = env.path("r");
        let args = [
            "--method",
            "agrivln",
            "--vlm",
            &srv.ollama("m"),
            "--out",
            s(&run),
            "--episodes",
            "farm_2",
        ];
        let child = env
            .cmd()
            .arg("run")
            .arg(env.ds())
            .args(["--headless", "-q"])
            .args(args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let lock = run.join("farm_2/.agrivln.lock");
        let t = std::time::Instant::now();
        while len_or_zero(&run.join("farm_2/predict.json")) < 3 {
            assert!(t.elapsed() < Duration::from_secs(20), "no steps");
            std::thread::sleep(Duration::from_millis(20));
        }
        let held = json(&lock);
        assert_eq!(held["pid"], child.id());
        Command::new("kill")
            .arg(signal)
            .arg(child.id().to_string())
            .status()
            .unwrap();
        let out = child.wait_with_output().unwrap();
        if signal == "-INT" {
            assert_eq!(out.status.code(), Some(130), "{}", err(&out));
            assert!(!lock.exists(), "Ctrl-C releases the lock");
        } else {
            assert!(lock.exists(), "a killed run leaves its lock");
        }
        // Its pid is gone: the next run takes the lock over and finishes the episode.
        let mut resume = args.to_vec();
        resume.push("--resume");
        let e = succeeded(&env.run(&resume));
        assert!(!e.contains("being run by"), "{e}");
        assert_eq!(
            json(&run.join("farm_2/run_status.json"))["status"],
            "finished"
        );
        assert!(!lock.exists());
    }
}

fn len_or_zero(p: &Path) -> usize {
    std::fs::read(p)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v.as_array().map(Vec::len))
        .unwrap_or(0)
}

#[test]
fn a_closed_stderr_or_stdout_does_not_cut_a_run_short() {
    let env = Env::new();
    let out = env.path("run-piped");
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args([
            "run",
            env.ds().to_str().unwrap(),
            "--method",
            "fixed",
            "--headless",
            "--out",
        ])
        .arg(&out)
        .env("AGRIVLN_CACHE", env.path("cache"))
        .env("HOME", env.dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away at once, as `| head -1` does after its line.
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    for e in ["farm_1", "farm_2", "garden_1"] {
        let p = std::fs::read(out.join(e).join("predict.json")).unwrap();
        assert!(p.len() > 2, "{e} was not run");
    }
}

#[test]
fn an_episode_refused_for_missing_files_is_left_out_of_the_end_table() {
    let env = Env::new();
    let out = env.path("run-table");
    let run = |extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
        c.args([
            "run",
            env.ds().to_str().unwrap(),
            "--method",
            "fixed",
            "--headless",
            "--out",
        ])
        .arg(&out)
        .args(extra)
        .env("AGRIVLN_CACHE", env.path("cache"))
        .env("HOME", env.dir.path());
        c.output().unwrap()
    };
    assert!(run(&[]).status.success());
    std::fs::remove_file(out.join("farm_1/predict.json")).unwrap();
    let o = run(&[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("1 episode failed and is left out of the table"),
        "{stderr}"
    );
    assert!(
        stdout.contains("All (2)") && !stdout.contains("All (3)"),
        "{stdout}"
    );
}

#[test]
fn an_out_that_is_a_file_is_named_as_one() {
    let env = Env::new();
    let file = env.path("notes.txt");
    std::fs::write(&file, b"mine").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args([
            "run",
            env.ds().to_str().unwrap(),
            "--method",
            "fixed",
            "--headless",
            "--out",
        ])
        .arg(&file)
        .env("AGRIVLN_CACHE", env.path("cache"))
        .env("HOME", env.dir.path())
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("notes.txt: is a file where agrivln writes the run folder; move it away or pass another --out"),
        "{e}"
    );
    assert_eq!(std::fs::read(&file).unwrap(), b"mine");
}

// ---- item: frames are decoded before they are sent ----

/// Frames that are no picture, each put in place of one frame of garden_1.
fn bad_frames() -> Vec<(&'static str, Vec<u8>, &'static str)> {
    let good = crate::common::jpeg(64, 36);
    let png = {
        let mut out = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(image::RgbImage::new(64, 36))
            .write_to(&mut out, image::ImageFormat::Png)
            .unwrap();
        out.into_inner()
    };
    let mut giant = good.clone();
    let sof = giant.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
    giant[sof + 5..sof + 9].copy_from_slice(&[0x4E, 0x20, 0x4E, 0x20]);
    // Cut in half but closed with an end-of-image marker: a lenient decoder paints the rest.
    let mut half = good[..good.len() / 2].to_vec();
    half.extend_from_slice(&[0xFF, 0xD9]);
    vec![
        ("empty", Vec::new(), "it is empty"),
        ("text", b"these are my notes\n".to_vec(), "not a JPEG file"),
        ("png", png, "it is a PNG image"),
        (
            "truncated",
            good[..good.len() - 30].to_vec(),
            "truncated JPEG",
        ),
        (
            "half",
            half,
            "cannot be decoded (I/O errors Not enough bytes",
        ),
        ("giant", giant, "20000×20000 pixels"),
    ]
}

#[test]
fn an_undecodable_frame_fails_its_step_unsent_and_is_counted() {
    let srv = Server::start();
    for (kind, bytes, what) in bad_frames() {
        let env = Env::new();
        let frame = env.ds().join("garden_1/frames/frame_0'4.jpg");
        std::fs::write(&frame, &bytes).unwrap();
        let run = env.path("r");
        let before = srv.requests.lock().unwrap().len();
        let mut args = vec!["--method", "agrivln", "--vlm"];
        let vlm = srv.ollama("m1");
        args.push(&vlm);
        args.extend(["--out", s(&run), "--episodes", "garden_1"]);
        // The shrinking path decodes too; a giant header must not reach it either.
        if kind == "giant" {
            args.extend(["--max-image-side", "32"]);
        }
        let o = env
            .cmd()
            .arg("run")
            .arg(env.ds())
            .arg("--headless")
            .args(&args)
            .output()
            .unwrap();
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{kind}: {e}");
        assert!(!e.contains("panicked"), "{kind}: {e}");
        let named = format!(
            "error: garden_1: {}: unreadable frame, not sent to the model: ",
            frame.display()
        );
        assert!(
            e.lines().any(|l| l.starts_with(&named) && l.contains(what)),
            "{kind}: {e}"
        );
        assert!(
            e.contains("0 episodes run, 0 skipped (already finished), 1 failed"),
            "{kind}: {e}"
        );
        // One line per message: the decoder's own text is not split over lines.
        assert!(e.lines().all(|l| !l.starts_with(')')), "{kind}: {e}");
        let status = json(&run.join("garden_1/run_status.json"));
        assert_eq!(status["status"], "failed", "{kind}");
        assert!(
            status["reason"].as_str().unwrap().contains("frame_0'4.jpg"),
            "{kind}: {status}"
        );
        let preds = json(&run.join("garden_1/predict.json"));
        let last = preds.as_array().unwrap().last().unwrap().clone();
        assert_eq!(last["time"], "0'4", "{kind}: {preds}");
        assert!(last["action"].is_null() && last["error"].as_str().unwrap().contains(what));
        // Steps 0'0 and 0'2 were sent with their frames; the bad one never was.
        let sent: Vec<_> = srv.requests.lock().unwrap()[before..]
            .iter()
            .filter(|r| {
                r.body["messages"].as_array().is_some_and(|m| {
                    m.iter()
                        .any(|m| m["images"].as_array().is_some_and(|i| !i.is_empty()))
                })
            })
            .cloned()
            .collect();
        assert_eq!(
            sent.len(),
            2,
            "{kind}: {} requests with a frame",
            sent.len()
        );
    }
}

// ---- item: an error line never ends in exit status 0 ----

#[test]
fn errors_check_reports_in_the_dataset_make_the_run_exit_1_with_a_closing_line() {
    let env = Env::new();
    // An empty instruction and overlapping label segments: `check` refuses both, yet the
    // episodes can be run.
    std::fs::write(
        env.ds().join("farm_1/info.json"),
        r#"{"instruction": "", "length": 8.0}"#,
    )
    .unwrap();
    std::fs::write(
        env.ds().join("farm_2/label.json"),
        r#"[{"action": "[FORWARD]", "time_range": [0.0, 2.5]}, {"action": "[LEFT ROTATE]", "time_range": [2.0, 2.6]}, {"action": "[FORWARD]", "time_range": [2.6, 4.0]}, {"action": "[STOP]", "time_range": [4.0, 5.0]}]"#,
    )
    .unwrap();
    let o = env.cmd().args(["check"]).arg(env.ds()).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let run = env.path("r");
    let o = env
        .cmd()
        .arg("run")
        .arg(env.ds())
        .args(["--headless", "--method", "fixed", "--out", s(&run)])
        .output()
        .unwrap();
    let e = err(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.lines()
            .any(|l| l.starts_with("error: ") && l.contains("farm_1") && l.contains("empty")),
        "{e}"
    );
    assert!(
        e.contains("3 episodes run, 0 skipped (already finished), 0 failed"),
        "{e}"
    );
    let last = e.lines().last().unwrap();
    assert!(
        last.starts_with(&format!(
            "error: {}: 2 errors in the dataset",
            env.ds().display()
        )) && last.contains("agrivln check"),
        "{e}"
    );
    // Every episode was run all the same, and a second run skips them but still says so.
    for ep in ["farm_1", "farm_2", "garden_1"] {
        assert_eq!(
            json(&run.join(ep).join("run_status.json"))["status"],
            "finished"
        );
    }
    let o = env
        .cmd()
        .arg("run")
        .arg(env.ds())
        .args(["--headless", "-q", "--method", "fixed", "--out", s(&run)])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", err(&o));
    assert!(
        err(&o)
            .lines()
            .last()
            .unwrap()
            .contains("2 errors in the dataset")
    );
}

// ---- item: something in the way of a run's files is named, with the fix ----

#[test]
fn a_file_where_an_episode_folder_goes_is_named_and_never_sent_to_resume() {
    let env = Env::new();
    let run = env.path("r");
    std::fs::create_dir_all(&run).unwrap();
    let blocker = run.join("farm_1");
    std::fs::write(&blocker, b"my notes").unwrap();
    let args = ["--method", "fixed", "--out", s(&run)];
    for resume in [false, true] {
        let mut a = args.to_vec();
        if resume {
            a.push("--resume");
        }
        let o = env.run(&a);
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(!e.contains("panicked") && !e.contains("--resume"), "{e}");
        assert!(
            !e.contains("Not a directory") && !e.contains("File exists"),
            "{e}"
        );
        assert!(
            e.contains(&format!(
                "error: farm_1: {}: is a file where agrivln writes this episode's folder; move or remove it, then run again",
                blocker.display()
            )),
            "{e}"
        );
        assert!(
            e.contains("1 episode failed and is left out of the table:"),
            "{e}"
        );
        // The other episodes ran; the user's file is as it was.
        assert_eq!(
            json(&run.join("farm_2/run_status.json"))["status"],
            "finished"
        );
        assert_eq!(std::fs::read(&blocker).unwrap(), b"my notes");
    }
    // Moved away, the episode runs.
    std::fs::rename(&blocker, env.path("notes")).unwrap();
    succeeded(&env.run(&args));
    assert_eq!(
        json(&run.join("farm_1/run_status.json"))["status"],
        "finished"
    );
}

#[test]
fn a_folder_where_a_run_file_goes_is_named_with_the_fix() {
    let env = Env::new();
    // run.json a folder: refused before anything is written.
    let run = env.path("r1");
    std::fs::create_dir_all(run.join("run.json")).unwrap();
    let o = env.run(&["--method", "fixed", "--out", s(&run)]);
    let e = refused(
        &o,
        &["r1/run.json: is a folder where agrivln writes the run's settings; move or remove it"],
    );
    assert!(!e.contains("--resume"), "{e}");
    assert!(!run.join("farm_1").exists());

    // predict.json of a finished episode replaced by a folder: with --resume or not, the
    // same sentence, and nothing in the folder is touched.
    let run = env.path("r2");
    let args = [
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--episodes",
        "farm_1",
    ];
    succeeded(&env.run(&args));
    let predict = run.join("farm_1/predict.json");
    std::fs::remove_file(&predict).unwrap();
    std::fs::create_dir_all(predict.join("mine")).unwrap();
    for resume in [false, true] {
        let mut a = args.to_vec();
        if resume {
            a.push("--resume");
        }
        let o = env.run(&a);
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{e}");
        assert!(!e.contains("--resume") && !e.contains("panicked"), "{e}");
        assert!(
            e.contains(&format!(
                "{}: is a folder where agrivln writes this episode's predictions; move or remove it, then run again",
                predict.display()
            )),
            "{e}"
        );
        assert!(predict.join("mine").is_dir());
    }
}
