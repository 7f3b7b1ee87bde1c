//! Marking objects while annotating (`agrivln annotate`, cursor on with `c`): space adds the
//! cursor's cell, enter names the object and saves the mark for this episode and frame
//! where `agrivln marks` and `agrivln misalign` keep and read them, by the annotator's name;
//! the action keys wait while the cursor is on; the marks of a frame show again when the
//! annotator comes back to it, and `X` takes them back; a marks file that cannot be read is
//! one sentence, and annotation goes on.

use std::path::{Path, PathBuf};

use agrivln::cli::annotate::AnnotateArgs;
use agrivln_core::run::EpisodeRun;
use ratatui::crossterm::event::KeyCode;

use crate::tui_support::{Harness, write_fixture};

fn args(dataset: &Path, out: &Path) -> AnnotateArgs {
    AnnotateArgs {
        dataset: dataset.to_path_buf(),
        annotator: "ana".into(),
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

/// A dataset of its own (marks are written beside it) and the annotation folder.
fn fixture(d: &Path) -> (PathBuf, PathBuf) {
    write_fixture(d);
    (d.join("dataset"), d.join("human-ana"))
}

fn marks_file(dataset: &Path) -> PathBuf {
    dataset.join(".agrivln-marks/farm_1.json")
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// Steps entered so far: in the session and in the autosaved folder.
fn steps(h: &Harness, out: &Path) -> (usize, usize) {
    let session = h.app.mode().annotation().unwrap().session.steps().len();
    let saved = EpisodeRun::load(&out.join("farm_1")).map_or(0, |r| r.predictions().len());
    (session, saved)
}

/// Marks the cursor's cell and the one right of it with `c`, space, `l`, space, then names
/// them `name`; the cells, `(row, col)` from 0.
fn mark_two(h: &mut Harness, name: &str) -> [(usize, usize); 2] {
    h.keys("c");
    let (c0, r0) = h.app.cursor().expect("c turns the cursor on");
    h.key(KeyCode::Char(' '));
    h.keys("l");
    h.key(KeyCode::Char(' '));
    let s = h.screen();
    assert!(s.contains("2 cells marked; enter names the object"), "{s}");
    h.key(KeyCode::Enter);
    h.keys(name);
    h.key(KeyCode::Enter);
    [(r0, c0), (r0, c0 + 1)]
}

#[test]
fn an_annotator_marks_two_cells_of_an_object_on_the_frame_in_view() {
    let d = tempfile::tempdir().unwrap();
    let (ds, out) = fixture(d.path());
    let mut h = Harness::annotate(&args(&ds, &out), 100, 30).unwrap();
    let s = h.screen();
    // The footer and the pane offer the key.
    assert!(
        s.contains("c mark") && s.contains("c to mark an object"),
        "{s}"
    );
    h.keys("w");
    assert!(h.screen().contains("farm_1 0'2"));
    h.keys("c");
    let (c, r) = h.app.cursor().unwrap();
    let s = h.screen();
    // The frame's title names the cell as every output writes it; the footer has the
    // marking keys instead of the actions.
    assert!(
        s.contains(&format!("frame 0'2 ({},{})", r + 1, c + 1)),
        "{s}"
    );
    assert!(
        s.contains("space mark cell") && s.contains("enter name object"),
        "{s}"
    );
    assert!(!s.contains("1 FORWARD"), "{s}");
    h.keys("c");
    assert!(h.app.cursor().is_none(), "c again turns it off");

    let cells = mark_two(&mut h, "the tank");
    let s = h.screen();
    assert!(s.contains("marked the tank on 2 cells at 0'2"), "{s}");
    assert!(s.contains(".agrivln-marks"), "{s}");
    assert!(!s.contains("label maps"), "this episode has none: {s}");
    // The saved mark is drawn on the frame (double lines) and listed in the pane.
    assert!(s.contains('╔') && s.contains("the tank (2 cells)"), "{s}");
    assert!(h.app.mode().mark().is_none(), "the mark is done");

    let v = read_json(&marks_file(&ds));
    assert_eq!(v["episode"], "farm_1");
    let m = &v["marks"][0];
    assert_eq!(m["object"], "the tank");
    assert_eq!(m["time"], "0'2");
    assert_eq!(m["by"], serde_json::json!({"annotator": "ana"}));
    let [(r0, c0), (r1, c1)] = cells;
    assert_eq!(
        m["cells"],
        serde_json::json!([[r0 + 1, c0 + 1], [r1 + 1, c1 + 1]]),
        "{v:#}"
    );
    // What `agrivln marks` reads, and who it says marked.
    let o = crate::common::agrivln(&["marks", "list", ds.to_str().unwrap()]);
    let listed = String::from_utf8_lossy(&o.stdout);
    assert!(
        listed.contains(&format!(
            "farm_1\t0'2\tthe tank\t({},{}) ({},{})\thuman ana",
            r0 + 1,
            c0 + 1,
            r1 + 1,
            c1 + 1
        )),
        "{listed}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The A2A files and the annotation are untouched by marking.
    assert_eq!(steps(&h, &out), (1, 1));
    assert!(!ds.join("farm_1/.agrivln-marks").exists());
}

#[test]
fn the_action_keys_wait_while_the_cursor_is_on() {
    let d = tempfile::tempdir().unwrap();
    let (ds, out) = fixture(d.path());
    let mut h = Harness::annotate(&args(&ds, &out), 100, 30).unwrap();
    h.keys("w");
    assert_eq!(steps(&h, &out), (1, 1));
    h.keys("c");
    let at = h.app.cursor().unwrap();
    // Every action key, the arrow FORWARD is bound to, undo, a STOP and its confirmation,
    // and a note: none is entered, and the cursor stays where it is but for ↑.
    h.keys("1w2a3d4syut");
    assert_eq!(steps(&h, &out), (1, 1));
    assert!(h.screen().contains("farm_1 0'2"));
    let s = h.screen();
    assert!(
        s.contains("marking objects: esc takes the cursor off before actions are entered"),
        "{s}"
    );
    assert!(!s.contains("STOP at") && !s.contains("note:"), "{s}");
    assert_eq!(h.app.cursor(), Some(at));
    h.key(KeyCode::Up);
    assert_eq!(h.app.cursor(), Some((at.0, at.1 - 1)), "↑ moves the cursor");
    assert_eq!(steps(&h, &out), (1, 1));
    // Esc drops a mark being made first, then takes the cursor off; then keys act again.
    h.key(KeyCode::Char(' '));
    h.key(KeyCode::Esc);
    assert!(h.screen().contains("object mark dropped"));
    assert!(h.app.cursor().is_some());
    h.key(KeyCode::Esc);
    assert!(h.app.cursor().is_none());
    h.keys("w");
    assert_eq!(steps(&h, &out), (2, 2));
    assert!(!marks_file(&ds).exists(), "nothing was saved");
}

#[test]
fn the_marks_of_a_frame_show_again_when_the_annotator_comes_back_to_it() {
    let d = tempfile::tempdir().unwrap();
    let (ds, out) = fixture(d.path());
    let mut h = Harness::annotate(&args(&ds, &out), 100, 30).unwrap();
    h.keys("w");
    let [(r, c), _] = mark_two(&mut h, "the tank");
    h.key(KeyCode::Esc);
    // The next frame has no mark of its own.
    h.keys("w");
    let s = h.screen();
    assert!(s.contains("farm_1 0'4") && !s.contains("the tank ("), "{s}");
    assert!(!s.contains('╔'), "{s}");
    // Undo comes back to 0'2: its mark is listed and drawn again.
    h.keys("u");
    let s = h.screen();
    assert!(
        s.contains("farm_1 0'2") && s.contains("the tank (2 cells)"),
        "{s}"
    );
    assert!(s.contains('╔'), "{s}");
    // So does a new session resuming there.
    drop(h);
    let mut h = Harness::annotate(&args(&ds, &out), 100, 30).unwrap();
    let s = h.screen();
    assert!(
        s.contains("farm_1 0'2") && s.contains("the tank (2 cells)"),
        "{s}"
    );

    // X on a cell of the mark takes it back (after saying when there is none there).
    h.keys("c");
    assert_eq!(h.app.cursor(), Some((c, r)));
    h.keys("k");
    h.keys("X");
    let s = h.screen();
    assert!(
        s.contains(&format!("no saved mark on ({},{}) at 0'2", r, c + 1)),
        "{s}"
    );
    h.keys("j");
    h.keys("X");
    let s = h.screen();
    assert!(s.contains("removed the mark of the tank at 0'2"), "{s}");
    assert!(!s.contains("the tank (2 cells)") && !s.contains('╔'), "{s}");
    assert_eq!(read_json(&marks_file(&ds))["marks"], serde_json::json!([]));
}

#[test]
fn an_unreadable_marks_file_is_one_sentence_and_annotation_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let (ds, out) = fixture(d.path());
    std::fs::create_dir_all(marks_file(&ds).parent().unwrap()).unwrap();
    std::fs::write(marks_file(&ds), b"{\"format\": 3").unwrap();
    let mut h = Harness::annotate(&args(&ds, &out), 120, 30).unwrap();
    let s = h.screen();
    assert!(s.contains("marks of farm_1 not read: "), "{s}");
    assert!(s.contains("marks not read: "), "the pane says it too: {s}");
    h.keys("w");
    assert_eq!(steps(&h, &out), (1, 1));
    // An empty name is refused; the name is asked again.
    h.keys("c");
    h.key(KeyCode::Enter);
    h.keys("  ");
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("an object mark needs a name"), "{s}");
    assert!(
        h.app.mode().mark().is_some_and(|m| m.naming.is_some()),
        "still naming"
    );
    h.keys("the tank");
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("mark not saved: "), "{s}");
    assert!(!h.app.quit_requested());
    // The file is left as it was, for the annotator to mend.
    assert_eq!(std::fs::read(marks_file(&ds)).unwrap(), b"{\"format\": 3");
    h.key(KeyCode::Esc);
    h.key(KeyCode::Esc);
    h.key(KeyCode::Esc);
    h.keys("w");
    assert_eq!(steps(&h, &out), (2, 2));
}

/// On a synthetic episode the label maps are the object truth: the mark is kept, and the
/// status line says that misalign checks the label maps instead, as in the viewer.
#[test]
fn a_mark_while_annotating_an_episode_with_label_maps_says_they_count_instead() {
    let d = tempfile::tempdir().unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes/farm_1");
    let ds = d.path().join("ds");
    crate::common::copy_dir(&shipped, &ds.join("farm_1"));
    let mut h = Harness::annotate(&args(&ds, &d.path().join("out")), 120, 40).unwrap();
    h.keys("c");
    h.key(KeyCode::Enter);
    h.keys("the farmer");
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(
        s.contains("marked the farmer on 1 cell at 0'0 (this episode has label maps, which misalign checks instead)"),
        "{s}"
    );
    assert!(marks_file(&ds).is_file());
}

/// Once every episode is annotated there is no frame to mark: `c` does nothing, and undo
/// still reopens the last episode.
#[test]
fn no_cursor_once_every_episode_is_done() {
    let d = tempfile::tempdir().unwrap();
    let (ds, out) = fixture(d.path());
    let mut h = Harness::annotate(&args(&ds, &out), 100, 30).unwrap();
    h.keys("sy");
    h.keys("sy");
    assert!(h.screen().contains("All 2 episodes are annotated"));
    h.keys("c");
    assert!(h.app.cursor().is_none());
    h.keys("u");
    assert!(h.screen().contains("garden_2 0'0"), "{}", h.screen());
}
