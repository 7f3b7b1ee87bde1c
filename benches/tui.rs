//! Viewer benchmarks: the whole benchmark opened with 8 runs (time until the browser is
//! drawn, until every verdict is in, peak resident memory), stepping to the next frame and
//! drawing with prefetch (halfblocks, TestBackend), sixel encoding of both images, and
//! resident memory over a 300-frame episode (the caches are bounded in bytes).
//!
//! The scale part runs first, in a child process, so its peak memory is its own:
//! `AGRIVLN_TUI_SCALE=EPISODES[xRUNS]` changes its size (default 1560x8), `0` skips it.

#[path = "../tests/suite/tui_support/mod.rs"]
mod tui_support;

#[path = "support/scale.rs"]
mod scale;

use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use agrivln_tui::draw::draw;
use agrivln_tui::event::channel_pair;
use agrivln_tui::images::{self, ImageClient};
use agrivln_tui::layout::Panel;
use agrivln_tui::{App, AppEvent};
use criterion::{Criterion, criterion_group, criterion_main};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{Event, KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use ratatui_image::picker::{Picker, ProtocolType};

/// 300 steps: 0'0 … 59'8.
const T_STOP: f64 = 59.5;

struct Viewer {
    app: App,
    rx: Receiver<AppEvent>,
    term: Terminal<TestBackend>,
}

fn viewer(root: &std::path::Path) -> Viewer {
    let (tx, rx) = channel_pair();
    let a = tui_support::args(
        &root.join("dataset"),
        &[root.join("runs/long-run")],
        Some(&root.join("depth")),
    );
    let app = agrivln::cli::view::build(&a.resolve().unwrap(), ProtocolType::Halfblocks, |_| {
        let p = Picker::halfblocks();
        let font = p.font_size();
        (
            ImageClient::spawn(p, [255, 0, 255], agrivln_tui::event::work_sink(tx)),
            font,
        )
    })
    .unwrap();
    let mut v = Viewer {
        app,
        rx,
        term: Terminal::new(TestBackend::new(160, 48)).unwrap(),
    };
    v.app.handle_event(AppEvent::Input(Event::Resize(160, 48)));
    v.app.open(0);
    v
}

impl Viewer {
    /// Steps one frame, waits until the new frame's images are in, draws. Returns the time.
    fn step_and_draw(&mut self) -> Duration {
        let area = Rect::new(0, 0, 160, 48);
        let start = Instant::now();
        self.app
            .handle_event(AppEvent::Input(Event::Key(KeyEvent::new(
                KeyCode::Right,
                KeyModifiers::NONE,
            ))));
        loop {
            self.app.prepare(area);
            while let Ok(ev) = self.rx.try_recv() {
                self.app.handle_event(ev);
            }
            if self.ready() {
                break;
            }
            if let Ok(ev) = self.rx.recv_timeout(Duration::from_secs(2)) {
                self.app.handle_event(ev);
            }
        }
        self.app.prepare(area);
        self.term.draw(|f| draw(f, &self.app)).unwrap();
        start.elapsed()
    }

    fn ready(&self) -> bool {
        let ep = self.app.episode().unwrap();
        [Panel::Frame, Panel::DepthMap].iter().all(|p| {
            let k = self.app.image_key(ep, self.app.key(), *p).unwrap();
            self.app.has_image(&k)
        }) && self.app.current_depth().is_some()
    }

    /// Lets prefetching run, as between two key presses.
    fn idle(&mut self, d: Duration) {
        let end = Instant::now() + d;
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            match self.rx.recv_timeout(left) {
                Ok(ev) => self.app.handle_event(ev),
                Err(_) => break,
            }
        }
        self.app.prepare(Rect::new(0, 0, 160, 48));
    }
}

fn rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

fn rss_peak_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Opens a generated benchmark-sized tree with several runs as `agrivln view` does (scores
/// on the background thread), and reports the open time, the time to every verdict and
/// the peak resident memory, then steps through an episode.
fn scale_figures() {
    let spec = std::env::var("AGRIVLN_TUI_SCALE").unwrap_or_else(|_| "1560x8".into());
    if spec == "0" {
        return;
    }
    let (episodes, runs) = spec
        .split_once('x')
        .map_or((spec.parse().unwrap_or(1560), 8), |(e, r)| {
            (e.parse().unwrap_or(1560), r.parse().unwrap_or(8))
        });
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    scale::write_tree(dir.path(), episodes, 60);
    let first = dir.path().join("runs/scale-run");
    let mut run_dirs = vec![first.clone()];
    for k in 2..=runs {
        let to = dir.path().join(format!("runs/scale-run-{k}"));
        for e in std::fs::read_dir(&first).unwrap() {
            let e = e.unwrap();
            let d = to.join(e.file_name());
            std::fs::create_dir_all(&d).unwrap();
            for f in std::fs::read_dir(e.path()).unwrap() {
                let f = f.unwrap();
                std::fs::copy(f.path(), d.join(f.file_name())).unwrap();
            }
        }
        run_dirs.push(to);
    }
    println!(
        "scale tree: {episodes} episodes × 60 steps × {runs} runs written in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    let rss_before = rss_mb();
    let a = tui_support::args(&dir.path().join("dataset"), &run_dirs, None);
    let (tx, rx) = channel_pair();
    let start = Instant::now();
    let cfg = a.resolve().unwrap();
    let scores = tx.clone();
    let mut app =
        agrivln::cli::view::build_app(&cfg, ProtocolType::Halfblocks, None, Some(scores), |_| {
            let p = Picker::halfblocks();
            let font = p.font_size();
            (
                ImageClient::spawn(p, [255, 0, 255], agrivln_tui::event::work_sink(tx)),
                font,
            )
        })
        .unwrap();
    let area = Rect::new(0, 0, 200, 60);
    let mut term = Terminal::new(TestBackend::new(200, 60)).unwrap();
    app.prepare(area);
    term.draw(|f| draw(f, &app)).unwrap();
    let browser = start.elapsed();
    // Every verdict in, the browser redrawn as events arrive (as the main loop does).
    let total = episodes * runs;
    let mut got = 0;
    while got < total {
        match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(ev) => {
                if matches!(ev, AppEvent::Scored(_)) {
                    got += 1;
                }
                app.handle_event(ev);
                while let Ok(ev) = rx.try_recv() {
                    if matches!(ev, AppEvent::Scored(_)) {
                        got += 1;
                    }
                    app.handle_event(ev);
                }
                app.prepare(area);
                term.draw(|f| draw(f, &app)).unwrap();
            }
            Err(_) => break,
        }
    }
    let scored = start.elapsed();
    // Sort by NE of the focused run (every score is read), open an episode, step 20 times.
    app.update(agrivln_tui::action::Command::Sort.into());
    app.update(agrivln_tui::action::Command::Open.into());
    let mut steps = Vec::new();
    for _ in 0..20 {
        let s = Instant::now();
        app.update(agrivln_tui::action::Command::StepForward.into());
        app.prepare(area);
        while let Ok(ev) = rx.try_recv() {
            app.handle_event(ev);
        }
        term.draw(|f| draw(f, &app)).unwrap();
        steps.push(s.elapsed());
    }
    steps.sort();
    println!(
        "scale open ({episodes} episodes × {runs} runs, halfblocks 200×60): browser drawn in {:.0} ms, every verdict ({got} of {total}) in {:.2} s, peak resident memory {:.0} MB ({:.0} MB before opening), step + draw p50 {:.2} ms in an episode with {runs} runs",
        browser.as_secs_f64() * 1e3,
        scored.as_secs_f64(),
        rss_peak_mb(),
        rss_before,
        steps[steps.len() / 2].as_secs_f64() * 1e3,
    );
}

fn benches(c: &mut Criterion) {
    // The scale figures run in a child process of this bench, so that its peak memory is
    // its own and the figures below are not raised by it.
    if std::env::var_os("AGRIVLN_TUI_SCALE_CHILD").is_some() {
        scale_figures();
        std::process::exit(0);
    }
    if std::env::var("AGRIVLN_TUI_SCALE").as_deref() != Ok("0") {
        let status = std::process::Command::new(std::env::current_exe().unwrap())
            .args(std::env::args().skip(1))
            .env("AGRIVLN_TUI_SCALE_CHILD", "1")
            .status()
            .unwrap();
        assert!(status.success(), "the scale run failed: {status}");
    }
    let dir = tempfile::tempdir().unwrap();
    tui_support::write_long_fixture(dir.path(), T_STOP);

    // Step + draw, key presses 50 ms apart (20 per second, faster than key repeat).
    let mut v = viewer(dir.path());
    v.idle(Duration::from_millis(300));
    let mut times = Vec::new();
    for _ in 0..299 {
        v.idle(Duration::from_millis(50));
        times.push(v.step_and_draw());
    }
    times.sort();
    let p = |q: f64| times[((times.len() - 1) as f64 * q) as usize].as_secs_f64() * 1e3;
    println!(
        "step + draw with prefetch (halfblocks, 160×48): p50 {:.2} ms, p95 {:.2} ms, max {:.2} ms over {} steps",
        p(0.5),
        p(0.95),
        p(1.0),
        times.len()
    );
    println!(
        "resident memory after 300 frames: {:.0} MB (caches: sources 2 × {} MB, encoded {} MB)",
        rss_mb(),
        images::SOURCE_CACHE_BYTES >> 20,
        images::RENDERED_CACHE_BYTES >> 20
    );

    let mut g = c.benchmark_group("tui");
    g.sample_size(20);
    g.bench_function("step_and_draw_prefetched", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                if v.app.view().step + 1 >= v.app.view().steps.len() {
                    v.app.update(agrivln_tui::action::Command::First.into());
                    v.idle(Duration::from_millis(300));
                }
                v.idle(Duration::from_millis(50));
                total += v.step_and_draw();
            }
            total
        })
    });

    // Sixel encode of both images at the wide layout's sizes.
    let frame = image::open(dir.path().join("dataset/farm_3/frames/frame_0'0.jpg"))
        .unwrap()
        .to_rgb8();
    let d = agrivln_depth::npz::read_depth(&dir.path().join("depth/farm_3/frame_0'0.npz")).unwrap();
    let (map, _, _) = agrivln_tui::depth_adapter::colorize(&d);
    let mut sixel = Picker::halfblocks();
    sixel.set_protocol_type(ProtocolType::Sixel);
    g.bench_function("sixel_encode_frame_and_map", |b| {
        b.iter(|| {
            let a = images::encode(&sixel, &frame, (62, 17), None, [255, 0, 255]).unwrap();
            let m = images::encode(&sixel, &map, (54, 15), None, [255, 0, 255]).unwrap();
            (a.bytes, m.bytes)
        })
    });
    // The encode alone, on pictures already at panel size (what the terminal protocol
    // costs, without the resize that every protocol shares).
    let font = sixel.font_size();
    let fit = |img: &image::RgbImage, c: (u16, u16)| {
        image::DynamicImage::ImageRgb8(img.clone()).resize_exact(
            c.0 as u32 * font.width as u32,
            c.1 as u32 * font.height as u32,
            image::imageops::FilterType::Triangle,
        )
    };
    let (f_small, m_small) = (fit(&frame, (62, 17)), fit(&map, (54, 15)));
    g.bench_function("sixel_encode_only_frame_and_map", |b| {
        b.iter(|| {
            let size = |c: (u16, u16)| ratatui::layout::Size::new(c.0, c.1);
            let a = sixel
                .new_protocol(
                    f_small.clone(),
                    size((62, 17)),
                    ratatui_image::Resize::Fit(None),
                )
                .unwrap();
            let m = sixel
                .new_protocol(
                    m_small.clone(),
                    size((54, 15)),
                    ratatui_image::Resize::Fit(None),
                )
                .unwrap();
            (a.size(), m.size())
        })
    });
    g.finish();
}

criterion_group!(tui, benches);
criterion_main!(tui);
