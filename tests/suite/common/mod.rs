//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The committed A2A fixture: `dataset/` and `runs/demo-run/`.
pub fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/a2a")
}

/// A private copy of the fixture (tests that write into runs use it).
pub fn fixture_copy() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&fixture(), dir.path());
    dir
}

/// Copies a folder tree.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// A home of the test binary's own: no test reads the developer's key map or theme
/// (`~/.config/agrivln`) or writes into their cache (`~/.cache/agrivln`).
pub fn sandbox() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("sandbox-home")
}

/// Points HOME, the XDG folders and AGRIVLN_CACHE into [`sandbox`] (a test that wants its
/// own cache sets AGRIVLN_CACHE after this).
pub fn isolate(c: &mut Command) -> &mut Command {
    let home = sandbox();
    c.env("HOME", &home)
        .env("XDG_CONFIG_HOME", home.join(".config"))
        .env("XDG_CACHE_HOME", home.join(".cache"))
        .env("AGRIVLN_CACHE", home.join(".cache/agrivln"))
}

/// The same as `env` assignments for a shell command line (tmux sessions).
pub fn isolated_env_prefix() -> String {
    let home = sandbox();
    format!(
        "env HOME='{0}' XDG_CONFIG_HOME='{0}/.config' XDG_CACHE_HOME='{0}/.cache' AGRIVLN_CACHE='{0}/.cache/agrivln'",
        home.display()
    )
}

/// Runs the binary with its own ground-truth cache folder.
pub fn agrivln_in_cache(args: &[&str], cache: &Path) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    isolate(&mut c);
    c.args(args).env("AGRIVLN_CACHE", cache);
    c.output().expect("run agrivln")
}

/// Runs the binary.
pub fn agrivln(args: &[&str]) -> Output {
    isolate(&mut Command::new(env!("CARGO_BIN_EXE_agrivln")))
        .args(args)
        .output()
        .expect("run agrivln")
}

/// stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A small JPEG of the given size.
pub fn jpeg(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut out, image::ImageFormat::Jpeg)
        .unwrap();
    out.into_inner()
}

/// Adds 1280×720 frames for every step the fixture's episodes need.
pub fn add_frames(dataset: &Path) {
    let frame = jpeg(1280, 720);
    let (ds, _) = agrivln_core::episode::Dataset::discover(dataset).unwrap();
    for r in ds.load_all() {
        let (ep, _) = r.unwrap();
        std::fs::create_dir_all(ep.dir.join("frames")).unwrap();
        for k in ep.step_keys() {
            std::fs::write(ep.frame_path(k), &frame).unwrap();
        }
    }
}

/// Every file under `dir` (path relative to it) with its bytes, sorted by path.
pub fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// The variable that tells a child started by [`in_own_process`] which test it runs.
const OWN_PROCESS: &str = "AGRIVLN_TEST_OWN_PROCESS";

/// For a test whose code makes a process-wide choice (ort's backend: ONNX Runtime and tract
/// cannot both be selected in one process), while every test shares one binary: in the
/// test process it runs `path` (`module::test`, as `cargo test` lists it) alone in a child
/// copy of this binary, fails if the child did not run and pass it, and returns false; in
/// that child it returns true, and the test's body runs there.
pub fn in_own_process(path: &str) -> bool {
    let path = path.strip_prefix("suite::").unwrap_or(path);
    if std::env::var_os(OWN_PROCESS).is_some_and(|v| v == path) {
        return true;
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args([path, "--exact", "--test-threads=1"])
        .env(OWN_PROCESS, path)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{path}, run in its own process, failed:\n{text}"
    );
    assert!(
        text.contains("1 passed"),
        "{path} did not run in its own process (no such test?):\n{text}"
    );
    false
}

/// What the environment variable lists as required: CI sets it, so a test that would skip
/// for want of one of them fails instead of passing quietly.
pub const REQUIRE_ENV: &str = "AGRIVLN_TEST_REQUIRE";

/// A test that cannot run here for want of `need` (`tmux`, `onnxruntime`, `mount`): says so
/// on the terminal itself (the harness captures `eprintln!`, so a skip would pass unseen),
/// and panics when [`REQUIRE_ENV`] lists `need` (or `all`), as `.ci/run` sets it.
pub fn skipped(need: &str, why: &str) {
    use std::io::Write;
    let required = std::env::var(REQUIRE_ENV).unwrap_or_default();
    let required = required
        .split(',')
        .map(str::trim)
        .any(|r| r == need || r == "all");
    assert!(
        !required,
        "{why}, and {REQUIRE_ENV} requires {need}: install it (.ci/run installs tmux; tools/test provides ONNX Runtime)"
    );
    let _ = writeln!(std::io::stderr(), "note: SKIPPED: {why}");
}

/// Whether tmux runs here; when it does not, the test is [`skipped`] (`what` names it).
pub fn tmux_or_skip(what: &str) -> bool {
    let ok = Command::new("tmux").arg("-V").output().is_ok();
    if !ok {
        skipped(
            "tmux",
            &format!("tmux is not installed, so {what} did not run"),
        );
    }
    ok
}

/// The lines `from` gives up to and including the first that `stop` accepts (all of them
/// when none does): for a test that acts once a child has said something on stderr.
pub fn lines_until(from: &mut impl std::io::BufRead, stop: impl Fn(&str) -> bool) -> String {
    let mut seen = String::new();
    let mut line = String::new();
    while from.read_line(&mut line).unwrap_or(0) > 0 {
        seen.push_str(&line);
        if stop(&line) {
            break;
        }
        line.clear();
    }
    seen
}
