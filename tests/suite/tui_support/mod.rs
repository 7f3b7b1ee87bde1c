//! A small A2A dataset with frames, depth and two runs, and a harness that drives the viewer
//! through its event API on a `TestBackend` (halfblocks, dark theme).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::mpsc::Receiver;

use agrivln::cli::annotate::{self, AnnotateArgs};
use agrivln::cli::view::{ImagesFor, ViewArgs, build};
use agrivln_core::episode::TimeKey;
use agrivln_core::run::dir::{write_log, write_predictions, write_stl, write_tokens};
use agrivln_core::run::{LogEntry, Prediction, StepState, Subtask, SubtaskState, TokenEntry};
use agrivln_depth::npz::write_depth;
use agrivln_tui::draw::draw;
use agrivln_tui::event::channel_pair;
use agrivln_tui::event::work_sink;
use agrivln_tui::images::ImageClient;
use agrivln_tui::{App, AppEvent};
use image::{Rgb, RgbImage};
use ndarray::Array2;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use ratatui_image::picker::{Picker, ProtocolType};
use serde_json::json;

/// The label stop of `farm_1`.
pub const T_STOP: f64 = 5.0;

/// The fixture of [`write_fixture`], written once per test binary.
pub fn shared_fixture() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        write_fixture(d.path());
        d
    })
    .path()
}

/// Writes the dataset and runs into `root`: `dataset/{farm_1, garden_2}`, `depth/`,
/// `runs/good-run` (both episodes and `village_7`, which the dataset lacks) and
/// `runs/drifting-run` (farm_1 only, ends by deviation).
pub fn write_fixture(root: &Path) {
    let ds = root.join("dataset");
    episode(
        &ds.join("farm_1"),
        "Walk forward along the crop row and stop at the red post.",
        6.5,
        &[
            ("[FORWARD]", 0.0, 3.0),
            ("[WAIT]", 3.0, 3.4),
            ("[FORWARD]", 3.4, 5.0),
            ("[STOP]", 5.0, 6.0),
        ],
    );
    episode(
        &ds.join("garden_2"),
        "Turn left towards the bench, then stop.",
        0.0,
        &[("[LEFT ROTATE]", 0.0, 1.0), ("[STOP]", 1.0, 2.0)],
    );
    frames(&ds.join("farm_1"), T_STOP);
    frames(&ds.join("garden_2"), 1.0);
    // A corrupt frame in the middle of farm_1.
    std::fs::write(
        ds.join("farm_1/frames/frame_0'6.jpg"),
        b"\xff\xd8\xff\xe0 not a jpeg",
    )
    .unwrap();
    depth(&root.join("depth/farm_1"), T_STOP);
    depth_units(&root.join("depth"));

    let good = root.join("runs/good-run");
    let steps = keys(T_STOP);
    let actions: Vec<&str> = steps
        .iter()
        .map(|k| match k.seconds() {
            s if s >= 4.8 => "[STOP]",
            s if (3.0..3.4).contains(&s) => "[FORWARD]",
            _ => "[FORWARD]",
        })
        .collect();
    run_episode(&good.join("farm_1"), "farm", &steps, &actions);
    let g_steps = keys(1.0);
    let g_actions = vec!["[LEFT ROTATE]"; g_steps.len()];
    run_episode(&good.join("garden_2"), "garden", &g_steps, &g_actions);
    run_episode(&good.join("village_7"), "village", &g_steps, &g_actions);

    let drift = root.join("runs/drifting-run");
    let d_actions: Vec<&str> = steps
        .iter()
        .enumerate()
        .map(|(i, _)| if i < 8 { "[FORWARD]" } else { "[RIGHT ROTATE]" })
        .collect();
    run_episode(&drift.join("farm_1"), "farm", &steps, &d_actions);
}

/// One long episode (`farm_3`, label stop `t_stop`) with frames, depth and a run, for
/// benchmarks: `dataset/`, `depth/`, `runs/long-run`.
pub fn write_long_fixture(root: &Path, t_stop: f64) {
    let ds = root.join("dataset");
    episode(
        &ds.join("farm_3"),
        "Walk forward along the crop row and stop at the red post.",
        t_stop * 1.3,
        &[("[FORWARD]", 0.0, t_stop), ("[STOP]", t_stop, t_stop + 1.0)],
    );
    frames(&ds.join("farm_3"), t_stop);
    depth(&root.join("depth/farm_3"), t_stop);
    depth_units(&root.join("depth"));
    let steps = keys(t_stop);
    let actions = vec!["[FORWARD]"; steps.len()];
    run_episode(&root.join("runs/long-run/farm_3"), "farm", &steps, &actions);
}

/// The hand-written meta.json the viewer and the runner need to read a depth folder's
/// values as metres.
fn depth_units(dir: &Path) {
    std::fs::write(dir.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
}

fn keys(t_stop: f64) -> Vec<TimeKey> {
    agrivln_core::episode::episode::step_keys(t_stop)
}

fn episode(dir: &Path, instruction: &str, length: f64, labels: &[(&str, f64, f64)]) {
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    std::fs::write(
        dir.join("info.json"),
        serde_json::to_string(&json!({"instruction": instruction, "length": length})).unwrap(),
    )
    .unwrap();
    let l: Vec<_> = labels
        .iter()
        .map(|(a, s, e)| json!({"action": a, "time_range": [s, e]}))
        .collect();
    std::fs::write(dir.join("label.json"), serde_json::to_string(&l).unwrap()).unwrap();
}

/// Frames: sky over a field, with a red post that grows as the robot approaches.
fn frames(dir: &Path, t_stop: f64) {
    for (i, k) in keys(t_stop).iter().enumerate() {
        let post = 40 + (i as u32 * 12) % 300;
        let img = RgbImage::from_fn(1280, 720, |x, y| {
            if (600..600 + post / 2).contains(&x) && y > 360 - post && y < 360 + post {
                Rgb([220, 30, 30])
            } else if y < 330 {
                Rgb([120, 170, 235])
            } else {
                Rgb([70, 140 + (x % 40) as u8, 50])
            }
        });
        img.save(dir.join("frames").join(k.frame_name())).unwrap();
    }
}

/// Depth in metres: far sky, ground getting nearer towards the bottom, a near post.
fn depth(dir: &Path, t_stop: f64) {
    for (i, k) in keys(t_stop).iter().enumerate() {
        let post = (20 + (i * 6) % 150) as f32;
        let d = Array2::from_shape_fn((360, 640), |(y, x)| {
            let (x, y) = (x as f32, y as f32);
            if (300.0..300.0 + post / 2.0).contains(&x) && (180.0 - post..180.0 + post).contains(&y)
            {
                (8.0 - i as f32 * 0.25).max(1.0)
            } else if y < 165.0 {
                60.0
            } else {
                2.0 + 4000.0 / (y - 150.0).powi(2) + x / 640.0
            }
        });
        write_depth(&dir.join(format!("frame_{k}.npz")), &d).unwrap();
    }
}

fn run_episode(dir: &Path, place: &str, steps: &[TimeKey], actions: &[&str]) {
    std::fs::create_dir_all(dir).unwrap();
    let stl = vec![
        subtask(
            1,
            "Walk forward along the crop row",
            "always",
            "the red post is within 2 m",
        ),
        subtask(
            2,
            "Stop when the red post is within 2 m",
            "the red post is within 2 m",
            "stopped",
        ),
    ];
    write_stl(dir, &stl).unwrap();
    let preds: Vec<Prediction> = steps
        .iter()
        .zip(actions)
        .map(|(k, a)| {
            let mut p = Prediction::new(*k, Some(a));
            p.thought = Some(format!(
                "At {k} the red post is ahead, slightly left.\nThe row continues straight, so I keep going.\nDepth in the middle columns reads about {:.1} m.",
                8.0 - k.seconds() * 1.2
            ));
            p.state = Some(if *a == "[STOP]" {
                "Subtask NO.2 changes from doing to done.".into()
            } else {
                "Subtask NO.1 keeps state of doing.".into()
            });
            p.extra.insert(
                "raw_reply".into(),
                json!(format!("<thought>raw text at {k}</thought> <action>{a}</action>")),
            );
            p
        })
        .collect();
    write_predictions(dir, &preds).unwrap();
    let log: Vec<LogEntry> = std::iter::once(TimeKey::ZERO)
        .chain(steps.iter().map(|k| k.next_step()))
        .map(|k| {
            let late = k.seconds() >= 4.0;
            LogEntry {
                time: k.to_string(),
                subtask_list: vec![
                    StepState::new(
                        1,
                        if late {
                            SubtaskState::Done
                        } else if k.seconds() > 0.0 {
                            SubtaskState::Doing
                        } else {
                            SubtaskState::Pending
                        },
                    ),
                    StepState::new(
                        2,
                        if late {
                            SubtaskState::Doing
                        } else {
                            SubtaskState::Pending
                        },
                    ),
                ],
                extra: Default::default(),
            }
        })
        .collect();
    write_log(dir, &log).unwrap();
    let tokens: Vec<TokenEntry> = steps
        .iter()
        .map(|k| TokenEntry {
            place: place.into(),
            time: k.to_string(),
            token_prompt: Some(2200),
            token_completion: Some(190),
            extra: Default::default(),
        })
        .collect();
    write_tokens(dir, &tokens).unwrap();
}

fn subtask(step: u64, what: &str, start: &str, end: &str) -> Subtask {
    Subtask::new(step, what, start, end)
}

/// The viewer on a test terminal, fed through its event API.
pub struct Harness {
    /// The app.
    pub app: App,
    /// Results of image work.
    pub rx: Receiver<AppEvent>,
    /// The test terminal.
    pub term: Terminal<TestBackend>,
}

/// View arguments for `dataset` with these runs and depth.
pub fn args(dataset: &Path, runs: &[PathBuf], depth: Option<&Path>) -> ViewArgs {
    ViewArgs {
        dataset: dataset.to_path_buf(),
        runs: runs.to_vec(),
        depth: agrivln::cli::view::DepthSourceArgs {
            dir: depth.map(Path::to_path_buf),
            estimator: None,
            units: None,
        },
        ..Default::default()
    }
}

impl Harness {
    /// Builds the app for `args` on a `w × h` terminal (synchronous image work).
    pub fn new(args: &ViewArgs, w: u16, h: u16) -> Harness {
        Harness::try_with(w, h, |images, _| {
            build(&args.resolve()?, ProtocolType::Halfblocks, images)
        })
        .expect("app builds")
    }

    /// Builds the app in annotation mode for `args`.
    pub fn annotate(args: &AnnotateArgs, w: u16, h: u16) -> anyhow::Result<Harness> {
        Harness::try_with(w, h, |images, _| {
            annotate::build(args, ProtocolType::Halfblocks, images)
        })
    }

    /// Builds an app with `make` (given the synchronous halfblocks image client and the
    /// app's event channel, for live runs).
    pub fn try_with(
        w: u16,
        h: u16,
        make: impl FnOnce(ImagesFor, std::sync::mpsc::Sender<AppEvent>) -> anyhow::Result<App>,
    ) -> anyhow::Result<Harness> {
        let (tx, rx) = channel_pair();
        let events = tx.clone();
        let app = make(
            Box::new(move |_: &agrivln_tui::theme::Theme| {
                let picker = Picker::halfblocks();
                let font = picker.font_size();
                (
                    ImageClient::inline(picker, [255, 0, 255], work_sink(tx)),
                    font,
                )
            }),
            events,
        )?;
        let mut h = Harness {
            app,
            rx,
            term: Terminal::new(TestBackend::new(w, h)).unwrap(),
        };
        h.app.handle_event(AppEvent::Input(Event::Resize(
            w,
            h.term.size().unwrap().height,
        )));
        Ok(h)
    }

    /// Lets every requested image and depth arrive.
    pub fn settle(&mut self) {
        loop {
            let s = self.term.size().unwrap();
            self.app
                .prepare(ratatui::layout::Rect::new(0, 0, s.width, s.height));
            let mut any = false;
            while let Ok(ev) = self.rx.try_recv() {
                self.app.handle_event(ev);
                any = true;
            }
            if !any {
                break;
            }
        }
    }

    /// Draws and returns the screen as text.
    pub fn screen(&mut self) -> String {
        self.settle();
        self.term.draw(|f| draw(f, &self.app)).unwrap();
        let buf = self.term.backend().buffer().clone();
        let mut out = String::new();
        for y in 0..buf.area.height {
            let mut line = String::new();
            for x in 0..buf.area.width {
                // A no-break space (values held together) reads as a space.
                line.push_str(&buf[(x, y)].symbol().replace('\u{a0}', " "));
            }
            out.push_str(line.trim_end());
            out.push('\n');
        }
        out
    }

    /// Draws and returns the buffer, styles included.
    pub fn buffer(&mut self) -> ratatui::buffer::Buffer {
        self.settle();
        self.term.draw(|f| draw(f, &self.app)).unwrap();
        self.term.backend().buffer().clone()
    }

    /// Scrolls the mouse wheel down over a cell.
    pub fn wheel_down(&mut self, x: u16, y: u16) {
        self.app
            .handle_event(AppEvent::Input(Event::Mouse(MouseEvent {
                kind: MouseEventKind::ScrollDown,
                column: x,
                row: y,
                modifiers: KeyModifiers::NONE,
            })));
        self.settle();
    }

    /// Sends a key.
    pub fn key(&mut self, code: KeyCode) {
        self.key_mod(code, KeyModifiers::NONE);
    }

    /// Sends a key with modifiers.
    pub fn key_mod(&mut self, code: KeyCode, m: KeyModifiers) {
        self.app
            .handle_event(AppEvent::Input(Event::Key(KeyEvent::new(code, m))));
        self.settle();
    }

    /// Types characters.
    pub fn keys(&mut self, s: &str) {
        for c in s.chars() {
            self.key(KeyCode::Char(c));
        }
    }

    /// Clicks a cell.
    pub fn click(&mut self, x: u16, y: u16) {
        self.app
            .handle_event(AppEvent::Input(Event::Mouse(MouseEvent {
                kind: MouseEventKind::Down(MouseButton::Left),
                column: x,
                row: y,
                modifiers: KeyModifiers::NONE,
            })));
        self.settle();
    }
}

/// Replaces temporary folder names so snapshots are stable.
pub fn scrub(s: &str, root: &Path) -> String {
    s.replace(&root.display().to_string(), "[TMP]")
}
