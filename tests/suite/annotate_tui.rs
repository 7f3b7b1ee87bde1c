//! `agrivln annotate` through the app's event API (no terminal): annotate, undo, note, quit
//! half-way, resume, STOP confirmation, finish, evaluate as the Human row; what the
//! annotator is (not) shown; remapped keys; a snapshot of the annotation screen.

use crate::tui_support;

use std::path::{Path, PathBuf};

use agrivln::cli::annotate::AnnotateArgs;
use agrivln_agent::annotate::{ANNOTATOR_FIELD, WALL_TIME_FIELD};
use agrivln_core::episode::Dataset;
use agrivln_core::run::{EpisodeRun, RunDir, StopType};
use agrivln_eval::{EvalOptions, evaluate_run};
use ratatui::crossterm::event::KeyCode;
use tui_support::{Harness, scrub, shared_fixture as fixture};

fn args(out: &Path, annotator: &str) -> AnnotateArgs {
    AnnotateArgs {
        dataset: fixture().join("dataset"),
        annotator: annotator.into(),
        out: out.to_path_buf(),
        episodes: Vec::new(),
        show_depth: false,
        reveal: false,
        depth: Default::default(),
        display: agrivln::cli::view::DisplayArgs {
            protocol: agrivln::cli::view::ProtocolArg::Halfblocks,
            ..Default::default()
        },
    }
}

fn actions(run: &EpisodeRun) -> Vec<String> {
    run.predictions()
        .iter()
        .map(|p| p.action.clone().unwrap_or_default())
        .collect()
}

#[test]
fn annotate_undo_quit_resume_and_evaluate_as_the_human_row() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human-ana");
    let mut h = Harness::annotate(&args(&out, "ana"), 100, 30).unwrap();
    let s = h.screen();
    assert!(
        s.contains("farm_1") && s.contains("0'0") && s.contains("episode 1/2"),
        "{s}"
    );
    assert!(s.contains("Walk forward along the crop row"), "{s}");

    // Five FORWARD by three different keys, a LEFT ROTATE, then undo it.
    h.keys("1w1");
    h.key(KeyCode::Up);
    h.keys("w2");
    let farm = out.join("farm_1");
    assert_eq!(EpisodeRun::load(&farm).unwrap().predictions().len(), 6);
    h.keys("u");
    assert_eq!(EpisodeRun::load(&farm).unwrap().predictions().len(), 5);
    // A note for the next step: typed keys are text, not actions ("1" stays a character).
    h.keys("t");
    h.keys("red post 1 ahead");
    h.key(KeyCode::Enter);
    assert!(h.screen().contains("note: red post 1 ahead"));
    h.keys(&"w".repeat(15));
    assert!(h.screen().contains("4'0"));
    // Quit half-way: everything is already on disk.
    h.keys("q");
    assert!(h.app.quit_requested());
    drop(h);
    let saved = EpisodeRun::load(&farm).unwrap();
    assert_eq!(actions(&saved), vec!["[FORWARD]"; 20]);
    let p5 = &saved.predictions()[5];
    assert_eq!(p5.thought.as_deref(), Some("red post 1 ahead"));
    assert_eq!(p5.extra[ANNOTATOR_FIELD], "ana");
    assert!(p5.extra[WALL_TIME_FIELD].as_f64().unwrap() >= 0.0);
    assert_eq!(saved.predictions()[4].thought, None);
    assert_eq!(saved.tokens.as_ref().unwrap().len(), 20);

    // Resume where we stopped.
    let mut h = Harness::annotate(&args(&out, "ana"), 100, 30).unwrap();
    let s = h.screen();
    assert!(s.contains("farm_1 4'0"), "{s}");
    // Nothing tells the annotator how many frames the episode has (roughly where its label
    // stop is): no step count, no "of 27".
    assert!(!s.contains("step 21") && !s.contains("/27"), "{s}");
    // STOP asks first; any other key cancels it without recording anything.
    h.keys("s");
    assert!(h.screen().contains("STOP at 4'0? y confirms"));
    h.keys("w");
    assert!(h.screen().contains("STOP cancelled"));
    assert_eq!(EpisodeRun::load(&farm).unwrap().predictions().len(), 20);
    h.keys("ww");
    h.key(KeyCode::Char('4'));
    h.keys("y");
    let s = h.screen();
    assert!(s.contains("garden_2") && s.contains("episode 2/2"), "{s}");
    let saved = EpisodeRun::load(&farm).unwrap();
    assert_eq!(saved.predictions().len(), 23);
    assert_eq!(saved.predictions()[22].action.as_deref(), Some("[STOP]"));
    assert_eq!(saved.predictions()[22].time, "4'4");
    // garden_2: four LEFT ROTATE, then STOP.
    h.keys("aaaa");
    h.keys("sy");
    let s = h.screen();
    assert!(s.contains("All 2 episodes are annotated"), "{s}");

    // Scored as the Human row.
    let (ds, _) = Dataset::discover(&fixture().join("dataset")).unwrap();
    let eps: Vec<_> = ds.load_all().into_iter().map(|r| r.unwrap().0).collect();
    let ev = evaluate_run(&eps, &RunDir::new(&out), &EvalOptions::default());
    let farm = ev
        .scores
        .iter()
        .find(|s| s.id.to_string() == "farm_1")
        .unwrap();
    // STOP at 4.4 s against the label stop 5.0: t1 = 0.6 s of t2 = 3.0 + 1.6 s of FORWARD,
    // NE = 0.6 / 4.6 × 6.5 m = 0.848 m → success; ISR 1/1.
    assert_eq!((farm.kind, farm.stop_t), (StopType::ValidStop, 4.4));
    assert_eq!((farm.sr, farm.ne, farm.isr), (1, 0.848, (1, 1)));
    // garden_2's STOP at 0.8 s comes before the scan's first look at 2.0 s: no_stop.
    let garden = ev
        .scores
        .iter()
        .find(|s| s.id.to_string() == "garden_2")
        .unwrap();
    assert_eq!((garden.kind, garden.sr), (StopType::NoStop, 0));

    // Reopening a finished folder shows it finished; undo reopens the last episode.
    let mut h = Harness::annotate(&args(&out, "ana"), 100, 30).unwrap();
    assert!(h.screen().contains("All 2 episodes are annotated"));
    h.keys("u");
    let s = h.screen();
    assert!(s.contains("garden_2 0'8"), "{s}");
    assert_eq!(
        EpisodeRun::load(&out.join("garden_2"))
            .unwrap()
            .predictions()
            .len(),
        4
    );
}

#[test]
fn ground_truth_and_depth_only_when_asked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    let mut h = Harness::annotate(&args(&out, "ana"), 120, 36).unwrap();
    h.keys("ww");
    let s = h.screen();
    for hidden in ["label", "SR ", "depth", "timeline", "good-run"] {
        assert!(
            !s.contains(hidden),
            "{hidden:?} shown without --reveal:\n{s}"
        );
    }
    let mut a = args(&out, "ana");
    a.reveal = true;
    a.show_depth = true;
    a.depth.dir = Some(fixture().join("depth"));
    let mut h = Harness::annotate(&a, 120, 36).unwrap();
    let s = h.screen();
    assert!(s.contains("timeline") && s.contains("label stop"), "{s}");
    assert!(s.contains("depth"), "{s}");
    // The revealed timeline follows the steps as they are entered.
    h.keys("w");
    assert_eq!(h.app.run_episode(0).unwrap().0.predictions().len(), 3);
}

#[test]
fn a_folder_is_continued_only_by_its_annotator_and_never_over_a_model_run() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    let mut h = Harness::annotate(&args(&out, "ana"), 100, 30).unwrap();
    h.keys("w");
    drop(h);
    let err = Harness::annotate(&args(&out, "ben"), 100, 30)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("farm_1/predict.json") && err.contains("annotated by \"ana\""),
        "{err}"
    );
    let model: PathBuf = fixture().join("runs/good-run");
    let err = Harness::annotate(&args(&model, "ana"), 100, 30)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("is not an annotation"), "{err}");
    let mut bad = args(&out, "ana");
    bad.episodes = vec!["forest_*".into()];
    let err = Harness::annotate(&bad, 100, 30).err().unwrap().to_string();
    assert!(
        err.contains("no episode") && err.contains("forest_*"),
        "{err}"
    );
}

#[test]
fn annotation_keys_are_remappable() {
    let tmp = tempfile::tempdir().unwrap();
    let keys = tmp.path().join("keys.toml");
    std::fs::write(
        &keys,
        "[annotate]\nforward = [\"f\"]\nundo = [\"backspace\"]\n",
    )
    .unwrap();
    let out = tmp.path().join("human");
    let mut a = args(&out, "ana");
    a.display.keys = Some(keys);
    let mut h = Harness::annotate(&a, 100, 30).unwrap();
    h.keys("ff1");
    let run = EpisodeRun::load(&out.join("farm_1")).unwrap();
    assert_eq!(
        actions(&run),
        vec!["[FORWARD]"; 2],
        "1 is no longer FORWARD"
    );
    h.key(KeyCode::Backspace);
    assert_eq!(
        EpisodeRun::load(&out.join("farm_1"))
            .unwrap()
            .predictions()
            .len(),
        1
    );
    h.keys("?");
    let s = h.screen();
    assert!(s.contains("annotate FORWARD") && s.contains("f "), "{s}");
    h.key(KeyCode::Esc);
    // A pending STOP is taken back by any key, bound or not, help included.
    for k in ['k', '?'] {
        h.keys("s");
        assert!(h.app.mode().annotation().unwrap().session.confirming_stop());
        h.keys(&k.to_string());
        let s = h.screen();
        assert!(
            s.contains("STOP cancelled") && !s.contains("keys ·"),
            "{k}: {s}"
        );
    }
    // Ctrl-C quits even while a note is being typed.
    h.keys("t");
    h.keys("half a note");
    h.key_mod(
        KeyCode::Char('c'),
        ratatui::crossterm::event::KeyModifiers::CONTROL,
    );
    assert!(h.app.quit_requested());
}

#[test]
fn ctrl_c_quits_and_the_footer_names_the_keys_that_really_quit() {
    let tmp = tempfile::tempdir().unwrap();
    let keys = tmp.path().join("keys.toml");
    // q is STOP here and Ctrl-C is zoom: neither may be offered as what it no longer does.
    std::fs::write(&keys, "[annotate]\nstop = [\"q\"]\nzoom = [\"ctrl+c\"]\n").unwrap();
    let out = tmp.path().join("human");
    let mut a = args(&out, "ana");
    a.display.keys = Some(keys);
    let mut h = Harness::annotate(&a, 100, 30).unwrap();
    let s = h.screen();
    let footer = s.lines().rev().find(|l| !l.trim().is_empty()).unwrap();
    assert!(footer.contains("ctrl+c quit"), "{footer}");
    assert!(!footer.contains("q quit"), "{footer}");
    assert!(footer.contains("q STOP"), "{footer}");
    assert!(!footer.contains("zoom"), "{footer}");
    h.keys("q");
    assert!(!h.app.quit_requested());
    assert!(h.app.mode().annotation().unwrap().session.confirming_stop());
    // Even a pending STOP does not hold Ctrl-C back, nor does its binding to zoom.
    h.key_mod(
        KeyCode::Char('c'),
        ratatui::crossterm::event::KeyModifiers::CONTROL,
    );
    assert!(h.app.quit_requested());
    assert!(
        EpisodeRun::load(&out.join("farm_1"))
            .map(|r| r.predictions().is_empty())
            .unwrap_or(true),
        "the STOP was never confirmed"
    );
}

#[test]
fn the_help_offers_only_keys_that_do_their_action() {
    let tmp = tempfile::tempdir().unwrap();
    let keys = tmp.path().join("keys.toml");
    std::fs::write(&keys, "[annotate]\nstop = [\"q\"]\n").unwrap();
    let mut a = args(&tmp.path().join("human"), "ana");
    a.display.keys = Some(keys);
    let mut h = Harness::annotate(&a, 120, 50).unwrap();
    h.keys("?");
    let s = h.screen();
    let quit: Vec<&str> = s
        .lines()
        .filter(|l| l.contains("│") && l.contains(" quit "))
        .collect();
    assert_eq!(quit.len(), 1, "{s}");
    // q stops here; only Ctrl-C still quits, and the help says so.
    assert!(quit[0].contains("ctrl+c"), "{s}");
    assert!(!quit[0].contains("q/") && !quit[0].contains(" q "), "{s}");
    assert!(
        s.lines().any(|l| l.contains(" q ") && l.contains("STOP")),
        "{s}"
    );
}

#[test]
fn a_key_map_with_no_way_to_quit_is_refused_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    for (text, entry) in [
        ("[global]\nquit = []\n", "global.quit lists no key"),
        ("[global]\nquit = [1, 2]\n", "global.quit: 1 is not a key"),
        (
            "[global]\nquit = [\"q\"]\n[annotate]\nstop = [\"q\"]\n",
            "annotate.stop takes \"q\" from global.quit",
        ),
        ("[global]\nhelp = [\"q\"]\n", "both bind \"q\""),
    ] {
        let keys = tmp.path().join("keys.toml");
        std::fs::write(&keys, text).unwrap();
        let mut a = args(&out, "ana");
        a.display.keys = Some(keys.clone());
        let Err(e) = Harness::annotate(&a, 100, 30) else {
            panic!("{text:?} was accepted")
        };
        let e = format!("{e:#}");
        assert!(
            e.contains(&keys.display().to_string()) && e.contains(entry),
            "{text:?}: {e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
    }
}

#[test]
fn snapshot_of_the_annotation_screen() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    let mut a = args(&out, "ana");
    a.show_depth = true;
    a.depth.dir = Some(fixture().join("depth"));
    let mut h = Harness::annotate(&a, 100, 30).unwrap();
    h.keys("w2");
    h.keys("t");
    h.keys("post on the left");
    h.key(KeyCode::Enter);
    h.keys("s");
    let s = scrub(&h.screen(), tmp.path());
    assert!(
        !s.contains("step 3/27") && !s.contains("/27"),
        "no frame count: {s}"
    );
    insta::assert_snapshot!("annotate_screen_100x30", s);
}

#[test]
fn the_newest_steps_stay_in_view_at_120x30() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    let mut h = Harness::annotate(&args(&out, "ana"), 120, 30).unwrap();
    // Notes make the lines above the list wrap; the list must still end at the newest.
    h.keys("t");
    h.keys("a long note about the red post that is somewhere ahead on the left of the row");
    h.key(KeyCode::Enter);
    h.keys(&"w".repeat(22));
    let s = h.screen();
    assert!(s.contains("4'2 [FORWARD]"), "the newest step is shown: {s}");
    assert!(!s.contains(" 0'0 [FORWARD]"), "the oldest gave way: {s}");
}

/// An annotation folder says what it is in run.json (method `human`), so `eval` names the
/// row instead of calling its method unknown; a folder whose run.json is a model's is
/// refused.
#[test]
fn an_annotation_writes_run_json_naming_the_human_row() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("human");
    let mut h = Harness::annotate(&args(&out, "ana"), 100, 30).unwrap();
    h.keys("w");
    drop(h);
    let m = agrivln_core::run::RunManifest::load(&out).unwrap().unwrap();
    assert_eq!(m.method, "human");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(["eval", "--ci", "none", "-d"])
        .arg(fixture().join("dataset"))
        .arg("-r")
        .arg(&out)
        .output()
        .unwrap();
    let said =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("human: human"), "{said}");
    assert!(!said.contains("method and prompts unknown"), "{said}");
    let model = tmp.path().join("model");
    let mut mm = agrivln_core::run::RunManifest::new("mde-matrix");
    mm.matrix = Some("16x9".into());
    std::fs::create_dir_all(&model).unwrap();
    agrivln_core::fsio::write_json(&agrivln_core::run::RunManifest::path(&model), &mm, 2).unwrap();
    let err = Harness::annotate(&args(&model, "ana"), 100, 30)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("run.json of a mde-matrix run"), "{err}");
}
