//! Prompt templates (docs/a2a-format.md, "Run folders"): text files with `{name}` placeholders,
//! embedded from `prompts/` at build time; `--prompts DIR` replaces any of them by a file of
//! the same name.
//!
//! Each file has a fixed set of placeholders it may hold, and each method needs some of them
//! (a matrix method whose user.txt lacks `{depth_matrix}` would run without depth): a set
//! that lacks a needed one, names an unknown one or leaves a used file empty is refused
//! before anything runs ([`Templates::validate`]).

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::inputs::DepthUnits;
// One pass over the template: a value that spells a placeholder (a subtask that mentions
// `{depth_matrix}`) is never filled again.
use super::prompt_literal::fill;

/// How depth reaches the model (the paper's four rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Representation {
    /// AgriVLN baseline: frame only.
    None,
    /// Depth matrix in the user prompt.
    Matrix,
    /// Depth map as a second image.
    Map,
    /// Both.
    Hybrid,
}

impl Representation {
    /// The matrix goes into the user prompt.
    pub(crate) fn uses_matrix(self) -> bool {
        matches!(self, Representation::Matrix | Representation::Hybrid)
    }
    /// The map goes as a second image.
    pub(crate) fn uses_map(self) -> bool {
        matches!(self, Representation::Map | Representation::Hybrid)
    }
    /// Lower-case name, used in template file names.
    pub fn as_str(self) -> &'static str {
        match self {
            Representation::None => "none",
            Representation::Matrix => "matrix",
            Representation::Map => "map",
            Representation::Hybrid => "hybrid",
        }
    }
}

/// The template files and their embedded defaults.
const DEFAULTS: &[(&str, &str)] = &[
    ("system.txt", include_str!("../../../prompts/system.txt")),
    (
        "inputs_none.txt",
        include_str!("../../../prompts/inputs_none.txt"),
    ),
    (
        "inputs_matrix.txt",
        include_str!("../../../prompts/inputs_matrix.txt"),
    ),
    (
        "inputs_map.txt",
        include_str!("../../../prompts/inputs_map.txt"),
    ),
    (
        "inputs_hybrid.txt",
        include_str!("../../../prompts/inputs_hybrid.txt"),
    ),
    ("user.txt", include_str!("../../../prompts/user.txt")),
    (
        "depth_matrix.txt",
        include_str!("../../../prompts/depth_matrix.txt"),
    ),
    (
        "stl_system.txt",
        include_str!("../../../prompts/stl_system.txt"),
    ),
    (
        "stl_user.txt",
        include_str!("../../../prompts/stl_user.txt"),
    ),
];

/// The placeholders each file may hold; JSON braces such as `{"step": …}` are not
/// placeholders (a placeholder is `{` + a lower-case identifier + `}`).
const ALLOWED: &[(&str, &[&str])] = &[
    ("system.txt", &["inputs"]),
    ("inputs_none.txt", &["cols", "rows", "units"]),
    ("inputs_matrix.txt", &["cols", "rows", "units"]),
    ("inputs_map.txt", &["cols", "rows", "units"]),
    ("inputs_hybrid.txt", &["cols", "rows", "units"]),
    ("user.txt", &["subtask_list", "depth_matrix"]),
    ("depth_matrix.txt", &["matrix"]),
    ("stl_system.txt", &[]),
    ("stl_user.txt", &["instruction"]),
];

/// What a run asks of the templates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TemplateUse {
    /// The step prompts for this representation (`None`: no model steps).
    pub steps: Option<Representation>,
    /// Subtask lists are written by an LLM.
    pub stl: bool,
}

impl TemplateUse {
    /// The files the run reads and the placeholders it needs in each.
    pub fn needs(self) -> Vec<(&'static str, &'static [&'static str])> {
        let mut out: Vec<(&'static str, &'static [&'static str])> = Vec::new();
        if let Some(rep) = self.steps {
            out.push(("system.txt", &["inputs"]));
            out.push((inputs_file(rep), &[]));
            if rep.uses_matrix() {
                out.push(("user.txt", &["subtask_list", "depth_matrix"]));
                out.push(("depth_matrix.txt", &["matrix"]));
            } else {
                out.push(("user.txt", &["subtask_list"]));
            }
        }
        if self.stl {
            out.push(("stl_system.txt", &[]));
            out.push(("stl_user.txt", &["instruction"]));
        }
        out
    }
}

fn inputs_file(rep: Representation) -> &'static str {
    match rep {
        Representation::None => "inputs_none.txt",
        Representation::Matrix => "inputs_matrix.txt",
        Representation::Map => "inputs_map.txt",
        Representation::Hybrid => "inputs_hybrid.txt",
    }
}

/// One template: its name, text and the file it came from (`None`: built in).
#[derive(Debug, Clone)]
struct File {
    name: &'static str,
    text: String,
    source: Option<PathBuf>,
}

/// A literal template (crates/agent/src/prompt_literal.rs), sent as written: `system_{rep}.txt` or
/// `system_{rep}_{cols}x{rows}.txt` replaces the whole system prompt, `user_{rep}.txt` the
/// user prompt (only `{subtask_list}` and `{matrix}` filled in). `agrivln prompts import`
/// writes them from the reference's own functions; none is built in.
#[derive(Debug, Clone)]
struct Literal {
    name: String,
    text: String,
    source: PathBuf,
}

/// A loaded set of templates.
#[derive(Debug, Clone)]
pub struct Templates {
    files: Vec<File>,
    literal: Vec<Literal>,
}

/// What a literal template's file name says it is for, or why it is not one.
fn literal_kind(name: &str) -> Option<Result<(), String>> {
    let stem = name.strip_suffix(".txt")?;
    let (kind, rest) = if let Some(r) = stem.strip_prefix("system_") {
        ("system", r)
    } else if let Some(r) = stem.strip_prefix("user_") {
        ("user", r)
    } else {
        return None;
    };
    let (rep, size) = match rest.split_once('_') {
        Some((rep, size)) => (rep, Some(size)),
        None => (rest, None),
    };
    let rep_ok = ["none", "matrix", "map", "hybrid"].contains(&rep);
    let size_ok = size.is_none_or(|s| {
        kind == "system"
            && s.split_once('x').is_some_and(|(c, r)| {
                c.parse::<u32>().is_ok_and(|c| c > 0) && r.parse::<u32>().is_ok_and(|r| r > 0)
            })
    });
    Some(if rep_ok && size_ok {
        Ok(())
    } else {
        Err(format!(
            "{name} is not a template agrivln reads: literal templates are system_{{none|matrix|map|hybrid}}.txt, system_{{representation}}_{{cols}}x{{rows}}.txt and user_{{representation}}.txt"
        ))
    })
}

impl Default for Templates {
    fn default() -> Self {
        Templates {
            literal: Vec::new(),
            files: DEFAULTS
                .iter()
                .map(|(n, t)| File {
                    name: n,
                    text: t.to_string(),
                    source: None,
                })
                .collect(),
        }
    }
}

/// The `{identifier}` placeholders in a template, in order of first appearance.
pub(crate) fn placeholders(text: &str) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        rest = &rest[open + 1..];
        let end = rest
            .find(|c: char| !(c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_'))
            .unwrap_or(rest.len());
        let name = &rest[..end];
        let starts_well = name.starts_with(|c: char| c.is_ascii_lowercase() || c == '_');
        if starts_well && rest[end..].starts_with('}') && !out.contains(&name) {
            out.push(name);
        }
    }
    out
}

impl Templates {
    /// The embedded defaults, with any file of the same name in `dir` taking their place.
    pub fn load(dir: Option<&Path>) -> anyhow::Result<Self> {
        let mut t = Templates::default();
        let Some(dir) = dir else { return Ok(t) };
        if !dir.is_dir() {
            anyhow::bail!(
                "{}: prompt folder not found; pass a folder holding any of {}",
                dir.display(),
                DEFAULTS.iter().map(|d| d.0).collect::<Vec<_>>().join(", ")
            );
        }
        let read = |p: &Path| -> anyhow::Result<Option<String>> {
            match agrivln_core::fsio::read_optional_bytes(p, agrivln_core::fsio::FileKind::Text)? {
                Some(bytes) => String::from_utf8(bytes).map(Some).map_err(|_| {
                    anyhow::anyhow!("{}: prompt template is not UTF-8 text", p.display())
                }),
                None => Ok(None),
            }
        };
        for f in &mut t.files {
            let p = dir.join(f.name);
            if let Some(text) = read(&p)? {
                f.text = text;
                f.source = Some(p);
            }
        }
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map_err(|e| anyhow::anyhow!("{}: cannot list the prompt folder ({e})", dir.display()))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        for name in names {
            match literal_kind(&name) {
                None => {}
                Some(Err(why)) => anyhow::bail!("{}: {why}", dir.join(&name).display()),
                Some(Ok(())) => {
                    let source = dir.join(&name);
                    if let Some(text) = read(&source)? {
                        t.literal.push(Literal { name, text, source });
                    }
                }
            }
        }
        Ok(t)
    }

    fn literal(&self, name: &str) -> Option<&Literal> {
        self.literal.iter().find(|l| l.name == name)
    }

    /// The literal system prompt for this representation and size, if the folder has one
    /// (the size's own file first).
    fn literal_system(&self, rep: Representation, cols: usize, rows: usize) -> Option<&Literal> {
        self.literal(&format!("system_{}_{cols}x{rows}.txt", rep.as_str()))
            .or_else(|| self.literal(&format!("system_{}.txt", rep.as_str())))
    }

    fn literal_user(&self, rep: Representation) -> Option<&Literal> {
        self.literal(&format!("user_{}.txt", rep.as_str()))
    }

    /// Refuses a template set the run cannot use: an unknown placeholder in any file, or a
    /// file the run reads that is empty or lacks a placeholder it needs. The error names
    /// the file and the fix.
    pub fn validate(&self, usage: TemplateUse) -> anyhow::Result<()> {
        for f in &self.files {
            let allowed = ALLOWED
                .iter()
                .find(|(n, _)| *n == f.name)
                .map_or(&[][..], |(_, a)| *a);
            if let Some(bad) = placeholders(&f.text)
                .into_iter()
                .find(|p| !allowed.contains(p))
            {
                anyhow::bail!(
                    "{}: unknown placeholder {{{bad}}}; {} may hold {}",
                    self.origin(f),
                    f.name,
                    list_or_none(allowed)
                );
            }
        }
        for l in self.literal.iter().filter(|l| l.name.starts_with("user_")) {
            let rep_matrix = l.name == "user_matrix.txt" || l.name == "user_hybrid.txt";
            let allowed: &[&str] = if rep_matrix {
                &["subtask_list", "matrix"]
            } else {
                &["subtask_list"]
            };
            let found = placeholders(&l.text);
            if let Some(bad) = found.iter().find(|p| !allowed.contains(p)) {
                anyhow::bail!(
                    "{}: unknown placeholder {{{bad}}}; {} may hold {}",
                    l.source.display(),
                    l.name,
                    list_or_none(allowed)
                );
            }
            if let Some(missing) = allowed.iter().find(|p| !found.contains(p)) {
                anyhow::bail!(
                    "{}: lacks the placeholder {{{missing}}}, which this method needs (without it {}); add it, or remove the file",
                    l.source.display(),
                    why_needed(missing)
                );
            }
        }
        for l in &self.literal {
            if l.text.trim().is_empty() {
                anyhow::bail!(
                    "{}: prompt template is empty; write the prompt, or remove the file",
                    l.source.display()
                );
            }
        }
        for (name, needed) in usage.needs() {
            let Some(f) = self.files.iter().find(|f| f.name == name) else {
                continue;
            };
            if f.text.trim().is_empty() {
                anyhow::bail!(
                    "{}: prompt template is empty; write the prompt, or remove the file to use the built-in one",
                    self.origin(f)
                );
            }
            let found = placeholders(&f.text);
            if let Some(missing) = needed.iter().find(|p| !found.contains(p)) {
                anyhow::bail!(
                    "{}: lacks the placeholder {{{missing}}}, which this method needs (without it {}); add it, or remove the file to use the built-in one",
                    self.origin(f),
                    why_needed(missing)
                );
            }
        }
        Ok(())
    }

    fn origin(&self, f: &File) -> String {
        match &f.source {
            Some(p) => p.display().to_string(),
            None => format!("built-in {}", f.name),
        }
    }

    /// Each template the run reads, with a hash of its text (recorded in run.json so that
    /// a run is never continued with other prompts).
    pub fn hashes(&self, usage: TemplateUse) -> Vec<(&'static str, String)> {
        let mut out: Vec<(&'static str, String)> = Vec::new();
        for (name, _) in usage.needs() {
            if let Some(f) = self.files.iter().find(|f| f.name == name) {
                out.push((f.name, agrivln_core::fsio::text_hash(f.text.as_bytes())));
            }
        }
        out
    }

    /// The literal templates of the folder with a hash of each (recorded in run.json beside
    /// [`Templates::hashes`]).
    pub fn literal_hashes(&self) -> Vec<(String, String)> {
        self.literal
            .iter()
            .map(|l| {
                (
                    l.name.clone(),
                    agrivln_core::fsio::text_hash(l.text.as_bytes()),
                )
            })
            .collect()
    }

    fn get(&self, name: &str) -> &str {
        self.files
            .iter()
            .find(|f| f.name == name)
            .map_or("", |f| f.text.as_str())
    }

    /// The system prompt for a representation and matrix size.
    pub fn system(
        &self,
        rep: Representation,
        cols: usize,
        rows: usize,
        units: DepthUnits,
    ) -> String {
        if let Some(l) = self.literal_system(rep, cols, rows) {
            return l.text.clone();
        }
        let units = match units {
            DepthUnits::Metres => "values in metres",
            DepthUnits::Relative => {
                "values in relative depth units (not metres; only their order and ratios mean something)"
            }
        };
        let (c, r) = (cols.to_string(), rows.to_string());
        let inputs = fill(
            self.get(&format!("inputs_{}.txt", rep.as_str())),
            &[("cols", &c), ("rows", &r), ("units", units)],
        );
        fill(self.get("system.txt"), &[("inputs", inputs.trim_end())])
    }

    /// The user prompt: the subtask list with states (JSON, 3-space indent as the
    /// reference's `json.dumps(…, indent=3)`) and, when given, the depth matrix text.
    pub fn user(&self, merged_list: &[Value], matrix: Option<&str>) -> String {
        let list = String::from_utf8(agrivln_core::fsio::to_json_bytes(merged_list, 3))
            .unwrap_or_default();
        let depth = matrix.map_or(String::new(), |m| {
            fill(self.get("depth_matrix.txt"), &[("matrix", m)])
        });
        fill(
            self.get("user.txt"),
            &[
                ("subtask_list", list.trim_end()),
                ("depth_matrix", depth.trim_end()),
            ],
        )
    }

    /// The user prompt of a step of `rep`: the folder's literal `user_{rep}.txt` when it
    /// has one, else [`Templates::user`].
    pub(crate) fn user_for(
        &self,
        rep: Representation,
        merged_list: &[Value],
        matrix: Option<&str>,
    ) -> String {
        match self.literal_user(rep) {
            Some(l) => super::prompt_literal::user(&l.text, merged_list, matrix),
            None => self.user(merged_list, matrix),
        }
    }

    /// The subtask-list prompts `(system, user)` for an instruction.
    pub fn stl(&self, instruction: &str) -> (String, String) {
        (
            self.get("stl_system.txt").to_string(),
            fill(self.get("stl_user.txt"), &[("instruction", instruction)]),
        )
    }
}

fn list_or_none(names: &[&str]) -> String {
    if names.is_empty() {
        return "no placeholders".into();
    }
    names
        .iter()
        .map(|n| format!("{{{n}}}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn why_needed(placeholder: &str) -> &'static str {
    match placeholder {
        "depth_matrix" => "the depth matrix never reaches the model",
        "matrix" => "the depth matrix text is dropped",
        "subtask_list" => "the model never sees the subtask list",
        "inputs" => "the model is not told what it receives",
        "instruction" => "the LLM never sees the instruction",
        _ => "the prompt is incomplete",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn system_prompts_name_their_inputs_and_units() {
        let t = Templates::default();
        let m = t.system(Representation::Matrix, 16, 9, DepthUnits::Metres);
        assert!(
            m.contains("640×360 to 16×9") && m.contains("in metres"),
            "{m}"
        );
        assert!(!m.contains("{inputs}") && !m.contains("{cols}"));
        let r = t.system(Representation::Hybrid, 32, 18, DepthUnits::Relative);
        assert!(r.contains("32×18") && r.contains("relative") && !r.contains("in metres"));
        let n = t.system(Representation::None, 16, 9, DepthUnits::Metres);
        assert!(!n.contains("depth"));
        assert!(
            t.system(Representation::Map, 16, 9, DepthUnits::Metres)
                .contains("red (near)")
        );
        // The JSON example keeps its braces.
        assert!(n.contains("{\"step\": number"));
    }

    #[test]
    fn text_that_spells_a_placeholder_is_never_filled_again() {
        let t = Templates::default();
        let u = t.user(
            &[json!({"step": 1, "subtask": "read {depth_matrix} aloud"})],
            Some("[\n  [1.0],\n]"),
        );
        assert!(u.contains("read {depth_matrix} aloud"), "{u}");
        assert_eq!(u.matches("[1.0]").count(), 1, "{u}");
    }

    #[test]
    fn user_prompt_holds_list_and_matrix() {
        let t = Templates::default();
        let u = t.user(
            &[json!({"step": 1, "state": "pending"})],
            Some("[\n  [1.0],\n]"),
        );
        assert!(
            u.starts_with("<subtask_list>\n[\n   {\n      \"step\": 1,"),
            "{u}"
        );
        assert!(u.contains("<depth_matrix>\n[\n  [1.0],\n]\n</depth_matrix>"));
        assert!(!t.user(&[], None).contains("depth"));
    }

    #[test]
    fn a_folder_overrides_single_files() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join("stl_user.txt"), "Do: {instruction}").unwrap();
        let t = Templates::load(Some(d.path())).unwrap();
        assert_eq!(t.stl("go").1, "Do: go");
        assert!(t.stl("go").0.contains("Stop when"));
        assert!(Templates::load(Some(&d.path().join("nope"))).is_err());
    }

    #[test]
    fn placeholders_are_identifiers_in_braces() {
        assert_eq!(
            placeholders("{a} {\"step\": 1} {b_2} {a} {Cap} {} {x y}"),
            ["a", "b_2"]
        );
    }

    #[test]
    fn the_built_in_set_is_valid_for_every_method() {
        let t = Templates::default();
        for rep in [
            Representation::None,
            Representation::Matrix,
            Representation::Map,
            Representation::Hybrid,
        ] {
            t.validate(TemplateUse {
                steps: Some(rep),
                stl: true,
            })
            .unwrap();
        }
    }

    #[test]
    fn a_set_missing_or_inventing_a_placeholder_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let matrix = TemplateUse {
            steps: Some(Representation::Matrix),
            stl: false,
        };
        std::fs::write(d.path().join("user.txt"), "{subtask_list}").unwrap();
        let t = Templates::load(Some(d.path())).unwrap();
        let e = t.validate(matrix).unwrap_err().to_string();
        assert!(
            e.contains("user.txt") && e.contains("{depth_matrix}"),
            "{e}"
        );
        // The frame-only method does not need it.
        t.validate(TemplateUse {
            steps: Some(Representation::None),
            stl: false,
        })
        .unwrap();
        std::fs::write(
            d.path().join("user.txt"),
            "{subtask_list}{depth_matrix}{foo}",
        )
        .unwrap();
        let e = Templates::load(Some(d.path()))
            .unwrap()
            .validate(matrix)
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown placeholder {foo}"), "{e}");
        std::fs::remove_file(d.path().join("user.txt")).unwrap();
        std::fs::write(d.path().join("system.txt"), " \n").unwrap();
        let e = Templates::load(Some(d.path()))
            .unwrap()
            .validate(matrix)
            .unwrap_err()
            .to_string();
        assert!(e.contains("system.txt") && e.contains("empty"), "{e}");
    }
}
