//! The misalignment overlays on `TestBackend` (halfblocks, dark theme): the focused run's
//! claims marked in the thought, their cells on the matrix and their patches on the
//! frame, in the verdict's colour; the browser's mismatch column and filter; the
//! mismatch jumps. The claims are analysed by the claims module, inline.

use crate::tui_support;

use std::path::Path;

use agrivln::cli::view::build;
use agrivln_depth::MatrixSize;
use agrivln_depth::matrix::DepthMatrix;
use agrivln_depth::npz::read_depth;
use agrivln_tui::mode::Screen;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::KeyCode;
use ratatui_image::picker::ProtocolType;
use tui_support::{Harness, args, scrub, write_fixture};

/// The printed value of matrix cell `(col, row)` of farm_1 at `key`.
fn printed(root: &Path, key: &str, col: usize, row: usize) -> f64 {
    let d = read_depth(&root.join(format!("depth/farm_1/frame_{key}.npz"))).unwrap();
    DepthMatrix::sample_size(&d, MatrixSize::DEFAULT)
        .unwrap()
        .values[row][col]
}

/// The shared fixture with good-run's farm_1 thoughts replaced: a consistent claim at 0'0
/// (the bottom-right cell's value, said to be at the bottom right) and a region mismatch
/// at 1'0 (that cell's value, said to be at the top left); no claims elsewhere.
fn fixture() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let root = d.path();
        write_fixture(root);
        let path = root.join("runs/good-run/farm_1/predict.json");
        let mut preds: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        for p in preds.as_array_mut().unwrap() {
            let time = p["time"].as_str().unwrap().to_string();
            let thought = match time.as_str() {
                "0'0" => format!(
                    "The ground at the bottom right is {:.2} m away.\nI keep going.",
                    printed(root, "0'0", 15, 8)
                ),
                "1'0" => format!(
                    "The red post in the top left is {:.2} m away.\nI keep going.",
                    printed(root, "1'0", 15, 8)
                ),
                _ => "The row continues straight, so I keep going.".to_string(),
            };
            p["thought"] = serde_json::Value::String(thought);
        }
        std::fs::write(&path, serde_json::to_vec_pretty(&preds).unwrap()).unwrap();
        d
    })
    .path()
}

fn harness(w: u16, h: u16) -> Harness {
    let root = fixture();
    let a = args(
        &root.join("dataset"),
        &[root.join("runs/good-run"), root.join("runs/drifting-run")],
        Some(&root.join("depth")),
    );
    Harness::try_with(w, h, |images, _| {
        let mut app = build(&a.resolve()?, ProtocolType::Halfblocks, images)?;
        app.start_claims_inline();
        Ok(app)
    })
    .unwrap()
}

fn snap(h: &mut Harness) -> String {
    scrub(&h.screen(), fixture())
}

/// The cells of `buf` whose symbols spell `needle` on one line, as (x, y) of its first
/// character.
fn find(buf: &Buffer, needle: &str) -> Option<(u16, u16)> {
    let n: Vec<String> = needle.chars().map(|c| c.to_string()).collect();
    for y in 0..buf.area.height {
        for x in 0..buf.area.width.saturating_sub(n.len() as u16) {
            if n.iter()
                .enumerate()
                .all(|(i, s)| buf[(x + i as u16, y)].symbol() == s)
            {
                return Some((x, y));
            }
        }
    }
    None
}

#[test]
fn the_browser_counts_mismatches_and_filters_on_them() {
    let mut h = harness(140, 16);
    let s = snap(&mut h);
    assert!(s.contains("mism"), "{s}");
    // farm_1 has one step with a mismatch in good-run.
    let line = s.lines().find(|l| l.contains("farm_1")).unwrap();
    assert!(line.contains(" 1 "), "{line}");
    // drifting-run has no folder for garden_2: no count, a dash.
    h.key(KeyCode::Tab);
    let s = snap(&mut h);
    let col = |s: &str, name: &str| {
        let head = s.lines().find(|l| l.contains("mism")).unwrap();
        let at = head[..head.find("mism").unwrap()].chars().count();
        let line = s.lines().find(|l| l.contains(name)).unwrap();
        line.chars().nth(at).unwrap()
    };
    assert_eq!(col(&s, "garden_2"), '–', "{s}");
    assert!(col(&s, "farm_1").is_ascii_digit(), "{s}");
    h.key(KeyCode::Tab);
    h.keys("a");
    let s = snap(&mut h);
    assert!(s.contains("filter claim mismatches in good-run"), "{s}");
    let rows = h.app.browser_rows();
    assert_eq!(rows.len(), 1, "{s}");
    assert_eq!(h.app.episodes().loaded[rows[0]].id.to_string(), "farm_1");
    h.keys("a");
    assert_eq!(h.app.browser_rows().len(), 2);
}

#[test]
fn claims_are_marked_in_the_thought_matrix_and_frame_in_their_verdicts_colour() {
    let mut h = harness(160, 48);
    h.key(KeyCode::Enter);
    assert_eq!(h.app.screen(), Screen::Episode);
    let theme = h.app.theme().clone();
    // 0'0: a consistent claim.
    let buf = h.buffer();
    let s = snap(&mut h);
    assert!(s.contains("1 claim"), "{s}");
    let v = format!("{:.2} m", printed(fixture(), "0'0", 15, 8));
    let (x, y) = find(&buf, &v).unwrap_or_else(|| panic!("{v} in {s}"));
    assert_eq!(
        buf[(x, y)].fg,
        theme.ok,
        "the claim's value is marked consistent"
    );
    let (mx, my) = find(&buf, "◆").expect("a cited cell on the matrix");
    assert_eq!(buf[(mx, my)].fg, theme.ok);

    // The jump goes to the step with the mismatch, and says when there is none further.
    h.keys("a");
    assert_eq!(h.app.key().to_string(), "1'0");
    let buf = h.buffer();
    let s = snap(&mut h);
    assert!(s.contains("1 claim, 1 mismatch"), "{s}");
    let v = format!("{:.2} m", printed(fixture(), "1'0", 15, 8));
    let (x, y) = find(&buf, &v).unwrap_or_else(|| panic!("{v} in {s}"));
    assert_eq!(
        buf[(x, y)].fg,
        theme.bad,
        "a region mismatch is marked as one"
    );
    assert!(
        buf[(x, y)]
            .modifier
            .contains(ratatui::style::Modifier::UNDERLINED)
    );
    let (mx, my) = find(&buf, "◆").expect("the cited cell");
    assert_eq!(buf[(mx, my)].fg, theme.bad);
    // The patch of the cited cell (bottom right) is outlined on the frame.
    let g = h.app.geometry().episode.clone().unwrap();
    let img = g
        .image(agrivln_tui::layout::Panel::Frame)
        .expect("frame drawn");
    let outlined = (img.y..img.bottom()).any(|y| {
        (img.x..img.right()).any(|x| {
            let c = &buf[(x, y)];
            c.fg == theme.bad && "┌┐└┘─│▣".contains(c.symbol())
        })
    });
    assert!(outlined, "the cited patch is outlined on the frame: {s}");
    insta::assert_snapshot!("overlay_mismatch_1_0", s);
    h.keys("a");
    assert_eq!(h.app.key().to_string(), "1'0");
    assert!(
        snap(&mut h).contains("no later step with a claim mismatch"),
        "the status says so"
    );
    h.keys("A");
    assert!(snap(&mut h).contains("no earlier step with a claim mismatch"));
    // Another step: no claims, no marks on the matrix.
    h.keys("l");
    let buf = h.buffer();
    let m = h
        .app
        .geometry()
        .episode
        .clone()
        .unwrap()
        .matrix
        .unwrap()
        .body;
    let marked = (m.y..m.bottom()).any(|y| (m.x..m.right()).any(|x| buf[(x, y)].symbol() == "◆"));
    assert!(!marked, "no claims at 1'2");
}

#[test]
fn a_run_without_a_depth_source_says_so() {
    let root = fixture();
    let a = args(&root.join("dataset"), &[root.join("runs/good-run")], None);
    let mut h = Harness::try_with(160, 48, |images, _| {
        let mut app = build(&a.resolve()?, ProtocolType::Halfblocks, images)?;
        app.start_claims_inline();
        Ok(app)
    })
    .unwrap();
    let s = snap(&mut h);
    let line = s.lines().find(|l| l.contains("farm_1")).unwrap();
    assert!(line.contains(" ! "), "{line}");
    h.key(KeyCode::Enter);
    let s = snap(&mut h);
    assert!(s.contains("claims not checked"), "{s}");
}

#[test]
fn the_dashboard_shows_the_evaluators_numbers_and_filters_the_browser() {
    let mut h = harness(80, 24);
    h.keys("D");
    assert_eq!(
        h.app.mode().overlay(),
        Some(agrivln_tui::mode::Overlay::Dashboard)
    );
    let s = snap(&mut h);
    // farm_1 is good-run's valid stop (NE 0.28 m) and drifting-run's deviation (4.80 m).
    assert!(
        s.contains("farm: good-run SR 100.0% NE 0.28 m (1 ep) · drifting-run SR 0.0% NE 4.80"),
        "{s}"
    );
    assert!(
        s.contains("SR % per scene") && s.contains("NE histogram · good-run"),
        "{s}"
    );
    assert!(s.contains("outcomes · good-run"), "{s}");
    insta::assert_snapshot!("dashboard_80x24", s);
    // The selected scene's label is drawn reversed in the accent colour.
    let buf = h.buffer();
    let theme = h.app.theme().clone();
    let (x, y) = find(&buf, "farm").expect("the farm group's label");
    assert!(
        buf[(x, y)]
            .modifier
            .contains(ratatui::style::Modifier::REVERSED)
    );
    assert_eq!(buf[(x, y)].fg, theme.accent);
    // The values inside the bars read: digits on the bar's own colour, in a colour that
    // differs from it (they were drawn in the panel's background colour on the panel's
    // background, dark notches in the bars).
    let (x, y) = find(&buf, "100██").expect("good-run's farm SR value");
    for dx in 0..3 {
        let c = &buf[(x + dx, y)];
        assert_eq!(
            (c.bg, c.symbol()),
            (theme.accent, &"100"[dx as usize..=dx as usize])
        );
        assert_ne!(c.fg, c.bg, "a value drawn in its bar's colour");
        assert_ne!(c.fg, theme.bg, "a value drawn in the background colour");
    }
    // An axis: the scale's top and zero on the left of each chart.
    assert!(
        s.lines().nth(2).is_some_and(|l| l.starts_with("│100┤")),
        "{s}"
    );
    // No label cut mid-word.
    for cut in ["deviat ", "no_sto ", "missin", "greenh", "mounta", "villag"] {
        assert!(!s.contains(cut), "{cut:?} in {s}");
    }

    // Enter on the farm bars: the browser shows farm episodes only.
    h.key(KeyCode::Enter);
    assert!(h.app.mode().overlay().is_none());
    let rows = h.app.browser_rows();
    assert_eq!(rows.len(), 1);
    assert_eq!(h.app.episodes().loaded[rows[0]].id.to_string(), "farm_1");
    assert!(snap(&mut h).contains("scene farm"));
    h.key(KeyCode::Esc);
    assert_eq!(h.app.browser_rows().len(), 2, "esc clears the pick");

    // The outcomes chart: good-run never stops on garden_2.
    h.keys("D");
    h.keys("kll");
    let s = snap(&mut h);
    assert!(s.contains("good-run: no_stop 1"), "{s}");
    h.key(KeyCode::Enter);
    let rows = h.app.browser_rows();
    assert_eq!(rows.len(), 1);
    assert_eq!(h.app.episodes().loaded[rows[0]].id.to_string(), "garden_2");
    h.key(KeyCode::Esc);
    // drifting-run has no folder for garden_2: its missing bar picks it.
    h.keys("D");
    h.key(KeyCode::Tab);
    h.keys("ll");
    let s = snap(&mut h);
    assert!(s.contains("drifting-run: missing 1"), "{s}");
    h.key(KeyCode::Enter);
    let rows = h.app.browser_rows();
    assert_eq!(rows.len(), 1);
    assert_eq!(h.app.episodes().loaded[rows[0]].id.to_string(), "garden_2");
    assert!(snap(&mut h).contains("missing in drifting-run"));
    // D closes the dashboard without a pick.
    h.key(KeyCode::Esc);
    h.keys("DD");
    assert!(h.app.mode().overlay().is_none());
    assert_eq!(h.app.browser_rows().len(), 2);
}

#[test]
fn the_export_key_writes_the_step_figure() {
    let mut h = harness(160, 48);
    let out = tempfile::tempdir().unwrap();
    h.app.write_figures_to(out.path().join("figs"));
    h.key(KeyCode::Enter);
    h.keys("a");
    assert_eq!(h.app.key().to_string(), "1'0");
    h.keys("e");
    // No shell-special character in the name, and the whole path on the status line.
    let path = out.path().join("figs").join("farm_1_1-0.png");
    let s = snap(&mut h);
    assert!(
        s.contains("wrote ") && s.contains("farm_1_1-0.png"),
        "the status line names the file: {s}"
    );
    let shown = s.lines().find(|l| l.contains("wrote ")).unwrap();
    assert!(shown.contains(&path.display().to_string()), "{shown}");
    let img = image::open(&path).expect("a PNG that decodes");
    assert!(img.width() > 200 && img.height() > 100);
    // A folder that cannot be made is said in place, and the viewer goes on.
    let file = out.path().join("a-file");
    std::fs::write(&file, b"x").unwrap();
    h.app.write_figures_to(file.join("sub"));
    h.keys("e");
    assert!(snap(&mut h).contains("figure not written"));
    h.keys("l");
    assert_eq!(h.app.key().to_string(), "1'2");
}

/// `--figures DIR` is where `e` writes.
#[test]
fn the_figures_flag_names_the_folder() {
    let root = fixture();
    let out = tempfile::tempdir().unwrap();
    let mut a = args(
        &root.join("dataset"),
        &[root.join("runs/good-run")],
        Some(&root.join("depth")),
    );
    a.display.figures = Some(out.path().join("paper"));
    let mut h = Harness::new(&a, 160, 48);
    h.key(KeyCode::Enter);
    h.keys("e");
    assert!(
        out.path().join("paper/farm_1_0-0.png").is_file(),
        "{}",
        snap(&mut h)
    );
}

/// The key map's `[export] folder` is where `e` writes, unless `--figures` says.
#[test]
fn the_key_map_names_the_figures_folder() {
    let root = fixture();
    let out = tempfile::tempdir().unwrap();
    let keys = out.path().join("keys.toml");
    std::fs::write(
        &keys,
        format!(
            "[export]\nfolder = {:?}\n",
            out.path().join("from-keys").display().to_string()
        ),
    )
    .unwrap();
    let mut a = args(
        &root.join("dataset"),
        &[root.join("runs/good-run")],
        Some(&root.join("depth")),
    );
    a.display.keys = Some(keys.clone());
    let mut h = Harness::new(&a, 160, 48);
    h.key(KeyCode::Enter);
    h.keys("e");
    assert!(
        out.path().join("from-keys/farm_1_0-0.png").is_file(),
        "{}",
        snap(&mut h)
    );
    a.display.figures = Some(out.path().join("from-flag"));
    let mut h = Harness::new(&a, 160, 48);
    h.key(KeyCode::Enter);
    h.keys("e");
    assert!(
        out.path().join("from-flag/farm_1_0-0.png").is_file(),
        "the flag wins"
    );
}

#[test]
fn the_dashboard_answers_the_mouse() {
    let mut h = harness(80, 24);
    h.keys("D");
    let s = snap(&mut h);
    let buf = h.buffer();
    // A click on the no-stop bar's column selects it; the footer says what it holds.
    let (x, y) = find(&buf, "nostop").expect("the outcomes chart's labels");
    h.click(x + 1, y - 1);
    assert!(h.app.mode().overlay().is_some(), "one click only selects");
    let s2 = snap(&mut h);
    assert!(s2.contains("good-run: no_stop 1"), "{s}\n{s2}");
    // The wheel moves along the chart's bars, as ←/→ do.
    h.wheel_down(x + 1, y - 1);
    assert!(snap(&mut h).contains("good-run: model error 0"));
    h.keys("h");
    // A click on the selected bar picks it, as enter does.
    h.click(x + 1, y - 1);
    assert!(h.app.mode().overlay().is_none());
    let rows = h.app.browser_rows();
    assert_eq!(rows.len(), 1);
    assert_eq!(h.app.episodes().loaded[rows[0]].id.to_string(), "garden_2");
    // A click between charts or on a scale selects nothing.
    h.keys("D");
    let before = snap(&mut h);
    let (x, y) = find(&h.buffer(), "100┤").expect("the SR scale");
    h.click(x, y);
    assert_eq!(snap(&mut h), before);
}

#[test]
fn at_100_columns_or_fewer_the_thought_comes_before_the_subtask_list() {
    for (w, h) in [(80, 24), (100, 30)] {
        let mut hr = harness(w, h);
        hr.key(KeyCode::Enter);
        hr.keys("ll");
        let s = snap(&mut hr);
        // The thought itself, not only the action line; the subtasks summed up above it.
        assert!(s.contains("The row continues straight"), "{w}x{h}:\n{s}");
        assert!(
            s.contains("subtasks ●") && s.contains("doing: "),
            "{w}x{h}:\n{s}"
        );
        assert!(
            !s.contains("╭ subtasks"),
            "{w}x{h}: no room for the list's panel:\n{s}"
        );
        // Titles keep whole values: the step key is never cut.
        let title = s.lines().find(|l| l.contains("╭ thought")).unwrap();
        assert!(title.contains(&format!("· {} ", hr.app.key())), "{title}");
    }
    // Wider, the list has its own panel again.
    let mut hr = harness(110, 34);
    hr.key(KeyCode::Enter);
    let s = snap(&mut hr);
    assert!(s.contains("╭ subtasks"), "{s}");
}

#[test]
fn the_help_scrolls_when_it_does_not_fit() {
    let mut h = harness(80, 24);
    h.key(KeyCode::Enter);
    h.keys("?");
    let s = snap(&mut h);
    let head = |s: &str| {
        s.lines()
            .find(|l| l.contains("╭ keys"))
            .unwrap()
            .to_string()
    };
    assert!(head(&s).contains("keys 1–22 of "), "{s}");
    assert!(!s.contains("enlarge the terminal"), "{s}");
    let last = "to place the cursor; the timeline to jump";
    assert!(!s.contains(last), "{s}");
    h.key(KeyCode::Down);
    assert!(head(&snap(&mut h)).contains("keys 2–23 of "));
    h.key(KeyCode::End);
    let s = snap(&mut h);
    assert!(s.contains(last), "{s}");
    h.key(KeyCode::PageUp);
    assert!(!snap(&mut h).contains(last));
    h.key(KeyCode::Esc);
    assert!(h.app.mode().overlay().is_none());
    // Opened again, it starts at the top.
    h.keys("?");
    assert!(head(&snap(&mut h)).contains("keys 1–22 of "));
}

/// A live run's step is analysed for claims as it is written: the overlays follow the run
/// (the step is on disk before its event reaches the viewer).
#[test]
fn a_step_a_live_run_writes_is_analysed_for_claims() {
    use agrivln_core::run::Prediction;
    use agrivln_tui::event::{AppEvent, LiveEvent};
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    crate::common::copy_dir(fixture(), root);
    let a = args(
        &root.join("dataset"),
        &[root.join("runs/good-run")],
        Some(&root.join("depth")),
    );
    let mut h = Harness::try_with(160, 48, |images, _| {
        let mut app = build(&a.resolve()?, ProtocolType::Halfblocks, images)?;
        app.start_claims_inline();
        Ok(app)
    })
    .unwrap();
    h.key(KeyCode::Enter);
    h.keys("llllll");
    assert_eq!(h.app.key().to_string(), "1'2");
    assert!(!snap(&mut h).contains("1 claim"), "no claim at 1'2 yet");
    // The run writes step 1'2 again, now with a depth claim, then says so.
    let path = root.join("runs/good-run/farm_1/predict.json");
    let mut preds: Vec<Prediction> =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let step = preds.iter_mut().find(|p| p.time == "1'2").unwrap();
    step.thought = Some(format!(
        "The ground at the bottom right is {:.2} m away.\nI keep going.",
        printed(root, "1'2", 15, 8)
    ));
    let written = step.clone();
    std::fs::write(&path, serde_json::to_vec_pretty(&preds).unwrap()).unwrap();
    h.app.handle_event(AppEvent::Live(LiveEvent::StepFinished {
        run: "good-run".into(),
        episode: "farm_1".parse().unwrap(),
        prediction: Box::new(written),
        log: None,
        tokens: None,
    }));
    let s = snap(&mut h);
    assert!(s.contains("1 claim"), "{s}");
}
