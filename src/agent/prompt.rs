//! Prompt templates (A2A.md §3.1–3.2): text files with `{name}` placeholders, embedded from
//! `prompts/` at build time; `--prompts DIR` replaces any of them by a file of the same name.

use std::path::Path;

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

/// A loaded set of templates.
#[derive(Debug, Clone)]
pub struct Templates {
    files: Vec<(&'static str, String)>,
}

impl Default for Templates {
    fn default() -> Self {
        Templates {
            files: DEFAULTS.iter().map(|(n, t)| (*n, t.to_string())).collect(),
        }
    }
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
        for (name, text) in &mut t.files {
            let p = dir.join(*name);
            if p.is_file() {
                let bytes = crate::fsio::read_bytes(&p, crate::fsio::FileKind::Text)?;
                *text = String::from_utf8(bytes).map_err(|_| {
                    anyhow::anyhow!("{}: prompt template is not UTF-8 text", p.display())
                })?;
            }
        }
        Ok(t)
    }

    fn get(&self, name: &str) -> &str {
        self.files
            .iter()
            .find(|(n, _)| *n == name)
            .map_or("", |(_, t)| t.as_str())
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
}
