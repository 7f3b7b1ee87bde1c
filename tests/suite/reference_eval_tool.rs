//! `tools/check_reference_eval.py` exits 1 on any difference between the reference's files and
//! agrivln's, the one newline agrivln ends its files with aside (docs/commands.md,
//! "Protocols"). The reference here is a stand-in `mde_agrivln.evaluate` whose `evaluate()`
//! lets agrivln score the episode and then writes its files back in one of three ways: as
//! json.dump would (no final newline: no difference), with one newline too many, or with the
//! same values spaced differently (both differences in bytes only, which must fail the check).
//!
//! Needs python3; without it the test says so and passes (AGRIVLN_TEST_REQUIRE makes it fail).

use std::path::Path;
use std::process::{Command, Output};

const STAND_IN: &str = r#"
import json, os, subprocess, time

def evaluate(run, place, eid):
    out = os.path.join("runs", run, f"{place}_{eid}")
    if not os.path.exists(os.path.join(out, "evaluate.json")):
        subprocess.run([os.environ["AGRIVLN_BIN"], "eval", "--dataset", "dataset", "--run",
                        os.path.join("runs", run), "--write-evaluate", "--protocol", "a2a"],
                       check=True, capture_output=True)
    mode = os.environ["STAND_IN_MODE"]
    for f in ("evaluate.json", "predict.json"):
        p = os.path.join(out, f)
        with open(p, "rb") as r:
            b = r.read().rstrip(b"\n")
        if mode == "extra-newline":
            b += b"\n\n"
        elif mode == "spaced" and f == "evaluate.json":
            b = json.dumps(json.loads(b), indent=1).encode()
        with open(p, "wb") as w:
            w.write(b)
"#;

fn check(reference: &Path, mode: &str) -> Output {
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/check_reference_eval.py");
    let mut c = Command::new("python3");
    crate::common::isolate(&mut c);
    c.arg(tool)
        .args(["--reference", reference.to_str().unwrap()])
        .args(["--agrivln", env!("CARGO_BIN_EXE_agrivln")])
        .args(["--episodes", "12", "--seed", "3"])
        .env("AGRIVLN_BIN", env!("CARGO_BIN_EXE_agrivln"))
        .env("STAND_IN_MODE", mode);
    c.output().expect("run python3")
}

#[test]
fn check_reference_eval_fails_on_any_byte_but_the_final_newline() {
    let python = Command::new("python3")
        .args(["-c", "import json"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !python {
        crate::common::skipped(
            "python3",
            "no python3, so tools/check_reference_eval.py was not checked",
        );
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let pkg = d.path().join("mde_agrivln");
    std::fs::create_dir(&pkg).unwrap();
    std::fs::write(pkg.join("__init__.py"), "").unwrap();
    std::fs::write(pkg.join("evaluate.py"), STAND_IN).unwrap();

    let text = |o: &Output| {
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    };
    let same = check(d.path(), "json.dump");
    assert_eq!(same.status.code(), Some(0), "{}", text(&same));
    assert!(
        text(&same).contains("byte for byte but the final newline: 12 of 12"),
        "{}",
        text(&same)
    );
    for mode in ["extra-newline", "spaced"] {
        let o = check(d.path(), mode);
        assert_eq!(o.status.code(), Some(1), "{mode}: {}", text(&o));
        assert!(text(&o).contains("bytes differ"), "{mode}: {}", text(&o));
    }
}
