//! Several "hosts" sharing one run folder, as the nodes of a cluster or the containers of
//! one machine do: a second host is a process in its own UTS and PID namespace (`unshare
//! --uts --pid --fork`), with the same host name (a container) or another (a node). Its
//! pids mean nothing outside it, so its locks and temporary files must be judged by their
//! heartbeat and age, never by looking its pid up here. Each case drives the real binary
//! against a scripted 127.0.0.1 server.

use crate::common;
use crate::support;

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use support::vlm_server::Server;

const RUN_FILES: [&str; 4] = ["predict.json", "log.json", "token.json", "STL.json"];

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn agrivln() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0);
    c
}

/// A pid free on this host, for the namespaced process to take: what it records then names
/// no process here, as a container's pids usually do not.
fn free_pid() -> u32 {
    let max: u32 = std::fs::read_to_string("/proc/sys/kernel/pid_max")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(32768);
    (max / 2..max - 10)
        .rev()
        .find(|p| (0..4).all(|i| !Path::new(&format!("/proc/{}", p + i)).exists()))
        .expect("a free pid")
}

/// `agrivln ARGS` on a second "host": its own PID namespace (and `/proc`), host name `host`
/// (`None`: this host's own, as in a container). Its pid there is one that no process has
/// here. `None` when namespaces cannot be made here.
fn on_other_host(host: Option<&str>, args: &[&str]) -> Option<Child> {
    let pid = free_pid();
    let script = format!(
        "{} echo {} > /proc/sys/kernel/ns_last_pid || exit 77; \"$0\" \"$@\"; exit $?",
        host.map(|h| format!("hostname {h} || exit 77;"))
            .unwrap_or_default(),
        pid - 1
    );
    let probe = Command::new("unshare")
        .args(["--uts", "--pid", "--fork", "--mount-proc", "true"])
        .output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        common::skipped(
            "namespaces",
            &format!(
                "a second host (unshare --uts --pid --fork --mount-proc) cannot be made here: {}",
                probe
                    .map(|o| text(&o.stderr))
                    .unwrap_or_else(|e| e.to_string())
            ),
        );
        return None;
    }
    let mut u = Command::new("unshare");
    common::isolate(&mut u);
    u.args([
        "--uts",
        "--pid",
        "--fork",
        "--mount-proc",
        "sh",
        "-c",
        &script,
    ])
    .arg(env!("CARGO_BIN_EXE_agrivln"))
    .args(args)
    .env_remove("AGRIVLN_API_KEY")
    .env_remove("OPENAI_API_KEY")
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .process_group(0);
    Some(u.spawn().unwrap())
}

/// Signals a child's whole process group (a namespaced process is a grandchild).
fn signal_group(child: &Child, sig: &str) {
    assert!(
        Command::new("kill")
            .args([sig, "--", &format!("-{}", child.id())])
            .status()
            .unwrap()
            .success()
    );
}

fn wait(mut child: Child, limit: Duration) -> Output {
    let t = Instant::now();
    while t.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    signal_group(&child, "-KILL");
    let out = child.wait_with_output().unwrap();
    panic!(
        "still running after {limit:?}; stderr so far:\n{}",
        text(&out.stderr)
    );
}

fn wait_until(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let t = Instant::now();
    while t.elapsed() < limit {
        if ok() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("{what} did not happen within {limit:?}");
}

fn steps(file: &Path) -> usize {
    std::fs::read(file)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v.as_array().map(Vec::len))
        .unwrap_or(0)
}

/// A server whose replies take the current value of `ms` each.
fn server(ms: Arc<AtomicUsize>) -> Server {
    let srv = Server::start();
    srv.set_default(move |r| {
        let mut a = support::vlm_server::default_answer(r);
        a.delay = Duration::from_millis(ms.load(Ordering::SeqCst) as u64);
        a
    });
    srv
}

fn run_args(ds: &Path, vlm: &str, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "run",
        s(ds),
        "--method",
        "agrivln",
        "--vlm",
        vlm,
        "--out",
        s(out),
        "--headless",
        "-q",
        "--resume",
        "--lock-heartbeat",
        "1s",
        "--stale-after",
        "3s",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    v.extend(extra.iter().map(|a| a.to_string()));
    v
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn a_live_lock_from_another_pid_namespace_of_this_host_is_left_to_its_holder() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let delay = Arc::new(AtomicUsize::new(150));
    let srv = server(delay.clone());
    let out = d.path().join("r");
    let args = run_args(&ds, &srv.openai("m"), &out, &["--episodes", "farm_2"]);
    // The container: this host's name, its own pids.
    let Some(a) = on_other_host(None, &strs(&args)) else {
        return;
    };
    let ep = out.join("farm_2");
    wait_until(
        "the container's first steps",
        Duration::from_secs(30),
        || steps(&ep.join("predict.json")) >= 2,
    );
    let lock = read(&ep.join(".agrivln.lock"));
    let pid = lock["pid"].as_u64().unwrap();
    assert!(
        !Path::new(&format!("/proc/{pid}")).exists(),
        "the holder's pid names no process here: {lock}"
    );
    // A pid that is dead here says nothing of a process in another PID namespace.
    let b = agrivln().args(strs(&args)).spawn().unwrap();
    let b = wait(b, Duration::from_secs(30));
    let e = text(&b.stderr);
    assert_eq!(b.status.code(), Some(3), "left to its holder: {e}");
    assert!(
        e.contains(&format!("being run by pid {pid}"))
            && e.contains("from another container, PID namespace or boot of this host")
            && e.contains("--steal-locks"),
        "{e}"
    );
    delay.store(0, Ordering::SeqCst);
    let a = wait(a, Duration::from_secs(60));
    assert_eq!(a.status.code(), Some(0), "{}", text(&a.stderr));
    assert_eq!(read(&ep.join("run_status.json"))["status"], "finished");
    // Every step was requested by the holder alone, once.
    let whole = d.path().join("whole");
    let fresh = server(Arc::new(AtomicUsize::new(0)));
    let w = run_args(&ds, &fresh.openai("m"), &whole, &["--episodes", "farm_2"]);
    let o = wait(
        agrivln().args(strs(&w)).spawn().unwrap(),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert_eq!(srv.count(), fresh.count());
    for f in RUN_FILES {
        assert_eq!(
            read(&ep.join(f)),
            read(&whole.join("farm_2").join(f)),
            "{f}"
        );
    }
}

#[test]
fn wait_for_locks_waits_for_a_live_holder_and_takes_over_a_stale_one() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let delay = Arc::new(AtomicUsize::new(100));
    let srv = server(delay.clone());
    let out = d.path().join("r");
    let one = run_args(&ds, &srv.openai("m"), &out, &["--episodes", "farm_2"]);
    let a = agrivln().args(strs(&one)).spawn().unwrap();
    let ep = out.join("farm_2");
    wait_until("the first steps", Duration::from_secs(30), || {
        steps(&ep.join("predict.json")) >= 2
    });
    // A resubmitted task: it waits for the live holder, then finds the episode finished.
    let mut waiter = one.clone();
    waiter.push("--wait-for-locks".into());
    waiter.retain(|a| a != "-q");
    let b = agrivln().args(strs(&waiter)).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(500));
    delay.store(0, Ordering::SeqCst);
    let a = wait(a, Duration::from_secs(60));
    assert_eq!(a.status.code(), Some(0), "{}", text(&a.stderr));
    let b = wait(b, Duration::from_secs(60));
    let e = text(&b.stderr);
    assert_eq!(b.status.code(), Some(0), "{e}");
    assert!(
        e.contains("farm_2: being run by pid") && e.contains("waiting for it (--wait-for-locks"),
        "{e}"
    );
    assert!(e.contains("1 skipped (already finished)"), "{e}");
    // A holder on a node that died: its lock stays fresh-looking until the stale limit.
    // Without waiting the task leaves it (3); with it, it takes the episode over once the
    // lock is 3 s old.
    let dead = d.path().join("dead");
    let ep = dead.join("farm_1");
    std::fs::create_dir_all(&ep).unwrap();
    std::fs::write(
        ep.join(".agrivln.lock"),
        serde_json::json!({"pid": 4242, "host": "node7", "since": "2026-12-22T00:00:00Z",
            "token": "t", "heartbeat_ms": 1000})
        .to_string(),
    )
    .unwrap();
    let leave = run_args(&ds, &srv.openai("m"), &dead, &["--episodes", "farm_1"]);
    let o = wait(
        agrivln().args(strs(&leave)).spawn().unwrap(),
        Duration::from_secs(30),
    );
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let mut wait_args = leave.clone();
    wait_args.push("--wait-for-locks".into());
    let t = Instant::now();
    let o = wait(
        agrivln().args(strs(&wait_args)).spawn().unwrap(),
        Duration::from_secs(60),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        t.elapsed() >= Duration::from_secs(2),
        "waited for the stale limit: {:?}",
        t.elapsed()
    );
    assert_eq!(read(&ep.join("run_status.json"))["status"], "finished");
    assert!(!ep.join(".agrivln.lock").exists());
    // Stopped while waiting: the episode is left to its holder, the exit status says the
    // signal.
    let stuck = d.path().join("stuck");
    std::fs::create_dir_all(stuck.join("farm_1")).unwrap();
    std::fs::write(
        stuck.join("farm_1/.agrivln.lock"),
        serde_json::json!({"pid": 4242, "host": "node7", "since": "2026-12-22T00:00:00Z",
            "token": "t", "heartbeat_ms": 60000})
        .to_string(),
    )
    .unwrap();
    let mut w = run_args(
        &ds,
        &srv.openai("m"),
        &stuck,
        &["--episodes", "farm_1", "--wait-for-locks"],
    );
    w.retain(|a| a != "-q");
    let c = agrivln().args(strs(&w)).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    signal_group(&c, "-TERM");
    let o = wait(c, Duration::from_secs(10));
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{e}");
    assert!(e.contains("farm_1: being run by pid 4242 on node7"), "{e}");
    assert!(
        stuck.join("farm_1/.agrivln.lock").exists(),
        "not ours to remove"
    );
}

#[test]
fn temporary_files_of_writers_elsewhere_are_kept_and_dead_ones_here_are_swept() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let out = d.path().join("r");
    let ep = out.join("farm_1");
    std::fs::create_dir_all(&ep).unwrap();
    let tag = &agrivln_core::process::me().tag;
    let dead_pid = free_pid();
    let name = |f: &str, tag: &str| -> PathBuf {
        agrivln_core::fsio::temp_name_of(&ep.join(f), dead_pid, tag)
    };
    // Written by a process of this host that is gone: a leftover.
    let here = name("predict.json", tag);
    // Written by a live process on another host or in a container sharing the folder: its
    // pid is free here, which says nothing there.
    let elsewhere = name("log.json", "0badc0de");
    // Written by an agrivln that put no scope in its names.
    let untagged = ep.join(format!(".token.json.{dead_pid}.0.tmp-agrivln"));
    for p in [&here, &elsewhere, &untagged] {
        std::fs::write(p, b"partial").unwrap();
    }
    let o = agrivln()
        .args([
            "run",
            s(&ds),
            "--method",
            "fixed",
            "--out",
            s(&out),
            "--headless",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        !here.exists(),
        "a dead writer's leftover of this host is swept"
    );
    assert!(
        elsewhere.exists() && untagged.exists(),
        "writers that may live are left alone"
    );
    assert!(
        text(&o.stderr).contains("removed 1 temporary file"),
        "{}",
        text(&o.stderr)
    );
}

/// Six episodes of about twenty steps each.
fn six(root: &Path) -> Vec<String> {
    let names: Vec<String> = [
        "farm_1", "farm_2", "farm_3", "garden_1", "garden_2", "garden_3",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (i, n) in names.iter().enumerate() {
        let stop = 3.0 + 0.2 * i as f64;
        support::dataset::episode(
            root,
            n,
            &[
                ("[FORWARD]", 0.0, stop - 1.0),
                ("[LEFT ROTATE]", stop - 1.0, stop),
                ("[STOP]", stop, stop + 1.0),
            ],
            64,
            36,
        );
    }
    names
}

/// The most steps any of `episodes` has in `out`, and whether one of them is part-way.
fn under_way(out: &Path, episodes: &[&str]) -> bool {
    episodes.iter().any(|e| {
        let ep = out.join(e);
        steps(&ep.join("predict.json")) >= 2
            && std::fs::read(ep.join("run_status.json"))
                .ok()
                .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
                .is_some_and(|v| v["status"] == "running")
    })
}

/// A sharded run on two hosts sharing one folder, through what a cluster does to its
/// tasks: one is cancelled (SIGTERM) and requeued on the other host, the requeued one is
/// killed (SIGKILL) there and resubmitted here; the other is suspended (SIGSTOP) past the
/// stale limit while a resubmitted copy takes its episodes over, then resumed. The union is
/// byte for byte what one uninterrupted process writes.
#[test]
fn a_sharded_run_through_cancels_requeues_kills_and_suspends_on_two_hosts_is_one_uninterrupted_run()
{
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let names = six(&ds);
    let whole = d.path().join("whole");
    let quick = server(Arc::new(AtomicUsize::new(0)));
    let w = run_args(&ds, &quick.openai("m"), &whole, &[]);
    let o = wait(
        agrivln().args(strs(&w)).spawn().unwrap(),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));

    let delay = Arc::new(AtomicUsize::new(60));
    let srv = server(delay.clone());
    let out = d.path().join("shared");
    let shard = |k: &str, extra: &[&str]| {
        let mut e = vec!["--shard", k];
        e.extend_from_slice(extra);
        run_args(&ds, &srv.openai("m"), &out, &e)
    };
    let first: Vec<&str> = vec!["farm_1", "farm_3", "garden_2"];
    let second: Vec<&str> = vec!["farm_2", "garden_1", "garden_3"];
    // Task 2 on node2, task 1 here.
    let Some(t2) = on_other_host(Some("node2"), &strs(&shard("2/2", &[]))) else {
        return;
    };
    let t1 = agrivln().args(strs(&shard("1/2", &[]))).spawn().unwrap();
    // scancel task 1 mid-episode.
    wait_until("task 1 under way", Duration::from_secs(30), || {
        under_way(&out, &first)
    });
    signal_group(&t1, "-TERM");
    let o = wait(t1, Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(143), "{}", text(&o.stderr));
    // Suspend task 2 mid-episode.
    wait_until("task 2 under way", Duration::from_secs(30), || {
        under_way(&out, &second)
    });
    signal_group(&t2, "-STOP");
    // Task 1 requeued on node2, then killed there mid-episode: its lock stays, naming a
    // pid of node2's namespace.
    let t1b = on_other_host(Some("node2"), &strs(&shard("1/2", &[]))).unwrap();
    wait_until(
        "the requeued task 1 under way",
        Duration::from_secs(30),
        || under_way(&out, &first),
    );
    signal_group(&t1b, "-KILL");
    let _ = t1b.wait_with_output();
    assert!(
        first
            .iter()
            .any(|e| out.join(e).join(".agrivln.lock").exists()),
        "the killed task left its lock"
    );
    // Both resubmitted here, waiting for the locks they find: the killed task's and the
    // suspended one's go stale after 3 s and are taken over.
    let t1c = agrivln()
        .args(strs(&shard("1/2", &["--wait-for-locks"])))
        .spawn()
        .unwrap();
    let t2b = agrivln()
        .args(strs(&shard("2/2", &["--wait-for-locks"])))
        .spawn()
        .unwrap();
    let o = wait(t1c, Duration::from_secs(90));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let o = wait(t2b, Duration::from_secs(90));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // Task 2 wakes up on node2: what it held was taken over, and it writes nothing more.
    let finished: Vec<Vec<u8>> = names
        .iter()
        .flat_map(|n| RUN_FILES.iter().map(move |f| (n, f)))
        .map(|(n, f)| std::fs::read(out.join(n).join(f)).unwrap())
        .collect();
    signal_group(&t2, "-CONT");
    let o = wait(t2, Duration::from_secs(60));
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{e}");
    let after: Vec<Vec<u8>> = names
        .iter()
        .flat_map(|n| RUN_FILES.iter().map(move |f| (n, f)))
        .map(|(n, f)| std::fs::read(out.join(n).join(f)).unwrap())
        .collect();
    assert!(
        after == finished,
        "the woken task rewrote finished files: {e}"
    );
    for n in &names {
        let ep = out.join(n);
        for f in RUN_FILES {
            assert_eq!(
                std::fs::read(ep.join(f)).unwrap(),
                std::fs::read(whole.join(n).join(f)).unwrap(),
                "{n}/{f} differs from the uninterrupted run's"
            );
        }
        assert_eq!(
            read(&ep.join("run_status.json"))["status"],
            "finished",
            "{n}"
        );
        let mut left: Vec<String> = std::fs::read_dir(&ep)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|f| f.starts_with('.'))
            .collect();
        left.sort();
        assert!(left.is_empty(), "{n}: {left:?}");
    }
    // The run is complete: eval and check say nothing is unfinished.
    let o = agrivln()
        .args(["eval", "-d", s(&ds), "-r", s(&out)])
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}
