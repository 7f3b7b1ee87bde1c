//! Marking an object in the viewer (cursor on): space adds the cursor's cell to a mark,
//! enter names the object and saves the mark where `agrivln marks` and `agrivln misalign`
//! keep and read them; esc drops the mark; a mark that cannot be saved says so in place.

use ratatui::crossterm::event::KeyCode;

use crate::tui_support::{Harness, args, write_fixture};

fn viewer(root: &std::path::Path) -> Harness {
    Harness::new(
        &args(
            &root.join("dataset"),
            &[root.join("runs/good-run")],
            Some(&root.join("depth")),
        ),
        160,
        48,
    )
}

#[test]
fn the_viewer_marks_an_object_on_the_cells_under_the_cursor() {
    let d = tempfile::tempdir().unwrap();
    write_fixture(d.path());
    let mut h = viewer(d.path());
    h.key(KeyCode::Enter);
    let id = h.app.episode().unwrap().id;
    h.keys("c");
    let (c0, r0) = h.app.cursor().unwrap();
    h.key(KeyCode::Char(' '));
    h.keys("l");
    h.key(KeyCode::Char(' '));
    let s = h.screen();
    assert!(s.contains("2 cells marked; enter names the object"), "{s}");
    // The marked cells carry a `+` in the matrix (the cursor's its `▶`).
    assert!(s.contains('+'), "{s}");
    h.key(KeyCode::Enter);
    h.keys("the crate");
    let s = h.screen();
    assert!(s.contains("object on 2 marked cells: the crate"), "{s}");
    // While the name is typed, keys are text: `q` does not quit.
    h.keys("q");
    assert!(!h.app.quit_requested());
    h.key(KeyCode::Backspace);
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("marked the crate on 2 cells at 0'0"), "{s}");
    assert!(!s.contains("label maps"), "this episode has none: {s}");
    let file = d.path().join(format!("dataset/.agrivln-marks/{id}.json"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    let m = &v["marks"][0];
    assert_eq!(m["object"], "the crate");
    assert_eq!(m["time"], "0'0");
    assert_eq!(m["by"], "human");
    // Cells as every output writes them: (row,col) counted from 1.
    assert_eq!(
        m["cells"],
        serde_json::json!([[r0 + 1, c0 + 1], [r0 + 1, c0 + 2]]),
        "{v:#}"
    );
    // The file is what `agrivln marks` reads.
    let o = crate::common::agrivln(&["marks", "list", d.path().join("dataset").to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("the crate"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // Esc drops a mark being made, and leaves the cursor on.
    h.key(KeyCode::Char(' '));
    h.key(KeyCode::Esc);
    assert!(h.screen().contains("object mark dropped"));
    assert!(h.app.cursor().is_some() && h.app.mode().mark().is_none());
    // Esc while naming goes back to the cells.
    h.key(KeyCode::Enter);
    h.keys("x");
    h.key(KeyCode::Esc);
    assert!(h.screen().contains("the marked cells are kept"));
    assert_eq!(h.app.mode().mark().map(|m| m.cells.len()), Some(1));
    // A folder that cannot be written: said in place, and the viewer goes on.
    std::fs::remove_file(&file).unwrap();
    std::fs::remove_dir(file.parent().unwrap()).unwrap();
    std::fs::write(file.parent().unwrap(), b"in the way").unwrap();
    h.key(KeyCode::Enter);
    h.keys("the post");
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("mark not saved"), "{s}");
    assert!(!h.app.quit_requested());
}

/// On a synthetic episode the label maps are the object truth: a mark is kept, and the
/// status line says that misalign checks the label maps instead.
#[test]
fn a_mark_on_an_episode_with_label_maps_says_they_count_instead() {
    let d = tempfile::tempdir().unwrap();
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes/farm_1");
    let ds = d.path().join("ds");
    crate::common::copy_dir(&shipped, &ds.join("farm_1"));
    let mut h = Harness::new(&args(&ds, &[], None), 160, 48);
    h.key(KeyCode::Enter);
    h.keys("c");
    h.key(KeyCode::Enter);
    h.keys("the post");
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(
        s.contains("marked the post")
            && s.contains("has label maps, which misalign checks instead"),
        "{s}"
    );
    assert!(ds.join(".agrivln-marks/farm_1.json").is_file());
}

/// The marks saved for a frame are drawn on it (double lines) when the episode is opened
/// again, and X with the cursor on one of their cells takes them back, as in annotation.
#[test]
fn the_viewer_draws_saved_marks_and_x_takes_them_back() {
    let d = tempfile::tempdir().unwrap();
    write_fixture(d.path());
    let mut h = viewer(d.path());
    h.key(KeyCode::Enter);
    assert!(!h.screen().contains('╔'));
    h.keys("c");
    h.key(KeyCode::Char(' '));
    h.key(KeyCode::Enter);
    h.keys("the crate");
    h.key(KeyCode::Enter);
    // Back to the browser and in again: the mark is still drawn.
    h.key(KeyCode::Esc);
    h.key(KeyCode::Esc);
    h.key(KeyCode::Enter);
    assert!(h.screen().contains('╔'), "{}", h.screen());
    h.keys("c");
    h.keys("X");
    let s = h.screen();
    assert!(s.contains("removed the mark of the crate at 0'0"), "{s}");
    assert!(!s.contains('╔'), "{s}");
    let id = h.app.episode().unwrap().id;
    let file = d.path().join(format!("dataset/.agrivln-marks/{id}.json"));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(v["marks"], serde_json::json!([]));
    // A mark `agrivln marks` adds while the episode is closed shows when it is opened.
    h.key(KeyCode::Esc);
    h.key(KeyCode::Esc);
    let o = crate::common::agrivln(&[
        "marks",
        "add",
        d.path().join("dataset").to_str().unwrap(),
        &id.to_string(),
        "0'0",
        "the post",
        "--cells",
        "1,1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    h.key(KeyCode::Enter);
    assert!(h.screen().contains('╔'), "{}", h.screen());
}
