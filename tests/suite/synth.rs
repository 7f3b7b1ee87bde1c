//! End-to-end checks of `agrivln synth`: determinism, A2A validity, labels against the
//! route, on-demand ground-truth depth, and clear refusals of bad input.

use std::path::Path;
use std::process::Command;

use agrivln_core::check::{CheckOptions, check};
use agrivln_core::episode::{Action, Dataset, Place, TimeKey};
use agrivln_depth::npz::{encode_depth, read_depth};
use agrivln_synth::writer::{WriteOptions, encode_jpeg, write_depth_folder, write_episode};
use agrivln_synth::{FRAME_SIZE, GroundTruth, SKY_DEPTH, SynthEpisode, SynthSpec};

use crate::common;
use common::files;

/// Small frames keep the debug-build test quick; depth is always 360×640.
fn small() -> WriteOptions {
    WriteOptions {
        frame_size: (320, 180),
        ..WriteOptions::default()
    }
}

fn write(dir: &Path, seed: u64, place: Place, index: u32) -> SynthEpisode {
    let ep = SynthEpisode::generate(SynthSpec::derive(seed, place, index)).unwrap();
    write_episode(&dir.join(format!("{place}_{index}")), &ep, &small(), &|| {}).unwrap();
    ep
}

/// The shipped episodes are what `agrivln synth --out episodes --seed 1 --quality 50` makes
/// (the README's regeneration command). Renderer changes that move a pixel (a faster tree
/// that breaks exact ties between coincident faces differently, say) fail here and need a
/// new generator version. Two frames keep the debug build quick; greenhouse frames have
/// many coincident faces.
#[test]
fn shipped_frames_are_what_the_generator_makes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes");
    for (episode, frame) in [("greenhouse_1", "3'0"), ("mountain_1", "2'0")] {
        let dir = root.join(episode);
        let info: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("info.json")).unwrap()).unwrap();
        let ep = SynthEpisode::generate(SynthSpec::from_json(&info["synth"]).unwrap()).unwrap();
        let key: TimeKey = frame.parse().unwrap();
        let img = ep.frame(key, FRAME_SIZE.0, FRAME_SIZE.1);
        let shipped = std::fs::read(dir.join(format!("frames/frame_{frame}.jpg"))).unwrap();
        assert!(
            encode_jpeg(&img, 50) == shipped,
            "{episode} frame {frame} differs from the shipped one"
        );
    }
}

#[test]
fn same_seed_gives_the_same_bytes_and_another_seed_does_not() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    write(a.path(), 11, Place::Garden, 1);
    write(b.path(), 11, Place::Garden, 1);
    write(c.path(), 12, Place::Garden, 1);
    let (fa, fb, fc) = (files(a.path()), files(b.path()), files(c.path()));
    assert!(fa.len() > 10);
    assert_eq!(fa, fb);
    assert_ne!(fa, fc);
    // Depth too: two independently generated episodes give the same npz bytes.
    let e1 = SynthEpisode::generate(SynthSpec::derive(11, Place::Garden, 1)).unwrap();
    let e2 = SynthEpisode::generate(SynthSpec::derive(11, Place::Garden, 1)).unwrap();
    for key in [e1.keys()[0], *e1.keys().last().unwrap()] {
        assert_eq!(encode_depth(&e1.depth(key)), encode_depth(&e2.depth(key)));
    }
}

#[test]
fn written_episodes_pass_check_and_labels_match_the_route() {
    let dir = tempfile::tempdir().unwrap();
    // Farm index 1 is low complexity, greenhouse index 1 high (see SynthSpec::derive).
    write(dir.path(), 3, Place::Farm, 1);
    write(dir.path(), 3, Place::Greenhouse, 1);
    let report = check(
        dir.path(),
        &[],
        CheckOptions {
            decode_frames: true,
        },
    )
    .unwrap();
    // Frames here are 320×180, so the only findings allowed are frame-size warnings.
    assert_eq!(report.problems.errors(), 0, "{:?}", report.problems.items);
    let (ds, _) = Dataset::discover(dir.path()).unwrap();
    let mut counts = Vec::new();
    for r in ds.load_all() {
        let (ep, problems) = r.unwrap();
        assert!(problems.is_empty(), "{problems:?}");
        let segs = &ep.labels.segments;
        assert_eq!(segs[0].start, 0.0);
        for w in segs.windows(2) {
            assert_eq!(w[0].end, w[1].start);
        }
        let fwd: f64 = segs
            .iter()
            .filter(|s| s.action == Action::Forward)
            .map(|s| s.end - s.start)
            .sum();
        let length = ep.info.length.unwrap();
        assert!((fwd * 1.3 - length).abs() < 1e-3, "{fwd} × 1.3 vs {length}");
        assert!(ep.instruction().contains("stop"));
        assert!(ep.info.raw.contains_key("synth"));
        counts.push(ep.subtask_count());
    }
    assert!(
        counts.contains(&2) && counts.iter().any(|&c| c >= 3),
        "{counts:?}"
    );
}

#[test]
fn ground_truth_is_rendered_once_then_read_from_the_cache() {
    let data = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    let ep = write(data.path(), 5, Place::Forest, 1);
    let gt = GroundTruth::open_with_cache(&data.path().join("forest_1"), cache.path()).unwrap();
    let key = ep.keys()[3];
    let d = gt.depth(key).unwrap();
    assert_eq!(d.dim(), (360, 640));
    assert!(
        d.iter()
            .all(|v| v.is_finite() && *v > 0.0 && *v <= SKY_DEPTH)
    );
    let file = gt.cache_dir().join(format!("frame_{key}.npz"));
    assert!(file.starts_with(cache.path().join("ground-truth")));
    assert!(file.ends_with(format!("forest_1/frame_{key}.npz")));
    assert_eq!(read_depth(&file).unwrap(), d);
    assert_eq!(gt.depth(key).unwrap(), ep.depth(key));
    // The next reader takes the cached file as it is: plant other values in it and a fresh
    // ground truth (no scene built, nothing in memory) returns them, from the same file.
    let planted = ndarray::Array2::from_elem((360, 640), 7.25f32);
    agrivln_depth::npz::write_depth(&file, &planted).unwrap();
    let inode = std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(&file).unwrap());
    let fresh = GroundTruth::open_with_cache(&data.path().join("forest_1"), cache.path()).unwrap();
    assert_eq!(
        fresh.depth(key).unwrap(),
        planted,
        "rendered again instead of read"
    );
    assert_eq!(
        std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(&file).unwrap()),
        inode,
        "the cached file was replaced"
    );
    assert_eq!(read_depth(&file).unwrap(), planted);
    std::fs::remove_file(&file).unwrap();
    assert_eq!(
        fresh.depth(key).unwrap(),
        d,
        "a removed file is rendered again"
    );
    // `synth --depth` writes the same layout: DIR/{episode}/frame_{a}'{b}.npz.
    let out = tempfile::tempdir().unwrap();
    let n = write_depth_folder(&out.path().join("forest_1"), &ep, &|| {}).unwrap();
    assert_eq!(n, ep.keys().len());
    assert_eq!(
        read_depth(&out.path().join(format!("forest_1/frame_{key}.npz"))).unwrap(),
        d
    );
    // A real (non-synthetic) episode has no ground truth, and says so.
    let real = data.path().join("farm_1");
    std::fs::create_dir_all(&real).unwrap();
    std::fs::write(
        real.join("info.json"),
        br#"{"instruction": "go", "length": 3.0}"#,
    )
    .unwrap();
    let err = GroundTruth::open_with_cache(&real, cache.path()).unwrap_err();
    assert!(err.to_string().contains("not a synthetic episode"), "{err}");
}

#[test]
fn the_command_refuses_bad_input_in_one_sentence() {
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let dir = tempfile::tempdir().unwrap();
    let out = common::isolate(&mut Command::new(bin))
        .args(["synth", "--out"])
        .arg(dir.path().join("x"))
        .args(["--scenes", "farm,barn"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "unknown scene \"barn\": expected farm, greenhouse, forest, mountain, garden or village"
        ),
        "{err}"
    );
    std::fs::write(dir.path().join("keep.txt"), b"mine").unwrap();
    let out = common::isolate(&mut Command::new(bin))
        .args(["synth", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is not empty: pass --force"), "{err}");
    assert!(!err.contains("panicked"));
    assert_eq!(std::fs::read(dir.path().join("keep.txt")).unwrap(), b"mine");
}

#[test]
fn ground_truth_estimator_and_score_need_no_depth_folder() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    write(&data, 3, Place::Garden, 1);
    let cache = dir.path().join("cache");
    let out = dir.path().join("gt");
    let bin = env!("CARGO_BIN_EXE_agrivln");
    let run = common::isolate(&mut Command::new(bin))
        .env("AGRIVLN_CACHE", &cache)
        .args(["depth", "run"])
        .arg(&data)
        .args(["--estimator", "ground-truth", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (ds, _) = Dataset::discover(&data).unwrap();
    let ep = ds.load_all().remove(0).unwrap().0;
    let keys = ep.step_keys();
    let first = read_depth(&out.join("garden_1").join(format!("frame_{}.npz", keys[0]))).unwrap();
    let truth = GroundTruth::open_with_cache(&ep.dir, &cache)
        .unwrap()
        .depth(keys[0])
        .unwrap();
    assert_eq!(first, truth, "the estimator hands on the exact depth");
    // Scoring the ground truth against the dataset's own exact depth: no error at all.
    let score = common::isolate(&mut Command::new(bin))
        .env("AGRIVLN_CACHE", &cache)
        .args(["depth", "score"])
        .arg(&out)
        .arg("--dataset")
        .arg(&data)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        score.status.success(),
        "{}",
        String::from_utf8_lossy(&score.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&score.stdout).unwrap();
    let m = &v["overall"]["metrics"];
    assert_eq!(v["overall"]["frames"], keys.len());
    assert_eq!(
        (
            m["abs_rel"].as_f64(),
            m["rmse"].as_f64(),
            m["delta1"].as_f64()
        ),
        (Some(0.0), Some(0.0), Some(1.0)),
        "{v}"
    );
}

/// `--distractors`: the same seed gives the same episode, info.json records what was placed
/// (and still reads as an A2A info.json), and nothing else about the episode moves.
#[test]
fn distractors_are_deterministic_recorded_and_readable() {
    use agrivln_synth::class::ObjectClass;
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let spec = SynthSpec {
        distractors: true,
        ..SynthSpec::derive(5, Place::Farm, 1)
    };
    for dir in [a.path(), b.path()] {
        let ep = SynthEpisode::generate(spec).unwrap();
        write_episode(&dir.join("farm_1"), &ep, &small(), &|| {}).unwrap();
    }
    assert_eq!(files(a.path()), files(b.path()));
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("farm_1/info.json")).unwrap()).unwrap();
    assert_eq!(info["synth"]["distractors"], true);
    let ds = info["distractors"].as_array().unwrap();
    assert_eq!(ds.len(), 2);
    let sides: Vec<&str> = ds.iter().map(|d| d["side"].as_str().unwrap()).collect();
    assert!(
        sides.contains(&"left") && sides.contains(&"right"),
        "{sides:?}"
    );
    for d in ds {
        assert!(["plant", "post", "crate"].contains(&d["class"].as_str().unwrap()));
        let f = d["forward_m"].as_f64().unwrap();
        assert!((0.3..=1.5).contains(&f), "{d}");
    }
    // The A2A reader takes the extra field without a word, and check passes.
    let (_, problems) =
        agrivln_core::episode::Info::load(&a.path().join("farm_1/info.json")).unwrap();
    assert!(problems.is_empty(), "{problems:?}");
    let report = check(a.path(), &[], CheckOptions::default()).unwrap();
    assert_eq!(report.problems.errors(), 0, "{:?}", report.problems.items);
    // The recipe rebuilds them: the route, instruction and labels are those without.
    let with = SynthEpisode::generate(SynthSpec::from_json(&info["synth"]).unwrap()).unwrap();
    let without = SynthEpisode::generate(SynthSpec::derive(5, Place::Farm, 1)).unwrap();
    assert_eq!(with.distractors.len(), 2);
    assert_eq!(with.instruction, without.instruction);
    assert_eq!(with.trajectory, without.trajectory);
    assert_eq!(
        with.scene.objects.len(),
        without.scene.objects.len() + 2,
        "one shape per distractor"
    );
    // At the stop they are the nearest thing off the ground at the sides of the view.
    let key = *with.keys().last().unwrap();
    let labels = with.labels(key);
    let depth = with.depth(key);
    for d in &with.distractors {
        let near = labels
            .iter()
            .zip(depth.iter())
            .filter(|&(&l, _)| ObjectClass::from_code(l) == Some(d.class) && l < 128)
            .map(|(_, &z)| z)
            .fold(f32::INFINITY, f32::min);
        assert!(near.is_finite(), "{:?} not in view", d.class);
        assert!(near < 1.6, "{:?} at {near} m", d.class);
    }
    // Episodes without distractors keep the bytes of the shipped ones (info.json is what
    // the README's regeneration command writes).
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes/farm_1");
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(shipped.join("info.json")).unwrap()).unwrap();
    let spec = SynthSpec::from_json(&info["synth"]).unwrap();
    assert!(!spec.distractors);
    let c = tempfile::tempdir().unwrap();
    let ep = SynthEpisode::generate(spec).unwrap();
    write_episode(&c.path().join("farm_1"), &ep, &small(), &|| {}).unwrap();
    for f in ["info.json", "label.json"] {
        assert_eq!(
            std::fs::read(c.path().join("farm_1").join(f)).unwrap(),
            std::fs::read(shipped.join(f)).unwrap(),
            "{f}"
        );
    }
}

/// Label maps: classed pixels that line up with the exact depth, cached beside it and
/// rendered again when missing or damaged.
#[test]
fn label_maps_line_up_with_the_depth_and_are_cached() {
    use agrivln_synth::class::{ObjectClass, TARGET};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes/farm_1");
    let cache = tempfile::tempdir().unwrap();
    let gt = GroundTruth::open_with_cache(&root, cache.path()).unwrap();
    let key = *gt.episode().keys().last().unwrap();
    let labels = gt.labels(key).unwrap();
    let depth = gt.depth(key).unwrap();
    assert_eq!(labels.dim(), (360, 640));
    let class = |l: u8| ObjectClass::from_code(l).unwrap();
    for (&l, &z) in labels.iter().zip(depth.iter()) {
        if class(l) == ObjectClass::Sky {
            assert_eq!(z, SKY_DEPTH);
        }
    }
    // The target stands ahead at the stop: the centre column shows it.
    let centre: Vec<u8> = (0..360).map(|y| labels[[y, 320]]).collect();
    assert!(centre.iter().any(|&l| l & TARGET != 0), "{centre:?}");
    // The farm has crop rows and a path.
    assert!(labels.iter().any(|&l| class(l) == ObjectClass::CropRow));
    assert!(labels.iter().any(|&l| class(l) == ObjectClass::Path));
    // Cached beside the depth; rebuilt when removed or damaged.
    let path = gt.cache_dir().join(format!("frame_{key}.labels.png"));
    assert!(path.is_file());
    std::fs::write(&path, b"not a png").unwrap();
    assert_eq!(gt.labels(key).unwrap(), labels);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(gt.labels(key).unwrap(), labels);
    assert!(path.is_file());
}

/// `synth --depth DIR` labels its folder as `depth run --estimator ground-truth` does, so
/// `run --estimator cache --depth-dir DIR` reads it with no hand-written meta.json and sees
/// the exact depth (the same predictions as the built-in ground truth), a later `depth run`
/// resumes into it, and a folder labelled with another estimator is refused untouched.
#[test]
fn synth_depth_folder_is_read_by_the_cache_estimator_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let (ds, depth) = (dir.path().join("ds"), dir.path().join("depth"));
    let cache = dir.path().join("cache");
    let agrivln = |args: &[&str]| {
        let o = common::agrivln_in_cache(args, &cache);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!err.contains("panicked"), "{err}");
        (o.status.code(), err)
    };
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let synth = [
        "synth",
        "--out",
        &s(&ds),
        "--depth",
        &s(&depth),
        "--scenes",
        "garden",
        "--quality",
        "30",
    ];
    let (code, err) = agrivln(&synth);
    assert_eq!(code, Some(0), "{err}");
    let frames = std::fs::read_dir(depth.join("garden_1")).unwrap().count();
    let meta: agrivln_depth::cache::DepthMeta =
        agrivln_core::fsio::read_json(&depth.join("meta.json")).unwrap();
    assert_eq!(meta, agrivln_synth::writer::depth_meta(frames));
    assert_eq!(meta.estimator, "ground-truth");
    assert_eq!(meta.units, agrivln_depth::estimator::Units::Metres);
    assert_eq!(
        meta.mean_ms_per_frame, None,
        "no timing: the same bytes every time"
    );
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "run".to_string(),
            s(&ds),
            "--method".into(),
            "depth-rule".into(),
            "--out".into(),
            s(out),
            "--headless".into(),
            "-q".into(),
        ];
        args.extend(extra.iter().map(|a| a.to_string()));
        agrivln(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let (cached, exact) = (dir.path().join("cached"), dir.path().join("exact"));
    let (code, err) = run(
        &cached,
        &["--estimator", "cache", "--depth-dir", &s(&depth)],
    );
    assert_eq!(code, Some(0), "{err}");
    let (code, err) = run(&exact, &[]);
    assert_eq!(code, Some(0), "{err}");
    for f in ["predict.json", "log.json"] {
        assert_eq!(
            std::fs::read(cached.join("garden_1").join(f)).unwrap(),
            std::fs::read(exact.join("garden_1").join(f)).unwrap(),
            "{f}"
        );
    }
    // `depth run` with the same estimator resumes into the folder: every frame cached.
    let (code, err) = agrivln(&[
        "depth",
        "run",
        &s(&ds),
        "--estimator",
        "ground-truth",
        "--out",
        &s(&depth),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let meta: agrivln_depth::cache::DepthMeta =
        agrivln_core::fsio::read_json(&depth.join("meta.json")).unwrap();
    assert_eq!((meta.frames_estimated, meta.frames_cached), (0, frames));
    // Another estimator's folder is not mixed with exact depth.
    let other = dir.path().join("other");
    std::fs::create_dir_all(&other).unwrap();
    let theirs = br#"{"estimator": "onnx", "preset": "depth-pro", "units": "metres"}"#;
    std::fs::write(other.join("meta.json"), theirs).unwrap();
    let ds2 = dir.path().join("ds2");
    let (code, err) = agrivln(&[
        "synth",
        "--out",
        &s(&ds2),
        "--depth",
        &s(&other),
        "--scenes",
        "garden",
        "--force",
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("holds depth from depth-pro") && err.contains("choose another --depth"),
        "{err}"
    );
    assert_eq!(std::fs::read(other.join("meta.json")).unwrap(), theirs);
    assert_eq!(std::fs::read_dir(&other).unwrap().count(), 1);
    assert!(!ds2.exists());
}
