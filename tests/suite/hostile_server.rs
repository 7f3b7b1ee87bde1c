//! Hostile model servers and hostile numbers: every case runs the real binary (or the chat
//! client) against a real HTTP server on 127.0.0.1 and asserts a non-zero exit that is not a
//! panic, one sentence naming the flag, URL or file, and no secret anywhere.

use crate::support;

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use agrivln_agent::vlm::{
    ChatClient, ChatError, ChatOptions, Endpoint, Message, RetryPolicy, Role, Timeouts,
};
use support::vlm_server::{Answer, FORWARD, Fault, Probe, STL_REPLY, Server};

const KEY: &str = "sk-live-0123456789abcdefSECRET";

struct Run {
    out: Output,
    stderr: String,
    stdout: String,
}

/// Runs the binary with a private cache, home and config, and `env` on top.
fn agrivln(home: &Path, args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    c.args(args)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .env_remove("RUST_BACKTRACE")
        .env("AGRIVLN_CACHE", home.join("cache"))
        .env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"));
    for (k, v) in env {
        c.env(k, v);
    }
    let out = c.output().expect("run agrivln");
    Run {
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        out,
    }
}

/// A refusal: non-zero, not a panic (101) nor a signal, no panic text.
fn assert_refused(r: &Run, what: &str) {
    let code = r.out.status.code();
    assert!(
        matches!(code, Some(c) if c != 0 && c != 101),
        "{what}: exit {code:?}: {}",
        r.stderr
    );
    for bad in ["panicked", "RUST_BACKTRACE", "backtrace"] {
        assert!(!r.stderr.contains(bad), "{what}: {}", r.stderr);
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn numeric_flags_out_of_range_are_refused_with_the_range() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let out = d.path().join("out");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "run",
            s(&ds),
            "--out",
            s(&out),
            "--headless",
            "--method",
            "random",
        ];
        a.extend_from_slice(extra);
        agrivln(d.path(), &a, &[])
    };
    let cases: &[(&[&str], &str, &str)] = &[
        (&["--timeout-reply", "1e300"], "--timeout-reply", "604800"),
        (
            &["--timeout-connect", "1e20"],
            "--timeout-connect",
            "604800",
        ),
        (
            &["--timeout-first-token", "0"],
            "--timeout-first-token",
            "greater than 0",
        ),
        (&["--timeout-reply", "nan"], "--timeout-reply", "604800"),
        (&["--temperature", "nan"], "--vlm-temperature", "0 to 2"),
        (&["--vlm-temperature=-1"], "--vlm-temperature", "or none"),
        (
            &["--max-image-side", "0"],
            "--max-image-side",
            "32 to 16384",
        ),
        (&["--concurrency", "0"], "--concurrency", "1 to 256"),
        (&["--retries", "1000000"], "--retries", "0 to 100"),
        (&["--num-ctx", "0"], "--num-ctx", "1 to 16777216"),
    ];
    for (extra, flag, range) in cases {
        let r = run(extra);
        assert_refused(&r, flag);
        assert_eq!(r.out.status.code(), Some(2), "{flag}: {}", r.stderr);
        assert!(
            r.stderr.contains(flag) && r.stderr.contains(range),
            "{extra:?}: {}",
            r.stderr
        );
    }
    assert!(
        !out.exists(),
        "nothing is written for a refused command line"
    );
    // The other subcommands with numbers.
    let cases: &[(&[&str], &str)] = &[
        (&["view", s(&ds), "--matrix", "100000x100000"], "640"),
        (&["view", s(&ds), "--matrix", "0x9"], "640"),
        (
            &[
                "depth",
                "run",
                s(&ds),
                "--estimator",
                "custom",
                "--out",
                "x",
                "--threads",
                "0",
            ],
            "1 to 1024",
        ),
        (
            &[
                "depth",
                "run",
                s(&ds),
                "--estimator",
                "custom",
                "--out",
                "x",
                "--input-size",
                "99999x99999",
            ],
            "8192",
        ),
        (
            &[
                "depth",
                "run",
                s(&ds),
                "--estimator",
                "custom",
                "--out",
                "x",
                "--std",
                "0,0,0",
            ],
            "greater than 0",
        ),
        (
            &[
                "depth",
                "run",
                s(&ds),
                "--estimator",
                "custom",
                "--out",
                "x",
                "--mean",
                "nan,0,0",
            ],
            "finite",
        ),
        (&["depth", "score", "x", "--max-depth", "nan"], "100000"),
        (&["synth", "--out", "x", "--per-scene", "0"], "1..=1000"),
    ];
    for (args, want) in cases {
        let r = agrivln(d.path(), args, &[]);
        assert_refused(&r, args[0]);
        assert!(r.stderr.contains(want), "{args:?}: {}", r.stderr);
    }
    // --help shows the ranges.
    let h = agrivln(d.path(), &["run", "--help"], &[]);
    assert!(
        h.stdout.contains("0 to 2") && h.stdout.contains("604800"),
        "{}",
        h.stdout
    );
}

/// Every file under `dir`, as text.
fn all_text(dir: &Path) -> String {
    let mut out = String::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.push_str(&all_text(&p));
        } else {
            out.push_str(&String::from_utf8_lossy(&std::fs::read(&p).unwrap()));
        }
    }
    out
}

fn run_args<'a>(ds: &'a Path, out: &'a Path, url: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "run",
        s(ds),
        "--method",
        "agrivln",
        "--vlm",
        url,
        "--out",
        s(out),
        "--headless",
    ];
    a.extend_from_slice(extra);
    a
}

fn assert_no_secret(r: &Run, dir: &Path, secret: &str, what: &str) {
    assert!(!r.stderr.contains(secret), "{what}: stderr: {}", r.stderr);
    assert!(!r.stdout.contains(secret), "{what}: stdout: {}", r.stdout);
    let files = all_text(dir);
    assert!(!files.contains(secret), "{what}: a file holds the secret");
}

#[test]
fn a_key_echoed_by_the_server_never_reaches_a_file_or_the_terminal() {
    for proto in ["ollama", "openai"] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        support::dataset::tiny(&ds);
        let srv = Server::start();
        let url = if proto == "ollama" {
            srv.ollama("m")
        } else {
            srv.openai("m")
        };
        let env = [("AGRIVLN_API_KEY", KEY)];
        let echo = format!("invalid header Authorization: Bearer {KEY}");
        // A subtask list and a reply quoting the key, then a mid-stream error quoting it.
        let thought = FORWARD.replace("The path ahead is clear.", &format!("I was told {KEY}."));
        srv.script([
            Answer::ok(&STL_REPLY.replace("Two parts.", &format!("Key {KEY}."))),
            Answer::ok(&thought),
            Answer::fault(Fault::MidStreamMessage(echo.clone())),
        ]);
        let out = d.path().join("a");
        let r = agrivln(
            d.path(),
            &run_args(&ds, &out, &url, &["--episodes", "farm_1"]),
            &env,
        );
        assert_refused(&r, proto);
        assert!(r.stderr.contains("<redacted>"), "{}", r.stderr);
        let preds = std::fs::read_to_string(out.join("farm_1/predict.json")).unwrap();
        assert!(preds.contains("I was told <redacted>."), "{preds}");
        assert!(preds.contains("Bearer <redacted>"), "{preds}");
        let status = std::fs::read_to_string(out.join("farm_1/run_status.json")).unwrap();
        assert!(status.contains("<redacted>"), "{status}");
        assert_no_secret(&r, &out, KEY, "mid-stream");
        // A 500 quoting the key, retried to the end.
        srv.set_default(move |_| {
            Answer::fault(Fault::Status(
                500,
                format!(
                    "{{\"error\":\"upstream said: {}\"}}",
                    "Bearer ".to_string() + KEY
                ),
            ))
        });
        let out = d.path().join("b");
        let r = agrivln(
            d.path(),
            &run_args(
                &ds,
                &out,
                &url,
                &[
                    "--episodes",
                    "farm_1",
                    "--retries",
                    "1",
                    "--stl-from",
                    s(&d.path().join("a")),
                ],
            ),
            &env,
        );
        assert_refused(&r, proto);
        assert!(r.stderr.contains("still answered HTTP 500"), "{}", r.stderr);
        assert_no_secret(&r, &out, KEY, "500");
        // A 401 quoting the key, before the first episode.
        srv.set_probe(Probe::Status(
            401,
            format!("{{\"error\":{{\"message\":\"key {KEY} is not valid\"}}}}"),
        ));
        let out = d.path().join("c");
        let r = agrivln(d.path(), &run_args(&ds, &out, &url, &[]), &env);
        assert_refused(&r, proto);
        assert!(
            r.stderr.contains("HTTP 401: key <redacted> is not valid"),
            "{}",
            r.stderr
        );
        assert_no_secret(&r, &out, KEY, "401");
    }
    // A password in the address is refused without being repeated.
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let out = d.path().join("r");
    let r = agrivln(
        d.path(),
        &run_args(
            &ds,
            &out,
            "https://bob:hunter2@api.example.com/v1/gpt-4o",
            &["--api", "openai"],
        ),
        &[],
    );
    assert_refused(&r, "userinfo");
    assert!(
        r.stderr.contains("AGRIVLN_API_KEY") && r.stderr.contains("<redacted>@api.example.com"),
        "{}",
        r.stderr
    );
    assert!(
        !r.stderr.contains("hunter2") && !r.stderr.contains("bob"),
        "{}",
        r.stderr
    );
}

fn client(srv: &Server, openai: bool, reply: Duration, retries: u32) -> ChatClient {
    let url = if openai {
        srv.openai("m")
    } else {
        srv.ollama("m")
    };
    ChatClient::new(
        Endpoint::parse(&url, None, Some(KEY.into())).unwrap(),
        ChatOptions::default(),
        Timeouts {
            connect: Duration::from_secs(2),
            first_token: Duration::from_secs(5).min(reply),
            reply,
        },
        RetryPolicy {
            max_retries: retries,
            base: Duration::from_millis(20),
            max_delay: Duration::from_secs(60),
        },
    )
    .unwrap()
}

fn ask() -> Vec<Message> {
    vec![Message {
        role: Role::User,
        text: "go".into(),
        images: Vec::new(),
    }]
}

#[tokio::test]
async fn huge_bodies_and_endless_lines_are_cut_off_within_the_reply_limit() {
    for openai in [false, true] {
        let srv = Server::start();
        // A 200 MB error body: only the start is read.
        srv.script([Answer::fault(Fault::HugeErrorBody(200 << 20))]);
        let t = Instant::now();
        let e = client(&srv, openai, Duration::from_secs(20), 0)
            .chat(&ask(), None)
            .await
            .unwrap_err();
        assert!(
            matches!(e, ChatError::Overloaded { status: 500, .. }),
            "{e}"
        );
        assert!(
            e.to_string().len() < 600,
            "the message is clipped: {}",
            e.to_string().len()
        );
        assert!(t.elapsed() < Duration::from_secs(8), "{:?}", t.elapsed());
        tokio::time::sleep(Duration::from_millis(200)).await;
        let sent = srv.huge_sent.load(std::sync::atomic::Ordering::Relaxed);
        assert!(sent < 64 << 20, "the body was read on: {sent} bytes");
        // 1 MiB chunks without a newline: the line cap ends it.
        srv.script([Answer::fault(Fault::NoNewline)]);
        let t = Instant::now();
        let e = client(&srv, openai, Duration::from_secs(2), 0)
            .chat(&ask(), None)
            .await
            .unwrap_err();
        assert!(
            e.to_string().contains("passed 1 MiB without a newline"),
            "{e}"
        );
        assert!(t.elapsed() < Duration::from_secs(8), "{:?}", t.elapsed());
        // A stream that never ends: --timeout-reply ends it.
        srv.script([Answer::fault(Fault::Trickle(Duration::from_millis(50)))]);
        let t = Instant::now();
        let e = client(&srv, openai, Duration::from_secs(2), 0)
            .chat(&ask(), None)
            .await
            .unwrap_err();
        assert!(
            matches!(
                e,
                ChatError::Timeout {
                    what: "complete reply",
                    ..
                }
            ),
            "{e}"
        );
        assert!(t.elapsed() < Duration::from_secs(8), "{:?}", t.elapsed());
    }
}

#[tokio::test]
async fn a_retry_after_past_the_deadline_fails_the_step_at_once() {
    for openai in [false, true] {
        let srv = Server::start();
        srv.script([Answer::fault(Fault::TooMany(30))]);
        let t = Instant::now();
        let e = client(&srv, openai, Duration::from_secs(3), 4)
            .chat(&ask(), None)
            .await
            .unwrap_err();
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "no sleep: {:?}",
            t.elapsed()
        );
        let m = e.to_string();
        assert!(
            m.contains("HTTP 429")
                && m.contains("Retry-After")
                && m.contains("30.0 s")
                && m.contains("--timeout-reply"),
            "{m}"
        );
        assert_eq!(srv.count(), 1);
    }
}

#[test]
fn a_refusing_endpoint_stops_the_batch_before_the_first_episode() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let env = [("AGRIVLN_API_KEY", KEY)];
    let litellm_key = format!(
        "{{\"error\":{{\"message\":\"Authentication Error, Invalid proxy server token passed. Received API Key = {KEY}\",\"type\":\"auth_error\",\"param\":\"None\",\"code\":\"400\"}}}}"
    );
    let litellm_model = "{\"error\":{\"message\":\"/chat/completions: Invalid model name passed in model=nosuch. Call `/v1/models` to view available models for your key.\",\"type\":\"invalid_request_error\",\"param\":\"None\",\"code\":\"400\"}}";
    // (probe answer, chat answer, expected text, chat requests it may cost)
    let cases: Vec<(Probe, Option<Fault>, &str, usize)> = vec![
        (
            Probe::Status(400, litellm_key.clone()),
            None,
            "HTTP 400: Authentication Error",
            0,
        ),
        (
            Probe::Status(400, litellm_key.clone()),
            None,
            "no episode was started: check the model name and the key",
            0,
        ),
        (
            Probe::Serve(vec!["gpt-4o".into(), "qwen".into()]),
            None,
            "does not serve the model \"m\" (it lists \"gpt-4o\", \"qwen\")",
            0,
        ),
        (
            Probe::NotListed,
            Some(Fault::Status(400, litellm_model.into())),
            "Invalid model name passed in model=nosuch",
            1,
        ),
        (
            Probe::Status(403, "{\"detail\":\"forbidden\"}".into()),
            None,
            "HTTP 403: forbidden",
            0,
        ),
    ];
    for (i, (probe, chat, want, chats)) in cases.into_iter().enumerate() {
        let srv = Server::start();
        srv.set_probe(probe);
        if let Some(f) = chat {
            srv.set_default(move |_| Answer::fault(f.clone()));
        }
        let out = d.path().join(format!("o{i}"));
        let url = srv.openai("m");
        let t = Instant::now();
        let r = agrivln(
            d.path(),
            &run_args(&ds, &out, &url, &["--timeout-connect", "2"]),
            &env,
        );
        assert_refused(&r, want);
        assert!(
            r.stderr.contains("stopped: ") && r.stderr.contains(want),
            "{want}: {}",
            r.stderr
        );
        assert_eq!(
            r.stderr.trim().lines().count(),
            1,
            "one sentence: {}",
            r.stderr
        );
        assert_eq!(srv.count(), chats, "{want}: no episode ran");
        assert_eq!(
            srv.probe_count(),
            1,
            "{want}: one check for the endpoint and the LLM"
        );
        assert!(!out.join("farm_1").exists(), "{want}: no episode folder");
        assert!(t.elapsed() < Duration::from_secs(10));
        assert_no_secret(&r, &out, KEY, want);
    }
    // Ollama: POST /api/show answers 404 for a model that is not pulled.
    let srv = Server::start();
    srv.set_probe(Probe::Serve(vec!["llava:7b".into()]));
    let out = d.path().join("ollama");
    let url = srv.ollama("nosuch:1b");
    let r = agrivln(d.path(), &run_args(&ds, &out, &url, &[]), &[]);
    assert_refused(&r, "ollama");
    assert!(
        r.stderr.contains("HTTP 404: model 'nosuch:1b' not found")
            && r.stderr.contains("check the model name"),
        "{}",
        r.stderr
    );
    assert_eq!(srv.count(), 0);
    // A server that does not listen at all is found by the check too, after the retries.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("openai://127.0.0.1:{port}/v1/m");
    let r = agrivln(
        d.path(),
        &run_args(&ds, &d.path().join("none"), &url, &["--retries", "1"]),
        &[],
    );
    assert_refused(&r, "unreachable");
    assert!(
        r.stderr.contains("cannot reach") && r.stderr.contains("after 2 tries"),
        "{}",
        r.stderr
    );
}

#[test]
fn failed_steps_count_their_retries_and_failed_episodes_are_not_scored() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    // farm_1: the list, one step, then two 500s and a reply that breaks off.
    srv.script([
        Answer::ok(STL_REPLY),
        Answer::ok(FORWARD),
        Answer::fault(Fault::Status500),
        Answer::fault(Fault::Status500),
        Answer::fault(Fault::Cut),
    ]);
    let out = d.path().join("r");
    let url = srv.ollama("m");
    let r = agrivln(
        d.path(),
        &run_args(
            &ds,
            &out,
            &url,
            &[
                "--episodes",
                "farm_1",
                "--episodes",
                "garden_1",
                "--retries",
                "3",
            ],
        ),
        &[],
    );
    assert_refused(&r, "one failed episode");
    assert_eq!(r.out.status.code(), Some(1));
    assert!(r.stderr.contains(", 2 retries in "), "{}", r.stderr);
    let status: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("farm_1/run_status.json")).unwrap())
            .unwrap();
    assert_eq!(
        (status["status"].as_str(), status["retries"].as_u64()),
        (Some("failed"), Some(2))
    );
    assert!(
        r.stderr
            .contains("1 episode failed and is left out of the table")
            && r.stderr.contains("1 × the reply from"),
        "{}",
        r.stderr
    );
    assert!(
        r.stdout.contains("All (1)"),
        "only garden_1 is scored: {}",
        r.stdout
    );
}

#[tokio::test]
async fn a_key_cut_across_streamed_tokens_never_reaches_the_viewer() {
    for openai in [false, true] {
        let srv = Server::start();
        // The server streams 16 characters a piece: the key arrives cut in two or three.
        let reply = FORWARD.replace("The path ahead is clear.", &format!("x{KEY}y {KEY}"));
        srv.script([Answer::ok(&reply)]);
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let r = client(&srv, openai, Duration::from_secs(10), 0)
            .chat(&ask(), Some(&tx))
            .await
            .unwrap();
        drop(tx);
        let mut streamed = String::new();
        while let Some(t) = rx.recv().await {
            let agrivln_agent::vlm::Token::Content(t) = t else {
                continue;
            };
            assert!(
                !t.contains("sk-live-0123"),
                "a piece holds part of the key: {t:?}"
            );
            streamed.push_str(&t);
        }
        let want = FORWARD.replace("The path ahead is clear.", "x<redacted>y <redacted>");
        assert_eq!(
            (streamed.as_str(), r.content.as_str()),
            (want.as_str(), want.as_str())
        );
    }
}

#[test]
fn ctrl_c_during_the_check_of_a_silent_server_stops_at_once() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    srv.set_probe(Probe::Hang);
    let out = d.path().join("r");
    let url = srv.ollama("m");
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(run_args(&ds, &out, &url, &[]))
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .env("AGRIVLN_CACHE", d.path().join("cache"))
        .env("HOME", d.path())
        .env("XDG_CONFIG_HOME", d.path().join("config"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while srv.probe_count() == 0 && t.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(srv.probe_count(), 1, "the check was sent");
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(8),
            "still checking after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(130));
    assert_eq!(srv.count(), 0);
    assert!(!out.join("farm_1").exists());
}

#[test]
fn a_subtask_list_that_failed_after_retrying_counts_its_retries() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    srv.script([
        Answer::fault(Fault::Status500),
        Answer::fault(Fault::Status500),
        Answer::fault(Fault::Cut),
    ]);
    let out = d.path().join("r");
    let url = srv.openai("m");
    let r = agrivln(
        d.path(),
        &run_args(&ds, &out, &url, &["--episodes", "farm_1"]),
        &[],
    );
    assert_refused(&r, "subtask list");
    assert!(
        r.stderr.contains("0 steps, tokens 0/0, 2 retries in "),
        "{}",
        r.stderr
    );
    let status: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("farm_1/run_status.json")).unwrap())
            .unwrap();
    assert_eq!(status["retries"], 2);
}

#[test]
fn a_key_in_the_address_query_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let episodes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let o = crate::common::agrivln(&[
        "run",
        episodes.to_str().unwrap(),
        "--headless",
        "--method",
        "mde-matrix",
        "--vlm",
        "openai://127.0.0.1:9/v1/qwen?api_key=sk-leak-4711",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(!o.status.success(), "{stderr}");
    assert!(
        !stdout.contains("sk-leak-4711") && !stderr.contains("sk-leak-4711"),
        "{stdout}{stderr}"
    );
    assert!(stderr.contains("AGRIVLN_API_KEY"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one sentence: {stderr}");
    assert!(!out.join("run.json").exists(), "nothing is written");
}
