//! Ctrl-C during `agrivln eval --write-evaluate`: the run is left exactly as it was (no
//! evaluate.json, no judge, no temporary file) and the exit status is 130.

use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use crate::scale;

use crate::common;
use common::{copy_dir, files};

#[test]
fn ctrl_c_leaves_the_run_as_it_was() {
    let tree = tempfile::tempdir().unwrap();
    scale::write_tree(tree.path(), 400, 60);
    let pristine = tree.path().join("runs/scale-run");
    let before = files(&pristine);
    let mut interrupted = 0;
    // The signal must land after the handler is installed and before the evaluation ends:
    // try later and later until the run finishes first.
    for delay_ms in [20u64, 40, 60, 80, 120, 160, 240, 320, 480, 640, 960, 1280] {
        let work = tempfile::tempdir().unwrap();
        let run = work.path().join("scale-run");
        copy_dir(&pristine, &run);
        let child = common::isolate(&mut Command::new(env!("CARGO_BIN_EXE_agrivln")))
            .args(["eval", "--write-evaluate", "--dataset"])
            .arg(tree.path().join("dataset"))
            .arg("--run")
            .arg(&run)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let start = Instant::now();
        let out = child.wait_with_output().unwrap();
        assert!(start.elapsed() < Duration::from_secs(60));
        match out.status.code() {
            Some(130) => {
                interrupted += 1;
                let stderr = String::from_utf8_lossy(&out.stderr);
                assert!(stderr.contains("interrupted"), "{stderr}");
                assert!(
                    files(&run) == before,
                    "an interrupted evaluation changed the run"
                );
            }
            // Finished before the signal (or it landed once renaming had begun, which
            // then finishes): the run must be wholly evaluated, and later delays would
            // finish too.
            Some(0) => {
                assert_fully_evaluated(&run);
                break;
            }
            // Killed by the signal itself, before the handler was installed: nothing was
            // staged yet. Any other ending (a panic's 101, an error's 1) is a failure.
            None if out.status.signal() == Some(2) => assert!(
                files(&run) == before,
                "killed before the handler, yet the run changed"
            ),
            _ => panic!(
                "eval ended with {:?} after SIGINT at {delay_ms} ms: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            ),
        }
    }
    assert!(interrupted > 0, "no attempt was interrupted mid-way");
}

/// Every episode folder of the run has its evaluate.json and no unjudged prediction.
fn assert_fully_evaluated(run: &Path) {
    let mut episodes = 0;
    for e in std::fs::read_dir(run).unwrap() {
        let dir = e.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        episodes += 1;
        assert!(
            dir.join("evaluate.json").is_file(),
            "{}: no evaluate.json after a finished evaluation",
            dir.display()
        );
        let predict = std::fs::read_to_string(dir.join("predict.json")).unwrap();
        assert!(
            !predict.contains("\"judge\": \"null\""),
            "{}: unjudged predictions after a finished evaluation",
            dir.display()
        );
    }
    assert!(episodes > 0);
}
