//! File input/output shared by every format: atomic writes and JSON reads whose errors name
//! the file, the line and column, or the field path.

use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

/// A problem with one user file, phrased as one sentence that names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct FileError {
    /// The file the problem is in.
    pub path: PathBuf,
    /// What is wrong, without the path.
    pub what: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.what)
    }
}

impl FileError {
    /// Builds an error for `path`.
    pub fn new(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        FileError {
            path: path.into(),
            what: what.into(),
        }
    }
}

/// Reads a whole file, naming it in the error.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, FileError> {
    fs::read(path).map_err(|e| FileError::new(path, io_what(&e)))
}

fn io_what(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "file not found".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => format!("cannot be read ({e})"),
    }
}

/// Parses JSON bytes into `T`. Syntax errors give line and column; type errors give the
/// path of the offending field (`[3].time_range[1]`).
pub fn parse_json<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, FileError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let result: Result<T, _> = serde_path_to_error::deserialize(&mut de);
    let value = result.map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        FileError::new(path, describe_json_error(&field, &inner))
    })?;
    de.end()
        .map_err(|e| FileError::new(path, describe_json_error(".", &e)))?;
    Ok(value)
}

/// One sentence for a serde_json error, with line and column for syntax errors and the field
/// path for type errors.
pub(crate) fn describe_json_error(field: &str, e: &serde_json::Error) -> String {
    use serde_json::error::Category;
    let msg = strip_position(&e.to_string());
    match e.classify() {
        Category::Syntax | Category::Eof => format!(
            "malformed JSON at line {}, column {}: {msg}",
            e.line(),
            e.column().max(1)
        ),
        Category::Data if field != "." && !field.is_empty() => {
            format!("field `{field}`: {msg}")
        }
        Category::Data => format!("unexpected content: {msg}"),
        Category::Io => format!("cannot be read ({msg})"),
    }
}

/// serde_json appends " at line L column C" to its messages; we report position ourselves.
fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

/// Reads and parses a JSON file.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    let bytes = read_bytes(path)?;
    parse_json(path, &bytes)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename,
/// so a reader (or a crash) only ever sees the old or the new content.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&dir)
        .map_err(|e| FileError::new(&dir, format!("cannot create folder ({e})")))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(
        ".{name}.{}.{}.tmp-agrivln",
        std::process::id(),
        unique_suffix()
    ));
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.flush()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        FileError::new(path, format!("cannot be written ({e})"))
    })
}

/// Like [`write_atomic`], but leaves the file alone when it already holds exactly `bytes`.
/// Replacing a file costs far more than reading it on journalling file systems (the rename
/// forces the new data out), and re-evaluating an unchanged run should not touch it.
/// Returns whether the file was written.
pub fn write_atomic_if_changed(path: &Path, bytes: &[u8]) -> Result<bool, FileError> {
    if let Ok(old) = fs::read(path)
        && old == bytes
    {
        return Ok(false);
    }
    write_atomic(path, bytes)?;
    Ok(true)
}

fn unique_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Serialises `value` as JSON with `indent` spaces (the reference uses 3 for predictions and
/// 4 for token files) and writes it atomically.
pub fn write_json<T: Serialize + ?Sized>(
    path: &Path,
    value: &T,
    indent: usize,
) -> Result<(), FileError> {
    let bytes = to_json_bytes(value, indent);
    write_atomic(path, &bytes)
}

/// JSON text with the given indent and a trailing newline.
pub fn to_json_bytes<T: Serialize + ?Sized>(value: &T, indent: usize) -> Vec<u8> {
    let pad = vec![b' '; indent];
    let fmt = serde_json::ser::PrettyFormatter::with_indent(&pad);
    let mut out = Vec::with_capacity(4096);
    let mut ser = serde_json::Serializer::with_formatter(&mut out, fmt);
    // Serialising our own types into a Vec cannot fail: every map key is a string.
    value
        .serialize(&mut ser)
        .expect("JSON serialisation of an in-memory value");
    out.push(b'\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[allow(dead_code)]
    struct Seg {
        action: String,
        time_range: [f64; 2],
    }

    #[test]
    fn syntax_errors_give_line_and_column() {
        let e = parse_json::<Vec<Seg>>(Path::new("x/label.json"), b"[\n  {\"action\": }\n]")
            .unwrap_err();
        let s = e.to_string();
        assert!(
            s.starts_with("x/label.json: malformed JSON at line 2, column"),
            "{s}"
        );
    }

    #[test]
    fn type_errors_give_field_path() {
        let e = parse_json::<Vec<Seg>>(
            Path::new("label.json"),
            br#"[{"action": "[STOP]", "time_range": [0, 1]}, {"action": "[STOP]", "time_range": [0, "x"]}]"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("field `[1].time_range[1]`"), "{e}");
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }
}
