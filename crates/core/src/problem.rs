//! Validation findings: every problem with its file and entry, collected rather than
//! stopping at the first.

use std::fmt;
use std::path::{Path, PathBuf};

/// How bad a finding is: errors make `check` exit 1, warnings do not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Something a reader of the data should know, which does not break evaluation.
    Warning,
    /// The file does not follow the A2A format.
    Error,
}

/// One finding in one file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Problem {
    /// Error or warning.
    pub severity: Severity,
    /// The file (or folder) the finding is about.
    pub path: PathBuf,
    /// Which entry inside the file, e.g. `entry 3` or `time 4'2`.
    pub entry: Option<String>,
    /// What is wrong and, where it helps, how to fix it.
    pub what: String,
}

impl Problem {
    /// An error about `path`.
    pub fn error(path: &Path, entry: Option<String>, what: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Error,
            path: path.to_path_buf(),
            entry,
            what: what.into(),
        }
    }

    /// A warning about `path`.
    pub fn warning(path: &Path, entry: Option<String>, what: impl Into<String>) -> Self {
        Problem {
            severity: Severity::Warning,
            ..Problem::error(path, entry, what)
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let tag = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        write!(f, "{tag}: {}", self.path.display())?;
        if let Some(e) = &self.entry {
            write!(f, ": {e}")?;
        }
        write!(f, ": {}", self.what)
    }
}

/// Shorthand for the entry label of list item `i`.
pub fn entry(i: usize) -> Option<String> {
    Some(format!("entry {i}"))
}

/// A list of findings with counts.
#[derive(Debug, Default, Clone)]
pub struct Problems {
    /// All findings in the order they were found.
    pub items: Vec<Problem>,
}

impl Problems {
    /// Adds one finding.
    pub fn push(&mut self, p: Problem) {
        self.items.push(p);
    }

    /// Adds many findings.
    pub fn extend(&mut self, ps: impl IntoIterator<Item = Problem>) {
        self.items.extend(ps);
    }

    /// Number of errors.
    pub fn errors(&self) -> usize {
        self.items
            .iter()
            .filter(|p| p.severity == Severity::Error)
            .count()
    }

    /// Number of warnings.
    pub fn warnings(&self) -> usize {
        self.items.len() - self.errors()
    }
}
