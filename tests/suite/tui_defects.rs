//! The defects a new user hit, each pinned: marker jumps on the label-stop frame, a
//! matrix that keeps its decimals and scrolls at 80×24, the "too small" notice, the loading
//! note, metrics that wrap between values, the full instruction, the browser's ellipsis and
//! headers, help by screen; and the colours (judge, matrix, deviation window, theme)
//! asserted cell by cell.

use crate::tui_support;

use std::path::{Path, PathBuf};

use agrivln_tui::depth_adapter::color_of;
use agrivln_tui::domain::deviation_window;
use agrivln_tui::panels::rgb;
use agrivln_tui::theme::Theme;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{Event, KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use tui_support::{Harness, args, shared_fixture as fixture};

fn runs(names: &[&str]) -> Vec<PathBuf> {
    names
        .iter()
        .map(|n| fixture().join("runs").join(n))
        .collect()
}

fn full(w: u16, h: u16) -> Harness {
    let root = fixture();
    Harness::new(
        &args(
            &root.join("dataset"),
            &runs(&["good-run", "drifting-run"]),
            Some(&root.join("depth")),
        ),
        w,
        h,
    )
}

/// The text of one screen line.
fn line(b: &Buffer, y: u16) -> String {
    (0..b.area.width).map(|x| b[(x, y)].symbol()).collect()
}

#[test]
fn previous_marker_leaves_the_label_stop_frame() {
    // A label stop between two steps (4.95 s: the 5'0 frame), as the shipped
    // greenhouse_1's 8.051 s is the 8'2 frame.
    let tmp = tempfile::tempdir().unwrap();
    tui_support::write_fixture(tmp.path());
    let ds = tmp.path().join("dataset");
    std::fs::write(
        ds.join("farm_1/label.json"),
        r#"[{"action": "[FORWARD]", "time_range": [0.0, 3.0]},
            {"action": "[WAIT]", "time_range": [3.0, 3.4]},
            {"action": "[FORWARD]", "time_range": [3.4, 4.95]},
            {"action": "[STOP]", "time_range": [4.95, 6.0]}]"#,
    )
    .unwrap();
    let mut h = Harness::new(
        &args(&ds, &[tmp.path().join("runs/good-run")], None),
        120,
        34,
    );
    h.key(KeyCode::Enter);
    h.keys("G");
    h.keys("h");
    assert_eq!(h.app.key().to_string(), "5'0", "the label stop's frame");
    // good-run's STOPs from 4'8 on are markers before it.
    h.keys("M");
    assert_eq!(
        h.app.key().to_string(),
        "4'8",
        "M moves back from the label stop"
    );
    h.keys("m");
    assert_eq!(h.app.key().to_string(), "5'0", "m comes back to it");
    // With nothing earlier, M says so instead of doing nothing.
    h.keys("g");
    h.keys("M");
    assert_eq!(h.app.key().to_string(), "0'0");
    assert!(h.screen().contains("no earlier marker"));
}

#[test]
fn the_matrix_keeps_decimals_and_every_row_is_reachable_at_80x24() {
    let mut h = full(80, 24);
    h.key(KeyCode::Enter);
    let s = h.screen();
    // Rows 5–9 hold values near 2–7 m: shown with two decimals, never whole metres.
    assert!(s.contains("6.48 6.54"), "{s}");
    assert!(s.contains("rows 1–"), "the title says rows are cut: {s}");
    let g = h.app.geometry().episode.clone().unwrap().matrix.unwrap();
    assert!(g.shown_rows < 9, "80×24 cannot show all 9 rows: {g:?}");
    // The wheel scrolls to the last row without the cursor.
    for _ in 0..9 {
        h.wheel_down(g.body.x + 1, g.body.y + 1);
    }
    let g = h.app.geometry().episode.clone().unwrap().matrix.unwrap();
    assert_eq!(g.first_row + g.shown_rows, 9, "{g:?}");
    let s = h.screen();
    assert!(s.contains("/9 "), "{s}");
    assert!(s.contains("2.14 2.20"), "the last row is shown: {s}");
    // And the cursor reaches the last column, scrolling across.
    h.keys("c");
    h.keys(&"l".repeat(15));
    h.keys(&"j".repeat(8));
    assert_eq!(h.app.cursor(), Some((15, 8)));
    let g = h.app.geometry().episode.clone().unwrap().matrix.unwrap();
    assert_eq!(g.first_col + g.shown_cols, 16, "{g:?}");
    assert!(h.screen().contains("(9,16) = "));
}

#[test]
fn a_terminal_too_small_says_so() {
    let mut h = full(60, 20);
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(
        s.contains("The terminal is 60×20") && s.contains("needs 80×24"),
        "{s}"
    );
    // Zoom still works below the minimum.
    h.keys("z");
    let s = h.screen();
    assert!(s.contains("frame 0'0") && !s.contains("needs 80×24"), "{s}");
}

#[test]
fn a_picture_still_loading_says_for_which_step() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    let _ = h.screen();
    // Step without letting the worker's results in: the last frame stays, and says so.
    h.app
        .handle_event(agrivln_tui::AppEvent::Input(Event::Key(KeyEvent::new(
            KeyCode::Char('G'),
            KeyModifiers::NONE,
        ))));
    h.app.prepare(Rect::new(0, 0, 160, 48));
    h.term.draw(|f| agrivln_tui::draw::draw(f, &h.app)).unwrap();
    let b = h.term.backend().buffer().clone();
    let all: String = (0..48).map(|y| line(&b, y)).collect();
    assert!(all.contains("⟳ loading 5'2 (showing 0'0)"), "{all}");
    // Once in, the note is gone.
    let s = h.screen();
    assert!(!s.contains("⟳ loading"), "{s}");
}

#[test]
fn metrics_wrap_between_values_and_the_instruction_is_readable() {
    let mut h = full(120, 34);
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("length 6.5 m"), "{s}");
    assert!(s.contains("high (3)"), "{s}");
    assert!(s.contains("valid_stop 4.8 s"), "{s}");
    // The header cuts the instruction with an ellipsis at 80 columns; i shows all of it.
    let mut h = full(80, 24);
    h.key(KeyCode::Enter);
    assert!(h.screen().lines().next().unwrap().ends_with('…'));
    h.keys("i");
    let s = h.screen();
    assert!(
        s.contains("Walk forward along the crop row and stop at the red post."),
        "{s}"
    );
    h.keys("i");
    assert!(h.app.mode().overlay().is_none());
    // The timeline has time ticks.
    let s = h.screen();
    assert!(
        s.contains("0s") && s.contains("2s") && s.contains("4s"),
        "{s}"
    );
}

#[test]
fn browser_columns_never_run_together() {
    let tmp = tempfile::tempdir().unwrap();
    tui_support::write_fixture(tmp.path());
    let long = tmp.path().join("runs/token-MDE-AgriVLN-main");
    std::fs::rename(tmp.path().join("runs/good-run"), &long).unwrap();
    let mut h = Harness::new(&args(&tmp.path().join("dataset"), &[long], None), 100, 40);
    let s = h.screen();
    assert!(!s.contains("mainstruction"), "{s}");
    assert!(s.contains("token-MDE-AgriVLN-… instruction"), "{s}");
    assert!(
        s.contains("Walk forward along the crop row and sto…"),
        "cut with an ellipsis: {s}"
    );
    // Help in the browser speaks of episodes, not frames.
    h.keys("?");
    let s = h.screen();
    assert!(
        s.contains("first episode") && !s.contains("first frame"),
        "{s}"
    );
    assert!(!s.contains("scroll the thought"), "{s}");
}

#[test]
fn the_subtasks_panel_says_when_there_are_none() {
    let tmp = tempfile::tempdir().unwrap();
    tui_support::write_fixture(tmp.path());
    let run = tmp.path().join("runs/good-run");
    std::fs::write(run.join("farm_1/STL.json"), "[]").unwrap();
    let mut h = Harness::new(&args(&tmp.path().join("dataset"), &[run], None), 120, 34);
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("STL.json lists no subtasks"), "{s}");
}

/// The timeline's line of a run, and the cells of its axis.
fn timeline_row(h: &mut Harness, name: &str) -> (Buffer, u16, Rect) {
    let b = h.buffer();
    let t = h.app.geometry().episode.clone().unwrap().timeline.unwrap();
    let y = (t.body.y..t.body.bottom())
        .find(|&y| line(&b, y).contains(name))
        .expect("run row");
    (b, y, t.body)
}

#[test]
fn colours_follow_the_judge_the_depth_and_the_theme() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    h.keys("l");
    let dark = Theme::builtin("dark").unwrap();
    // Judge colouring: drifting-run is right for 8 steps, then wrong.
    let (b, y, body) = timeline_row(&mut h, "drifting-run");
    let t = h.app.geometry().episode.clone().unwrap().timeline.unwrap();
    let x0 = body.x + t.name_w;
    let early = b[(x0 + t.col_of(0.4) as u16, y)].clone();
    let late = b[(x0 + t.col_of(3.0) as u16, y)].clone();
    assert_eq!(
        (early.symbol(), early.bg),
        ("F", dark.ok),
        "right: {early:?}"
    );
    assert_eq!((late.symbol(), late.bg), ("R", dark.bad), "wrong: {late:?}");
    // The deviation window of the focused run: only drifting-run deviates.
    let marks_y = y - 3;
    let has_window = |b: &Buffer| {
        (x0..body.right())
            .any(|x| b[(x, marks_y)].symbol() == "═" && b[(x, marks_y)].fg == dark.deviation)
    };
    assert!(!has_window(&b), "good-run is focused and stops validly");
    h.key(KeyCode::Tab);
    let b = h.buffer();
    let (_, score) = h.app.run_episode(1).unwrap();
    let (a, z) = deviation_window(score);
    for x in x0..body.right() {
        let c = &b[(x, marks_y)];
        let s = t.time_of((x - x0) as usize);
        if c.symbol() == "═" {
            assert_eq!(c.fg, dark.deviation);
            assert!(s >= a && s <= z, "═ at {s} outside [{a}, {z}]");
        }
    }
    assert!(has_window(&b), "the window is drawn for drifting-run");
    // Matrix colours are the depth map's: each cell's background is turbo_r of its value.
    let m = h.app.geometry().episode.clone().unwrap().matrix.unwrap();
    let d = h.app.current_depth().unwrap().as_ref().unwrap().clone();
    for (r, c) in [(0usize, 0usize), (4, 7), (8, 15)] {
        let x = m.body.x + (c - m.first_col) as u16 * m.cell_w + 1;
        let cell = &b[(x, m.body.y + (r - m.first_row) as u16)];
        assert_eq!(
            cell.bg,
            rgb(color_of(d.matrix[r][c], d.lo, d.hi)),
            "cell [{c},{r}] = {}",
            d.matrix[r][c]
        );
    }
    // A theme colours the whole screen: the light theme's background and judge colours.
    let root = fixture();
    let mut a = args(
        &root.join("dataset"),
        &runs(&["good-run", "drifting-run"]),
        None,
    );
    a.display.theme = "light".into();
    let mut h = Harness::new(&a, 160, 48);
    h.key(KeyCode::Enter);
    let light = Theme::builtin("light").unwrap();
    let (b, y, _) = timeline_row(&mut h, "drifting-run");
    assert_eq!(b[(0, 0)].bg, light.bg);
    let late = &b[(x0 + t.col_of(3.0) as u16, y)];
    assert_eq!(late.bg, light.bad);
    assert_ne!(light.bad, dark.bad);
}

#[test]
fn view_help_lists_every_key_and_how_to_get_sixel() {
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let o = std::process::Command::new(bin)
        .args(["view", "--help"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    for k in [
        ",/.",
        "J/K",
        "esc back",
        "tab next run",
        "i the whole",
        "allowWindowOps",
        "vt340",
    ] {
        assert!(s.contains(k), "{k:?} missing from view --help:\n{s}");
    }
    let o = std::process::Command::new(bin)
        .args(["annotate", "--help"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("agrivln eval --agreement RUN_A RUN_B"), "{s}");
    assert!(!s.contains("--dataset D --agreement"), "{s}");
}

#[test]
fn the_status_line_says_which_image_protocol_and_why() {
    use agrivln::cli::view::protocol_note;
    use ratatui_image::picker::{Capability, ProtocolType};
    let none = protocol_note(ProtocolType::Halfblocks, &[]);
    assert!(
        none.contains("halfblocks") && none.contains("no graphics reported"),
        "{none}"
    );
    let xterm = protocol_note(ProtocolType::Halfblocks, &[Capability::CellSize(None)]);
    assert!(
        xterm.contains("no sixel") && xterm.contains("-ti vt340"),
        "{xterm}"
    );
    let no_ops = protocol_note(
        ProtocolType::Halfblocks,
        &[Capability::Sixel, Capability::CellSize(None)],
    );
    assert!(no_ops.contains("allowWindowOps"), "{no_ops}");
    let sixel = protocol_note(
        ProtocolType::Sixel,
        &[Capability::Sixel, Capability::CellSize(Some((10, 20)))],
    );
    assert!(sixel.starts_with("images: sixel"), "{sixel}");
    let _ = Path::new("");
}

/// Without --matrix the viewer shows the grid the run's prompts printed (run.json's
/// `matrix`), so its claims' cells are on screen; --matrix still wins, and a run.json whose
/// matrix cannot be read is named with the way out.
#[test]
fn the_viewer_takes_the_runs_matrix_size_from_run_json() {
    let tmp = tempfile::tempdir().unwrap();
    tui_support::write_fixture(tmp.path());
    let run = tmp.path().join("runs/good-run");
    let mut m = agrivln_core::run::RunManifest::new("mde-matrix");
    m.matrix = Some("32x18".into());
    agrivln_core::fsio::write_json(&agrivln_core::run::RunManifest::path(&run), &m, 2).unwrap();
    let ds = tmp.path().join("dataset");
    let depth = tmp.path().join("depth");
    let title = |a: &agrivln::cli::view::ViewArgs| {
        let mut h = Harness::new(a, 140, 44);
        h.key(KeyCode::Enter);
        let s = h.screen();
        s.lines()
            .find_map(|l| l.find("depth matrix ").map(|i| l[i..i + 19].to_string()))
            .unwrap_or_else(|| panic!("{s}"))
    };
    let mut a = args(&ds, std::slice::from_ref(&run), Some(&depth));
    assert!(title(&a).starts_with("depth matrix 32×18"), "{}", title(&a));
    a.matrix = Some("16x9".parse().unwrap());
    assert!(title(&a).starts_with("depth matrix 16×9"), "{}", title(&a));
    a.matrix = None;
    m.matrix = Some("many".into());
    agrivln_core::fsio::write_json(&agrivln_core::run::RunManifest::path(&run), &m, 2).unwrap();
    let e = a.resolve().err().unwrap().to_string();
    assert!(
        e.contains("run.json: entry \"matrix\"") && e.contains("--matrix"),
        "{e}"
    );
}

/// Keys that do nothing where they are pressed say so: `D` in the episode view says where
/// the dashboard opens; `esc` in the browser clears every filter at once and says so, or
/// says there was none.
#[test]
fn keys_that_do_nothing_here_say_where_they_work() {
    let mut h = full(140, 44);
    h.keys("f");
    let filtered = h.app.browser_rows().len();
    h.keys("s");
    assert!(h.app.browser_rows().len() <= filtered);
    h.key(KeyCode::Esc);
    assert_eq!(h.app.browser_rows().len(), 2, "every episode again");
    assert!(h.screen().contains("filters cleared"), "{}", h.screen());
    // With nothing to clear, esc says so and leaves the selection where it was.
    h.key(KeyCode::Down);
    h.key(KeyCode::Esc);
    assert!(
        h.screen().contains("no filter to clear; q"),
        "{}",
        h.screen()
    );
    assert_eq!(h.app.browser().selected, 1);
    h.key(KeyCode::Enter);
    h.keys("D");
    assert!(h.app.mode().overlay().is_none());
    let s = h.screen();
    assert!(
        s.contains("D (") && s.contains(") works in the episode browser only"),
        "{s}"
    );
}

/// A key bound only in another place says where it works (here: the browser's filter key
/// in an episode).
#[test]
fn a_key_of_another_screen_says_where_it_works() {
    let mut h = full(140, 44);
    h.key(KeyCode::Enter);
    h.keys("f");
    let s = h.screen();
    assert!(
        s.contains("f (") && s.contains(") works in the episode browser only"),
        "{s}"
    );
}

/// The browser's help says what its marks mean (the mism column's `…` and `!` too).
#[test]
fn the_browsers_help_explains_its_marks() {
    let mut h = full(140, 44);
    h.keys("?");
    let s = h.screen();
    assert!(
        s.contains("mism: the focused run's steps with a claim mismatch"),
        "{s}"
    );
    assert!(s.contains("… still analysed, ! analysis failed"), "{s}");
}
