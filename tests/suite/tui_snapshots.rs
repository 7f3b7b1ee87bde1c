//! Snapshot tests of the viewer on ratatui's `TestBackend` (halfblocks images, dark theme),
//! driven through its event API: browser, episode view at three times, the misalignment
//! cursor, help, 80×24, and the error states.

use crate::tui_support;

use std::path::{Path, PathBuf};

use agrivln_core::run::Prediction;
use agrivln_tui::event::{AppEvent, LiveEvent};
use agrivln_tui::layout::Panel;
use agrivln_tui::mode::Screen;
use ratatui::crossterm::event::KeyCode;
use tui_support::{Harness, args, scrub, shared_fixture as fixture};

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

fn snap(h: &mut Harness) -> String {
    scrub(&h.screen(), fixture())
}

#[test]
fn browser_lists_episodes_runs_and_notices() {
    let mut h = full(140, 16);
    insta::assert_snapshot!("browser", snap(&mut h));
}

#[test]
fn browser_filters_sort_and_search() {
    let mut h = full(140, 16);
    assert_eq!(h.app.browser_rows().len(), 2);
    // The filters follow the focused run, and the title says which.
    h.keys("f");
    assert!(snap(&mut h).contains("filter failed in good-run"));
    assert_eq!(
        h.app.browser_rows().len(),
        1,
        "good-run fails garden_2 only (it never stops there)"
    );
    h.keys("f");
    h.key(KeyCode::Tab);
    assert!(snap(&mut h).contains("focused run: drifting-run"));
    h.keys("f");
    // farm_1 fails in drifting-run; garden_2 has no folder there, which also counts.
    assert_eq!(h.app.browser_rows().len(), 2);
    assert!(snap(&mut h).contains("filter failed in drifting-run"));
    h.keys("d");
    assert_eq!(
        h.app.browser_rows().len(),
        1,
        "only farm_1 ends by deviation"
    );
    h.keys("fd");
    h.keys("o");
    assert!(snap(&mut h).contains("sort NE ↓ of drifting-run"));
    h.keys("ooo");
    h.keys("/bench");
    h.key(KeyCode::Enter);
    assert_eq!(h.app.browser_rows().len(), 1);
    let s = snap(&mut h);
    assert!(s.contains("filter \"bench\""), "{s}");
    assert!(s.contains("garden_2"));
    h.key(KeyCode::Esc);
    assert_eq!(h.app.browser_rows().len(), 2);
    h.keys("s");
    assert_eq!(
        h.app.browser().scene,
        Some(agrivln_core::episode::Place::Farm)
    );
    assert_eq!(h.app.browser_rows().len(), 1);
}

#[test]
fn episode_view_at_three_times() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    assert_eq!(h.app.screen(), Screen::Episode);
    insta::assert_snapshot!("episode_0_0", snap(&mut h));
    h.keys("llllllll");
    assert_eq!(h.app.key().to_string(), "1'6");
    insta::assert_snapshot!("episode_1_6", snap(&mut h));
    h.keys("G");
    assert_eq!(h.app.key().to_string(), "5'2");
    insta::assert_snapshot!("episode_5_2", snap(&mut h));
}

#[test]
fn cursor_on_a_matrix_cell_outlines_frame_and_map() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    h.keys("c");
    assert_eq!(h.app.cursor(), Some((8, 4)));
    h.keys("llk");
    assert_eq!(h.app.cursor(), Some((10, 3)));
    assert_eq!(
        h.app.key().to_string(),
        "0'0",
        "h/l move the cursor, not time, in cursor mode"
    );
    let s = snap(&mut h);
    assert!(s.contains("(4,11) = "), "{s}");
    assert!(s.contains("@ px (420, 140)"), "the sample pixel: {s}");
    assert!(
        s.contains("px (840, 280)"),
        "the frame pixel is twice the depth pixel: {s}"
    );
    insta::assert_snapshot!("cursor_cell_10_3", s);
}

#[test]
fn clicking_the_frame_picks_the_nearest_cell() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    let _ = h.screen();
    let g = h.app.geometry().episode.clone().unwrap();
    let img = g.image(Panel::Frame).unwrap();
    // The bottom-right corner of the picture is the last cell.
    h.click(img.right() - 1, img.bottom() - 1);
    assert_eq!(h.app.cursor(), Some((15, 8)));
    h.click(img.x, img.y);
    assert_eq!(h.app.cursor(), Some((0, 0)));
    // And on the matrix itself.
    let m = g.matrix.unwrap();
    h.click(m.body.x + m.cell_w * 3 + 1, m.body.y + 2);
    assert_eq!(h.app.cursor(), Some((3, 2)));
}

#[test]
fn help_lists_the_live_bindings() {
    let mut h = full(120, 40);
    h.key(KeyCode::Enter);
    h.keys("?");
    insta::assert_snapshot!("help_episode", snap(&mut h));
    h.key(KeyCode::Esc);
    assert!(h.app.mode().overlay().is_none());
    // A remapped key shows in help.
    let dir = tempfile::tempdir().unwrap();
    let keys = dir.path().join("keys.toml");
    std::fs::write(&keys, "[episode]\nstep_forward = [\"ctrl+f\"]\n").unwrap();
    let root = fixture();
    let mut a = args(&root.join("dataset"), &runs(&["good-run"]), None);
    a.display.keys = Some(keys);
    let mut h = Harness::new(&a, 120, 40);
    h.key(KeyCode::Enter);
    h.keys("?");
    let s = snap(&mut h);
    assert!(s.contains("ctrl+f"), "{s}");
    h.key(KeyCode::Esc);
    h.keys("l");
    assert_eq!(h.app.key().to_string(), "0'0", "l no longer steps");
}

#[test]
fn episode_view_fits_80x24() {
    let mut h = full(80, 24);
    h.key(KeyCode::Enter);
    // 0'4: a frame that decodes (0'6 is the fixture's corrupt one, snapshotted at 120×34).
    h.keys("ll");
    let s = snap(&mut h);
    assert!(!s.contains("cannot decode"), "{s}");
    assert!(s.contains("▀▀▀"), "the frame is drawn: {s}");
    insta::assert_snapshot!("episode_80x24", s);
    h.keys("z");
    let s = snap(&mut h);
    assert!(s.contains("frame 0'4"), "zoomed frame: {s}");
}

#[test]
fn missing_frames_show_in_their_panel() {
    let fx = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/a2a");
    let mut h = Harness::new(
        &args(&fx.join("dataset"), &[fx.join("runs/demo-run")], None),
        120,
        34,
    );
    h.key(KeyCode::Enter);
    let s = snap(&mut h);
    assert!(s.contains("frame not found"), "{s}");
    insta::assert_snapshot!("missing_frame", s);
    // The rest keeps working.
    h.keys("l");
    assert_eq!(h.app.key().to_string(), "0'2");
}

#[test]
fn corrupt_jpeg_shows_in_its_panel() {
    let mut h = full(120, 34);
    h.key(KeyCode::Enter);
    h.keys("lll");
    let s = snap(&mut h);
    assert!(s.contains("cannot decode frame_0'6.jpg"), "{s}");
    insta::assert_snapshot!("corrupt_jpeg", s);
}

#[test]
fn run_without_this_episode_says_so() {
    let mut h = full(120, 34);
    h.keys("j");
    h.key(KeyCode::Enter);
    assert_eq!(h.app.episode().unwrap().id.to_string(), "garden_2");
    h.key(KeyCode::Tab);
    let s = snap(&mut h);
    assert!(s.contains("drifting-run has no folder for garden_2"), "{s}");
    insta::assert_snapshot!("run_without_episode", s);
}

#[test]
fn jumps_follow_disagreements_and_markers() {
    let mut h = full(120, 34);
    h.key(KeyCode::Enter);
    h.key(KeyCode::Tab); // drifting-run: wrong from step 8 (1'6) on.
    h.keys("n");
    assert_eq!(h.app.key().to_string(), "1'6");
    h.keys("N");
    assert_eq!(
        h.app.key().to_string(),
        "1'6",
        "no earlier disagreement: stay"
    );
    h.keys("g");
    h.keys("m");
    let first = h.app.key();
    assert!(first.seconds() > 0.0, "a marker after 0'0");
    let marks = h.app.markers();
    assert!(
        marks.iter().any(|m| m.kind.label() == "deviation window"),
        "{marks:?}"
    );
    assert!(marks.iter().any(|m| m.kind.label() == "label stop"));
}

#[test]
fn live_events_stream_into_the_thought_and_append_predictions() {
    let mut h = full(120, 34);
    h.key(KeyCode::Enter);
    let ep = h.app.episode().unwrap().id;
    let key = "0'0".parse().unwrap();
    let live = |e| AppEvent::Live(e);
    h.app.handle_event(live(LiveEvent::StepStarted {
        run: "good-run".into(),
        episode: ep,
        key,
    }));
    h.app.handle_event(live(LiveEvent::Token {
        run: "good-run".into(),
        episode: ep,
        text: "The post is ".into(),
    }));
    h.app.handle_event(live(LiveEvent::Token {
        run: "good-run".into(),
        episode: ep,
        text: "far away.".into(),
    }));
    let s = snap(&mut h);
    assert!(s.contains("● live"), "{s}");
    assert!(s.contains("The post is far away."), "{s}");
    let mut p = Prediction::new(key, Some("[LEFT ROTATE]"));
    p.thought = Some("Turning to find the post.".into());
    h.app.handle_event(live(LiveEvent::StepFinished {
        run: "good-run".into(),
        episode: ep,
        prediction: Box::new(p),
        log: None,
        tokens: None,
    }));
    let s = snap(&mut h);
    assert!(s.contains("Turning to find the post."), "{s}");
    assert!(
        s.contains("[LEFT ROTATE] ✗ wrong"),
        "re-judged by the evaluator: {s}"
    );
}

#[test]
fn raw_reply_and_scrolling() {
    let mut h = full(160, 48);
    h.key(KeyCode::Enter);
    h.keys("r");
    let s = snap(&mut h);
    assert!(s.contains("<thought>raw text at 0'0</thought>"), "{s}");
    h.keys("r");
    // A thought that fits its panel does not scroll away: J leaves it in view.
    h.keys("J");
    let s = snap(&mut h);
    assert_eq!(h.app.view().scroll, 0, "nothing to scroll at 160×48");
    assert!(s.contains("At 0'0 the red post is ahead"), "{s}");
    // In a short panel J scrolls by lines, and K back.
    let mut h = full(80, 24);
    h.key(KeyCode::Enter);
    h.keys("J");
    assert!(
        h.app.view().scroll > 0,
        "the thought is longer than its panel at 80×24"
    );
    let s = snap(&mut h);
    assert!(
        !s.contains("[FORWARD] ✓ right"),
        "the first line scrolled away: {s}"
    );
    h.keys("K");
    assert_eq!(h.app.view().scroll, 0);
    assert!(snap(&mut h).contains("[FORWARD] ✓ right"));
}

#[test]
fn without_runs_the_panels_say_how_to_make_one() {
    let root = fixture();
    let mut h = Harness::new(&args(&root.join("dataset"), &[], None), 140, 40);
    h.key(KeyCode::Enter);
    let s = snap(&mut h);
    assert!(
        s.contains(" subtasks ─") && s.contains(" thought · 0'0 "),
        "{s}"
    );
    assert!(
        !s.contains("·  ·") && !s.contains("· ─"),
        "no empty run name: {s}"
    );
    assert!(s.contains("make one with `agrivln run"), "{s}");
}
