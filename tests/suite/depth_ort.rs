//! The ONNX Runtime path. ort's backend is process-wide and the other depth tests of this
//! binary select tract, so each test here runs in a child process of its own
//! ([`common::in_own_process`]) that uses ONNX Runtime only. Runs when `ORT_DYLIB_PATH` names libonnxruntime.so, as
//! `tools/test` (the project's test command) arranges; otherwise each test prints a note
//! on stderr, uncaptured, and passes.

use crate::common;
use crate::depth_support;

use std::process::Command;

use agrivln_depth::cache::DepthStore;
use agrivln_depth::onnx::{Backend, OnnxEstimator, OnnxOptions, Provider};
use agrivln_depth::preprocess::{InputSpec, to_tensor};
use depth_support::*;

fn ort_lib() -> Option<std::path::PathBuf> {
    match std::env::var_os("ORT_DYLIB_PATH") {
        Some(p) if !p.is_empty() => Some(p.into()),
        _ => {
            crate::common::skipped(
                "onnxruntime",
                "ORT_DYLIB_PATH is not set, so the ONNX Runtime test did not run (tools/test provides the library; see README)",
            );
            None
        }
    }
}

fn options(dir: &std::path::Path, providers: Vec<Provider>) -> OnnxOptions {
    OnnxOptions {
        model: write_tiny_model(dir),
        preset: tiny_preset(),
        backend: Backend::OnnxRuntime,
        ort_lib: None,
        providers,
        threads: Some(1),
    }
}

#[test]
fn onnxruntime_matches_the_formula_and_tract() {
    let Some(_) = ort_lib() else { return };
    if !common::in_own_process(concat!(
        module_path!(),
        "::onnxruntime_matches_the_formula_and_tract"
    )) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut est = OnnxEstimator::load(options(tmp.path(), Vec::new())).unwrap();
    // A gradient image: the output must be 2·mean_c + 0.5 exactly (up to f32 rounding).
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
    let raw = est.run_raw(&t).unwrap();
    assert_eq!(raw.dim(), (36, 64));
    for ((y, x), v) in raw.indexed_iter() {
        let m = (t[[0, 0, y, x]] + t[[0, 1, y, x]] + t[[0, 2, y, x]]) / 3.0;
        assert!((v - (2.0 * m + 0.5)).abs() < 1e-5, "{v} at {y},{x}");
    }

    // Same dataset through both backends, each in its own process: identical npz.
    let data = tmp.path().join("data");
    make_dataset(&data, &[("village_3", 2)]);
    let preset = write_tiny_preset(tmp.path());
    let model = tmp.path().join("tiny.onnx");
    let mut outs = Vec::new();
    for backend in ["tract", "onnxruntime"] {
        let out = tmp.path().join(backend);
        let st = common::isolate(&mut Command::new(env!("CARGO_BIN_EXE_agrivln")))
            .args([
                "depth",
                "run",
                data.to_str().unwrap(),
                "--estimator",
                "custom",
                "--model",
            ])
            .arg(&model)
            .arg("--preset-file")
            .arg(&preset)
            .args(["--backend", backend, "-q", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{backend}: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        outs.push(DepthStore::flat(out));
    }
    let id = "village_3".parse().unwrap();
    for i in 0..2 {
        let key = agrivln_core::episode::TimeKey::from_step(i);
        let (a, b) = (
            outs[0].read(id, key).unwrap(),
            outs[1].read(id, key).unwrap(),
        );
        let diff = a
            .iter()
            .zip(b.iter())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(
            diff < 1e-5,
            "frame {i}: tract and ONNX Runtime differ by {diff}"
        );
    }
}

#[test]
fn unavailable_providers_are_errors_not_cpu_fallbacks() {
    let Some(_) = ort_lib() else { return };
    if !common::in_own_process(concat!(
        module_path!(),
        "::unavailable_providers_are_errors_not_cpu_fallbacks"
    )) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let lib = std::env::var("ORT_DYLIB_PATH").unwrap();
    if lib.contains("gpu") {
        // Not a missing tool: this library could run CUDA, so the check does not apply.
        crate::common::skipped(
            "cpu-only-onnxruntime",
            &format!("{lib} may carry CUDA, so the unavailable-provider check did not run"),
        );
        return;
    }
    let e = OnnxEstimator::load(options(tmp.path(), vec![Provider::Cuda]))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("execution provider cuda was asked for") && e.contains("onnxruntime-gpu"),
        "{e}"
    );
}

#[test]
fn onnxruntime_loads_external_weights_after_the_shape_rewrite() {
    let Some(_) = ort_lib() else { return };
    if !common::in_own_process(concat!(
        module_path!(),
        "::onnxruntime_loads_external_weights_after_the_shape_rewrite"
    )) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut opts = options(tmp.path(), Vec::new());
    opts.model = tmp.path().join("ext.onnx");
    agrivln_depth::onnx::tiny::write_with_external_data(&opts.model).unwrap();
    let mut est = OnnxEstimator::load(opts).unwrap();
    let raw = est
        .run_raw(&ndarray::Array4::from_elem((1, 3, 36, 64), 0.25f32))
        .unwrap();
    assert!(raw.iter().all(|&v| (v - 1.0).abs() < 1e-6));
}
