//! `agrivln prompts import` on a stand-in for a reference checkout (tests/fixtures/ref_prompts,
//! the project's own texts in the reference's shape), then a run with the imported folder
//! against the test server: every system and user text the server receives must be exactly
//! what the fixture's own Python functions build for the same subtask list and matrix.
//! Needs python3 (the import runs the checkout's code); without it the tests say so and pass.

use crate::support;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::{Value, json};
use support::vlm_server::Server;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ref_prompts")
}

fn have_python() -> bool {
    let ok = Command::new("python3")
        .arg("-c")
        .arg("import json")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        crate::common::skipped(
            "python3",
            "no python3, so a prompts import test did not run",
        );
    }
    ok
}

fn agrivln(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", dir.join("cache"))
        .env("HOME", dir)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs one of the fixture's functions in python3: `call` is a Python expression over
/// `decide`, `STL`, and `args` (the JSON given).
fn python(call: &str, args: &Value) -> String {
    let script = format!(
        "import sys, json, types\n\
         sys.modules['ollama'] = types.ModuleType('ollama')\n\
         np = types.ModuleType('numpy'); sys.modules.setdefault('numpy', np)\n\
         sys.path.insert(0, {root:?})\n\
         from mde_agrivln import decide\n\
         args = json.loads(sys.stdin.read())\n\
         sys.stdout.write({call})\n",
        root = fixture().display().to_string()
    );
    let mut child = Command::new("python3")
        .arg("-c")
        .arg(script)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(args.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    text(&out.stdout)
}

/// The JSON between `<tag>` and `</tag>` in a prompt.
fn between(s: &str, tag: &str) -> Value {
    let open = format!("<{tag}>");
    let close = format!("</{tag}>");
    let a = s.find(&open).unwrap() + open.len();
    let b = s.find(&close).unwrap();
    // The matrix rows end in "," (Python's own layout): drop them to parse as JSON.
    let inner = s[a..b].replace(",\n]", "\n]");
    serde_json::from_str(&inner).unwrap_or_else(|e| panic!("{e}: {inner}"))
}

#[test]
fn imported_prompts_are_sent_byte_for_byte() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let prompts = dir.path().join("prompts");
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            prompts.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("wrote 10 templates"),
        "{}",
        text(&o.stderr)
    );

    // A one-episode dataset with depth in the reference layout (metres, no meta.json).
    let ds = dir.path().join("ds");
    support::dataset::tiny(&ds);
    for e in ["farm_2", "garden_1"] {
        std::fs::remove_dir_all(ds.join(e)).unwrap();
    }
    let depth = dir.path().join("depth");
    for k in agrivln_core::episode::episode::step_keys(3.0) {
        let a = ndarray::Array2::from_shape_fn((360, 640), |(y, x)| {
            0.3 + (y as f32) * 0.01 + (x as f32) * 0.003
        });
        agrivln_depth::npz::write_depth(&depth.join("farm_1").join(format!("frame_{k}.npz")), &a)
            .unwrap();
    }
    let server = Server::start();
    let run = dir.path().join("run");
    let o = agrivln(
        dir.path(),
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
            "--prompts",
            prompts.to_str().unwrap(),
            "--vlm",
            &server.ollama("vlm"),
            "--llm",
            &server.ollama("llm"),
            "--headless",
            "--out",
            run.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let requests = server.requests.lock().unwrap().clone();
    assert!(requests.len() > 3, "{} requests", requests.len());
    let content = |r: &support::vlm_server::Request, i: usize| -> String {
        r.body["messages"][i]["content"]
            .as_str()
            .unwrap()
            .to_string()
    };

    // The subtask list request: the fixture's STL() texts, the instruction filled in.
    let stl = requests.iter().find(|r| r.body["model"] == "llm").unwrap();
    let instruction = "Walk to the gate and stop there.";
    assert_eq!(
        content(stl, 0),
        std::fs::read_to_string(prompts.join("stl_system.txt")).unwrap()
    );
    assert_eq!(
        content(stl, 1),
        format!("<instruction> {instruction} </instruction>")
    );
    assert!(content(stl, 0).starts_with("\n   Fixture subtask-list prompt"));
    // As the reference: no sampling options for the subtask-list LLM (the server's own);
    // the paper's 1e-4 for the VLM.
    assert!(stl.body.get("options").is_none(), "{}", stl.body);

    // Every step: the system prompt is the fixture's for a 16×9 matrix, and the user prompt
    // is what the fixture's get_user_prompt builds from a list and a matrix made here, not
    // read back from what was sent: the LLM's list as the server gave it with the states
    // the reference's rules give (every subtask pending at 0'0; the first reply moves NO.1
    // to doing, the later ones ask for the same change and, as in the reference, change
    // nothing), and the matrix sampled from the depth written above at the reference's
    // pixels (every 40th from the 20th), rounded by Python's own `round(v, 2)`.
    let system = python("decide.get_system_prompt('matrix', [16, 9])", &json!(null));
    let llm_list: Value = between(support::vlm_server::STL_REPLY, "subtask_list");
    let list_at = |step: usize| -> Value {
        let mut l = llm_list.clone();
        for (i, s) in l.as_array_mut().unwrap().iter_mut().enumerate() {
            let state = if i == 0 && step > 0 {
                "doing"
            } else {
                "pending"
            };
            s.as_object_mut()
                .unwrap()
                .insert("state".into(), json!(state));
        }
        l
    };
    let raw: Vec<Vec<f64>> = (20..360)
        .step_by(40)
        .map(|y| {
            (20..640)
                .step_by(40)
                .map(|x| f64::from(0.3 + (y as f32) * 0.01 + (x as f32) * 0.003))
                .collect()
        })
        .collect();
    let steps: Vec<_> = requests
        .iter()
        .filter(|r| r.body["model"] == "vlm")
        .collect();
    assert!(steps.len() >= 15, "{} steps", steps.len());
    for (i, r) in steps.iter().enumerate() {
        assert_eq!(r.body["options"]["temperature"], 1e-4);
        assert_eq!(content(r, 0), system);
        let user = content(r, 1);
        let args = json!({"list": list_at(i), "raw": raw});
        let theirs = python(
            "decide.get_user_prompt(args['list'], [[round(v, 2) for v in row] for row in args['raw']], 'matrix')",
            &args,
        );
        assert_eq!(
            user, theirs,
            "step {i}: the user prompt differs from the reference function's"
        );
    }
}

#[test]
fn a_folder_that_is_not_a_checkout_or_lacks_the_functions_is_one_sentence() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            dir.path().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("no mde_agrivln/decide.py here"),
        "{}",
        text(&o.stderr)
    );

    let pkg = dir.path().join("ref/mde_agrivln");
    std::fs::create_dir_all(&pkg).unwrap();
    std::fs::write(pkg.join("__init__.py"), "").unwrap();
    std::fs::write(
        pkg.join("decide.py"),
        "def get_user_prompt(a, b, c):\n   return ''\n",
    )
    .unwrap();
    std::fs::write(pkg.join("STL.py"), "def STL(a, b, c, d):\n   return True\n").unwrap();
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            dir.path().join("ref").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let e = text(&o.stderr);
    assert!(
        !o.status.success() && e.contains("has no function get_system_prompt"),
        "{e}"
    );
    assert!(!e.contains("panicked") && !out.exists());

    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--python",
            "/nonexistent/python3",
        ],
    );
    let e = text(&o.stderr);
    assert!(
        !o.status.success() && e.contains("/nonexistent/python3 not found"),
        "{e}"
    );

    // A second import into the same folder needs --force.
    assert!(
        agrivln(
            dir.path(),
            &[
                "prompts",
                "import",
                fixture().to_str().unwrap(),
                "--out",
                out.to_str().unwrap()
            ]
        )
        .status
        .success()
    );
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(
        !o.status.success() && text(&o.stderr).contains("pass --force"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn llm_temperature_is_sent_only_when_given() {
    let dir = tempfile::tempdir().unwrap();
    let ds = dir.path().join("ds");
    support::dataset::tiny(&ds);
    let server = Server::start();
    for (extra, want) in [(None, None), (Some("0.5"), Some(0.5))] {
        let out = dir
            .path()
            .join(format!("run-{}", extra.unwrap_or("default")));
        let mut args = vec![
            "run".to_string(),
            ds.display().to_string(),
            "--method".into(),
            "fixed".into(),
            "--episodes".into(),
            "farm_1".into(),
            "--llm".into(),
            server.openai("llm"),
            "--headless".into(),
            "--out".into(),
            out.display().to_string(),
        ];
        if let Some(t) = extra {
            args.extend(["--llm-temperature".into(), t.into()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = agrivln(dir.path(), &args);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let body = server.requests.lock().unwrap().last().unwrap().body.clone();
        assert!(text(body.to_string().as_bytes()).contains("<instruction>"));
        assert_eq!(
            body.get("temperature").and_then(Value::as_f64),
            want,
            "{body}"
        );
        let manifest: Value =
            serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(manifest["llm_temperature"].as_f64(), want);
    }
}

#[test]
fn an_import_that_cannot_write_one_template_writes_none() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    // A folder where one template should go: that file cannot be written.
    std::fs::create_dir_all(out.join("stl_user.txt")).unwrap();
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ],
    );
    let e = text(&o.stderr);
    assert!(
        !o.status.success() && e.contains("stl_user.txt") && e.contains("nothing was written"),
        "{e}"
    );
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["stl_user.txt"],
        "only the folder that was there is left"
    );
}

/// A copy of the fixture checkout with `edit` applied to one of its files.
fn variant(dir: &Path, name: &str, file: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let root = dir.join(name);
    let pkg = root.join("mde_agrivln");
    std::fs::create_dir_all(&pkg).unwrap();
    for f in ["__init__.py", "decide.py", "STL.py", "read_depth.py"] {
        let text = std::fs::read_to_string(fixture().join("mde_agrivln").join(f)).unwrap();
        let text = if f == file { edit(text) } else { text };
        std::fs::write(pkg.join(f), text).unwrap();
    }
    root
}

#[test]
fn a_checkout_that_misbehaves_is_named_in_one_sentence() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let import = |root: &Path| {
        agrivln(
            dir.path(),
            &[
                "prompts",
                "import",
                root.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--force",
            ],
        )
    };
    let nonstr = variant(dir.path(), "nonstr", "decide.py", |t| {
        t.replace("   return user_prompt", "   return 42")
    });
    let e = text(&import(&nonstr).stderr);
    assert!(
        e.contains("get_user_prompt returned int for matrix, not a string"),
        "{e}"
    );
    let exits = variant(dir.path(), "exits", "__init__.py", |_| {
        "raise SystemExit(0)\n".into()
    });
    let e = text(&import(&exits).stderr);
    assert!(e.contains("the code exited (SystemExit 0)"), "{e}");
    // Megabytes of chatter on stderr and some on stdout must neither block nor break it.
    let loud = variant(dir.path(), "loud", "STL.py", |t| {
        t.replace(
            "def STL(my_model, exp, place, id):\n",
            "def STL(my_model, exp, place, id):\n   import sys\n   sys.stderr.write('y' * 20000000)\n   print('chatty')\n",
        )
    });
    let o = import(&loud);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 10);
}

/// Runs the binary, killing it (and failing) if it has not ended within `secs`: a hang is a
/// test failure, not a test that never ends.
fn agrivln_within(dir: &Path, args: &[&str], secs: u64) -> (Output, std::time::Duration) {
    let start = std::time::Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", dir.join("cache"))
        .env("HOME", dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() >= secs {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "agrivln {args:?} still running after {secs} s: {}",
                text(&o.stderr)
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    (child.wait_with_output().unwrap(), start.elapsed())
}

/// Whether process `pid` has ended (gone, or a zombie nobody has reaped yet).
fn ended(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        // "PID (comm) STATE …": the state follows the last ')'.
        Ok(s) => s
            .rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with(['Z', 'X'])),
    }
}

/// A checkout whose decide.py first starts `sleep` (recording its id in `pids`), then runs
/// `then`: the helper inherits the checkout's standard output and error.
fn with_helper(dir: &Path, name: &str, pids: &Path, then: &str) -> PathBuf {
    let pids = pids.display().to_string();
    let then = then.to_string();
    variant(dir, name, "decide.py", move |t| {
        format!(
            "import subprocess as _sp, time as _time\n\
             _p = _sp.Popen(['sleep', '120'])\n\
             open({pids:?}, 'a').write('%d\\n' % _p.pid)\n\
             {then}\n{t}"
        )
    })
}

fn helper_pids(pids: &Path) -> Vec<u32> {
    let ids: Vec<u32> = std::fs::read_to_string(pids)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert!(!ids.is_empty());
    ids
}

#[test]
fn a_checkout_whose_helper_keeps_its_output_open_neither_hangs_nor_leaves_it_running() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    // The checkout's code is done at once, but a process it started lives on holding the
    // pipes: the import ends with its Python, and the helper with it.
    let pids = dir.path().join("pids-done");
    let root = with_helper(dir.path(), "lingers", &pids, "");
    let (o, took) = agrivln_within(
        dir.path(),
        &[
            "prompts",
            "import",
            root.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        40,
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(took.as_secs() < 30, "took {took:?}");
    for pid in helper_pids(&pids) {
        assert!(ended(pid), "the checkout's helper {pid} is still running");
    }

    // The checkout's code itself never ends: stopped at the deadline, helper included, with
    // a sentence naming the checkout and the limit.
    let pids = dir.path().join("pids-stuck");
    let root = with_helper(dir.path(), "stuck", &pids, "_time.sleep(600)");
    let (o, took) = agrivln_within(
        dir.path(),
        &[
            "prompts",
            "import",
            root.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
            "--time-limit",
            "2",
        ],
        40,
    );
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(took.as_secs() < 30, "took {took:?}");
    let last = e.lines().last().unwrap();
    assert!(
        last.starts_with(&format!("error: {}", root.display()))
            && last.contains("still running after 2 s")
            && last.contains("every process it started were stopped")
            && last.contains("--time-limit"),
        "{e}"
    );
    for pid in helper_pids(&pids) {
        assert!(ended(pid), "the checkout's helper {pid} is still running");
    }
}

#[test]
fn output_past_the_limit_stops_the_checkout_at_once() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A Python that floods its standard output and then waits: it is stopped when the limit
    // is passed, not drained until the deadline.
    let python = dir.path().join("python-flood");
    std::fs::write(
        &python,
        "#!/bin/sh\nexec python3 -c 'import sys, time\nsys.stdout.write(\"x\" * (20 << 20))\nsys.stdout.flush()\ntime.sleep(600)'\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&python, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = dir.path().join("p");
    let (o, took) = agrivln_within(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--python",
            python.to_str().unwrap(),
        ],
        40,
    );
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(took.as_secs() < 30, "took {took:?}");
    assert!(
        e.contains("printed more than 16 MiB on standard output") && e.contains("stopped"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn every_import_says_whose_code_it_runs() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = agrivln(
        dir.path(),
        &[
            "prompts",
            "import",
            fixture().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let e = text(&o.stderr);
    assert!(o.status.success(), "{e}");
    let first = e.lines().next().unwrap();
    assert_eq!(
        first,
        format!(
            "agrivln: running {}'s own Python code (python3, importing mde_agrivln.decide and mde_agrivln.STL and calling their functions) to read its prompts; it runs with your permissions, for at most 60 s",
            fixture().display()
        )
    );
    // Before any code runs, the help says the same, without words that suggest a sandbox.
    let o = agrivln(dir.path(), &["prompts", "import", "--help"]);
    let help = text(&o.stdout);
    assert!(
        help.contains("This runs REF_DIR's own Python code")
            && help.contains("with your permissions")
            && help.contains("--time-limit"),
        "{help}"
    );
    assert!(!help.contains("private temporary folder"), "{help}");
}

#[test]
fn a_checkout_that_reads_input_or_breaks_is_quoted_not_called_not_the_prompts() {
    if !have_python() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let import = |root: &Path| {
        let o = agrivln(
            dir.path(),
            &[
                "prompts",
                "import",
                root.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(1));
        let e = text(&o.stderr);
        assert!(!e.contains("something other than the prompts"), "{e}");
        e.lines().last().unwrap().to_string()
    };
    // input() prints its prompt on standard output and then meets the empty input.
    let asks = variant(dir.path(), "asks", "decide.py", |t| {
        format!("_model = input('Which model? ')\n{t}")
    });
    let e = import(&asks);
    assert!(
        e.contains("EOFError") && e.contains("reads its standard input"),
        "{e}"
    );
    // Writing on descriptor 1 directly, then dying: the last line of standard error, its
    // escape sequences shown rather than sent.
    let dies = variant(dir.path(), "dies", "decide.py", |t| {
        format!(
            "import os as _os, sys as _sys\n_os.write(1, b'{{not json')\n\
             _sys.stderr.write('first\\nRuntimeError: no GPU \\x1b[31mfound\\n\\n')\n\
             _sys.stderr.flush()\n_os._exit(3)\n{t}"
        )
    });
    let e = import(&dies);
    assert!(
        e.contains(&format!(
            "python3 failed on {}",
            dir.path().join("dies").display()
        )) && e.contains("exit status: 3")
            && e.ends_with("RuntimeError: no GPU ␛[31mfound"),
        "{e}"
    );
    assert!(!e.contains('\x1b'), "{e:?}");
    assert!(!out.exists());
}
