//! How model outputs become metres, on real ONNX graphs through tract: the output shapes
//! depth exports use (`[H, W]`, `[1, H, W]`, `[1, 1, H, W]`), the metric clamp, and Depth
//! Pro's inverse depth with its focal length or field of view. Each tiny model computes
//! `2·mean_c(image) + 0.5` (crates/depth/src/onnx/tiny.rs), so every pixel's metres are known.

use crate::depth_support;

use agrivln_depth::onnx::tiny::{TinyOutput, tiny_model_with};
use agrivln_depth::onnx::{Backend, OnnxEstimator, OnnxOptions};
use agrivln_depth::preprocess::{InputSpec, to_tensor};
use agrivln_depth::preset::{OutputKind, Preset};
use ndarray::{Array2, Array4};

fn estimator(dir: &std::path::Path, output: TinyOutput, preset: Preset) -> OnnxEstimator {
    let model = dir.join("m.onnx");
    std::fs::write(&model, tiny_model_with(output)).unwrap();
    OnnxEstimator::load(OnnxOptions {
        model,
        preset,
        backend: Backend::Tract,
        ort_lib: None,
        providers: Vec::new(),
        threads: Some(1),
    })
    .unwrap()
}

fn preset(output: OutputKind, max_depth: Option<f32>) -> Preset {
    Preset {
        output,
        max_depth,
        ..depth_support::tiny_preset()
    }
}

/// A 36×64 gradient and the tiny formula's value at each pixel.
fn input() -> (Array4<f32>, Array2<f32>) {
    let img = image::RgbImage::from_fn(64, 36, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 7) as u8, 100])
    });
    let spec = InputSpec {
        height: 36,
        width: 64,
        mean: [0.0; 3],
        std: [1.0; 3],
    };
    let t = to_tensor(&img, &spec);
    let formula = Array2::from_shape_fn((36, 64), |(y, x)| {
        2.0 * (t[[0, 0, y, x]] + t[[0, 1, y, x]] + t[[0, 2, y, x]]) / 3.0 + 0.5
    });
    (t, formula)
}

fn assert_close(got: &Array2<f32>, want: &Array2<f32>, what: &str) {
    assert_eq!(got.dim(), want.dim(), "{what}");
    for ((i, g), w) in got.indexed_iter().zip(want.iter()) {
        assert!(
            (g - w).abs() <= 1e-5 * w.abs().max(1.0),
            "{what}: {g} vs {w} at {i:?}"
        );
    }
}

#[test]
fn every_output_shape_gives_the_same_metres() {
    let (t, formula) = input();
    for output in [TinyOutput::Plain, TinyOutput::Batched, TinyOutput::Channel] {
        let dir = tempfile::tempdir().unwrap();
        let mut est = estimator(dir.path(), output, preset(OutputKind::Metres, None));
        assert_close(&est.run_raw(&t).unwrap(), &formula, &format!("{output:?}"));
    }
}

#[test]
fn metric_output_is_clamped_to_the_preset_maximum() {
    let (t, formula) = input();
    let dir = tempfile::tempdir().unwrap();
    // The formula gives values on both sides of 1.5 m here: the cap must cut the top off.
    assert!(formula.iter().any(|&v| v > 1.5) && formula.iter().any(|&v| v < 1.5));
    let mut est = estimator(
        dir.path(),
        TinyOutput::Batched,
        preset(OutputKind::Metres, Some(1.5)),
    );
    assert_close(
        &est.run_raw(&t).unwrap(),
        &formula.mapv(|v| v.min(1.5)),
        "clamped",
    );
    // Relative output is never clamped or converted.
    let mut est = estimator(
        dir.path(),
        TinyOutput::Batched,
        preset(OutputKind::Relative, Some(1.5)),
    );
    assert_close(&est.run_raw(&t).unwrap(), &formula, "relative");
}

#[test]
fn inverse_depth_with_a_focal_length_or_field_of_view_becomes_metres() {
    let (t, inverse) = input();
    let dir = tempfile::tempdir().unwrap();
    // depth = f_px / (W · inverse): with f = 32 px on a 64 px wide input, 0.5 / inverse.
    let mut est = estimator(
        dir.path(),
        TinyOutput::InverseDepthFocal(32.0),
        preset(OutputKind::InverseDepthFocal, None),
    );
    assert_close(
        &est.run_raw(&t).unwrap(),
        &inverse.mapv(|v| 0.5 / v),
        "focal",
    );
    // A 90° field of view: W / f = 2·tan(45°) = 2, so depth = 1 / (2 · inverse).
    let mut est = estimator(
        dir.path(),
        TinyOutput::InverseDepthFov(90.0),
        preset(OutputKind::InverseDepthFocal, None),
    );
    assert_close(
        &est.run_raw(&t).unwrap(),
        &inverse.mapv(|v| 1.0 / (2.0 * v)),
        "fov",
    );
}

#[test]
fn inverse_depth_without_its_focal_output_is_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.onnx");
    std::fs::write(&model, tiny_model_with(TinyOutput::Batched)).unwrap();
    let e = OnnxEstimator::load(OnnxOptions {
        model,
        preset: preset(OutputKind::InverseDepthFocal, None),
        backend: Backend::Tract,
        ort_lib: None,
        providers: Vec::new(),
        threads: Some(1),
    })
    .err()
    .expect("refused");
    assert!(e.to_string().contains("\"focal\" or \"fov\""), "{e}");
}
