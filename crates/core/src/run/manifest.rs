//! `run.json` at a run folder's root: what made the run (method, models, prompts, depth,
//! settings). `agrivln run` writes it once and refuses to continue a folder whose run.json
//! disagrees with its own settings, so one folder never mixes two methods. Folders made by
//! the reference tools have none; readers (eval, view, check) treat it as optional.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::dir::read_optional;
use crate::fsio::{self, FileError};

/// The file name at the run root.
pub(crate) const MANIFEST: &str = "run.json";

/// The layout version written into `format`.
pub(crate) const FORMAT: u32 = 1;

/// One model a run talks to. The endpoint is kept for the record only (shards of one run
/// may use different servers); it never holds a key, which comes from the environment.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ModelRef {
    /// `ollama` or `openai`.
    pub api: String,
    /// The model name as the server knows it.
    pub model: String,
    /// The server address, without user information or query.
    pub endpoint: String,
}

/// The contents of run.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunManifest {
    /// Layout version ([`FORMAT`]).
    pub format: u32,
    /// The method, as `--method` spells it.
    pub method: String,
    /// How depth reaches the model (`none`, `matrix`, `map`, `hybrid`); `null` for methods
    /// without a model.
    #[serde(default)]
    pub representation: Option<String>,
    /// The VLM endpoints.
    #[serde(default)]
    pub models: Vec<ModelRef>,
    /// The LLM that writes subtask lists.
    #[serde(default)]
    pub llm: Option<ModelRef>,
    /// The run whose STL.json files were reused (`--stl-from`).
    #[serde(default)]
    pub stl_from: Option<String>,
    /// The run replayed (`--method replay`).
    #[serde(default)]
    pub replay: Option<String>,
    /// Each prompt template the run reads, with a hash of its text.
    #[serde(default)]
    pub prompts: BTreeMap<String, String>,
    /// The depth estimator (`ground-truth`, `cache`, an ONNX preset), if any.
    #[serde(default)]
    pub estimator: Option<String>,
    /// Where depth was read from: the npz folder or the model file, if any.
    #[serde(default)]
    pub depth_source: Option<String>,
    /// Depth matrix size, e.g. `16x9`.
    #[serde(default)]
    pub matrix: Option<String>,
    /// Sampling temperature (model methods).
    #[serde(default)]
    pub temperature: Option<f64>,
    /// Sampling temperature of the subtask-list LLM; `null`: the server's own sampling.
    #[serde(default)]
    pub llm_temperature: Option<f64>,
    /// `--seed` (random).
    #[serde(default)]
    pub seed: Option<u64>,
    /// `--max-image-side`.
    #[serde(default)]
    pub max_image_side: Option<u32>,
    /// The agrivln version that started the run.
    pub agrivln_version: String,
    /// When the run was started (UTC, RFC 3339).
    pub started: String,
    /// True when the folder had episodes before run.json existed (`--adopt`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub adopted: bool,
}

impl RunManifest {
    /// A manifest for `method` with nothing else set, stamped with this version and now.
    pub fn new(method: &str) -> Self {
        RunManifest {
            format: FORMAT,
            method: method.to_string(),
            representation: None,
            models: Vec::new(),
            llm: None,
            stl_from: None,
            replay: None,
            prompts: BTreeMap::new(),
            estimator: None,
            depth_source: None,
            matrix: None,
            temperature: None,
            llm_temperature: None,
            seed: None,
            max_image_side: None,
            agrivln_version: env!("CARGO_PKG_VERSION").to_string(),
            started: utc_now(),
            adopted: false,
        }
    }

    /// One line saying what made the run, for the head of a results table: method and
    /// representation, models, prompts (with a fingerprint of their texts, so two runs'
    /// prompts can be told apart), depth, sampling.
    pub fn describe(&self) -> String {
        let mut parts = vec![match &self.representation {
            Some(r) => format!("{} ({r})", self.method),
            None => self.method.clone(),
        }];
        let names = |ms: &[ModelRef]| {
            let mut seen: Vec<String> = Vec::new();
            for m in ms {
                let s = format!("{} {}", m.api, m.model);
                if !seen.contains(&s) {
                    seen.push(s);
                }
            }
            seen.join(", ")
        };
        if !self.models.is_empty() {
            parts.push(format!("VLM {}", names(&self.models)));
        }
        if let Some(l) = &self.llm {
            parts.push(format!("LLM {}", names(std::slice::from_ref(l))));
        }
        if let Some(s) = &self.stl_from {
            parts.push(format!("subtask lists from {s}"));
        }
        if let Some(r) = &self.replay {
            parts.push(format!("replaying {r}"));
        }
        if !self.prompts.is_empty() {
            let all: String = self
                .prompts
                .iter()
                .map(|(n, h)| format!("{n}={h};"))
                .collect();
            let fp = crate::fsio::text_hash(all.as_bytes());
            let short = fp.rsplit(':').next().unwrap_or(&fp);
            parts.push(format!(
                "prompts {} ({} files)",
                &short[..short.len().min(8)],
                self.prompts.len()
            ));
        }
        match (&self.estimator, &self.depth_source) {
            (Some(e), Some(d)) => parts.push(format!("depth {e} from {d}")),
            (Some(e), None) => parts.push(format!("depth {e}")),
            _ => {}
        }
        if let Some(m) = &self.matrix {
            parts.push(format!("matrix {m}"));
        }
        match self.temperature {
            Some(t) => parts.push(format!("temperature {t}")),
            // A method that sends a representation asks a VLM: no temperature is the
            // server's own sampling (`--vlm-temperature none`).
            None if self.representation.is_some() => {
                parts.push("the VLM server's own sampling".into())
            }
            None => {}
        }
        if let Some(t) = self.llm_temperature {
            parts.push(format!("LLM temperature {t}"));
        }
        if let Some(s) = self.seed {
            parts.push(format!("seed {s}"));
        }
        parts.push(format!(
            "agrivln {}, started {}",
            self.agrivln_version, self.started
        ));
        parts.join(" · ")
    }

    /// The path of run.json in `run_root`.
    pub fn path(run_root: &Path) -> PathBuf {
        run_root.join(MANIFEST)
    }

    /// Reads run.json of a run folder; `Ok(None)` when it has none (e.g. a folder made by
    /// the reference tools).
    pub fn load(run_root: &Path) -> Result<Option<RunManifest>, FileError> {
        read_optional(&Self::path(run_root))
    }

    /// The fields that make results differ and that disagree between `self` (on disk) and
    /// `other` (this run), each as `field (run.json: A, this run: B)`. Endpoints, version,
    /// start time and early exit are not compared: shards on other servers or with a newer
    /// build still make the same method's predictions.
    pub fn differences(&self, other: &RunManifest) -> Vec<String> {
        self.differences_as(other, "run.json", "this run")
    }

    /// [`RunManifest::differences`] with each side's value labelled: `field (mine: A,
    /// theirs: B)` (two shard folders' run.json files, for `eval --merge`).
    pub fn differences_as(&self, other: &RunManifest, mine: &str, theirs: &str) -> Vec<String> {
        fn show<T: Serialize>(v: &T) -> String {
            serde_json::to_string(v).unwrap_or_default()
        }
        let mut out = Vec::new();
        let mut cmp = |name: &str, a: String, b: String| {
            if a != b {
                out.push(format!("{name} ({mine}: {a}, {theirs}: {b})"));
            }
        };
        cmp("method", show(&self.method), show(&other.method));
        cmp(
            "representation",
            show(&self.representation),
            show(&other.representation),
        );
        cmp(
            "models",
            show(&model_names(&self.models)),
            show(&model_names(&other.models)),
        );
        cmp(
            "llm",
            show(&self.llm.as_ref().map(|m| &m.model)),
            show(&other.llm.as_ref().map(|m| &m.model)),
        );
        cmp("stl_from", show(&self.stl_from), show(&other.stl_from));
        cmp("replay", show(&self.replay), show(&other.replay));
        let mut names: Vec<&String> = self.prompts.keys().chain(other.prompts.keys()).collect();
        names.sort();
        names.dedup();
        for n in names {
            cmp(
                &format!("prompts.{n}"),
                show(&self.prompts.get(n)),
                show(&other.prompts.get(n)),
            );
        }
        cmp("estimator", show(&self.estimator), show(&other.estimator));
        cmp("matrix", show(&self.matrix), show(&other.matrix));
        cmp(
            "temperature",
            show(&self.temperature),
            show(&other.temperature),
        );
        cmp(
            "llm_temperature",
            show(&self.llm_temperature),
            show(&other.llm_temperature),
        );
        cmp("seed", show(&self.seed), show(&other.seed));
        cmp(
            "max_image_side",
            show(&self.max_image_side),
            show(&other.max_image_side),
        );
        out
    }

    /// Makes `run_root/run.json` hold this manifest, or checks that the one there agrees.
    /// Concurrent shards race safely: the file is created complete and only if absent, and
    /// whoever comes second compares with it. A folder that already holds episodes but no
    /// run.json is refused unless `adopt`.
    pub fn claim(&self, run_root: &Path, adopt: bool) -> anyhow::Result<()> {
        let path = Self::path(run_root);
        if let Some(on_disk) = Self::load(run_root)? {
            if on_disk.format > FORMAT {
                anyhow::bail!(
                    "{}: format {} is newer than this agrivln reads ({FORMAT}); continue the run with the agrivln version {} that started it",
                    path.display(),
                    on_disk.format,
                    on_disk.agrivln_version
                );
            }
            return on_disk.agrees(&path, self);
        }
        let mut mine = self.clone();
        if let Some(ep) = first_episode_with_files(run_root) {
            if !adopt {
                anyhow::bail!(
                    "{}: the run folder holds episodes ({} among them) but no run.json, so the method that made them is unknown (the reference tools and earlier agrivln versions write none); pass --adopt to continue it with this run's settings, recorded in run.json, or choose a new --out",
                    run_root.display(),
                    ep
                );
            }
            mine.adopted = true;
        }
        let staged = fsio::stage(&path, &fsio::to_json_bytes(&mine, 3))?;
        if !staged.commit_new()? {
            // Another shard created it between our read and our link.
            let on_disk = Self::load(run_root)?.ok_or_else(|| {
                anyhow::anyhow!("{}: vanished while being created", path.display())
            })?;
            return on_disk.agrees(&path, self);
        }
        Ok(())
    }

    fn agrees(&self, path: &Path, mine: &RunManifest) -> anyhow::Result<()> {
        let diff = self.differences(mine);
        if diff.is_empty() {
            return Ok(());
        }
        anyhow::bail!(
            "{}: this run folder was made with other settings, and one folder holds one method's run: {}; run with the same settings, or choose a new --out",
            path.display(),
            diff.join("; ")
        )
    }
}

fn model_names(models: &[ModelRef]) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = models
        .iter()
        .map(|m| (m.api.clone(), m.model.clone()))
        .collect();
    v.sort();
    v.dedup();
    v
}

/// The name of an episode folder of `run_root` that holds any run file.
fn first_episode_with_files(run_root: &Path) -> Option<String> {
    let (ids, _) = super::RunDir::new(run_root).episodes();
    ids.into_iter().map(|id| id.to_string()).find(|id| {
        let dir = run_root.join(id);
        [
            super::names::PREDICT,
            super::names::LOG,
            super::names::STL,
            super::names::TOKEN,
            super::status::STATUS_FILE,
        ]
        .iter()
        .any(|f| dir.join(f).exists())
    })
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ`.
pub(crate) fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    utc(secs)
}

/// Seconds since 1970 as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar).
pub(crate) fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates() {
        assert_eq!(utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc(951_782_400 + 3661), "2000-02-29T01:01:01Z");
        assert_eq!(utc(1_797_292_800), "2026-12-15T00:00:00Z");
    }

    #[test]
    fn claim_creates_once_and_compares() {
        let d = tempfile::tempdir().unwrap();
        let mut a = RunManifest::new("fixed");
        a.claim(d.path(), false).unwrap();
        let back = RunManifest::load(d.path()).unwrap().unwrap();
        assert_eq!(back, a);
        // Same settings later (another start time) agree.
        let mut again = a.clone();
        again.started = "2030-01-01T00:00:00Z".into();
        again.agrivln_version = "9.9.9".into();
        again.claim(d.path(), false).unwrap();
        a.method = "random".into();
        a.seed = Some(1);
        let e = a.claim(d.path(), false).unwrap_err().to_string();
        assert!(
            e.contains("run.json")
                && e.contains("method (run.json: \"fixed\", this run: \"random\")")
                && e.contains("seed"),
            "{e}"
        );
        assert_eq!(
            RunManifest::load(d.path()).unwrap().unwrap().method,
            "fixed"
        );
    }

    #[test]
    fn a_folder_with_episodes_and_no_manifest_needs_adopt() {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir(d.path().join("farm_1")).unwrap();
        std::fs::write(d.path().join("farm_1/predict.json"), "[]").unwrap();
        let m = RunManifest::new("fixed");
        let e = m.claim(d.path(), false).unwrap_err().to_string();
        assert!(e.contains("--adopt") && e.contains("farm_1"), "{e}");
        m.claim(d.path(), true).unwrap();
        assert!(RunManifest::load(d.path()).unwrap().unwrap().adopted);
    }
}
