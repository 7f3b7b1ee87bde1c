//! Prompt templates (A2A.md §3.1–3.2): text files with `{name}` placeholders, embedded from
//! `prompts/` at build time; `--prompts DIR` replaces any of them by a file of the same name.
//!
//! Each file has a fixed set of placeholders it may hold, and each method needs some of them
//! (a matrix method whose user.txt lacks `{depth_matrix}` would run without depth): a set
//! that lacks a needed one, names an unknown one or leaves a used file empty is refused
//! before anything runs ([`Templates::validate`]).

use std::path::{Path, PathBuf};

use serde_json::Value;

use super::inputs::DepthUnits;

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
    pub fn uses_matrix(self) -> bool {
        matches!(self, Representation::Matrix | Representation::Hybrid)
    }
    /// The map goes as a second image.
    pub fn uses_map(self) -> bool {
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
    ("system.txt", include_str!("../../prompts/system.txt")),
    (
        "inputs_none.txt",
        include_str!("../../prompts/inputs_none.txt"),
    ),
    (
        "inputs_matrix.txt",
        include_str!("../../prompts/inputs_matrix.txt"),
    ),
    (
        "inputs_map.txt",
        include_str!("../../prompts/inputs_map.txt"),
    ),
    (
        "inputs_hybrid.txt",
        include_str!("../../prompts/inputs_hybrid.txt"),
    ),
    ("user.txt", include_str!("../../prompts/user.txt")),
    (
        "depth_matrix.txt",
        include_str!("../../prompts/depth_matrix.txt"),
    ),
    (
        "stl_system.txt",
        include_str!("../../prompts/stl_system.txt"),
    ),
    ("stl_user.txt", include_str!("../../prompts/stl_user.txt")),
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

/// A loaded set of templates.
#[derive(Debug, Clone)]
pub struct Templates {
    files: Vec<File>,
}

impl Default for Templates {
    fn default() -> Self {
        Templates {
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
pub fn placeholders(text: &str) -> Vec<&str> {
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

/// Replaces `{name}` by its value for each pair; other braces (JSON examples) stay.
fn fill(template: &str, vars: &[(&str, &str)]) -> String {
    let mut out = template.to_string();
    for (k, v) in vars {
        out = out.replace(&format!("{{{k}}}"), v);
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
        for f in &mut t.files {
            let p = dir.join(f.name);
            if let Some(bytes) = crate::fsio::read_optional_bytes(&p, crate::fsio::FileKind::Text)?
            {
                f.text = String::from_utf8(bytes).map_err(|_| {
                    anyhow::anyhow!("{}: prompt template is not UTF-8 text", p.display())
                })?;
                f.source = Some(p);
            }
        }
        Ok(t)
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
                out.push((f.name, crate::run::manifest::text_hash(f.text.as_bytes())));
            }
        }
        out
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
        let list =
            String::from_utf8(crate::fsio::to_json_bytes(merged_list, 3)).unwrap_or_default();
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
