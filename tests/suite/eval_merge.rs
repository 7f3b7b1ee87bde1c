//! `agrivln eval --merge` (docs/run.md, "On a cluster"): shard folders written by the binary
//! with `--shard K/3` into separate `--out` folders score as one row, the same table as one
//! folder holding every episode; folders whose run.json files disagree are refused, and so
//! is an episode with two ended copies that differ; an ended copy wins over an unfinished
//! one, and an episode that has not ended is still named, with its folder.

use crate::common;
use crate::support;

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::Value;

fn agrivln(args: &[&str]) -> Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.args(args).output().expect("run agrivln")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Six episodes: the tiny three and three more.
fn dataset(root: &Path) {
    support::dataset::tiny(root);
    let ep = support::dataset::episode;
    ep(
        root,
        "farm_3",
        &[("[FORWARD]", 0.0, 2.0), ("[STOP]", 2.0, 3.0)],
        64,
        36,
    );
    ep(
        root,
        "forest_1",
        &[
            ("[FORWARD]", 0.0, 1.6),
            ("[RIGHT ROTATE]", 1.6, 2.2),
            ("[STOP]", 2.2, 3.0),
        ],
        64,
        36,
    );
    ep(
        root,
        "garden_2",
        &[("[FORWARD]", 0.0, 2.6), ("[STOP]", 2.6, 3.0)],
        64,
        36,
    );
}

/// `random --seed SEED` into `out`, one shard of three or (`None`) every episode.
fn run(ds: &Path, out: &Path, shard: Option<&str>, seed: &str) {
    let mut args = vec![
        "run",
        s(ds),
        "--method",
        "random",
        "--seed",
        seed,
        "--out",
        s(out),
        "--headless",
        "-q",
    ];
    if let Some(k) = shard {
        args.extend(["--shard", k]);
    }
    let o = agrivln(&args);
    assert!(o.status.success(), "{}", text(&o.stderr));
}

struct Setup {
    _dir: tempfile::TempDir,
    ds: PathBuf,
    /// The three shard folders.
    shards: Vec<PathBuf>,
    /// One folder holding every episode.
    whole: PathBuf,
}

fn setup() -> Setup {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    dataset(&ds);
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let out = d.path().join(format!("shard-{k}"));
            run(&ds, &out, Some(&format!("{k}/3")), "3");
            out
        })
        .collect();
    let whole = d.path().join("whole/shard");
    run(&ds, &whole, None, "3");
    Setup {
        _dir: d,
        ds,
        shards,
        whole,
    }
}

/// `eval` of `runs` (with `--merge` when asked) in `format`.
fn eval(ds: &Path, runs: &[&Path], merge: bool, extra: &[&str]) -> Output {
    let mut args = vec!["eval", "-d", s(ds), "--resamples", "200"];
    for r in runs {
        args.extend(["-r", s(r)]);
    }
    if merge {
        args.push("--merge");
    }
    args.extend(extra);
    agrivln(&args)
}

fn episodes_of(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn copy_episode(from: &Path, to: &Path, id: &str) {
    common::copy_dir(&from.join(id), &to.join(id));
}

#[test]
fn three_shard_folders_merge_into_the_table_of_one_folder() {
    let t = setup();
    for sh in &t.shards {
        assert_eq!(episodes_of(sh).len(), 2, "{}", sh.display());
    }
    let shards: Vec<&Path> = t.shards.iter().map(PathBuf::as_path).collect();
    let merged = eval(&t.ds, &shards, true, &["-f", "csv"]);
    assert!(merged.status.success(), "{}", text(&merged.stderr));
    let whole = eval(&t.ds, &[&t.whole], false, &["-f", "csv"]);
    assert!(whole.status.success(), "{}", text(&whole.stderr));
    let merged_csv = text(&merged.stdout);
    assert!(
        merged_csv.contains("\nshard (3 folders),all,6,"),
        "{merged_csv}"
    );
    // Byte for byte the same but for the row's name.
    assert_eq!(
        merged_csv.replace("shard (3 folders),", "shard,"),
        text(&whole.stdout)
    );
    // Without --merge each folder is a row of its own, missing the others' episodes.
    let apart = eval(&t.ds, &shards, false, &["-f", "csv", "--ci", "none"]);
    assert!(
        text(&apart.stdout).contains("\nshard-1,all,6,")
            && text(&apart.stderr).contains("no folder for 4 of 6"),
        "{}",
        text(&apart.stderr)
    );

    let json = |o: &Output| -> Value { serde_json::from_slice(&o.stdout).unwrap() };
    let m = json(&eval(&t.ds, &shards, true, &["-f", "json"]));
    let w = json(&eval(&t.ds, &[&t.whole], false, &["-f", "json"]));
    for key in ["episodes", "aggregates", "intervals", "missing_episodes"] {
        assert_eq!(m["runs"][0][key], w["runs"][0][key], "{key}");
    }
    assert_eq!(m["runs"].as_array().unwrap().len(), 1);
    assert_eq!(m["runs"][0]["folders"].as_array().unwrap().len(), 3);
    assert!(w["runs"][0].get("folders").is_none());

    // The table's head names the merged run and what made it.
    let table = eval(&t.ds, &shards, true, &[]);
    let out = text(&table.stdout);
    assert!(
        out.lines()
            .any(|l| l.starts_with("shard (3 folders): random") && l.contains("seed 3")),
        "{out}"
    );

    // --write-evaluate writes into the folder each episode was read from.
    let o = eval(&t.ds, &shards, true, &["--write-evaluate", "--ci", "none"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    for sh in &t.shards {
        let name = sh.file_name().unwrap().to_str().unwrap();
        for e in episodes_of(sh) {
            let v: Value =
                serde_json::from_slice(&std::fs::read(sh.join(&e).join("evaluate.json")).unwrap())
                    .unwrap();
            assert_eq!(v["exp"], name, "{e}");
        }
    }
}

#[test]
fn folders_of_different_runs_are_refused() {
    let t = setup();
    let other = t.shards[0].parent().unwrap().join("other-seed");
    run(&t.ds, &other, Some("2/3"), "4");
    let o = eval(&t.ds, &[&t.shards[0], &other, &t.shards[2]], true, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!(
            "{} and {} are not shards of one run: their run.json files differ in seed ({}: 3, {}: 4)",
            t.shards[0].display(),
            other.display(),
            t.shards[0].display(),
            other.display()
        )),
        "{err}"
    );
    assert!(o.stdout.is_empty(), "nothing scored");
    // A folder with run.json and one without are not known to be one run either.
    std::fs::remove_file(t.shards[1].join("run.json")).unwrap();
    let o = eval(&t.ds, &[&t.shards[0], &t.shards[1]], true, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!(
            "{} has a run.json and {} has none",
            t.shards[0].display(),
            t.shards[1].display()
        )),
        "{err}"
    );
    // All without one (as the reference tools write them) merge.
    std::fs::remove_file(t.shards[0].join("run.json")).unwrap();
    std::fs::remove_file(t.shards[2].join("run.json")).unwrap();
    let shards: Vec<&Path> = t.shards.iter().map(PathBuf::as_path).collect();
    let o = eval(&t.ds, &shards, true, &["-f", "csv", "--ci", "none"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("\nshard (3 folders),all,6,"));
}

#[test]
fn an_episode_with_two_ended_copies_that_differ_is_refused() {
    let t = setup();
    let (a, b) = (&t.shards[0], &t.shards[1]);
    let id = episodes_of(a)[0].clone();
    // An identical copy is fine, and said.
    copy_episode(a, b, &id);
    let shards: Vec<&Path> = t.shards.iter().map(PathBuf::as_path).collect();
    let o = eval(&t.ds, &shards, true, &["-f", "csv", "--ci", "none"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains(&format!(
            "{id}: the same in {}, {}",
            a.display(),
            b.display()
        )),
        "{}",
        text(&o.stderr)
    );
    // A copy whose predictions differ is not.
    let predict = b.join(&id).join("predict.json");
    let mut preds: Value = serde_json::from_slice(&std::fs::read(&predict).unwrap()).unwrap();
    let first = &mut preds[0]["action"];
    *first = Value::from(if first == "[STOP]" {
        "[FORWARD]"
    } else {
        "[STOP]"
    });
    std::fs::write(&predict, serde_json::to_vec_pretty(&preds).unwrap()).unwrap();
    let o = eval(&t.ds, &shards, true, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!(
            "{id} is in both {} and {}, and the two copies, both ended, differ in predict.json",
            a.display(),
            b.display()
        )),
        "{err}"
    );
}

#[test]
fn an_ended_copy_wins_over_an_unfinished_one_and_unfinished_episodes_are_named() {
    let t = setup();
    let (a, b) = (&t.shards[0], &t.shards[1]);
    let id = episodes_of(a)[0].clone();
    // A stopped, shorter copy in another folder (a task that lost the episode to another).
    copy_episode(a, b, &id);
    let dup = b.join(&id);
    let mut preds: Value =
        serde_json::from_slice(&std::fs::read(dup.join("predict.json")).unwrap()).unwrap();
    preds.as_array_mut().unwrap().truncate(2);
    std::fs::write(
        dup.join("predict.json"),
        serde_json::to_vec(&preds).unwrap(),
    )
    .unwrap();
    let mut status: Value =
        serde_json::from_slice(&std::fs::read(dup.join("run_status.json")).unwrap()).unwrap();
    status["status"] = "stopped".into();
    status["steps"] = 2.into();
    std::fs::write(
        dup.join("run_status.json"),
        serde_json::to_vec(&status).unwrap(),
    )
    .unwrap();
    // Listed after the folder holding the ended copy, and before it: the ended one is read.
    for order in [[a, b, &t.shards[2]], [b, a, &t.shards[2]]] {
        let runs: Vec<&Path> = order.iter().map(|p| p.as_path()).collect();
        let merged = eval(&t.ds, &runs, true, &["-f", "csv"]);
        assert_eq!(merged.status.code(), Some(0), "{}", text(&merged.stderr));
        let whole = eval(&t.ds, &[&t.whole], false, &["-f", "csv"]);
        assert_eq!(
            text(&merged.stdout).replace("shard (3 folders),", "shard,"),
            text(&whole.stdout)
        );
        assert!(
            text(&merged.stderr).contains(&format!(
                "the copy in {}, which has ended, is read",
                a.display()
            )),
            "{}",
            text(&merged.stderr)
        );
    }
    // An episode that has not ended in the folder it is read from is named, with it.
    let c = &t.shards[2];
    let other = episodes_of(c)[0].clone();
    let st = c.join(&other).join("run_status.json");
    let mut status: Value = serde_json::from_slice(&std::fs::read(&st).unwrap()).unwrap();
    status["status"] = "stopped".into();
    std::fs::write(&st, serde_json::to_vec(&status).unwrap()).unwrap();
    let shards: Vec<&Path> = t.shards.iter().map(PathBuf::as_path).collect();
    let o = eval(&t.ds, &shards, true, &["--ci", "none"]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains("warning: shard (3 folders): 1 episode has not ended")
            && err.contains(&format!("{}/{other}: stopped at step", c.display())),
        "{err}"
    );
}
