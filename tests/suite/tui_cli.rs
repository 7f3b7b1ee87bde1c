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

/// Plain `agrivln` and `agrivln view` start the same way: display flags reach the default
/// view, and `view` with nothing chosen opens the shipped episodes with the sample run on
/// the first episode, as plain `agrivln` does; anything chosen is kept.
#[test]
fn the_plain_command_and_view_start_alike() {
    use agrivln::cli::view::{ProtocolArg, ViewArgs};
    use agrivln::cli::{Cli, Command};
    use clap::Parser;
    let top = Cli::try_parse_from(["agrivln", "--protocol", "sixel", "--theme", "light"]).unwrap();
    assert!(top.command.is_none());
    assert_eq!(top.display.protocol, ProtocolArg::Sixel);
    assert_eq!(top.display.theme, "light");
    // Tests run in the package's folder, which ships episodes/ and sample-runs/.
    let plain = ViewArgs::first_look(top.display.clone());
    assert_eq!(
        plain.runs,
        [std::path::PathBuf::from(agrivln::cli::view::SAMPLE_RUN)]
    );
    assert!(plain.episode.is_some());
    let Some(Command::View(v)) = Cli::try_parse_from(["agrivln", "view", "--protocol", "sixel"])
        .unwrap()
        .command
    else {
        panic!("view parses as view");
    };
    let v = v.with_first_look();
    assert_eq!(
        (v.runs.clone(), v.episode.clone()),
        (plain.runs.clone(), plain.episode.clone())
    );
    assert_eq!(v.display.protocol, ProtocolArg::Sixel);
    // A run or a dataset of one's own is kept as chosen.
    let Some(Command::View(mine)) =
        Cli::try_parse_from(["agrivln", "view", "episodes", "--run", "elsewhere"])
            .unwrap()
            .command
    else {
        panic!("view parses as view");
    };
    assert_eq!(
        mine.with_first_look().runs,
        [std::path::PathBuf::from("elsewhere")]
    );
}
