//! A run folder: one sub-folder per episode holding the method's files.

use std::fs;
use std::path::{Path, PathBuf};

use super::evaluate::EvaluateFile;
use super::log::LogEntry;
use super::predict::{Prediction, PredictionCore};
use super::stl::Subtask;
use super::token::TokenEntry;
use crate::episode::EpisodeId;
use crate::episode::dataset::dir_name;
use crate::fsio::{self, FileError};
use crate::problem::Problem;

/// File names inside an episode's run folder.
pub mod names {
    /// The subtask list.
    pub const STL: &str = "STL.json";
    /// Subtask states over time.
    pub const LOG: &str = "log.json";
    /// Predictions.
    pub const PREDICT: &str = "predict.json";
    /// Token usage.
    pub const TOKEN: &str = "token.json";
    /// The verdict.
    pub const EVALUATE: &str = "evaluate.json";
}

/// JSON indentation the reference uses for each file (log.json uses its own layout).
const PREDICT_INDENT: usize = 3;
const TOKEN_INDENT: usize = 4;
const STL_INDENT: usize = 3;
const EVALUATE_INDENT: usize = 3;

/// A run (experiment) folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The folder.
    pub root: PathBuf,
    /// The experiment name: the folder's name.
    pub name: String,
}

impl RunDir {
    /// A run folder at `root` (it need not exist yet).
    pub fn new(root: &Path) -> Self {
        RunDir {
            root: root.to_path_buf(),
            name: dir_name(root),
        }
    }

    /// Opens an existing run folder.
    pub fn open(root: &Path) -> Result<Self, FileError> {
        if !root.is_dir() {
            return Err(FileError::new(
                root,
                "run folder not found: expected a folder with one {place}_{id} sub-folder per episode",
            ));
        }
        Ok(RunDir::new(root))
    }

    /// The folder of episode `id` inside the run.
    pub fn episode_dir(&self, id: EpisodeId) -> PathBuf {
        self.root.join(id.to_string())
    }

    /// The episode folders the run holds, sorted; odd folder names are reported.
    pub fn episodes(&self) -> (Vec<EpisodeId>, Vec<Problem>) {
        let mut ids = Vec::new();
        let mut problems = Vec::new();
        if let Ok(entries) = fs::read_dir(&self.root) {
            for ent in entries.flatten() {
                let path = ent.path();
                let name = ent.file_name().to_string_lossy().into_owned();
                if !path.is_dir() || name.starts_with('.') {
                    continue;
                }
                match name.parse::<EpisodeId>() {
                    Ok(id) => ids.push(id),
                    Err(e) => problems.push(Problem::warning(&path, None, format!("skipped: {e}"))),
                }
            }
        }
        ids.sort();
        (ids, problems)
    }
}

/// The files of one episode in a run. Each is `None` when absent.
#[derive(Debug, Clone, Default)]
pub struct EpisodeRun {
    /// The episode's run folder.
    pub dir: PathBuf,
    /// STL.json.
    pub stl: Option<Vec<Subtask>>,
    /// log.json.
    pub log: Option<Vec<LogEntry>>,
    /// predict.json.
    pub predictions: Option<Vec<Prediction>>,
    /// token.json.
    pub tokens: Option<Vec<TokenEntry>>,
}

impl EpisodeRun {
    /// Reads the files that exist; a file that exists but cannot be parsed is an error.
    pub fn load(dir: &Path) -> Result<EpisodeRun, FileError> {
        Ok(EpisodeRun {
            dir: dir.to_path_buf(),
            stl: read_optional(&dir.join(names::STL))?,
            log: read_optional(&dir.join(names::LOG))?,
            predictions: read_optional(&dir.join(names::PREDICT))?,
            tokens: read_optional(&dir.join(names::TOKEN))?,
        })
    }

    /// The predictions, or none.
    pub fn predictions(&self) -> &[Prediction] {
        self.predictions.as_deref().unwrap_or(&[])
    }
}

/// What evaluation reads of an episode's run folder: predictions without their thoughts,
/// the number of subtasks, the log and the tokens.
#[derive(Debug, Clone, Default)]
pub struct EvalRun {
    /// Time, action and judge of each prediction.
    pub predictions: Vec<PredictionCore>,
    /// predict.json exists.
    pub has_predictions: bool,
    /// Number of subtasks in STL.json (`None` when absent).
    pub subtasks: Option<usize>,
    /// log.json.
    pub log: Option<Vec<LogEntry>>,
    /// token.json.
    pub tokens: Option<Vec<TokenEntry>>,
}

impl EvalRun {
    /// Reads what evaluation needs from an episode's run folder.
    pub fn load(dir: &Path) -> Result<EvalRun, FileError> {
        let preds: Option<Vec<PredictionCore>> = read_optional(&dir.join(names::PREDICT))?;
        Self::load_with(dir, preds)
    }

    /// Like [`EvalRun::load`] with the predictions already read.
    pub fn load_with(dir: &Path, preds: Option<Vec<PredictionCore>>) -> Result<EvalRun, FileError> {
        let stl: Option<Vec<serde::de::IgnoredAny>> = read_optional(&dir.join(names::STL))?;
        Ok(EvalRun {
            has_predictions: preds.is_some(),
            predictions: preds.unwrap_or_default(),
            subtasks: stl.map(|v| v.len()),
            log: read_optional(&dir.join(names::LOG))?,
            tokens: read_optional(&dir.join(names::TOKEN))?,
        })
    }
}

impl From<&EpisodeRun> for EvalRun {
    fn from(r: &EpisodeRun) -> Self {
        EvalRun {
            predictions: r.predictions().iter().map(PredictionCore::from).collect(),
            has_predictions: r.predictions.is_some(),
            subtasks: r.stl.as_ref().map(Vec::len),
            log: r.log.clone(),
            tokens: r.tokens.clone(),
        }
    }
}

/// Reads a JSON file that may be absent.
pub fn read_optional<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>, FileError> {
    match fsio::read_optional_bytes(path, fsio::FileKind::Json)? {
        Some(bytes) => fsio::parse_json(path, &bytes).map(Some),
        None => Ok(None),
    }
}

/// Writes predict.json atomically.
pub fn write_predictions(dir: &Path, preds: &[Prediction]) -> Result<(), FileError> {
    stage_predictions(dir, preds)?.commit()
}

/// Writes token.json atomically.
pub fn write_tokens(dir: &Path, tokens: &[TokenEntry]) -> Result<(), FileError> {
    stage_tokens(dir, tokens)?.commit()
}

/// Writes STL.json atomically.
pub fn write_stl(dir: &Path, stl: &[Subtask]) -> Result<(), FileError> {
    stage_stl(dir, stl)?.commit()
}

/// predict.json staged, for a writer that commits only while it holds the episode's lock
/// (crates/core/src/run/lock.rs).
pub fn stage_predictions(dir: &Path, preds: &[Prediction]) -> Result<fsio::Staged, FileError> {
    fsio::stage(
        &dir.join(names::PREDICT),
        &fsio::to_json_bytes(preds, PREDICT_INDENT),
    )
}

/// token.json staged (see [`stage_predictions`]).
pub fn stage_tokens(dir: &Path, tokens: &[TokenEntry]) -> Result<fsio::Staged, FileError> {
    fsio::stage(
        &dir.join(names::TOKEN),
        &fsio::to_json_bytes(tokens, TOKEN_INDENT),
    )
}

/// STL.json staged (see [`stage_predictions`]).
pub fn stage_stl(dir: &Path, stl: &[Subtask]) -> Result<fsio::Staged, FileError> {
    fsio::stage(&dir.join(names::STL), &fsio::to_json_bytes(stl, STL_INDENT))
}

/// Writes evaluate.json atomically (untouched when it already holds the same verdict).
pub fn write_evaluate(dir: &Path, e: &EvaluateFile) -> Result<(), FileError> {
    match stage_evaluate(dir, e)? {
        Some(s) => s.commit(),
        None => Ok(()),
    }
}

/// [`write_evaluate`] staged for a batch (`None` when the file is already current).
pub fn stage_evaluate(dir: &Path, e: &EvaluateFile) -> Result<Option<fsio::Staged>, FileError> {
    let bytes = fsio::to_json_bytes(e, EVALUATE_INDENT);
    fsio::stage_if_changed(&dir.join(names::EVALUATE), &bytes)
}

/// Sets the `judge` of every prediction in predict.json to the given values and writes the
/// file back atomically. Every other field is copied byte for byte (thoughts are neither
/// unescaped nor re-escaped), which keeps this cheap on large runs.
pub fn rewrite_judges(dir: &Path, judges: &[&str]) -> Result<(), FileError> {
    stage_judges(dir, judges)?.commit()
}

/// [`rewrite_judges`] staged for a batch.
pub fn stage_judges(dir: &Path, judges: &[&str]) -> Result<fsio::Staged, FileError> {
    let path = dir.join(names::PREDICT);
    stage_judges_from(
        &path,
        &fsio::read_bytes(&path, fsio::FileKind::Json)?,
        judges,
    )
}

/// [`stage_judges`] for predict.json's text already read from `path`.
pub fn stage_judges_from(
    path: &Path,
    text: &[u8],
    judges: &[&str],
) -> Result<fsio::Staged, FileError> {
    // Read with plain serde_json: raw values need its borrowing deserializer. The file has
    // just been read by the typed loader, so errors here are rare; they still name the file.
    let entries: Vec<RawEntry<'_>> = serde_json::from_slice(text)
        .map_err(|e| FileError::new(path, fsio::describe_json_error(".", &e)))?;
    fsio::stage(path, &render_judges(&entries, judges, text.len()))
}

/// predict.json parsed once into raw entries (to write judges back into) and the cores the
/// evaluator reads; `None` when it does not parse that way (the typed loader then reports
/// what is wrong).
pub fn parse_raw(text: &[u8]) -> Option<(Vec<RawEntry<'_>>, Vec<PredictionCore>)> {
    let entries: Vec<RawEntry<'_>> = serde_json::from_slice(text).ok()?;
    let cores = entries
        .iter()
        .map(|e| {
            let get = |k: &str| e.0.iter().find(|(key, _)| key == k).map(|(_, v)| v.get());
            Some(PredictionCore {
                time: serde_json::from_str(get("time")?).ok()?,
                action: match get("action") {
                    Some(v) => serde_json::from_str(v).ok()?,
                    None => None,
                },
                judge: match get("judge") {
                    Some(v) => serde_json::from_str(v).ok()?,
                    None => None,
                },
            })
        })
        .collect::<Option<Vec<_>>>()?;
    Some((entries, cores))
}

/// predict.json's text with each entry's `judge` set (added last where missing) and every
/// other field copied byte for byte.
pub fn render_judges(entries: &[RawEntry<'_>], judges: &[&str], size_hint: usize) -> Vec<u8> {
    let pad = " ".repeat(PREDICT_INDENT);
    let mut out = Vec::with_capacity(size_hint + entries.len() * 8);
    out.extend_from_slice(b"[");
    for (i, entry) in entries.iter().enumerate() {
        out.extend_from_slice(if i == 0 { b"\n" } else { b",\n" });
        out.extend_from_slice(pad.as_bytes());
        out.extend_from_slice(b"{");
        let judge = judges.get(i).copied();
        let mut wrote_judge = false;
        let mut first = true;
        let mut field = |out: &mut Vec<u8>, key: &str, value: &[&str]| {
            out.extend_from_slice(if first { b"\n" } else { b",\n" });
            first = false;
            out.extend_from_slice(pad.as_bytes());
            out.extend_from_slice(pad.as_bytes());
            if key.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
                out.push(b'"');
                out.extend_from_slice(key.as_bytes());
                out.push(b'"');
            } else {
                out.extend_from_slice(serde_json::Value::from(key).to_string().as_bytes());
            }
            out.extend_from_slice(b": ");
            for v in value {
                out.extend_from_slice(v.as_bytes());
            }
        };
        for (key, value) in &entry.0 {
            match (key.as_ref(), judge) {
                ("judge", Some(j)) => {
                    field(&mut out, key, &["\"", j, "\""]);
                    wrote_judge = true;
                }
                _ => field(&mut out, key, &[value.get()]),
            }
        }
        if let (false, Some(j)) = (wrote_judge, judge) {
            field(&mut out, "judge", &["\"", j, "\""]);
        }
        out.extend_from_slice(b"\n");
        out.extend_from_slice(pad.as_bytes());
        out.extend_from_slice(b"}");
    }
    out.extend_from_slice(if entries.is_empty() { b"]\n" } else { b"\n]\n" });
    out
}

/// One JSON object with its values kept as raw text, in file order.
pub struct RawEntry<'a>(Vec<(std::borrow::Cow<'a, str>, &'a serde_json::value::RawValue)>);

impl<'de: 'a, 'a> serde::Deserialize<'de> for RawEntry<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<'a>(std::marker::PhantomData<&'a ()>);
        impl<'de: 'a, 'a> serde::de::Visitor<'de> for V<'a> {
            type Value = RawEntry<'a>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a prediction object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                let mut fields = Vec::new();
                while let Some(k) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                    fields.push((k, map.next_value::<&'de serde_json::value::RawValue>()?));
                }
                Ok(RawEntry(fields))
            }
        }
        d.deserialize_map(V(std::marker::PhantomData))
    }
}

/// Writes log.json atomically in the reference's layout: one entry per block with the
/// subtask list on one line.
pub fn write_log(dir: &Path, log: &[LogEntry]) -> Result<(), FileError> {
    stage_log(dir, log)?.commit()
}

/// log.json staged (see [`stage_predictions`]).
pub fn stage_log(dir: &Path, log: &[LogEntry]) -> Result<fsio::Staged, FileError> {
    fsio::stage(&dir.join(names::LOG), &log_bytes(log))
}

fn log_bytes(log: &[LogEntry]) -> Vec<u8> {
    let mut out = String::from("[\n");
    for (i, entry) in log.iter().enumerate() {
        out.push_str("  {\n");
        out.push_str(&format!("    \"time\": {},\n", json_str(&entry.time)));
        let list = serde_json::to_string(&entry.subtask_list).unwrap_or_else(|_| "[]".into());
        out.push_str(&format!("    \"subtask_list\": {list}"));
        for (k, v) in &entry.extra {
            out.push_str(&format!(",\n    {}: {}", json_str(k), v));
        }
        out.push_str("\n  }");
        out.push_str(if i + 1 < log.len() { ",\n" } else { "\n" });
    }
    out.push_str("]\n");
    out.into_bytes()
}

fn json_str(s: &str) -> String {
    serde_json::Value::from(s).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::log::{StepState, SubtaskState};

    #[test]
    fn log_layout_reads_back() {
        let dir = tempfile::tempdir().unwrap();
        let mut e = LogEntry {
            time: "0'2".into(),
            subtask_list: vec![
                StepState::new(1, SubtaskState::Doing),
                StepState::new(2, SubtaskState::Pending),
            ],
            extra: Default::default(),
        };
        e.extra.insert("note".into(), "x\"y".into());
        write_log(dir.path(), std::slice::from_ref(&e)).unwrap();
        let back: Vec<LogEntry> = fsio::read_json(&dir.path().join(names::LOG)).unwrap();
        assert_eq!(back, vec![e]);
    }

    #[test]
    fn judges_are_rewritten_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let text = r#"[{"time": "0'0", "action": "[FORWARD]", "thought": "a \"quoted\" \u00e9 thought\n", "judge": "null", "raw_reply": {"x": [1, 2]}},
                       {"time": "0'2", "action": null}]"#;
        fs::write(dir.path().join(names::PREDICT), text).unwrap();
        rewrite_judges(dir.path(), &["True", "False"]).unwrap();
        let bytes = fs::read(dir.path().join(names::PREDICT)).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(v[0]["judge"], "True");
        assert_eq!(v[0]["thought"], "a \"quoted\" é thought\n");
        assert_eq!(v[0]["raw_reply"]["x"][1], 2);
        assert_eq!(v[1]["judge"], "False", "a missing judge is added");
        let keys: Vec<&str> = v[0]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(keys, ["time", "action", "thought", "judge", "raw_reply"]);
        // The typed reader agrees.
        let run = EpisodeRun::load(dir.path()).unwrap();
        assert_eq!(run.predictions().len(), 2);
        assert!(
            String::from_utf8(bytes)
                .unwrap()
                .starts_with("[\n   {\n      \"time\": \"0'0\",\n")
        );
    }

    #[test]
    fn the_single_parse_agrees_with_the_typed_loader() {
        let text = br#"[{"time": "0'0", "action": "[FORWARD]", "thought": "x\"y", "judge": "null", "we\"ird key": [1]},
                        {"time": "0'2", "action": null}, {"time": "0'4"}]"#;
        let (entries, cores) = parse_raw(text).unwrap();
        let typed: Vec<PredictionCore> = fsio::parse_json(Path::new("p"), text).unwrap();
        assert_eq!(cores, typed);
        let out = render_judges(&entries, &["True", "False", "True"], text.len());
        let v: serde_json::Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(
            v[0]["we\"ird key"][0], 1,
            "escaped keys are written escaped"
        );
        assert_eq!(v[0]["thought"], "x\"y");
        assert_eq!(
            (&v[1]["judge"], &v[2]["judge"]),
            (&"False".into(), &"True".into())
        );
        // A wrong type is left to the typed loader, which names the field.
        assert!(parse_raw(br#"[{"time": 5}]"#).is_none());
        assert!(parse_raw(b"[{").is_none());
    }

    #[test]
    fn unknown_fields_survive_a_rewrite() {
        let dir = tempfile::tempdir().unwrap();
        let text = r#"[{"time": "0'0", "action": null, "thought": null, "state": null, "judge": "null", "raw_reply": "hi", "n": 1.5}]"#;
        fs::write(dir.path().join(names::PREDICT), text).unwrap();
        let run = EpisodeRun::load(dir.path()).unwrap();
        write_predictions(dir.path(), run.predictions()).unwrap();
        let v: serde_json::Value = fsio::read_json(&dir.path().join(names::PREDICT)).unwrap();
        let keys: Vec<&str> = v[0]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(
            keys,
            [
                "time",
                "action",
                "thought",
                "state",
                "judge",
                "raw_reply",
                "n"
            ]
        );
        assert_eq!(v[0]["n"], 1.5);
    }
}
