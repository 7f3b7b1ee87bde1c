//! The ONNX backend of this process. ort's API table is process-global (`ort::set_api`) and
//! so is its environment: a process picks tract or ONNX Runtime once, before any other ort
//! call, and keeps it. Asking for the other one later is an error, never a silent switch.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;

use anyhow::{Context, anyhow, bail};
use ort::environment::Environment;

/// Which implementation of the ONNX Runtime C API runs the models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// tract, pure Rust, compiled in (the default: needs no native library).
    #[default]
    Tract,
    /// Microsoft ONNX Runtime, loaded at run time from `libonnxruntime.so`.
    OnnxRuntime,
}

impl Backend {
    /// `tract` or `onnxruntime`.
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Tract => "tract",
            Backend::OnnxRuntime => "onnxruntime",
        }
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "tract" => Ok(Backend::Tract),
            "onnxruntime" | "ort" => Ok(Backend::OnnxRuntime),
            _ => Err(format!(
                "unknown backend {s:?}: expected tract or onnxruntime"
            )),
        }
    }
}

/// The backend in use, once chosen.
pub struct Runtime {
    /// Which backend.
    pub backend: Backend,
    /// The ONNX Runtime library loaded, with its version.
    pub library: Option<(PathBuf, String)>,
    /// ort's environment (one per process).
    pub env: Environment,
}

static RUNTIME: Mutex<Option<&'static Runtime>> = Mutex::new(None);

/// Environment variable naming `libonnxruntime.so` (the name ort itself uses).
pub(crate) const ORT_DYLIB_ENV: &str = "ORT_DYLIB_PATH";

/// Selects the backend for this process (first call) or returns the one already selected;
/// an error when a different backend was selected before.
pub(crate) fn init(backend: Backend, ort_lib: Option<&Path>) -> anyhow::Result<&'static Runtime> {
    let mut slot = RUNTIME.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(rt) = *slot {
        if rt.backend != backend {
            bail!(
                "this process already runs ONNX models with {}; {} cannot be selected as well (ort's backend is process-wide): run a separate agrivln process",
                rt.backend,
                backend
            );
        }
        return Ok(rt);
    }
    let library = match backend {
        Backend::Tract => {
            ort::set_api(ort_tract::api());
            None
        }
        Backend::OnnxRuntime => Some(load_onnxruntime(ort_lib)?),
    };
    let env = ort::init()
        .with_name("agrivln")
        .with_telemetry(false)
        .build()
        .map_err(|e| anyhow!("cannot start the {backend} backend: {e}"))?;
    let rt: &'static Runtime = Box::leak(Box::new(Runtime {
        backend,
        library,
        env,
    }));
    *slot = Some(rt);
    Ok(rt)
}

/// The backend already selected, if any.
pub fn current() -> Option<&'static Runtime> {
    *RUNTIME.lock().unwrap_or_else(|p| p.into_inner())
}

/// Where `libonnxruntime.so` is: `--ort-lib`, else `ORT_DYLIB_PATH`. A folder is searched
/// for `libonnxruntime.so*` (the PyPI wheel ships `onnxruntime/capi/libonnxruntime.so.1.x`).
pub(crate) fn resolve_library(ort_lib: Option<&Path>) -> anyhow::Result<PathBuf> {
    let given = match ort_lib {
        Some(p) => p.to_path_buf(),
        None => match std::env::var_os(ORT_DYLIB_ENV) {
            Some(v) if !v.is_empty() => PathBuf::from(v),
            _ => bail!(
                "the onnxruntime backend needs libonnxruntime.so: pass --ort-lib PATH or set {ORT_DYLIB_ENV} (pip install onnxruntime puts it in site-packages/onnxruntime/capi/)"
            ),
        },
    };
    if given.is_dir() {
        let mut found: Vec<PathBuf> = std::fs::read_dir(&given)
            .with_context(|| format!("{}: cannot list folder", given.display()))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                    n.starts_with("libonnxruntime.so")
                        || n == "onnxruntime.dll"
                        || n.starts_with("libonnxruntime.") && n.ends_with(".dylib")
                })
            })
            .collect();
        found.sort();
        return found.pop().ok_or_else(|| {
            anyhow!(
                "{}: no libonnxruntime.so in this folder; point --ort-lib at the library file",
                given.display()
            )
        });
    }
    if !given.exists() {
        bail!(
            "{}: ONNX Runtime library not found; install it with pip install onnxruntime and pass the path of onnxruntime/capi/libonnxruntime.so.*",
            given.display()
        );
    }
    Ok(given)
}

fn load_onnxruntime(ort_lib: Option<&Path>) -> anyhow::Result<(PathBuf, String)> {
    let path = resolve_library(ort_lib)?;
    // SAFETY: loading a shared library runs its initialisers; libonnxruntime's are sound.
    let lib = unsafe { libloading::Library::new(&path) }
        .map_err(|e| anyhow!("{}: cannot load ONNX Runtime ({e})", path.display()))?;
    type GetApiBase = unsafe extern "C" fn() -> *const ort::sys::OrtApiBase;
    // SAFETY: `OrtGetApiBase` has this signature in every ONNX Runtime release.
    let get_base = unsafe { lib.get::<GetApiBase>(b"OrtGetApiBase") }.map_err(|_| {
        anyhow!(
            "{}: not an ONNX Runtime library (no OrtGetApiBase)",
            path.display()
        )
    })?;
    // SAFETY: the function returns a pointer to a static table owned by the library.
    let base = unsafe { get_base() };
    if base.is_null() {
        bail!("{}: OrtGetApiBase returned nothing", path.display());
    }
    // SAFETY: base is non-null and points to the library's static OrtApiBase.
    let version = unsafe {
        let v = ((*base).GetVersionString)();
        std::ffi::CStr::from_ptr(v).to_string_lossy().into_owned()
    };
    // SAFETY: as above; GetApi returns null for API versions the library does not have.
    let api = unsafe { ((*base).GetApi)(ort::sys::ORT_API_VERSION) };
    if api.is_null() {
        bail!(
            "{}: ONNX Runtime {version} is too old (API version {} needed, ONNX Runtime 1.{} or newer)",
            path.display(),
            ort::sys::ORT_API_VERSION,
            ort::sys::ORT_API_VERSION
        );
    }
    // SAFETY: non-null table of function pointers; copied by value as ort requires.
    ort::set_api(unsafe { (*api).clone() });
    // The functions in the table live in the library: keep it loaded for the process.
    std::mem::forget(lib);
    Ok((path, version))
}
