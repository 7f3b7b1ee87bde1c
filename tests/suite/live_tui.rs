//! Live mode through the app's event API: the runner's loop on the open episode against a
//! real HTTP chat server on 127.0.0.1, the thought streaming into its panel, pause, stop,
//! start again (resumed), and the result an ordinary run folder that `eval` scores.

use crate::support;
use crate::tui_support;

use std::path::Path;
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

use agrivln::cli::run::RunPlan;
use agrivln::cli::view::build;
use agrivln::cli::{Cli, Command};
use agrivln_core::episode::Dataset;
use agrivln_core::run::status::{RunStatus, Status};
use agrivln_core::run::{EpisodeRun, RunDir};
use agrivln_eval::{EvalOptions, evaluate_run};
use agrivln_tui::live::{LiveRunner, LiveState};
use clap::Parser;
use ratatui_image::picker::ProtocolType;
use support::vlm_server::{Answer, FORWARD, STL_REPLY, Server};
use tui_support::{Harness, args, write_fixture};

fn run_plan(dataset: &Path, out: &Path, vlm: &str) -> RunPlan {
    let cli = Cli::try_parse_from([
        "agrivln",
        "run",
        dataset.to_str().unwrap(),
        "--method",
        "agrivln",
        "--vlm",
        vlm,
        "--out",
        out.to_str().unwrap(),
        "--episodes",
        "farm_1",
    ])
    .unwrap();
    let Some(Command::Run(a)) = cli.command else {
        panic!("not a run command")
    };
    RunPlan::resolve(&a).unwrap()
}

/// Handles events until `done` holds (checked before each event), or 20 s pass.
fn wait(h: &mut Harness, what: &str, mut done: impl FnMut(&mut Harness) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while !done(h) {
        let left = deadline.saturating_duration_since(Instant::now());
        match h.rx.recv_timeout(left.min(Duration::from_millis(50))) {
            Ok(ev) => h.app.handle_event(ev),
            Err(RecvTimeoutError::Timeout) if left.is_zero() => panic!("timed out: {what}"),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => panic!("event channel closed"),
        }
    }
}

fn idle(h: &mut Harness) -> bool {
    h.app.runner().unwrap().state() == LiveState::Idle
        && h.app.status().is_some_and(|s| s.starts_with("live-run:"))
        && h.app.live_steps().is_empty()
}

fn steps_on_disk(dir: &Path) -> usize {
    EpisodeRun::load(dir)
        .map(|r| r.predictions().len())
        .unwrap_or(0)
}

#[test]
fn live_run_streams_pauses_stops_resumes_and_writes_a_run_folder() {
    let tmp = tempfile::tempdir().unwrap();
    write_fixture(tmp.path());
    // The fixture's frame 0'6 is corrupt on purpose (for the viewer's error panel); a run
    // fails the step whose frame is no picture, so this run gets a readable one there.
    std::fs::copy(
        tmp.path().join("dataset/farm_1/frames/frame_0'4.jpg"),
        tmp.path().join("dataset/farm_1/frames/frame_0'6.jpg"),
    )
    .unwrap();
    let ds = tmp.path().join("dataset");
    let out = tmp.path().join("runs/live-run");
    let server = Server::start();
    // Each step takes 120 ms of "model time", so pauses and stops land mid-episode even
    // while the other tests of the binary load both cores.
    server.set_default(|r| {
        if r.text().contains("<instruction>") {
            Answer::ok(STL_REPLY)
        } else {
            Answer {
                delay: Duration::from_millis(120),
                ..Answer::ok(FORWARD)
            }
        }
    });
    let RunPlan { batch: cfg, .. } = run_plan(&ds, &out, &server.ollama("qwen"));
    let view = args(&ds, &[], None);
    let mut h = Harness::try_with(120, 36, |images, events| {
        let mut app = build(&view.resolve()?, ProtocolType::Halfblocks, images)?;
        app.attach_runner(LiveRunner::new(cfg, events)?);
        Ok(app)
    })
    .unwrap();
    h.keys("R");
    assert!(
        h.screen().contains("running farm_1"),
        "R in the browser runs the selection"
    );
    // R right after x (before the stop's end reaches the viewer) waits for the stop to
    // finish, then runs.
    for c in ['x', 'R'] {
        let key = ratatui::crossterm::event::KeyEvent::new(
            ratatui::crossterm::event::KeyCode::Char(c),
            ratatui::crossterm::event::KeyModifiers::NONE,
        );
        h.app.handle_event(agrivln_tui::event::AppEvent::Input(
            ratatui::crossterm::event::Event::Key(key),
        ));
    }
    assert!(
        h.screen().contains("starts once the stop finishes"),
        "{}",
        h.screen()
    );
    wait(&mut h, "the queued start", |h| {
        h.app.status().is_some_and(|s| s.contains("running farm_1"))
            && h.app.runner().unwrap().state() != LiveState::Idle
    });
    h.keys("x");
    wait(&mut h, "the first stop", idle);
    // Open farm_1 and run it from the episode view: the view follows the live step and the
    // thought streams into its panel.
    h.key(ratatui::crossterm::event::KeyCode::Enter);
    h.keys("R");
    let farm = out.join("farm_1");
    wait(&mut h, "a streamed thought on screen", |h| {
        let streaming = h.app.live_steps().values().any(|l| !l.text.is_empty());
        streaming && {
            let s = h.screen();
            s.contains("● live") && s.contains("The path ahead is clear")
        }
    });
    wait(&mut h, "three steps", |_| steps_on_disk(&farm) >= 3);
    assert!(h.screen().contains("● live farm_1"));
    // Pause: no new step starts.
    h.keys("p");
    assert!(h.screen().contains("(paused)"));
    // The step in flight when pausing still finishes; give it time on a loaded machine.
    std::thread::sleep(Duration::from_millis(800));
    h.settle();
    let paused_at = steps_on_disk(&farm);
    let calls = server.count();
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(server.count(), calls, "no model call while paused");
    assert_eq!(steps_on_disk(&farm), paused_at);
    // run_status.json is true while paused: the steps written, still running.
    let st = RunStatus::load(&farm).unwrap().unwrap();
    assert_eq!(
        (st.status, st.steps),
        (Status::Running, paused_at),
        "{st:?}"
    );
    // Resume, then stop part-way.
    h.keys("p");
    wait(&mut h, "a step after resuming", |_| {
        steps_on_disk(&farm) > paused_at
    });
    h.keys("x");
    wait(&mut h, "the stop", idle);
    assert!(h.screen().contains("stopped"), "{}", h.screen());
    let stopped_at = steps_on_disk(&farm);
    assert!(stopped_at > paused_at && stopped_at < 27, "{stopped_at}");
    // And after x it says stopped, with the steps written.
    let st = RunStatus::load(&farm).unwrap().unwrap();
    assert_eq!(
        (st.status, st.steps),
        (Status::Stopped, stopped_at),
        "{st:?}"
    );
    // Start again: it continues where it stopped and finishes.
    h.keys("R");
    wait(&mut h, "the end of the episode", |h| {
        idle(h) && h.app.status().unwrap_or("").contains("finished")
    });
    let run = EpisodeRun::load(&out.join("farm_1")).unwrap();
    assert_eq!(run.predictions().len(), 27);
    assert!(
        run.predictions()
            .iter()
            .all(|p| p.action.as_deref() == Some("[FORWARD]"))
    );
    // The viewer's copy of the run matches the files.
    let (shown, score) = h.app.run_episode(0).unwrap();
    assert_eq!(shown.predictions().len(), 27);
    // And the folder is an ordinary run: eval scores it (always FORWARD: no stop).
    let (dataset, _) = Dataset::discover(&ds).unwrap();
    let eps: Vec<_> = dataset
        .load_all()
        .into_iter()
        .map(|r| r.unwrap().0)
        .filter(|e| e.id.to_string() == "farm_1")
        .collect();
    let ev = evaluate_run(&eps, &RunDir::new(&out), &EvalOptions::default());
    assert_eq!(ev.scores[0].kind, score.kind);
    assert_eq!(ev.scores[0].isr, score.isr, "subtasks and log as on disk");
    assert_eq!(ev.scores[0].sr, 0);
    h.app.take_runner().unwrap().shutdown();
}

#[test]
fn live_keys_without_a_runner_say_how_to_get_one() {
    let tmp = tempfile::tempdir().unwrap();
    write_fixture(tmp.path());
    let mut h = Harness::new(&args(&tmp.path().join("dataset"), &[], None), 100, 30);
    h.keys("R");
    assert!(h.screen().contains("no live runner"));
}

#[test]
fn the_live_viewer_shows_the_matrix_the_model_is_sent() {
    let tmp = tempfile::tempdir().unwrap();
    write_fixture(tmp.path());
    let ds = tmp.path().join("dataset");
    let cli = Cli::try_parse_from([
        "agrivln",
        "run",
        ds.to_str().unwrap(),
        "--method",
        "random",
        "--matrix",
        "32x18",
        "--out",
        tmp.path().join("out").to_str().unwrap(),
    ])
    .unwrap();
    let Some(Command::Run(a)) = cli.command else {
        panic!("not a run command")
    };
    let view = RunPlan::resolve(&a).unwrap().view().unwrap();
    assert_eq!((view.matrix.cols, view.matrix.rows), (32, 18));
    let h = Harness::try_with(120, 36, |images, _| {
        build(&view, ProtocolType::Halfblocks, images)
    })
    .unwrap();
    assert_eq!(h.app.matrix(), (32, 18));
    // One parser: a size the reference grid does not give is refused, not read as 16x9.
    let e = Cli::try_parse_from(["agrivln", "run", "x", "--matrix", "20x10", "--out", "o"])
        .unwrap_err()
        .to_string();
    assert!(e.contains("16x9, 32x18 or 64x36"), "{e}");
}
