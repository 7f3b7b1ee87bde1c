//! Argument groups several commands take with the same flags, help and defaults: each is
//! one `clap::Args` struct, flattened where it is used, so the commands cannot drift apart.
//! (The viewer's groups, `DepthSourceArgs` and `DisplayArgs`, live in src/cli/view.rs.)

use std::path::PathBuf;

use agrivln_depth::onnx::Backend;

/// Which ONNX backend runs a depth model (`depth run`, `run --estimator PRESET`).
#[derive(Debug, Clone, clap::Args)]
pub struct OnnxBackendArgs {
    /// ONNX backend: tract (built in) or onnxruntime (needs --ort-lib or ORT_DYLIB_PATH).
    #[arg(long, default_value = "tract")]
    pub backend: Backend,
    /// Path of libonnxruntime.so (or its folder) for --backend onnxruntime.
    #[arg(long, value_name = "PATH")]
    pub ort_lib: Option<PathBuf>,
}
