//! Hostile conditions around evaluation and what commands leave on disk: run folders
//! without predictions, a dataset passed as a run, temporary files of killed processes, a
//! full disk during `eval --write-evaluate`, a killed `synth`, and the depth cache's budget.
//! Each case runs the real binary on files built in a temporary folder.

use crate::support;

use crate::scale;

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::{copy_dir, files};

/// A process id no process can have (above Linux's largest `pid_max`, 2^22).
const DEAD_PID: u32 = 4_194_305;

/// Runs the binary with its cache and config in `home`, never the user's.
fn agrivln_in(home: &Path, args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    c.args(args)
        .env("AGRIVLN_CACHE", home.join("cache"))
        .env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env("XDG_CACHE_HOME", home.join("xdg-cache"))
        .env_remove("AGRIVLN_CACHE_MAX");
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("run agrivln")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A refusal: non-zero, not a panic or a signal, no panic text, and a last stderr line
/// that names `names`.
fn assert_refused(o: &Output, names: &str) {
    let e = err(o);
    let code = o.status.code();
    assert!(
        code.is_some() && code != Some(0) && code != Some(101),
        "status {:?}: {e}",
        o.status
    );
    assert!(
        !e.contains("panicked") && !e.contains("RUST_BACKTRACE"),
        "{e}"
    );
    let last = e.lines().last().unwrap_or_default();
    assert!(last.contains(names), "names {names}: {e}");
}

/// The scale tree's episodes load whole at every length from the shortest on: with fewer
/// than about 38 steps its turn was drawn past the stop, and the label file held a segment
/// that ends before it begins, which the loader rightly refuses.
#[test]
fn the_scale_tree_writes_valid_labels_at_every_length() {
    for steps in [3usize, 4, 9, 10, 20, 33, 37, 38, 60] {
        let t = tempfile::tempdir().unwrap();
        scale::write_tree(t.path(), 12, steps);
        let (ds, issues) =
            agrivln_core::episode::Dataset::discover(&t.path().join("dataset")).unwrap();
        assert!(issues.is_empty(), "{steps} steps: {issues:?}");
        let loaded = ds.load_all();
        assert_eq!(loaded.len(), 12);
        for r in loaded {
            let (ep, warnings) = r.unwrap_or_else(|e| panic!("{steps} steps: {e}"));
            assert!(
                warnings.is_empty(),
                "{steps} steps, {}: {warnings:?}",
                ep.id
            );
            // The stop where the generator puts it: the step list reaches it + 0.4 s.
            let want = (steps as f64 - 2.0) * 0.2;
            assert!(
                (ep.stop_time() - want).abs() < 1e-9,
                "{steps} steps, {}",
                ep.id
            );
        }
    }
}

/// A small tree: `dataset/` and `runs/scale-run/` with `n` episodes of 60 steps.
fn tree(n: usize) -> tempfile::TempDir {
    let t = tempfile::tempdir().unwrap();
    scale::write_tree(t.path(), n, 60);
    t
}

fn eval(home: &Path, dataset: &Path, run: &Path, write: bool) -> Output {
    let mut args = vec!["eval", "--dataset", s(dataset), "--run", s(run)];
    if write {
        args.push("--write-evaluate");
    }
    agrivln_in(home, &args, &[])
}

/// Hidden temporary files (and folders) anywhere below `dir`.
fn temps_below(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if e.file_name().to_string_lossy().ends_with(".tmp-agrivln") {
                found.push(p.clone());
            }
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn episode_folders_without_predictions_are_named() {
    let home = tempfile::tempdir().unwrap();
    let t = tree(12);
    let run = t.path().join("runs/scale-run");
    std::fs::remove_file(run.join("farm_1/predict.json")).unwrap();
    std::fs::write(run.join("forest_1/predict.json"), "[]\n").unwrap();
    let o = eval(home.path(), &t.path().join("dataset"), &run, false);
    assert!(o.status.success(), "{}", err(&o));
    let e = err(&o);
    let line = e
        .lines()
        .find(|l| l.contains("no predictions"))
        .unwrap_or_else(|| panic!("no line names the empty episodes: {e}"));
    assert!(
        line.contains("farm_1") && line.contains("forest_1") && line.contains(s(&run)),
        "{line}"
    );
    assert!(line.contains("2 episode folders"), "{line}");
    assert!(!line.contains("garden_1"), "{line}");
    // A predict.json of no bytes at all is not a list: an error naming the file.
    let zero = run.join("garden_1/predict.json");
    std::fs::write(&zero, "").unwrap();
    let o = eval(home.path(), &t.path().join("dataset"), &run, false);
    assert_refused(&o, s(&run));
    assert!(
        err(&o).lines().any(|l| l.starts_with("error: ")
            && l.contains(s(&zero))
            && l.contains("malformed JSON")),
        "{}",
        err(&o)
    );
}

#[test]
fn one_unusable_episode_is_left_out_and_every_other_one_scored() {
    let home = tempfile::tempdir().unwrap();
    let t = tree(12);
    let ds = t.path().join("dataset");
    let run = t.path().join("runs/scale-run");
    // A length agrivln refuses (the reference scores it): farm_2 alone is left out.
    let info = ds.join("farm_2/info.json");
    std::fs::write(
        &info,
        r#"{"instruction": "Walk to the end of the row.", "length": 12000.0}"#,
    )
    .unwrap();
    // The reference raises on these two (FileNotFoundError); agrivln scores them.
    std::fs::remove_file(run.join("forest_1/log.json")).unwrap();
    std::fs::remove_file(run.join("garden_1/predict.json")).unwrap();
    let o = agrivln_in(
        home.path(),
        &[
            "eval",
            "--dataset",
            s(&ds),
            "--run",
            s(&run),
            "--write-evaluate",
            "--format",
            "json",
            "--ci",
            "none",
        ],
        &[],
    );
    let e = err(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.lines().any(|l| l.starts_with("error: ")
            && l.contains(s(&info))
            && l.contains("\"length\" is 12000 m")
            && l.ends_with("farm_2 is left out of the scores")),
        "{e}"
    );
    let last = e.lines().last().unwrap();
    assert!(
        last.starts_with(&format!(
            "error: {}: 1 of 12 episodes left out of the scores",
            s(&ds)
        )) && last.contains("farm_2"),
        "{e}"
    );
    // Its folder is the dataset's, not a stray one.
    assert!(!e.contains("not in the dataset"), "{e}");
    let v: serde_json::Value = serde_json::from_str(&out(&o)).unwrap();
    let eps = v["runs"][0]["episodes"].as_array().unwrap();
    let ids: Vec<&str> = eps
        .iter()
        .map(|e| e["episode_id"].as_str().unwrap())
        .collect();
    assert_eq!(ids.len(), 11, "{ids:?}");
    assert!(!ids.contains(&"farm_2"), "{ids:?}");
    assert!(!run.join("farm_2/evaluate.json").exists());
    assert!(run.join("farm_1/evaluate.json").is_file());
    let why = |id: &str| {
        eps.iter()
            .find(|e| e["episode_id"] == id)
            .map(|e| (e["reference_fails"].clone(), e["type"].clone()))
            .unwrap()
    };
    assert_eq!(why("forest_1").0, "log.json is missing");
    assert_eq!(
        why("garden_1"),
        ("predict.json is missing".into(), "no_stop".into())
    );
    assert!(why("farm_1").0.is_null(), "{:?}", why("farm_1"));
    assert!(run.join("garden_1/evaluate.json").is_file());
    // The outcomes table counts them, and says what the column means.
    let o = eval(home.path(), &ds, &run, false);
    let text = out(&o);
    let lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("Outcomes"))
        .unwrap();
    assert!(lines[at].contains("ref. fails"), "{text}");
    let row: Vec<&str> = lines[at + 2]
        .split_whitespace()
        .filter(|c| *c != "│")
        .collect();
    assert_eq!(
        row[5], "2",
        "stop, deviation, no_stop, missing, ref. fails: {text}"
    );
    assert!(
        text.contains("ref. fails: episodes the reference evaluator raises an exception on"),
        "{text}"
    );

    // With no usable episode at all there is nothing to score: refused.
    for entry in std::fs::read_dir(&ds).unwrap() {
        std::fs::write(
            entry.unwrap().path().join("info.json"),
            r#"{"length": 1e300}"#,
        )
        .unwrap();
    }
    let o = eval(home.path(), &ds, &run, false);
    assert_refused(&o, "none of the 12 episodes");
}

#[test]
fn a_dataset_passed_as_a_run_is_refused() {
    let home = tempfile::tempdir().unwrap();
    let t = tree(6);
    let dataset = t.path().join("dataset");
    let o = eval(home.path(), &dataset, &dataset, true);
    assert_refused(&o, s(&dataset));
    assert!(err(&o).contains("not a run folder"), "{}", err(&o));
    assert_eq!(err(&o).lines().count(), 1, "{}", err(&o));
    assert!(
        !dataset.join("farm_1/evaluate.json").exists(),
        "nothing written into the dataset"
    );
    // A copy of the dataset elsewhere is refused as well.
    let copy = t.path().join("copy");
    copy_dir(&dataset, &copy);
    let o = eval(home.path(), &dataset, &copy, false);
    assert_refused(&o, s(&copy));
    assert!(err(&o).contains("is a dataset"), "{}", err(&o));
}

/// Writes a temporary file as a killed writer would have left it.
fn leftover(dir: &Path, name: &str, pid: u32, bytes: usize) -> PathBuf {
    let p =
        agrivln_core::fsio::temp_name_of(&dir.join(name), pid, &agrivln_core::process::me().tag);
    std::fs::write(&p, vec![b'x'; bytes]).unwrap();
    p
}

#[test]
fn temporary_files_of_dead_writers_are_reported_and_removed() {
    let home = tempfile::tempdir().unwrap();
    let t = tree(6);
    let dataset = t.path().join("dataset");
    let run = t.path().join("runs/scale-run");
    let dead = [
        leftover(&run.join("farm_1"), "predict.json", DEAD_PID, 3000),
        leftover(&run.join("garden_1"), "evaluate.json", DEAD_PID, 100),
        leftover(&run, "x.json", DEAD_PID, 10),
    ];
    // One of a process that still runs (this test): it is being written, so it stays.
    let live = leftover(&run.join("farm_1"), "log.json", std::process::id(), 10);
    // `check` reports each folder's leftovers, and only warns.
    let o = agrivln_in(home.path(), &["check", s(&dataset), "--run", s(&run)], &[]);
    let report = out(&o);
    let farm = report
        .lines()
        .find(|l| l.contains("tmp-agrivln") && l.contains("farm_1"))
        .unwrap_or_else(|| panic!("{report}"));
    assert!(farm.contains("1 temporary file (2.9 KiB)"), "{farm}");
    assert!(
        report
            .lines()
            .any(|l| l.contains("tmp-agrivln") && l.contains("garden_1")),
        "{report}"
    );
    assert!(dead.iter().all(|p| p.exists()), "check removes nothing");
    // Reading does not remove them; writing does.
    assert!(eval(home.path(), &dataset, &run, false).status.success());
    assert!(dead.iter().all(|p| p.exists()));
    let o = eval(home.path(), &dataset, &run, true);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("removed 3 temporary files"), "{}", err(&o));
    assert!(dead.iter().all(|p| !p.exists()), "{:?}", temps_below(&run));
    assert!(live.exists(), "a live writer's file is left alone");
    std::fs::remove_file(&live).unwrap();
    assert!(temps_below(&run).is_empty());
    let o = agrivln_in(home.path(), &["check", s(&dataset), "--run", s(&run)], &[]);
    assert!(!out(&o).contains("tmp-agrivln"), "{}", out(&o));
}

#[test]
fn a_run_resumed_into_a_folder_sweeps_it() {
    let home = tempfile::tempdir().unwrap();
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let run = d.path().join("random");
    std::fs::create_dir_all(run.join("farm_1")).unwrap();
    let p = leftover(&run.join("farm_1"), "predict.json", DEAD_PID, 50);
    let o = agrivln_in(
        home.path(),
        &[
            "run",
            s(&ds),
            "--method",
            "random",
            "--seed",
            "1",
            "--out",
            s(&run),
            "--headless",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", err(&o));
    assert!(!p.exists());
    assert!(err(&o).contains("removed 1 temporary file"), "{}", err(&o));
}

/// A tmpfs of `size` mounted on a new folder, unmounted on drop; `None` where mounting is
/// refused (not root, or in a container without the right).
struct Tmpfs(tempfile::TempDir);

impl Tmpfs {
    fn mount(size: &str) -> Option<Tmpfs> {
        let dir = tempfile::tempdir().unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(Tmpfs(dir))
    }

    fn path(&self) -> &Path {
        self.0.path()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.0.path()).status();
    }
}

fn judges_of(predict: &Path) -> Vec<String> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(predict).unwrap()).unwrap();
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| p["judge"].as_str().unwrap_or("missing").to_string())
        .collect()
}

#[test]
fn a_full_disk_never_leaves_a_verdict_without_its_judges() {
    let Some(disk) = Tmpfs::mount("3m") else {
        crate::common::skipped(
            "mount",
            "mounting a tmpfs is refused here, so the full-disk case of eval did not run",
        );
        return;
    };
    let home = tempfile::tempdir().unwrap();
    let t = tree(120);
    let dataset = t.path().join("dataset");
    let pristine = t.path().join("runs/scale-run");
    // As many episodes as leave room for about a third of their predict.json copies.
    let run = disk.path().join("scale-run");
    let mut used = 0u64;
    let mut copied = Vec::new();
    let mut names: Vec<String> = std::fs::read_dir(&pristine)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    for name in names {
        let size: u64 = files(&pristine.join(&name))
            .iter()
            .map(|(_, b)| (b.len() as u64).div_ceil(4096) * 4096)
            .sum();
        if used + size > 2_300_000 {
            break;
        }
        copy_dir(&pristine.join(&name), &run.join(&name));
        used += size;
        copied.push(name);
    }
    let o = eval(home.path(), &dataset, &run, true);
    let e = err(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains("No space left"), "{e}");
    assert!(
        e.lines()
            .any(|l| l.contains("predict.json") && l.contains("so this episode is as it was")),
        "each failure says what of its episode was written: {e}"
    );
    let last = e.lines().last().unwrap();
    assert!(
        last.contains(s(&run)) && last.contains("written for"),
        "the last line counts what was written: {e}"
    );
    // Per episode: evaluate.json only beside current judges; no temporary file anywhere.
    let mut evaluated = 0;
    for name in &copied {
        let dir = run.join(name);
        let judges = judges_of(&dir.join("predict.json"));
        if dir.join("evaluate.json").exists() {
            evaluated += 1;
            assert!(
                judges.iter().all(|j| j == "True" || j == "False"),
                "{name}: evaluate.json written without its judges"
            );
        }
    }
    assert!(
        evaluated > 0 && evaluated < copied.len(),
        "{evaluated} of {}",
        copied.len()
    );
    assert!(temps_below(&run).is_empty(), "{:?}", temps_below(&run));
    // Evaluating again where there is room finishes the run, exactly as one evaluation of
    // the untouched run does.
    let work = tempfile::tempdir().unwrap();
    let resumed = work.path().join("scale-run");
    copy_dir(&run, &resumed);
    drop(disk);
    let o = eval(home.path(), &dataset, &resumed, true);
    assert!(o.status.success(), "{}", err(&o));
    let fresh = work.path().join("fresh/scale-run");
    for name in &copied {
        copy_dir(&pristine.join(name), &fresh.join(name));
    }
    assert!(eval(home.path(), &dataset, &fresh, true).status.success());
    assert!(files(&resumed) == files(&fresh), "the resumed run differs");
}

#[test]
fn a_half_evaluated_episode_is_repaired() {
    // What an older agrivln could leave on a full disk: the verdict without its judges.
    let home = tempfile::tempdir().unwrap();
    let t = tree(6);
    let dataset = t.path().join("dataset");
    let run = t.path().join("runs/scale-run");
    let fresh = t.path().join("fresh/scale-run");
    copy_dir(&run, &fresh);
    assert!(eval(home.path(), &dataset, &fresh, true).status.success());
    let before = std::fs::read(run.join("farm_1/predict.json")).unwrap();
    std::fs::copy(
        fresh.join("farm_1/evaluate.json"),
        run.join("farm_1/evaluate.json"),
    )
    .unwrap();
    assert_eq!(
        std::fs::read(run.join("farm_1/predict.json")).unwrap(),
        before
    );
    let o = eval(home.path(), &dataset, &run, true);
    assert!(o.status.success(), "{}", err(&o));
    assert!(files(&run) == files(&fresh));
}

#[test]
fn a_killed_synth_leaves_no_half_written_episode() {
    let home = tempfile::tempdir().unwrap();
    let d = tempfile::tempdir().unwrap();
    let out_dir = d.path().join("eps");
    let args = [
        "synth",
        "--out",
        s(&out_dir),
        "--scenes",
        "garden",
        "--per-scene",
        "1",
        "--quality",
        "30",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", home.path().join("cache"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Frozen (SIGSTOP) as soon as the episode is being written under its temporary name,
    // then killed: the kill lands mid-write every time.
    let start = std::time::Instant::now();
    while temps_below(&out_dir).is_empty() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "synth ended before it was caught writing"
        );
        assert!(
            start.elapsed().as_secs() < 60,
            "synth never started writing"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-STOP", &pid])
            .status()
            .unwrap()
            .success()
    );
    let left = temps_below(&out_dir);
    assert!(!left.is_empty());
    let _ = child.kill();
    let _ = child.wait();
    // Nothing of the episode under its own name: it is whole or absent.
    assert!(
        !out_dir.join("garden_1").exists(),
        "{:?}",
        std::fs::read_dir(&out_dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect::<Vec<_>>()
    );
    assert_eq!(
        temps_below(&out_dir),
        left,
        "the kill left the temporary folder"
    );
    // Writing again removes what the killed one left and writes every episode.
    let o = agrivln_in(home.path(), &[args.as_slice(), &["--force"]].concat(), &[]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(err(&o).contains("removed"), "{}", err(&o));
    assert!(
        temps_below(&out_dir).is_empty(),
        "{:?}",
        temps_below(&out_dir)
    );
    assert!(out_dir.join("garden_1/info.json").is_file());
    let o = agrivln_in(home.path(), &["check", s(&out_dir), "--quiet"], &[]);
    assert!(o.status.success(), "{}", out(&o));
}

#[test]
fn a_bad_cache_budget_is_one_sentence() {
    let home = tempfile::tempdir().unwrap();
    for bad in ["4X", "-1G", "lots"] {
        let o = agrivln_in(
            home.path(),
            &["cache", "info"],
            &[("AGRIVLN_CACHE_MAX", bad)],
        );
        assert_refused(&o, "AGRIVLN_CACHE_MAX");
        assert!(err(&o).contains("like 4G, 500M"), "{}", err(&o));
        assert_eq!(err(&o).lines().count(), 1, "{}", err(&o));
    }
    let o = agrivln_in(home.path(), &["cache", "info", "--cache-max", "5Q"], &[]);
    assert_refused(&o, "--help");
    assert!(err(&o).contains("is not a size"), "{}", err(&o));
}

/// Total bytes of the regular files below `dir`.
fn bytes_below(dir: &Path) -> u64 {
    files(dir).iter().map(|(_, b)| b.len() as u64).sum()
}

#[test]
fn the_ground_truth_cache_keeps_to_its_budget() {
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("data");
    let o = agrivln_in(
        home.path(),
        &[
            "synth",
            "--out",
            s(&data),
            "--scenes",
            "garden",
            "--quality",
            "30",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", err(&o));
    let cache = home.path().join("cache");
    // ONNX estimates made ahead are expensive: never evicted, kept by `clear`.
    let estimate = cache.join("depth/depth-pro-x-0123456789abcdef/garden_1/frame_0'0.npz");
    std::fs::create_dir_all(estimate.parent().unwrap()).unwrap();
    std::fs::write(&estimate, vec![0u8; 3 << 20]).unwrap();
    let gt_out = home.path().join("gt");
    let o = agrivln_in(
        home.path(),
        &[
            "depth",
            "run",
            s(&data),
            "--estimator",
            "ground-truth",
            "--out",
            s(&gt_out),
        ],
        &[("AGRIVLN_CACHE_MAX", "2M")],
    );
    assert!(o.status.success(), "{}", err(&o));
    let frames = std::fs::read_dir(data.join("garden_1/frames"))
        .unwrap()
        .count();
    let written = std::fs::read_dir(gt_out.join("garden_1"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "npz")
        })
        .count();
    assert_eq!(written, frames, "every frame's depth is handed on");
    let held = bytes_below(&cache.join("ground-truth"));
    assert!(
        held > 0 && held <= 2 << 20,
        "{held} bytes over the 2 MiB budget"
    );
    assert!(estimate.exists(), "estimates are not evicted");
    let o = agrivln_in(
        home.path(),
        &["cache", "info"],
        &[("AGRIVLN_CACHE_MAX", "2M")],
    );
    assert!(o.status.success(), "{}", err(&o));
    let info = out(&o);
    assert!(info.contains(s(&cache)), "{info}");
    assert!(
        info.contains("of 2.0 MiB budget (AGRIVLN_CACHE_MAX)"),
        "{info}"
    );
    assert!(
        info.contains("depth-pro-x-0123456789abcdef: 3.0 MiB in 1 file"),
        "{info}"
    );
    assert!(info.contains("never evicted"), "{info}");
    // What was evicted is rendered again, exactly.
    let again = home.path().join("gt-again");
    let o = agrivln_in(
        home.path(),
        &[
            "depth",
            "run",
            s(&data),
            "--estimator",
            "ground-truth",
            "--out",
            s(&again),
        ],
        &[("AGRIVLN_CACHE_MAX", "2M")],
    );
    assert!(o.status.success(), "{}", err(&o));
    assert!(files(&again.join("garden_1")) == files(&gt_out.join("garden_1")));
    // Trimming further, then clearing: ground truth goes, the estimates stay.
    let o = agrivln_in(home.path(), &["cache", "trim", "--max", "1M"], &[]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(bytes_below(&cache.join("ground-truth")) <= 1 << 20);
    let o = agrivln_in(home.path(), &["cache", "clear"], &[]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(out(&o).contains("pass --all"), "{}", out(&o));
    assert!(!cache.join("ground-truth").exists() && estimate.exists());
    // A file agrivln did not write, inside the cache, is left and named.
    std::fs::create_dir_all(cache.join("depth")).unwrap();
    std::fs::write(cache.join("depth/notes.txt"), b"mine").unwrap();
    let o = agrivln_in(home.path(), &["cache", "clear", "--all"], &[]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        out(&o).contains("left 1 file that agrivln did not write"),
        "{}",
        out(&o)
    );
    assert_eq!(
        std::fs::read(cache.join("depth/notes.txt")).unwrap(),
        b"mine"
    );
    assert!(!estimate.exists());
}

#[test]
fn clearing_a_cache_pointed_at_another_folder_removes_nothing_of_it() {
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("dataset");
    support::dataset::tiny(&data);
    std::fs::write(data.join("keep.txt"), b"mine").unwrap();
    let before = common::files(&data);
    // Not marked as the cache and holding a dataset: refused, and nothing goes (more in
    // tests/suite/hostile_cache.rs).
    let o = agrivln_in(
        home.path(),
        &["cache", "clear", "--all"],
        &[("AGRIVLN_CACHE", data.to_str().unwrap())],
    );
    assert_refused(&o, "not known to be agrivln's cache");
    assert!(
        common::files(&data) == before,
        "clear removed files of a dataset"
    );
}
