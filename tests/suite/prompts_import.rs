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
        let _ = writeln!(
            std::io::stderr(),
            "note: no python3; the prompts import test is skipped"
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
    // is what the fixture's get_user_prompt builds from the same list and matrix.
    let system = python("decide.get_system_prompt('matrix', [16, 9])", &json!(null));
    let steps: Vec<_> = requests
        .iter()
        .filter(|r| r.body["model"] == "vlm")
        .collect();
    assert!(steps.len() >= 15, "{} steps", steps.len());
    for r in &steps {
        assert_eq!(r.body["options"]["temperature"], 1e-4);
        assert_eq!(content(r, 0), system);
        let user = content(r, 1);
        let args = json!({"list": between(&user, "subtask_list"), "matrix": between(&user, "depth_matrix")});
        let theirs = python(
            "decide.get_user_prompt(args['list'], args['matrix'], 'matrix')",
            &args,
        );
        assert_eq!(
            user, theirs,
            "the user prompt differs from the reference function's"
        );
        assert_eq!(args["matrix"].as_array().unwrap().len(), 9);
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
