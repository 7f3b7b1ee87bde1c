//! Hostile datasets: implausible times and lengths, special files where files belong,
//! links that lead nowhere, frames that are cut short. Each is built in a temporary folder
//! and given to the real binary (`check`, `eval`, `run --method fixed --headless`), which
//! must exit non-zero, promptly, with a sentence naming the file and the entry, and never
//! panic.

use std::io::Read;
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use serde_json::json;

/// What a guarded run of the binary gave.
struct Ran {
    status: ExitStatus,
    stdout: String,
    stderr: String,
}

impl Ran {
    fn all(&self) -> String {
        format!("{}{}", self.stdout, self.stderr)
    }

    /// Exited by itself with a failure status: not 0, not a panic (101), not a signal.
    fn failed_cleanly(&self) {
        let code = self.status.code();
        assert!(
            code.is_some() && code != Some(0) && code != Some(101),
            "status {:?}\n{}",
            self.status,
            self.all()
        );
        for bad in ["panicked", "RUST_BACKTRACE"] {
            assert!(!self.all().contains(bad), "{}", self.all());
        }
    }
}

/// Runs agrivln isolated from the user's config and cache, killing it (and failing) when it
/// takes longer than 20 s: a FIFO or `/dev/zero` must never make a command wait or fill
/// memory.
fn agrivln(home: &Path, args: &[&str]) -> Ran {
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", home.join("cache"))
        .env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run agrivln");
    let pipe = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            let _ = r.read_to_end(&mut s);
            String::from_utf8_lossy(&s).into_owned()
        })
    };
    let out = pipe(Box::new(child.stdout.take().unwrap()));
    let err = pipe(Box::new(child.stderr.take().unwrap()));
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("agrivln {args:?} still running after 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Ran {
        status,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn jpeg(w: u32, h: u32) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([
            (x * 5 % 256) as u8,
            (y * 3 % 256) as u8,
            ((x ^ y) % 256) as u8,
        ])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    out.into_inner()
}

/// A complete episode `name` under `root`: a forward segment to 1 s, then the stop, and
/// frames for 0'0 … 1'2.
fn episode(root: &Path, name: &str) -> PathBuf {
    let dir = root.join(name);
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    write_info(
        &dir,
        json!({"instruction": "Walk to the gate and stop.", "length": 3.0}),
    );
    write_labels(&dir, json!([["[FORWARD]", 0.0, 1.0], ["[STOP]", 1.0, 2.0]]));
    let frame = jpeg(64, 36);
    for k in agrivln_core::episode::episode::step_keys(1.0) {
        std::fs::write(dir.join("frames").join(k.frame_name()), &frame).unwrap();
    }
    dir
}

fn write_info(dir: &Path, v: serde_json::Value) {
    std::fs::write(dir.join("info.json"), v.to_string()).unwrap();
}

/// Labels from `[[action, start, end], …]`.
fn write_labels(dir: &Path, segs: serde_json::Value) {
    let l: Vec<_> = segs
        .as_array()
        .unwrap()
        .iter()
        .map(|s| json!({"action": s[0], "time_range": [s[1], s[2]]}))
        .collect();
    std::fs::write(dir.join("label.json"), json!(l).to_string()).unwrap();
}

fn mkfifo(path: &Path) {
    let _ = std::fs::remove_file(path);
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

/// `check`, `eval` and `run --method fixed --headless` on `ds`: each fails cleanly, and the
/// line that says why names `file` and contains `what`.
/// `check`, `eval` and `run` all succeed and each prints a warning line holding `says`.
fn every_command_warns(home: &Path, ds: &Path, says: &str) {
    let run = home.join("run-warn");
    let empty_run = home.join("empty-run-warn");
    std::fs::create_dir_all(&empty_run).unwrap();
    let commands: [Vec<&str>; 3] = [
        vec!["check", s(ds)],
        vec!["eval", "--dataset", s(ds), "--run", s(&empty_run)],
        vec![
            "run",
            s(ds),
            "--method",
            "fixed",
            "--headless",
            "--out",
            s(&run),
        ],
    ];
    for args in commands {
        let r = agrivln(home, &args);
        assert!(r.status.success(), "{args:?}: {}", r.all());
        assert!(
            r.all()
                .lines()
                .any(|l| l.starts_with("warning: ") && l.contains(says)),
            "{args:?}: no warning with {says:?}:\n{}",
            r.all()
        );
    }
}

fn every_command_refuses(home: &Path, ds: &Path, file: &str, what: &str) {
    let run = home.join("run-out");
    let empty_run = home.join("empty-run");
    std::fs::create_dir_all(&empty_run).unwrap();
    let commands: [Vec<&str>; 3] = [
        vec!["check", s(ds)],
        vec!["eval", "--dataset", s(ds), "--run", s(&empty_run)],
        vec![
            "run",
            s(ds),
            "--method",
            "fixed",
            "--headless",
            "--out",
            s(&run),
        ],
    ];
    for args in commands {
        let r = agrivln(home, &args);
        r.failed_cleanly();
        // check lists its findings on stdout; eval and run say why on stderr.
        let said = if args[0] == "check" {
            &r.stdout
        } else {
            &r.stderr
        };
        assert!(
            said.lines()
                .any(|l| l.starts_with("error: ") && l.contains(file) && l.contains(what)),
            "{args:?}: no line naming {file} with {what:?}:\n{}",
            r.all()
        );
    }
}

#[test]
fn label_times_past_an_hour_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    // Used to wrap TimeKey's tenths and ask for gigabytes of step keys.
    write_labels(&ep, json!([["[FORWARD]", 0, 1e9], ["[STOP]", 1e9, 1e9]]));
    every_command_refuses(
        d.path(),
        &ds,
        "farm_1/label.json: entry 0: time_range [0, 1000000000] goes past 3600 s",
        "",
    );
    // Negative and absurd ones name their own entry.
    write_labels(&ep, json!([["[FORWARD]", 0, 1], ["[STOP]", 1, 1e300]]));
    let r = agrivln(d.path(), &["check", s(&ds)]);
    r.failed_cleanly();
    assert!(
        r.stdout
            .contains("label.json: entry 1: time_range [1, 1e+300] goes past 3600 s"),
        "{}",
        r.all()
    );
    write_labels(&ep, json!([["[FORWARD]", -2, 1], ["[STOP]", 1, 2]]));
    let r = agrivln(d.path(), &["check", s(&ds)]);
    r.failed_cleanly();
    assert!(
        r.stdout
            .contains("label.json: entry 0: time_range [-2, 1] must hold non-negative seconds"),
        "{}",
        r.all()
    );
}

#[test]
fn implausible_lengths_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    // 1e300 used to come out as a 300-digit NE.
    write_info(&ep, json!({"instruction": "go", "length": 1e300}));
    every_command_refuses(
        d.path(),
        &ds,
        "farm_1/info.json",
        "\"length\" is 1e+300 m, over the 10000 m agrivln accepts",
    );
    // The reference reads any length ≤ 0 as unknown: a warning, everywhere.
    write_info(&ep, json!({"instruction": "go", "length": -7}));
    every_command_warns(
        d.path(),
        &ds,
        "farm_1/info.json: \"length\" is -7: a path length cannot be negative, so it is read as unknown",
    );
    // -1 is how the reference writes "unknown": fine.
    write_info(&ep, json!({"instruction": "go", "length": -1}));
    let r = agrivln(d.path(), &["check", s(&ds)]);
    assert!(r.status.success(), "{}", r.all());
}

#[test]
fn a_fifo_info_or_label_file_is_refused_without_waiting() {
    for name in ["info.json", "label.json"] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        let ep = episode(&ds, "farm_1");
        mkfifo(&ep.join(name));
        every_command_refuses(
            d.path(),
            &ds,
            &format!("farm_1/{name}"),
            "is a FIFO (named pipe), not a regular file",
        );
    }
}

#[test]
fn one_episode_with_fifos_for_both_files_is_still_an_episode() {
    let d = tempfile::tempdir().unwrap();
    let ep = episode(d.path(), "farm_1");
    mkfifo(&ep.join("info.json"));
    mkfifo(&ep.join("label.json"));
    let r = agrivln(d.path(), &["check", s(&ep)]);
    r.failed_cleanly();
    for f in ["info.json", "label.json"] {
        assert!(
            r.stdout.contains(&format!(
                "farm_1/{f}: is a FIFO (named pipe), not a regular file"
            )),
            "{}",
            r.all()
        );
    }
    let r = agrivln(
        d.path(),
        &["eval", "--dataset", s(&ep), "--run", s(d.path())],
    );
    r.failed_cleanly();
    assert!(
        r.stderr.contains("farm_1/info.json: is a FIFO"),
        "{}",
        r.all()
    );
}

#[test]
fn frames_that_is_a_file_is_not_called_missing() {
    let d = tempfile::tempdir().unwrap();
    let ep = episode(d.path(), "farm_1");
    std::fs::remove_dir_all(ep.join("frames")).unwrap();
    std::fs::write(ep.join("frames"), b"").unwrap();
    let r = agrivln(d.path(), &["check", s(&ep)]);
    r.failed_cleanly();
    assert!(
        r.stdout
            .contains("farm_1/frames: is not a folder: expected frames/frame_"),
        "{}",
        r.all()
    );
}

#[test]
fn a_frame_linked_to_dev_zero_is_refused_without_reading_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    let frame = ep.join("frames/frame_0'4.jpg");
    std::fs::remove_file(&frame).unwrap();
    symlink("/dev/zero", &frame).unwrap();
    every_command_refuses(
        d.path(),
        &ds,
        "farm_1/frames/frame_0'4.jpg",
        "is a device, not a regular file",
    );
}

#[test]
fn an_unreadable_frame_is_not_called_missing() {
    // Tests run as root here, where chmod 000 stops nothing, so the unreadable frames are a
    // folder and a FIFO; the permission-denied wording is a unit test of crates/core/src/fsio.rs.
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    std::fs::remove_file(ep.join("frames/frame_0'2.jpg")).unwrap();
    std::fs::create_dir(ep.join("frames/frame_0'2.jpg")).unwrap();
    mkfifo(&ep.join("frames/frame_0'6.jpg"));
    std::fs::remove_file(ep.join("frames/frame_1'0.jpg")).unwrap();
    let r = agrivln(d.path(), &["check", s(&ds)]);
    r.failed_cleanly();
    let out = &r.stdout;
    assert!(
        out.contains("frames/frame_0'2.jpg: is a folder, not a regular file"),
        "{out}"
    );
    assert!(
        out.contains("frames/frame_0'6.jpg: is a FIFO (named pipe), not a regular file"),
        "{out}"
    );
    // The one truly absent frame is the only one called missing.
    assert_eq!(out.matches("missing").count(), 1, "{out}");
    assert!(out.contains("frames/frame_1'0.jpg: frame missing"), "{out}");
}

#[test]
fn a_stop_that_is_not_the_last_segment_is_a_warning_everywhere() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    write_labels(
        &ep,
        json!([
            ["[FORWARD]", 0, 1],
            ["[STOP]", 1, 1.5],
            ["[FORWARD]", 1.5, 2]
        ]),
    );
    // The reference scores such labels (the stop is the first [STOP]'s start): every
    // command goes on, and says so.
    every_command_warns(
        d.path(),
        &ds,
        "farm_1/label.json: entry 1: [STOP] is not the last segment (1 more follow)",
    );
}

#[test]
fn an_episode_link_loop_is_an_error_not_a_skip() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    episode(&ds, "farm_1");
    symlink("farm_2", ds.join("farm_2")).unwrap();
    every_command_refuses(
        d.path(),
        &ds,
        "ds/farm_2",
        "is a symbolic link loop (following it leads back to a link)",
    );
    // check still checks the rest.
    let r = agrivln(d.path(), &["check", s(&ds)]);
    assert!(
        r.stdout.contains("checked 1 episode, 7 frames"),
        "{}",
        r.all()
    );
}

#[test]
fn a_linked_episode_is_named_after_the_link() {
    let d = tempfile::tempdir().unwrap();
    let takes = d.path().join("takes");
    let target = episode(&takes, "2024-06-01");
    let link = d.path().join("farm_3");
    symlink(&target, &link).unwrap();
    let r = agrivln(d.path(), &["check", s(&link)]);
    assert!(r.status.success(), "{}", r.all());
    assert!(
        r.stdout.contains("checked 1 episode, 7 frames: 0 errors"),
        "{}",
        r.all()
    );
    let run = d.path().join("run");
    let r = agrivln(
        d.path(),
        &[
            "run",
            s(&link),
            "--method",
            "fixed",
            "--headless",
            "--out",
            s(&run),
        ],
    );
    assert!(r.status.success(), "{}", r.all());
    assert!(run.join("farm_3/predict.json").is_file());
}

#[test]
fn check_decode_refuses_a_frame_whose_second_half_is_missing() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    let ep = episode(&ds, "farm_1");
    let whole = jpeg(256, 144);
    // Half the file, closed with an end-of-image marker so the quick check passes.
    let mut half = whole[..whole.len() / 2].to_vec();
    half.extend_from_slice(&[0xFF, 0xD9]);
    std::fs::write(ep.join("frames/frame_0'8.jpg"), &half).unwrap();
    let r = agrivln(d.path(), &["check", s(&ds), "-q"]);
    assert!(
        r.status.success(),
        "the quick check sees markers only: {}",
        r.all()
    );
    let r = agrivln(d.path(), &["check", s(&ds), "--decode"]);
    r.failed_cleanly();
    assert!(
        r.stdout.contains(
            "frames/frame_0'8.jpg: unreadable frame: truncated JPEG (the image data stops before the last scanline)"
        ),
        "{}",
        r.all()
    );
    assert!(r.stdout.contains(": 1 error,"), "{}", r.all());
}
