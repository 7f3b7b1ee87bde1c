//! The ONNX path through tract (built in, runs everywhere): the tiny model on a two-episode
//! dataset, resume, meta.json, maps; and the command line's errors for bad models.

use crate::common;
use crate::depth_support;

use std::process::Command;

use agrivln_core::episode::{Dataset, EpisodeId, TimeKey};
use agrivln_depth::cache::{DepthMeta, DepthStore};
use agrivln_depth::onnx::{Backend, OnnxEstimator, OnnxOptions};
use agrivln_depth::run::{RunOptions, run_depth};
use agrivln_depth::{Colormap, Estimator, Units};
use depth_support::*;

fn tract_estimator(dir: &std::path::Path) -> OnnxEstimator {
    OnnxEstimator::load(OnnxOptions {
        model: write_tiny_model(dir),
        preset: tiny_preset(),
        backend: Backend::Tract,
        ort_lib: None,
        providers: Vec::new(),
        threads: None,
    })
    .unwrap()
}

#[test]
fn depth_run_with_tract_resumes_and_writes_meta_and_maps() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("farm_1", 3), ("forest_2", 2)]);
    let (dataset, _) = Dataset::discover(&data).unwrap();
    let mut est = tract_estimator(tmp.path());
    assert_eq!(est.input_size(), [36, 64]);
    let out = tmp.path().join("out");
    let opts = RunOptions {
        out: out.clone(),
        maps: true,
        colormap: Colormap::TURBO_R,
        progress: false,
        stop: None,
    };
    // Stopped before the first frame (a signal): nothing estimated, every frame left for
    // the next run.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let stopped = run_depth(
        &dataset,
        &mut est,
        &RunOptions {
            stop: Some(stop),
            ..opts.clone()
        },
    )
    .unwrap();
    assert_eq!((stopped.meta.frames_estimated, stopped.left), (0, 5));
    let first = run_depth(&dataset, &mut est, &opts).unwrap();
    assert_eq!(first.left, 0);
    assert_eq!(
        (first.meta.frames_estimated, first.meta.frames_cached),
        (5, 0)
    );
    assert!(first.meta.mean_ms_per_frame.unwrap() > 0.0);

    let store = DepthStore::flat(&out);
    let farm: EpisodeId = "farm_1".parse().unwrap();
    for i in 0..3 {
        let key = TimeKey::from_step(i);
        let d = store.read(farm, key).unwrap();
        assert_eq!(d.dim(), (360, 640));
        let want = tiny_depth(grey(i));
        assert!(
            d.iter().all(|v| (v - want).abs() < 0.02),
            "frame {i}: {} vs {want}",
            d[[0, 0]]
        );
        // A flat frame gives constant depth: the reference's white map (0/0 normalised is
        // NaN, which matplotlib leaves transparent over the white figure).
        let first = d[[0, 0]];
        let (lo, hi) = d
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(
            d.iter().all(|&v| v == first),
            "frame {i}: depth not constant: {lo} to {hi}"
        );
        let png = image::open(store.png_path(farm, key)).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (640, 360));
        let off_white = png.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert_eq!(off_white, 0, "frame {i}: {off_white} pixels are not white");
    }

    // meta.json says what made the depth.
    let meta: DepthMeta = agrivln_core::fsio::read_json(&out.join("meta.json")).unwrap();
    assert_eq!(meta.estimator, "onnx");
    assert_eq!(meta.backend.as_deref(), Some("tract"));
    assert_eq!(meta.preset.as_deref(), Some("custom"));
    assert_eq!(meta.input_size, Some([36, 64]));
    assert_eq!(meta.output_size, [360, 640]);
    assert_eq!(meta.units, Units::Metres);
    let raw = std::fs::read_to_string(out.join("meta.json")).unwrap();
    assert!(
        raw.contains("\"units\": \"metres\"") && raw.contains("\"mean_ms_per_frame\""),
        "{raw}"
    );

    // Second run: everything cached; a removed frame is redone.
    std::fs::remove_file(store.npz_path(farm, TimeKey::from_step(1))).unwrap();
    let second = run_depth(&dataset, &mut est, &opts).unwrap();
    assert_eq!(
        (second.meta.frames_estimated, second.meta.frames_cached),
        (1, 4)
    );
    let third = run_depth(&dataset, &mut est, &opts).unwrap();
    assert_eq!(
        (third.meta.frames_estimated, third.meta.frames_cached),
        (0, 5)
    );
    assert_eq!(third.meta.mean_ms_per_frame, None);
    assert_eq!(est.info().units, Units::Metres);
}

#[test]
fn models_with_external_weights_load_after_the_shape_rewrite() {
    let tmp = tempfile::tempdir().unwrap();
    let model = tmp.path().join("ext.onnx");
    agrivln_depth::onnx::tiny::write_with_external_data(&model).unwrap();
    let mut est = OnnxEstimator::load(OnnxOptions {
        model,
        preset: tiny_preset(),
        backend: Backend::Tract,
        ort_lib: None,
        providers: Vec::new(),
        threads: None,
    })
    .unwrap();
    let t = ndarray::Array4::<f32>::from_elem((1, 3, 36, 64), 0.25);
    let raw = est.run_raw(&t).unwrap();
    assert!(raw.iter().all(|&v| (v - (2.0 * 0.25 + 0.5)).abs() < 1e-6));
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "temporary copy removed: {left:?}");
}

fn agrivln(args: &[&str]) -> (i32, String, String) {
    let out = common::isolate(&mut Command::new(env!("CARGO_BIN_EXE_agrivln")))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn depth_run_cli_with_ground_truth_and_cache_then_render_matrix_score() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("garden_1", 2)]);
    let model = write_tiny_model(tmp.path());
    let preset = write_tiny_preset(tmp.path());
    let out = tmp.path().join("tiny/output");
    let (code, stdout, stderr) = agrivln(&[
        "depth",
        "run",
        data.to_str().unwrap(),
        "--estimator",
        "custom",
        "--model",
        model.to_str().unwrap(),
        "--preset-file",
        preset.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--maps",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("2 frames estimated, 0 cached; depth in metres"),
        "{stdout}"
    );
    assert!(stderr.contains("frames/s"), "{stderr}");
    let npz = out.join("garden_1/frame_0'2.npz");
    assert!(npz.is_file() && out.join("garden_1/frame_0'2.png").is_file());

    // The tiny model's output as ground truth, then as a cache in the reference layout.
    let gt_out = tmp.path().join("gt");
    let (code, _, stderr) = agrivln(&[
        "depth",
        "run",
        data.to_str().unwrap(),
        "--estimator",
        "ground-truth",
        "--depth-dir",
        out.to_str().unwrap(),
        "--out",
        gt_out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let cache_out = tmp.path().join("cache");
    let (code, _, stderr) = agrivln(&[
        "depth",
        "run",
        data.to_str().unwrap(),
        "--estimator",
        "cache",
        "--depth-dir",
        tmp.path().to_str().unwrap(),
        "--cache-name",
        "tiny",
        "--out",
        cache_out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(code, 0, "{stderr}");

    let (code, stdout, _) = agrivln(&["depth", "matrix", npz.to_str().unwrap()]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 11, "{stdout}");
    assert_eq!((lines[0], lines[10]), ("[", "]"));
    assert!(
        lines[1].starts_with("  [") && lines[1].ends_with("],"),
        "{}",
        lines[1]
    );
    let (code, stdout, _) = agrivln(&["depth", "matrix", npz.to_str().unwrap(), "--size", "32x18"]);
    assert_eq!((code, stdout.lines().count()), (0, 20));

    let png = tmp.path().join("one.png");
    let (code, _, _) = agrivln(&[
        "depth",
        "render",
        npz.to_str().unwrap(),
        png.to_str().unwrap(),
        "--colormap",
        "viridis",
    ]);
    assert_eq!(code, 0);
    assert_eq!(
        image::open(&png).unwrap().to_rgb8().dimensions(),
        (640, 360)
    );

    let (code, stdout, stderr) = agrivln(&[
        "depth",
        "score",
        cache_out.to_str().unwrap(),
        "--dataset",
        data.to_str().unwrap(),
        "--truth",
        gt_out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("alignment: none") && stdout.contains("garden"),
        "{stdout}"
    );
    // The cache holds the same depth as the truth: every frame scores perfectly, in the
    // columns the header names.
    let lines: Vec<Vec<&str>> = stdout
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    let header = lines
        .iter()
        .find(|l| l.first() == Some(&"scene"))
        .unwrap_or_else(|| panic!("no header: {stdout}"));
    assert_eq!(header, &["scene", "frames", "AbsRel", "RMSE", "δ<1.25"]);
    for scene in ["garden", "overall"] {
        let row = lines
            .iter()
            .find(|l| l.first() == Some(&scene))
            .unwrap_or_else(|| panic!("no {scene} row: {stdout}"));
        assert_eq!(row, &[scene, "2", "0.0000", "0.000", "1.0000"], "{stdout}");
    }
}

#[test]
fn bad_models_give_one_sentence_and_fail() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("farm_1", 1)]);
    let out = tmp.path().join("out");
    let run = |model: &str, estimator: &str| {
        agrivln(&[
            "depth",
            "run",
            data.to_str().unwrap(),
            "--estimator",
            estimator,
            "--model",
            model,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let missing = tmp.path().join("missing.onnx");
    let (code, _, err) = run(missing.to_str().unwrap(), "depth-anything-v2");
    assert_eq!(code, 1);
    assert!(
        err.starts_with("error: ") && err.contains("missing.onnx: model file not found"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");

    let text = tmp.path().join("readme.onnx");
    std::fs::write(&text, "Depth Anything V2 weights: see the website.\n").unwrap();
    let (code, _, err) = run(text.to_str().unwrap(), "depth-anything-v2");
    assert_eq!(code, 1);
    assert!(
        err.contains("readme.onnx: not an ONNX model") && err.contains("found text"),
        "{err}"
    );

    let wrong = tmp.path().join("gray.onnx");
    std::fs::write(
        &wrong,
        agrivln_depth::onnx::tiny::model_with_input("image", &[1, 1, 64, 64]),
    )
    .unwrap();
    let (code, _, err) = run(wrong.to_str().unwrap(), "depth-pro");
    assert_eq!(code, 1);
    assert!(
        err.contains("does not fit the depth-pro preset") && err.contains("has 1 channels"),
        "{err}"
    );

    let (code, _, err) = run(wrong.to_str().unwrap(), "midas");
    assert_eq!(code, 1);
    assert!(err.contains("unknown estimator \"midas\""), "{err}");
}

#[test]
fn run_estimates_onnx_depth_ahead_then_reads_it_as_a_cache() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("garden_1", 6), ("farm_2", 6)]);
    let model = write_tiny_model(tmp.path());
    let preset = write_tiny_preset(tmp.path());
    let depth = tmp.path().join("depth");
    let out = tmp.path().join("runs/rule");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            data.to_str().unwrap(),
            "--estimator",
            "custom",
            "--model",
            model.to_str().unwrap(),
            "--preset-file",
            preset.to_str().unwrap(),
            "--depth-dir",
            depth.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--headless",
            "--episodes",
            "garden_*",
        ];
        args.extend_from_slice(extra);
        agrivln(&args)
    };
    // No --method: depth-rule, the offline default, on the model's depth.
    let (code, stdout, stderr) = run(&[]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("estimating depth ahead with custom"),
        "{stderr}"
    );
    assert!(stdout.contains("rule"), "the eval table follows: {stdout}");
    let store = DepthStore::flat(&depth);
    let g: EpisodeId = "garden_1".parse().unwrap();
    assert!(store.contains(g, TimeKey::ZERO) && store.contains(g, TimeKey::from_step(1)));
    // Only the chosen episodes are estimated.
    assert!(!depth.join("farm_2").exists());
    let meta: DepthMeta = agrivln_core::fsio::read_json(&depth.join("meta.json")).unwrap();
    assert_eq!(meta.frames_estimated, 6);
    // The steps saw the model's depth: each thought names the nearest values ahead.
    let predict = std::fs::read_to_string(out.join("garden_1/predict.json")).unwrap();
    assert!(predict.contains("nearest in the band ahead"), "{predict}");
    // A second run estimates nothing again.
    std::fs::remove_dir_all(&out).unwrap();
    let (code, _, stderr) = run(&[]);
    assert_eq!(code, 0, "{stderr}");
    let meta: DepthMeta = agrivln_core::fsio::read_json(&depth.join("meta.json")).unwrap();
    assert_eq!(
        (meta.frames_estimated, meta.frames_cached),
        (0, 6),
        "{meta:?}"
    );
    // A preset file without custom, or custom without one: one sentence each.
    let (code, _, stderr) = agrivln(&[
        "run",
        data.to_str().unwrap(),
        "--estimator",
        "custom",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--headless",
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("--estimator custom needs --preset-file"),
        "{stderr}"
    );
}

/// Something other than a file where an ONNX estimate goes in agrivln's own cache (no
/// --depth-dir): the error says it is the cache's and how to clear it, not "give another
/// output path" for a path the user never gave.
#[test]
fn a_folder_in_the_estimates_cache_is_named_as_the_caches() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("garden_1", 3)]);
    let model = write_tiny_model(tmp.path());
    let preset = write_tiny_preset(tmp.path());
    let cache = tmp.path().join("cache");
    let run = |out: &str| {
        common::agrivln_in_cache(
            &[
                "run",
                data.to_str().unwrap(),
                "--estimator",
                "custom",
                "--model",
                model.to_str().unwrap(),
                "--preset-file",
                preset.to_str().unwrap(),
                "--out",
                tmp.path().join(out).to_str().unwrap(),
                "--headless",
            ],
            &cache,
        )
    };
    let o = run("first");
    assert!(o.status.success(), "{}", common::stderr(&o));
    let estimates: Vec<_> = std::fs::read_dir(cache.join("depth"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(estimates.len(), 1, "{estimates:?}");
    let meta = estimates[0].join("meta.json");
    std::fs::remove_file(&meta).unwrap();
    std::fs::create_dir(&meta).unwrap();
    let o = run("second");
    let e = common::stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(
        e.contains("agrivln's cache") && e.contains("agrivln cache clear --all"),
        "{e}"
    );
    assert!(!e.contains("give another output path"), "{e}");
}

/// `run --estimator PRESET` estimates ahead before any episode runs; a SIGTERM then (a job
/// cancelled while its depth is made) stops after the frame in flight with the signal's
/// status, keeps what was estimated, and the same command goes on from there.
#[test]
fn sigterm_during_the_estimate_ahead_keeps_what_was_estimated() {
    use std::io::BufReader;
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    make_dataset(&data, &[("garden_1", 120)]);
    // Large frames, so that decoding them keeps the estimate going for seconds.
    let big = image::RgbImage::from_fn(1280, 720, |x, y| {
        image::Rgb([
            (x * 7 % 251) as u8,
            (y * 13 % 241) as u8,
            ((x ^ y) % 239) as u8,
        ])
    });
    let frames = data.join("garden_1/frames");
    let first = std::fs::read_dir(&frames)
        .unwrap()
        .flatten()
        .next()
        .unwrap()
        .path();
    big.save(&first).unwrap();
    for f in std::fs::read_dir(&frames).unwrap().flatten() {
        if f.path() != first {
            std::fs::copy(&first, f.path()).unwrap();
        }
    }
    let model = write_tiny_model(tmp.path());
    let preset = write_tiny_preset(tmp.path());
    let depth = tmp.path().join("depth");
    let out = tmp.path().join("runs/rule");
    let args = [
        "run",
        data.to_str().unwrap(),
        "--estimator",
        "custom",
        "--model",
        model.to_str().unwrap(),
        "--preset-file",
        preset.to_str().unwrap(),
        "--depth-dir",
        depth.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--headless",
    ];
    let mut c = Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    let mut child = c
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let seen = common::lines_until(&mut err, |l| l.contains("estimating depth ahead"));
    assert!(
        Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let status = child.wait().unwrap();
    let e = format!("{seen}{rest}");
    assert_eq!(status.code(), Some(143), "{e}");
    assert!(
        e.contains("SIGTERM")
            && e.contains("stopping the estimate ahead after the frame in flight"),
        "{e}"
    );
    assert!(
        e.contains("stopped estimating depth ahead with ")
            && e.contains("the same command goes on from there"),
        "{e}"
    );
    // No episode was started.
    assert!(!out.join("garden_1/predict.json").exists(), "{e}");
    let left: usize = e
        .split("stopped estimating depth ahead with ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{e}"));
    let (code, _, stderr) = agrivln(&args);
    assert_eq!(code, 0, "{stderr}");
    let meta: DepthMeta = agrivln_core::fsio::read_json(&depth.join("meta.json")).unwrap();
    assert_eq!(
        (meta.frames_estimated, meta.frames_cached),
        (left, 120 - left),
        "what was estimated before the signal is kept: {meta:?}"
    );
}
