//! What a cluster does to a run: a job suspended (SIGSTOP) past the stale-lock limit while
//! another takes its episode over, and SIGTERM/SIGHUP from `scancel`, time limits and
//! preemption. Each case drives the real binary against a scripted 127.0.0.1 server.

use crate::common;
use crate::support;

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use support::vlm_server::Server;

const FILES: [&str; 5] = [
    "predict.json",
    "log.json",
    "token.json",
    "STL.json",
    "run_status.json",
];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.args(args)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn spawn(args: &[&str]) -> Child {
    command(args).spawn().unwrap()
}

fn signal(child: &Child, sig: &str) {
    assert!(
        Command::new("kill")
            .arg(sig)
            .arg(child.id().to_string())
            .status()
            .unwrap()
            .success()
    );
}

/// Waits for the child, killing it past `limit` (a hang fails the test, it does not stall
/// the suite).
fn wait(mut child: Child, limit: Duration) -> (Output, Duration) {
    let t = Instant::now();
    while t.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return (child.wait_with_output().unwrap(), t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    panic!(
        "still running after {limit:?}; stderr so far:\n{}",
        text(&out.stderr)
    );
}

fn wait_for_steps(file: &Path, n: usize) {
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(20) {
        if let Ok(b) = std::fs::read(file)
            && let Ok(v) = serde_json::from_slice::<serde_json::Value>(&b)
            && v.as_array().is_some_and(|a| a.len() >= n)
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("{} never reached {n} steps", file.display());
}

fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    FILES
        .iter()
        .map(|f| {
            (
                f.to_string(),
                std::fs::read(dir.join(f)).unwrap_or_default(),
            )
        })
        .collect()
}

/// Nothing but the run's own files: no lock, no temporary file.
fn only_run_files(dir: &Path) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want: Vec<String> = FILES.iter().map(|f| f.to_string()).collect();
    want.sort();
    assert_eq!(names, want, "{}", dir.display());
}

/// A server whose replies take `ms` each.
fn server(ms: Arc<AtomicUsize>) -> Server {
    let srv = Server::start();
    srv.set_default(move |r| {
        let mut a = support::vlm_server::default_answer(r);
        a.delay = Duration::from_millis(ms.load(Ordering::SeqCst) as u64);
        a
    });
    srv
}

#[test]
fn a_suspended_holder_whose_episode_was_taken_over_writes_nothing_when_it_wakes() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = server(Arc::new(AtomicUsize::new(40)));
    let run = d.path().join("r");
    let vlm = srv.openai("m");
    let args = [
        "run",
        s(&ds),
        "--method",
        "agrivln",
        "--vlm",
        &vlm,
        "--out",
        s(&run),
        "--headless",
        "-q",
        "--episodes",
        "farm_2",
        "--resume",
        "--lock-heartbeat",
        "1s",
        "--stale-after",
        "3s",
    ];
    let a = spawn(&args);
    let ep = run.join("farm_2");
    wait_for_steps(&ep.join("predict.json"), 3);
    signal(&a, "-STOP");
    // Past the stale limit: A's heartbeat stopped with it.
    std::thread::sleep(Duration::from_millis(4500));
    let (b, _) = wait(spawn(&args), Duration::from_secs(60));
    assert_eq!(b.status.code(), Some(0), "{}", text(&b.stderr));
    let status = read(&ep.join("run_status.json"));
    assert_eq!(status["status"], "finished", "{status}");
    let finished = snapshot(&ep);
    signal(&a, "-CONT");
    let (a, _) = wait(a, Duration::from_secs(30));
    let e = text(&a.stderr);
    assert!(
        snapshot(&ep) == finished,
        "the finished episode was rewritten:\n{e}"
    );
    assert!(
        e.contains("farm_2: another process took this episode's lock")
            && e.contains("while this one was stopped (suspended for")
            && e.contains("its files are left as that process wrote them"),
        "{e}"
    );
    // Left to another process, nothing failed.
    assert_eq!(a.status.code(), Some(3), "{e}");
    only_run_files(&ep);
}

#[test]
fn sigterm_and_sighup_stop_a_run_like_ctrl_c_and_resume_finishes_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let args = |vlm: &str, run: &Path| -> Vec<String> {
        [
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            vlm,
            "--out",
            s(run),
            "--headless",
            "-q",
            "--episodes",
            "farm_2",
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let fast = Arc::new(AtomicUsize::new(0));
    let srv = server(fast.clone());
    let whole = d.path().join("whole");
    let w = args(&srv.openai("m"), &whole);
    let w: Vec<&str> = w.iter().map(String::as_str).collect();
    let (o, _) = wait(spawn(&w), Duration::from_secs(60));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    for (sig, code, says) in [("-TERM", 143, "SIGTERM"), ("-HUP", 129, "SIGHUP")] {
        let run = d.path().join(&sig[1..]);
        let delay = Arc::new(AtomicUsize::new(20));
        let slow = server(delay.clone());
        let a = args(&slow.openai("m"), &run);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let child = spawn(&a);
        let ep = run.join("farm_2");
        wait_for_steps(&ep.join("predict.json"), 3);
        // The step in flight would take a minute: the signal abandons it.
        delay.store(60_000, Ordering::SeqCst);
        std::thread::sleep(Duration::from_millis(200));
        signal(&child, sig);
        let (out, took) = wait(child, Duration::from_secs(20));
        let e = text(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{sig}: {e}");
        assert!(took < Duration::from_secs(5), "{sig}: took {took:?}");
        assert!(e.contains(says) && e.contains("--resume"), "{sig}: {e}");
        assert!(
            !ep.join(".agrivln.lock").exists(),
            "{sig}: the lock is left"
        );
        assert_eq!(
            read(&ep.join("run_status.json"))["status"],
            "stopped",
            "{sig}"
        );
        delay.store(0, Ordering::SeqCst);
        let mut resume = a.clone();
        resume.push("--resume");
        let (o, _) = wait(spawn(&resume), Duration::from_secs(60));
        assert_eq!(o.status.code(), Some(0), "{sig}: {}", text(&o.stderr));
        for f in ["predict.json", "log.json", "token.json", "STL.json"] {
            assert_eq!(
                read(&ep.join(f)),
                read(&whole.join("farm_2").join(f)),
                "{sig}: {f} differs from the uninterrupted run's"
            );
        }
        assert_eq!(read(&ep.join("run_status.json"))["status"], "finished");
        only_run_files(&ep);
    }
}

#[test]
fn eval_and_check_name_every_episode_that_has_not_ended() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let run = d.path().join("r");
    let out = |args: &[&str]| command(args).stdout(Stdio::piped()).output().unwrap();
    let o = out(&[
        "run",
        s(&ds),
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--headless",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let eval = ["eval", "-d", s(&ds), "-r", s(&run)];
    let o = out(&eval);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        !text(&o.stderr).contains("not ended"),
        "{}",
        text(&o.stderr)
    );
    // farm_1 held by a live process (this test), farm_2 left `running` by a killed one.
    std::fs::write(
        run.join("farm_1/.agrivln.lock"),
        serde_json::json!({"pid": std::process::id(), "host": "node7", "since": "2026-01-01T00:00:00Z", "token": "t"})
            .to_string(),
    )
    .unwrap();
    let status = run.join("farm_2/run_status.json");
    let mut st = read(&status);
    st["status"] = "running".into();
    st["steps"] = 3.into();
    std::fs::write(&status, st.to_string()).unwrap();
    let o = out(&eval);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("2 episodes have not ended and are scored as they stand"),
        "{e}"
    );
    assert!(
        e.contains("farm_1: locked by pid") && e.contains("on node7"),
        "{e}"
    );
    assert!(
        e.contains("farm_2: running at step 3 of") && e.contains("no process holds its lock"),
        "{e}"
    );
    assert!(!e.contains("garden_1"), "{e}");
    assert!(text(&o.stdout).contains("SR"), "the table is still printed");
    let o = out(&["check", s(&ds), "--run", s(&run)]);
    let c = text(&o.stdout);
    for ep in ["farm_1: locked by pid", "farm_2: running at step 3"] {
        assert_eq!(
            c.lines()
                .filter(|l| l.contains("unfinished: ") && l.contains(ep))
                .count(),
            1,
            "{c}"
        );
    }
    assert!(!c.contains("garden_1: "), "{c}");
}

#[test]
fn lock_timings_out_of_range_are_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let run = d.path().join("r");
    for (extra, says) in [
        (["--stale-after", "2s"], "shorter than 3 heartbeats"),
        (["--stale-after", "10d"], "not a usable duration"),
        (["--lock-heartbeat", "0.5"], "too short"),
    ] {
        let mut args = vec![
            "run",
            s(&ds),
            "--method",
            "fixed",
            "--out",
            s(&run),
            "--headless",
        ];
        args.extend(extra);
        if extra[0] == "--stale-after" && extra[1] == "2s" {
            args.extend(["--lock-heartbeat", "1s"]);
        }
        let o = command(&args).output().unwrap();
        let e = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains(says), "{extra:?}: {e}");
        assert!(!run.exists(), "{extra:?}: nothing written");
    }
}

#[test]
fn sigterm_stops_depth_estimation_after_the_frame_in_flight_and_the_same_command_goes_on() {
    use std::io::BufReader;
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("depth");
    let episodes = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let args = [
        "depth",
        "run",
        s(&episodes),
        "--estimator",
        "ground-truth",
        "--out",
        s(&out),
    ];
    let mut child = spawn(&args);
    // The first progress line: estimation is under way, the watcher long since listening.
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let seen = common::lines_until(&mut err, |l| l.starts_with("depth: "));
    signal(&child, "-TERM");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let (o, _) = wait(child, Duration::from_secs(30));
    let e = format!("{seen}{rest}");
    assert_eq!(o.status.code(), Some(143), "{e}");
    assert!(
        e.contains("SIGTERM") && e.contains("stopping after the frame in flight"),
        "{e}"
    );
    let said = e
        .lines()
        .find(|l| l.contains("stopped with"))
        .unwrap_or_else(|| panic!("{e}"));
    let left: usize = said
        .split(" frames estimated and ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{said}"));
    assert!(left > 0, "{said}");
    assert!(
        said.contains("the same command goes on from there"),
        "{said}"
    );
    // Nothing half-written: every npz there reads, and the rerun estimates exactly what
    // was left.
    let o = command(&args).stdout(Stdio::piped()).output().unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let summary = text(&o.stdout);
    assert!(
        summary.contains(&format!(": {left} frames estimated,")),
        "{left} left: {summary}"
    );
}

/// A shard cancelled before it reached some of its episodes leaves no folder for them:
/// eval and check say what that can mean (the exit status stays 0: a run of part of the
/// dataset has no folder for the rest either); a folder of the reference tools, without
/// run.json, gets no such hint.
#[test]
fn an_episode_no_process_started_is_named_with_how_to_run_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let run = d.path().join("r");
    let out = |args: &[&str]| command(args).stdout(Stdio::piped()).output().unwrap();
    let o = out(&[
        "run",
        s(&ds),
        "--method",
        "fixed",
        "--out",
        s(&run),
        "--headless",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    std::fs::remove_dir_all(run.join("garden_1")).unwrap();
    let o = out(&["eval", "-d", s(&ds), "-r", s(&run)]);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("no folder for 1 of 3 dataset episodes, scored as failures: garden_1")
            && e.contains("no process got to them")
            && e.contains("running the same `agrivln run` again runs them"),
        "{e}"
    );
    let o = out(&["check", s(&ds), "--run", s(&run)]);
    let c = text(&o.stdout);
    assert_eq!(
        c.lines()
            .filter(|l| l.contains("no folder for garden_1") && l.contains("no process got to them"))
            .count(),
        1,
        "{c}"
    );
    // The same folder as the reference tools leave it: no run.json.
    std::fs::remove_file(run.join("run.json")).unwrap();
    let o = out(&["eval", "-d", s(&ds), "-r", s(&run)]);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("no folder for 1 of 3") && !e.contains("no process got to them"),
        "{e}"
    );
}
