//! `agrivln eval` with intervals and a baseline, end to end through the binary on the
//! shipped episodes, with runs the binary itself makes (the `fixed` and `random` baselines
//! need no server and no depth).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn episodes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes")
}

fn bin(args: &[&str], cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", cache)
        .env("HOME", cache)
        .output()
        .expect("run agrivln")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Two runs of the shipped episodes: `fixed` (never stops) and `random`.
fn runs() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let mut made = Vec::new();
    for m in ["fixed", "random"] {
        let out = dir.path().join(m);
        let o = bin(
            &[
                "run",
                episodes().to_str().unwrap(),
                "--method",
                m,
                "--seed",
                "3",
                "--headless",
                "--out",
                out.to_str().unwrap(),
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        made.push(out);
    }
    let random = made.pop().unwrap();
    let fixed = made.pop().unwrap();
    (dir, fixed, random)
}

fn eval(dir: &Path, extra: &[&str]) -> Output {
    let dataset = episodes();
    let mut args = vec!["eval", "--dataset", dataset.to_str().unwrap()];
    args.extend_from_slice(extra);
    bin(&args, dir)
}

#[test]
fn intervals_and_paired_tests_in_every_format() {
    let (dir, fixed, random) = runs();
    let (f, r) = (fixed.to_str().unwrap(), random.to_str().unwrap());
    let o = eval(dir.path(), &["--run", f, "--run", r, "--baseline", f]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let table = text(&o.stdout);
    let fixed_row = table.lines().find(|l| l.starts_with("fixed ")).unwrap();
    assert!(fixed_row.contains("0.00 [0.00, 0.00]"), "{table}");
    assert!(table.contains("Paired with fixed"), "{table}");
    assert!(table.contains("random · all"), "{table}");
    assert!(
        table.contains("95% percentile-bootstrap interval"),
        "{table}"
    );
    assert!(
        table.contains("†: differs from the baseline fixed"),
        "{table}"
    );
    assert!(
        table.contains("‡: NE counts episodes with no stop seen as 0 m"),
        "{table}"
    );
    // Deterministic for a seed.
    let again = eval(dir.path(), &["--run", f, "--run", r, "--baseline", f]);
    assert_eq!(table, text(&again.stdout));

    let csv = eval(
        dir.path(),
        &[
            "--run",
            f,
            "--run",
            r,
            "--baseline",
            "fixed",
            "--format",
            "csv",
        ],
    );
    assert!(csv.status.success(), "{}", text(&csv.stderr));
    let csv = text(&csv.stdout);
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let all_random: Vec<&str> = csv
        .lines()
        .find(|l| l.starts_with("random,all,"))
        .unwrap()
        .split(',')
        .collect();
    assert_eq!(all_random[col("baseline")], "fixed");
    assert_eq!(all_random[col("paired")], "6");
    let ne: f64 = all_random[col("NE")].parse().unwrap();
    let (lo, hi): (f64, f64) = (
        all_random[col("NE_lo")].parse().unwrap(),
        all_random[col("NE_hi")].parse().unwrap(),
    );
    assert!(lo <= ne && ne <= hi, "{lo} {ne} {hi}");
    let p: f64 = all_random[col("p_NE")].parse().unwrap();
    assert!((0.0..=1.0).contains(&p));
    let fixed_all = csv.lines().find(|l| l.starts_with("fixed,all,")).unwrap();
    assert!(
        fixed_all.ends_with(",,,,,,,,,,,,,,"),
        "the baseline has no comparison: {fixed_all}"
    );

    let json = eval(
        dir.path(),
        &["--run", f, "--run", r, "--baseline", f, "--format", "json"],
    );
    let doc: Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(doc["uncertainty"]["level"], 0.95);
    assert_eq!(doc["uncertainty"]["baseline"], "fixed");
    let rnd = &doc["runs"][1];
    let sr = rnd["aggregates"]["all"]["SR"].as_f64().unwrap();
    let iv = rnd["intervals"]["all"]["SR"].as_array().unwrap();
    assert!(iv[0].as_f64().unwrap() <= sr && sr <= iv[1].as_f64().unwrap());
    assert!(rnd["intervals"]["farm"]["ISR"].is_array());
    let c = &rnd["comparison"]["splits"]["all"];
    assert_eq!(c["paired"], 6);
    // Six episodes with a positive NE difference each (fixed scores 0 for never stopping):
    // exactly 2 of the 64 sign patterns are as extreme.
    assert!(
        (c["NE"]["p"].as_f64().unwrap() - 2.0 / 64.0).abs() < 1e-12,
        "{c}"
    );
    assert!(doc["runs"][0]["comparison"].is_null());

    let md = eval(
        dir.path(),
        &[
            "--run",
            f,
            "--run",
            r,
            "--baseline",
            f,
            "--format",
            "markdown",
        ],
    );
    assert!(
        text(&md.stdout).contains("| random · all |"),
        "{}",
        text(&md.stdout)
    );
    let tex = eval(
        dir.path(),
        &["--run", f, "--run", r, "--baseline", f, "--format", "latex"],
    );
    let tex = text(&tex.stdout);
    assert!(
        tex.contains("{\\scriptsize[") && tex.contains("$\\dagger$: differs"),
        "{tex}"
    );
}

#[test]
fn episodes_missing_from_a_run_are_named_and_left_out_of_the_pairing() {
    let (dir, fixed, random) = runs();
    std::fs::remove_dir_all(random.join("farm_1")).unwrap();
    let o = eval(
        dir.path(),
        &[
            "--run",
            fixed.to_str().unwrap(),
            "--run",
            random.to_str().unwrap(),
            "--baseline",
            "fixed",
            "--format",
            "json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &doc["runs"][1]["comparison"];
    assert_eq!(c["excluded"], serde_json::json!(["farm_1"]));
    assert_eq!(c["splits"]["all"]["paired"], 5);
    assert!(
        c["splits"].get("farm").is_none(),
        "no farm episode is paired: {c}"
    );
    let o = eval(
        dir.path(),
        &[
            "--run",
            fixed.to_str().unwrap(),
            "--run",
            random.to_str().unwrap(),
            "--baseline",
            "fixed",
        ],
    );
    assert!(
        text(&o.stdout).contains(
            "random: 1 episode left out of the pairing (missing from one of the two runs): farm_1"
        ),
        "{}",
        text(&o.stdout)
    );
}

#[test]
fn ci_none_prints_the_bare_table_and_bad_values_are_refused() {
    let (dir, fixed, random) = runs();
    let (f, r) = (fixed.to_str().unwrap(), random.to_str().unwrap());
    let o = eval(dir.path(), &["--run", f, "--ci", "none"]);
    assert!(o.status.success());
    assert!(!text(&o.stdout).contains('['), "{}", text(&o.stdout));
    let o = eval(
        dir.path(),
        &["--run", f, "--run", r, "--ci", "none", "--baseline", f],
    );
    assert!(o.status.success());
    let t = text(&o.stdout);
    assert!(
        !t.contains("percentile-bootstrap") && t.contains("Paired with fixed"),
        "{t}"
    );

    for (args, says) in [
        (vec!["--run", f, "--ci", "1.5"], "between 0 and 1"),
        (vec!["--run", f, "--ci", "nan"], "between 0 and 1"),
        (vec!["--run", f, "--resamples", "5"], "100..=1000000"),
        (
            vec!["--run", f, "--run", r, "--baseline", "/nowhere/else"],
            "not one of the --run folders",
        ),
        (
            vec!["--run", f, "--baseline", f],
            "needs at least one other --run",
        ),
    ] {
        let o = eval(dir.path(), &args);
        let e = text(&o.stderr);
        assert!(
            !o.status.success() && o.status.code() != Some(101),
            "{args:?}: {e}"
        );
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn one_folder_twice_is_refused_and_two_of_one_name_are_told_apart() {
    let (dir, fixed, random) = runs();
    let f = fixed.to_str().unwrap();
    let o = eval(dir.path(), &["--run", f, "--run", f]);
    assert!(!o.status.success());
    assert!(
        text(&o.stderr).contains("is given twice"),
        "{}",
        text(&o.stderr)
    );
    // Another folder also called "fixed".
    let other = dir.path().join("other/fixed");
    std::fs::create_dir_all(other.parent().unwrap()).unwrap();
    std::fs::rename(&random, &other).unwrap();
    let o = eval(
        dir.path(),
        &[
            "--run",
            f,
            "--run",
            other.to_str().unwrap(),
            "--baseline",
            f,
            "--format",
            "csv",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let csv = text(&o.stdout);
    let row = csv
        .lines()
        .find(|l| l.starts_with(&format!("{},all,", other.display())))
        .unwrap_or_else(|| panic!("{csv}"));
    assert!(
        row.contains(&format!(",{f},")),
        "the baseline is named by its path: {row}"
    );
}

/// `--seed` reaches the resampling: one seed gives the same intervals every time, two
/// seeds give different ones (on six episodes a bootstrap interval of NE moves with the
/// draws), so a seed that was ignored or fixed would show.
#[test]
fn the_seed_decides_the_intervals() {
    let (dir, _fixed, random) = runs();
    let r = random.to_str().unwrap();
    let ne = |seed: &str| -> serde_json::Value {
        let o = eval(
            dir.path(),
            &["--run", r, "--format", "json", "--seed", seed],
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["runs"][0]["intervals"]["all"]["NE"].clone()
    };
    let (one, two) = (ne("1"), ne("2"));
    assert!(one.is_array(), "{one}");
    assert_eq!(one, ne("1"));
    assert_ne!(one, two, "seeds 1 and 2 drew the same resamples");
}
