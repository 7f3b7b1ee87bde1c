//! ONNX depth models through `ort`: tract (built in) or ONNX Runtime (loaded at run time),
//! with the model's input fixed to the preset size before loading.

pub mod model;
pub mod runtime;
// The tiny model writer is for tests only: the root package's tests turn the feature on.
#[cfg(any(test, feature = "test-support"))]
pub mod tiny;

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use anyhow::{Context, anyhow, bail};
use ndarray::{Array2, Array4, ArrayViewD, Ix2};
use ort::ep::ExecutionProvider;
use ort::session::Session;
use ort::session::builder::GraphOptimizationLevel;
use ort::value::TensorRef;

pub use model::{ModelError, PreparedModel, load_model};
pub use runtime::Backend;

use super::estimator::{
    DEPTH_HEIGHT, DEPTH_WIDTH, DepthFrame, Estimator, EstimatorInfo, FrameRef, Prepare, Prepared,
};
use super::preprocess::{InputSpec, load_rgb, resize_depth, to_tensor};
use super::preset::{OutputKind, Preset};

/// A hardware execution provider of ONNX Runtime.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Provider {
    /// `CUDAExecutionProvider` (PyPI `onnxruntime-gpu`).
    Cuda,
    /// `TensorrtExecutionProvider`.
    TensorRt,
}

impl fmt::Display for Provider {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Provider::Cuda => "cuda",
            Provider::TensorRt => "tensorrt",
        })
    }
}

impl FromStr for Provider {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "cuda" => Ok(Provider::Cuda),
            "tensorrt" | "trt" => Ok(Provider::TensorRt),
            _ => Err(format!(
                "unknown execution provider {s:?}: expected cuda or tensorrt (CPU is always used otherwise)"
            )),
        }
    }
}

/// Everything needed to load an ONNX depth model.
#[derive(Debug, Clone)]
pub struct OnnxOptions {
    /// The `.onnx` file.
    pub model: PathBuf,
    /// What the model expects and returns.
    pub preset: Preset,
    /// tract or ONNX Runtime.
    pub backend: Backend,
    /// `libonnxruntime.so` (else `ORT_DYLIB_PATH`).
    pub ort_lib: Option<PathBuf>,
    /// Execution providers, in priority order; each must register or loading fails.
    pub providers: Vec<Provider>,
    /// Intra-op threads (ONNX Runtime); `None` lets the backend choose.
    pub threads: Option<usize>,
}

/// An ONNX depth model loaded in a session.
pub struct OnnxEstimator {
    session: Session,
    opts: OnnxOptions,
    input_name: String,
    input_size: [usize; 2],
    output_name: String,
    focal_output: Option<String>,
    preparer: Arc<ImagePreparer>,
}

impl OnnxEstimator {
    /// Checks and loads the model (errors name the file and what was expected).
    pub fn load(opts: OnnxOptions) -> anyhow::Result<OnnxEstimator> {
        let prepared = load_model(&opts.model, &opts.preset)?;
        if opts.backend == Backend::Tract && !opts.providers.is_empty() {
            bail!(
                "execution providers ({}) need --backend onnxruntime; tract runs on the CPU only",
                list(&opts.providers)
            );
        }
        let rt = runtime::init(opts.backend, opts.ort_lib.as_deref())?;
        let session = build_session(rt, &opts, &prepared)?;
        let output_name = match &opts.preset.output_name {
            Some(n) if prepared.outputs.contains(n) => n.clone(),
            Some(n) => bail!(
                "{}: the model has no output named \"{n}\" (outputs: {})",
                opts.model.display(),
                prepared.outputs.join(", ")
            ),
            None => prepared
                .outputs
                .first()
                .cloned()
                .ok_or_else(|| anyhow!("{}: the model has no outputs", opts.model.display()))?,
        };
        let focal_output = match opts.preset.output {
            OutputKind::InverseDepthFocal => Some(
                prepared
                    .outputs
                    .iter()
                    .find(|o| {
                        let l = o.to_ascii_lowercase();
                        *o != &output_name && (l.contains("focal") || l.contains("fov"))
                    })
                    .cloned()
                    .ok_or_else(|| {
                        anyhow!(
                            "{}: the {} preset expects a second output with the focal length or field of view (a name containing \"focal\" or \"fov\"), found outputs {}",
                            opts.model.display(),
                            opts.preset.name,
                            prepared.outputs.join(", ")
                        )
                    })?,
            ),
            _ => None,
        };
        let spec = opts
            .preset
            .input_spec(prepared.input_size[0], prepared.input_size[1]);
        Ok(OnnxEstimator {
            session,
            input_name: prepared.input_name,
            input_size: prepared.input_size,
            output_name,
            focal_output,
            preparer: Arc::new(ImagePreparer { spec }),
            opts,
        })
    }

    /// The network input `[height, width]`.
    pub fn input_size(&self) -> [usize; 2] {
        self.input_size
    }

    /// Runs the network on a prepared `[1, 3, H, W]` tensor and returns the raw depth at the
    /// network's output size, converted to the preset's units.
    pub fn run_raw(&mut self, input: &Array4<f32>) -> anyhow::Result<Array2<f32>> {
        let tensor = TensorRef::from_array_view(input.view())
            .map_err(|e| anyhow!("cannot pass the frame to the model: {e}"))?;
        let outputs = self
            .session
            .run(ort::inputs![self.input_name.as_str() => tensor])
            .map_err(|e| anyhow!("{}: inference failed: {e}", self.opts.model.display()))?;
        let out = outputs[self.output_name.as_str()]
            .try_extract_array::<f32>()
            .map_err(|e| {
                anyhow!(
                    "{}: output \"{}\" is not float32 ({e})",
                    self.opts.model.display(),
                    self.output_name
                )
            })?;
        let mut depth = to_2d(out).with_context(|| {
            format!(
                "{}: output \"{}\"",
                self.opts.model.display(),
                self.output_name
            )
        })?;
        match self.opts.preset.output {
            OutputKind::Relative => {}
            OutputKind::Metres => {
                if let Some(max) = self.opts.preset.max_depth {
                    depth.mapv_inplace(|v| v.clamp(0.0, max));
                }
            }
            OutputKind::InverseDepthFocal => {
                let name = self.focal_output.as_deref().unwrap_or_default();
                let v = outputs[name]
                    .try_extract_array::<f32>()
                    .map_err(|e| anyhow!("output \"{name}\" is not float32 ({e})"))?;
                let value = f64::from(
                    *v.iter()
                        .next()
                        .ok_or_else(|| anyhow!("output \"{name}\" is empty"))?,
                );
                // depth = f_px / (W · inverse depth); with the field of view,
                // W / f_px = 2·tan(fov/2) whatever the resolution.
                let w_over_f = if name.to_ascii_lowercase().contains("fov") {
                    2.0 * (value.to_radians() / 2.0).tan()
                } else {
                    self.input_size[1] as f64 / value
                } as f32;
                depth.mapv_inplace(|inv| 1.0 / (inv * w_over_f).clamp(1e-4, 1e4));
            }
        }
        Ok(depth)
    }
}

/// A network output as H×W: `[H, W]`, `[1, H, W]` or `[1, 1, H, W]`.
fn to_2d(out: ArrayViewD<f32>) -> anyhow::Result<Array2<f32>> {
    let shape = out.shape().to_vec();
    let keep: Vec<usize> = shape.iter().copied().skip_while(|&d| d == 1).collect();
    if shape.len() < 2
        || shape.len() > 4
        || keep.len() > 2
        || shape[..shape.len() - 2].iter().any(|&d| d != 1)
    {
        bail!("has shape {shape:?}; expected [1, H, W] (or [H, W], [1, 1, H, W])");
    }
    let (h, w) = (shape[shape.len() - 2], shape[shape.len() - 1]);
    let flat = out
        .to_shape((h, w))
        .map_err(|e| anyhow!("cannot reshape {shape:?}: {e}"))?;
    Ok(flat.into_dimensionality::<Ix2>()?.to_owned())
}

fn list(p: &[Provider]) -> String {
    p.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

fn build_session(
    rt: &runtime::Runtime,
    opts: &OnnxOptions,
    prepared: &PreparedModel,
) -> anyhow::Result<Session> {
    let e = |what: &str, err: String| anyhow!("{}: {what}: {err}", opts.model.display());
    let mut b =
        Session::builder(&rt.env).map_err(|x| e("cannot create a session", x.to_string()))?;
    b = b
        .with_optimization_level(GraphOptimizationLevel::Level3)
        .map_err(|x| e("cannot set optimisation", x.to_string()))?;
    if let (Some(n), Backend::OnnxRuntime) = (opts.threads, opts.backend) {
        b = b
            .with_intra_threads(n)
            .map_err(|x| e("cannot set threads", x.to_string()))?;
    }
    if !opts.providers.is_empty() {
        let lib = rt
            .library
            .as_ref()
            .map_or_else(String::new, |(p, v)| format!("{} ({v})", p.display()));
        let mut eps = Vec::new();
        for p in &opts.providers {
            let (available, dispatch) = match p {
                Provider::Cuda => (
                    ort::ep::CUDA::is_available(),
                    ort::ep::CUDA::default().build(),
                ),
                Provider::TensorRt => (
                    ort::ep::TensorRT::is_available(),
                    ort::ep::TensorRT::default().build(),
                ),
            };
            if !available.unwrap_or(false) {
                bail!(
                    "execution provider {p} was asked for but ONNX Runtime {lib} was built without it; install onnxruntime-gpu (pip install onnxruntime-gpu) and point --ort-lib at its library, or drop --ep {p}"
                );
            }
            eps.push(dispatch.error_on_failure());
        }
        b = b.with_execution_providers(eps).map_err(|x| {
            anyhow!(
                "execution provider {} could not start ({x}); check the CUDA/TensorRT libraries, or drop --ep to run on the CPU",
                list(&opts.providers)
            )
        })?;
    }
    let cannot_load = |x: String| {
        e(
            &format!("the {} backend cannot load the model", opts.backend),
            x,
        )
    };
    if !prepared.external_data {
        return b
            .commit_from_memory(&prepared.bytes)
            .map_err(|x| cannot_load(x.to_string()));
    }
    // External weights are found relative to the model file: load the rewritten graph from a
    // temporary file beside the original, removed right after.
    let dir = opts
        .model
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let tmp = dir.join(format!(".agrivln-static-{}.onnx", std::process::id()));
    agrivln_core::fsio::write_atomic(&tmp, &prepared.bytes).map_err(|x| {
        anyhow!("{x}; the model keeps its weights in external files, so its fixed-shape copy must be written beside it: make the folder writable")
    })?;
    let session = b
        .commit_from_file(&tmp)
        .map_err(|x| cannot_load(x.to_string()));
    let _ = std::fs::remove_file(&tmp);
    session
}

/// Decodes, resizes and normalises frames for a network input.
struct ImagePreparer {
    spec: InputSpec,
}

impl Prepare for ImagePreparer {
    fn prepare(&self, frame: &FrameRef) -> anyhow::Result<Prepared> {
        let img = load_rgb(&frame.image)?;
        Ok(Prepared::Tensor(to_tensor(&img, &self.spec)))
    }
}

impl Estimator for OnnxEstimator {
    fn info(&self) -> EstimatorInfo {
        EstimatorInfo {
            kind: "onnx".into(),
            model: Some(self.opts.model.clone()),
            preset: Some(self.opts.preset.name.clone()),
            backend: Some(self.opts.backend.to_string()),
            execution_providers: self
                .opts
                .providers
                .iter()
                .map(ToString::to_string)
                .collect(),
            input_size: Some(self.input_size),
            units: self.opts.preset.units(),
        }
    }

    fn preparer(&self) -> Arc<dyn Prepare> {
        self.preparer.clone()
    }

    fn estimate(&mut self, prepared: Prepared) -> anyhow::Result<DepthFrame> {
        let units = self.opts.preset.units();
        match prepared {
            Prepared::Tensor(t) => {
                let raw = self.run_raw(&t)?;
                Ok(DepthFrame {
                    data: resize_depth(raw.view(), DEPTH_HEIGHT, DEPTH_WIDTH),
                    float64: None,
                    units,
                })
            }
            Prepared::Depth(d) => Ok(d),
        }
    }
}
