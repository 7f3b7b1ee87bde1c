//! Inputs of the runner benchmark: the shipped episodes, throw-away datasets of real frame
//! size, a dataset at the benchmark's scale, and `agrivln run` under a resident-memory probe.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use agrivln_core::episode::{Dataset, Episode, EpisodeId, Place, TimeKey};
use agrivln_synth::SyntheticTruth;
use serde_json::json;

/// A temporary folder; AGRIVLN_BENCH_DIR puts it elsewhere (e.g. /dev/shm, to take disk
/// contention out of the numbers).
pub fn bench_dir() -> tempfile::TempDir {
    match std::env::var_os("AGRIVLN_BENCH_DIR") {
        Some(p) => tempfile::tempdir_in(p).unwrap(),
        None => tempfile::tempdir().unwrap(),
    }
}

/// The repository's `episodes/` folder (six synthetic episodes, 1280×720 frames).
pub fn shipped() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes")
}

/// The shipped episodes, loaded.
pub fn shipped_episodes() -> Vec<Arc<Episode>> {
    let (ds, _) = Dataset::discover(&shipped()).unwrap();
    ds.load_all()
        .into_iter()
        .map(|r| Arc::new(r.unwrap().0))
        .collect()
}

fn write_json(path: &Path, v: &serde_json::Value) {
    std::fs::write(path, v.to_string()).unwrap();
}

/// Labels and info of a plain (non-synthetic) episode that stops at `stop` seconds.
fn write_meta(dir: &Path, stop: f64) {
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    write_json(
        &dir.join("info.json"),
        &json!({"instruction": "Walk to the gate and stop.", "length": 8.0}),
    );
    write_json(
        &dir.join("label.json"),
        &json!([{"action": "[FORWARD]", "time_range": [0.0, stop]},
                {"action": "[STOP]", "time_range": [stop, stop + 1.0]}]),
    );
}

/// One real frame of the shipped farm episode (a field scene, 1280×720 JPEG).
fn real_frame() -> PathBuf {
    shipped().join("farm_1/frames/frame_0'0.jpg")
}

/// `n` episodes `farm_1 … farm_n` stopping at `stop`, every frame a copy of a real one.
pub fn copies_of_a_real_frame(root: &Path, n: usize, stop: f64) -> Vec<Arc<Episode>> {
    let frame = std::fs::read(real_frame()).unwrap();
    (1..=n)
        .map(|i| {
            let name = format!("farm_{i}");
            let dir = root.join(&name);
            write_meta(&dir, stop);
            for k in agrivln_core::episode::episode::step_keys(stop) {
                std::fs::write(dir.join("frames").join(k.frame_name()), &frame).unwrap();
            }
            let id: EpisodeId = name.parse().unwrap();
            Arc::new(Episode::load(id, &dir).unwrap().0)
        })
        .collect()
}

/// A dataset and its depth folder at benchmark scale.
pub struct Scale {
    /// `{place}_{id}` episodes.
    pub dataset: PathBuf,
    /// Flat npz layout, for `--estimator ground-truth --depth-dir`.
    pub depth: PathBuf,
    /// A run folder with an STL.json per episode, for `--stl-from` (the scripted server
    /// answers every request as a step, without reading it).
    pub stl: PathBuf,
    /// Episodes written.
    pub episodes: usize,
    /// Frames (= steps) per episode.
    pub steps_per_episode: usize,
}

/// Label stop of the scale episodes: 8 frames (0 … 1.4 s) each.
const SCALE_STOP: f64 = 1.0;

/// `n` episodes spread over the six scenes like A2A, each frame a hard link of one real
/// 1280×720 frame and each depth a hard link of that frame's exact 360×640 depth (a
/// thousandth of the disk space, the same bytes read per step).
pub fn scale_dataset(root: &Path, n: usize) -> Scale {
    let dataset = root.join("dataset");
    let depth = root.join("depth");
    let stl = root.join("stl");
    std::fs::create_dir_all(root).unwrap();
    let stl_json = root.join("STL.json");
    write_json(
        &stl_json,
        &json!([{"step": 1, "subtask": "Walk to the gate", "start_condition": "always", "end_condition": "at the gate"},
                {"step": 2, "subtask": "Stop at the gate", "start_condition": "at the gate", "end_condition": "stopped"}]),
    );
    std::fs::create_dir_all(&dataset).unwrap();
    std::fs::create_dir_all(&depth).unwrap();
    let frame = root.join("frame.jpg");
    std::fs::copy(real_frame(), &frame).unwrap();
    let truth = SyntheticTruth::new()
        .depth(&shipped().join("farm_1"), TimeKey::from_step(0))
        .unwrap();
    let npz = root.join("depth.npz");
    agrivln_depth::npz::write_depth(&npz, &truth).unwrap();
    let keys = agrivln_core::episode::episode::step_keys(SCALE_STOP);
    for i in 0..n {
        let name = format!("{}_{}", Place::ALL[i % 6], i / 6 + 1);
        let dir = dataset.join(&name);
        write_meta(&dir, SCALE_STOP);
        let ddir = depth.join(&name);
        std::fs::create_dir_all(&ddir).unwrap();
        std::fs::create_dir_all(stl.join(&name)).unwrap();
        std::fs::hard_link(&stl_json, stl.join(&name).join("STL.json")).unwrap();
        for k in &keys {
            std::fs::hard_link(&frame, dir.join("frames").join(k.frame_name())).unwrap();
            std::fs::hard_link(&npz, ddir.join(format!("frame_{k}.npz"))).unwrap();
        }
    }
    Scale {
        dataset,
        depth,
        stl,
        episodes: n,
        steps_per_episode: keys.len(),
    }
}

/// Two datasets: the full size and a tenth of it.
pub fn benchmark_scale(root: &Path, n: usize) -> (Scale, Scale) {
    (
        scale_dataset(&root.join("full"), n),
        scale_dataset(&root.join("tenth"), n / 10),
    )
}

/// What one `agrivln run` did, with its resident memory over time.
pub struct Observed {
    /// Steps written (every episode runs to its last frame: the server never stops).
    pub steps: usize,
    /// Wall time.
    pub wall: Duration,
    /// The kernel's high-water mark of resident memory (VmHWM), kB.
    pub peak_kb: u64,
    /// (seconds since start, VmRSS kB), every 50 ms.
    pub samples: Vec<(f64, u64)>,
    /// (seconds since start, episodes finished), about every second.
    pub progress: Vec<(f64, usize)>,
}

impl Observed {
    /// Episodes per second between the times `a` and `b` episodes were finished (so a run
    /// that slows down as its folder fills shows it).
    pub fn rate_between(&self, a: usize, b: usize) -> f64 {
        let at = |n: usize| {
            self.progress
                .iter()
                .find(|(_, done)| *done >= n)
                .map_or(self.wall.as_secs_f64(), |p| p.0)
        };
        (b - a) as f64 / (at(b) - at(a)).max(1e-9)
    }

    /// Resident memory at this fraction of the run's time.
    pub fn rss_at(&self, frac: f64) -> u64 {
        let t = self.wall.as_secs_f64() * frac;
        self.samples
            .iter()
            .find(|(s, _)| *s >= t)
            .or(self.samples.last())
            .map_or(0, |s| s.1)
    }
}

fn status_kb(pid: u32, field: &str) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with(field))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// `agrivln run --method mde-hybrid` over `scale` against `url`, 8 episodes in flight.
pub fn run_binary(url: &str, scale: &Scale, home: &Path, out: &str) -> Observed {
    let out = home.join("runs").join(out);
    let home = home.join("home");
    let mut child = Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .env("HOME", &home)
        .env("XDG_CONFIG_HOME", home.join(".config"))
        .env("XDG_CACHE_HOME", home.join(".cache"))
        .env("AGRIVLN_CACHE", home.join(".cache/agrivln"))
        .arg("run")
        .arg(&scale.dataset)
        .args(["--method", "mde-hybrid", "--estimator", "ground-truth"])
        .arg("--depth-dir")
        .arg(&scale.depth)
        .arg("--stl-from")
        .arg(&scale.stl)
        .args(["--vlm", url, "--concurrency", "8", "--headless", "--quiet"])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t = Instant::now();
    let mut samples = Vec::new();
    let mut progress = Vec::new();
    let mut last_count = Instant::now() - Duration::from_secs(1);
    let mut peak = 0;
    let status = loop {
        if let Some(kb) = status_kb(pid, "VmRSS:") {
            samples.push((t.elapsed().as_secs_f64(), kb));
        }
        if let Some(kb) = status_kb(pid, "VmHWM:") {
            peak = peak.max(kb);
        }
        if last_count.elapsed() >= Duration::from_secs(1) {
            last_count = Instant::now();
            progress.push((t.elapsed().as_secs_f64(), finished(&out)));
        }
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let wall = t.elapsed();
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(status.success(), "agrivln run failed: {err}");
    assert_eq!(finished(&out), scale.episodes, "{err}");
    Observed {
        steps: scale.episodes * scale.steps_per_episode,
        wall,
        peak_kb: peak,
        samples,
        progress,
    }
}

/// Episodes of a run folder whose run_status.json says they ended.
fn finished(out: &Path) -> usize {
    std::fs::read_dir(out).map_or(0, |d| {
        d.flatten()
            .filter(|e| {
                std::fs::read_to_string(e.path().join("run_status.json"))
                    .is_ok_and(|s| s.contains("\"finished\""))
            })
            .count()
    })
}
