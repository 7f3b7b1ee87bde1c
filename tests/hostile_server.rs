//! Hostile model servers and hostile numbers: every case runs the real binary (or the chat
//! client) against a real HTTP server on 127.0.0.1 and asserts a non-zero exit that is not a
//! panic, one sentence naming the flag, URL or file, and no secret anywhere.

mod support;

use std::path::Path;
use std::process::{Command, Output};
#[allow(unused_imports)]
use std::time::{Duration, Instant};

#[allow(unused_imports)]
use support::vlm_server::{Answer, FORWARD, Fault, Server};

#[allow(dead_code)]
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
        (&["--temperature", "nan"], "--temperature", "0 to 2"),
        (&["--temperature=-1"], "--temperature", "0 to 2"),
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
