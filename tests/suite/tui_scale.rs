//! What makes a benchmark-sized tree open at once and stay small: the browser comes up
//! before the runs are scored (cells fill in as the background scorer's verdicts arrive),
//! and only the episode in view has its run files in memory.

use crate::tui_support;

use std::time::{Duration, Instant};

use agrivln::cli::view::build_app;
use agrivln_tui::AppEvent;
use agrivln_tui::data::RunEpisode;
use agrivln_tui::event::work_sink;
use agrivln_tui::images::ImageClient;
use ratatui::crossterm::event::KeyCode;
use ratatui_image::picker::{Picker, ProtocolType};
use tui_support::{Harness, args, shared_fixture as fixture};

#[test]
fn scores_fill_in_after_the_browser_is_up() {
    let root = fixture();
    let a = args(
        &root.join("dataset"),
        &[root.join("runs/good-run"), root.join("runs/drifting-run")],
        None,
    );
    let cfg = a.resolve().unwrap();
    let (go, wait) = std::sync::mpsc::channel::<()>();
    let mut h = Harness::try_with(140, 16, |images, events| {
        // The scorer's verdicts go to a channel of their own, held back until asked for.
        let _ = images;
        let (tx, rx) = std::sync::mpsc::channel::<AppEvent>();
        std::thread::spawn(move || {
            // Hold the verdicts back until the test has seen the pending browser.
            let _ = wait.recv();
            for ev in rx {
                if events.send(ev).is_err() {
                    break;
                }
            }
        });
        build_app(&cfg, ProtocolType::Halfblocks, None, Some(tx), |_| {
            let (wtx, _) = std::sync::mpsc::channel();
            (
                ImageClient::inline(Picker::halfblocks(), [255, 0, 255], work_sink(wtx)),
                Picker::halfblocks().font_size(),
            )
        })
    })
    .unwrap();
    let s = h.screen();
    assert!(s.contains("scoring, 3 to go"), "{s}");
    assert!(s.contains(" …  "), "pending cells: {s}");
    go.send(()).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while h.app.runs().iter().map(|r| r.pending()).sum::<usize>() > 0 {
        assert!(Instant::now() < deadline, "scores never came");
        if let Ok(ev) = h.rx.recv_timeout(Duration::from_millis(50)) {
            h.app.handle_event(ev);
        }
    }
    let s = h.screen();
    assert!(!s.contains("scoring"), "{s}");
    assert!(s.contains("✓  0.28 stop"), "{s}");
}

#[test]
fn only_the_episode_in_view_keeps_its_run_files() {
    let root = fixture();
    let mut h = Harness::new(
        &args(&root.join("dataset"), &[root.join("runs/good-run")], None),
        120,
        34,
    );
    let farm = h.app.episodes().loaded[0].id;
    let garden = h.app.episodes().loaded[1].id;
    let loaded = |h: &Harness, id| {
        matches!(
            h.app.runs()[0].episodes.get(&id),
            Some(RunEpisode::Loaded { .. })
        )
    };
    assert!(
        !loaded(&h, farm) && !loaded(&h, garden),
        "the browser reads scores only"
    );
    assert!(h.app.runs()[0].score(farm).is_some());
    h.key(KeyCode::Enter);
    assert!(loaded(&h, farm), "opened: files read");
    assert!(h.screen().contains("At 0'0 the red post is ahead"));
    h.key(KeyCode::Esc);
    h.keys("j");
    h.key(KeyCode::Enter);
    assert!(
        loaded(&h, garden) && !loaded(&h, farm),
        "farm_1's files are dropped"
    );
    assert!(h.app.runs()[0].score(farm).is_some(), "its score stays");
}
