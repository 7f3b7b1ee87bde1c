//! On a synthetic episode the misalignment cursor names the object under it from the
//! episode's label map ("crop row · 0.44 m"). One test alone in its binary: it points
//! AGRIVLN_CACHE at its own folder before anything reads it, so the label maps and depth it
//! renders land there and not in a real cache.

use crate::tui_support;

use std::path::Path;

use agrivln::cli::view::build;
use agrivln_tui::mode::Screen;
use ratatui::crossterm::event::KeyCode;
use ratatui_image::picker::ProtocolType;
use tui_support::{Harness, args};

#[test]
fn the_cursor_names_the_object_under_it() {
    // The label maps are cached under the test binary's own sandbox, never the developer's
    // cache. The folder is the same for every test of the binary and is never removed, so a
    // test on another thread that reads the variable sees a folder that stays valid.
    let cache = crate::common::sandbox().join(".cache/agrivln-in-process");
    // SAFETY: std's environment lock orders this against the other threads' reads of it.
    unsafe { std::env::set_var("AGRIVLN_CACHE", &cache) };
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    let a = args(&shipped, &[], None);
    let mut h = Harness::try_with(160, 48, |images, _| {
        let mut app = build(&a.resolve()?, ProtocolType::Halfblocks, images)?;
        app.start_claims_inline();
        Ok(app)
    })
    .unwrap();
    h.key(KeyCode::Enter);
    assert_eq!(h.app.screen(), Screen::Episode);
    assert_eq!(h.app.episode().unwrap().id.to_string(), "farm_1");
    h.keys("c");
    let (c, r) = h.app.cursor().unwrap();
    let name = h.app.cursor_object().expect("the label map names the cell");
    let s = h.screen();
    assert!(
        s.contains(&format!("{name} ")),
        "the frame title names it: {s}"
    );
    // The value is the matrix cell's, in metres.
    let d = match h.app.current_depth() {
        Some(Ok(d)) => d.clone(),
        other => panic!("depth: {other:?}"),
    };
    assert!(
        name.ends_with(&format!(" · {:.2} m", d.matrix[r][c])),
        "{name}"
    );
    // The top row of a farm frame is sky; the bottom row the ground or crops before the
    // robot, never sky.
    h.keys("kkkkkkkk");
    let top = h.app.cursor_object().unwrap();
    assert!(top.starts_with("sky"), "{top}");
    h.keys("jjjjjjjjjjjj");
    let bottom = h.app.cursor_object().unwrap();
    assert!(!bottom.starts_with("sky"), "{bottom}");
}
