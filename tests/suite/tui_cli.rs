//! `agrivln view` on bad input: one clear sentence and exit status 1, before the terminal is
//! taken over.

use crate::common;

use common::{agrivln, fixture, stderr};

#[test]
fn a_missing_dataset_is_one_sentence() {
    let o = agrivln(&["view", "/nonexistent/episodes"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("dataset folder not found"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

#[test]
fn plain_agrivln_views_episodes_in_the_current_folder() {
    let dir = tempfile::tempdir().unwrap();
    let o = common::isolate(&mut std::process::Command::new(env!(
        "CARGO_BIN_EXE_agrivln"
    )))
    .current_dir(dir.path())
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("episodes") && e.contains("not found"), "{e}");
}

#[test]
fn estimator_without_depth_says_what_it_needs() {
    let ds = fixture().join("dataset");
    let o = agrivln(&["view", ds.to_str().unwrap(), "--estimator", "depth_pro"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--estimator needs --depth-dir DIR"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn no_terminal_is_refused_clearly() {
    let ds = fixture().join("dataset");
    let o = agrivln(&["view", ds.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("needs an interactive terminal"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_theme_and_missing_run_name_the_file() {
    let ds = fixture().join("dataset");
    let o = agrivln(&["view", ds.to_str().unwrap(), "--theme", "neon"]);
    assert!(
        stderr(&o).contains("neither a built-in theme"),
        "{}",
        stderr(&o)
    );
    let o = agrivln(&["view", ds.to_str().unwrap(), "--run", "/nonexistent/run"]);
    assert!(
        stderr(&o).contains("run folder not found"),
        "{}",
        stderr(&o)
    );
}
