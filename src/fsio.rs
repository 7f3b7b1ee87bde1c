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

/// The kinds of file agrivln reads, each with the largest size it accepts. A file over its
/// limit, or one that is not a regular file (a FIFO would block the reader for ever, a link
/// to `/dev/zero` would fill memory), is refused before anything is allocated for it. The
/// limits are far above what a real file of the kind holds; they are listed in the README.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// info.json, label.json and the run files (predict, log, token, STL, evaluate).
    Json,
    /// Camera frames.
    Jpeg,
    /// Depth arrays (a 4K float64 frame is 66 MB).
    Npz,
    /// Prompt templates, key maps, themes, presets.
    Text,
    /// ONNX models (Depth Pro's is about 1.9 GB).
    Model,
}

impl FileKind {
    /// The largest file of this kind that is read, in bytes.
    pub const fn limit(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            FileKind::Json => 256 * MIB,
            FileKind::Jpeg => 64 * MIB,
            FileKind::Npz => 512 * MIB,
            FileKind::Text => 4 * MIB,
            FileKind::Model => 8 * 1024 * MIB,
        }
    }

    fn name(self) -> &'static str {
        match self {
            FileKind::Json => "a JSON file",
            FileKind::Jpeg => "a frame",
            FileKind::Npz => "an npz depth file",
            FileKind::Text => "a text file",
            FileKind::Model => "a model",
        }
    }
}

/// Reads a whole regular file of `kind`, naming the file and the rule it broke in the error.
pub fn read_bytes(path: &Path, kind: FileKind) -> Result<Vec<u8>, FileError> {
    use std::io::Read;
    let meta = fs::metadata(path).map_err(|e| FileError::new(path, io_what(&e)))?;
    check_regular(path, &meta)?;
    check_size(path, meta.len(), kind)?;
    let file = fs::File::open(path).map_err(|e| FileError::new(path, io_what(&e)))?;
    // The file may have been swapped or grown since the stat: never read past the limit.
    let limit = kind.limit();
    let mut bytes = Vec::with_capacity(meta.len().min(limit) as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::new(path, io_what(&e)))?;
    check_size(path, bytes.len() as u64, kind)?;
    Ok(bytes)
}

/// [`read_bytes`] for a file that may be absent (`Ok(None)`); any other failure is an error.
pub fn read_optional_bytes(path: &Path, kind: FileKind) -> Result<Option<Vec<u8>>, FileError> {
    match fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        _ => read_bytes(path, kind).map(Some),
    }
}

/// Refuses anything but a regular file (after following links), saying what it is.
pub fn check_regular(path: &Path, meta: &fs::Metadata) -> Result<(), FileError> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    let what = if t.is_file() {
        return Ok(());
    } else if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a plain file"
    };
    Err(FileError::new(
        path,
        format!("is {what}, not a regular file: replace it with the file itself"),
    ))
}

/// Refuses a length over the limit for `kind`, naming the file, its size and the limit.
pub fn check_size(path: &Path, len: u64, kind: FileKind) -> Result<(), FileError> {
    if len > kind.limit() {
        return Err(FileError::new(
            path,
            format!(
                "is {} MiB, over the {} MiB limit for {}: this is not a file agrivln writes or reads",
                len.div_ceil(1 << 20),
                kind.limit() >> 20,
                kind.name()
            ),
        ));
    }
    Ok(())
}

/// Whether a process with this id is running on this machine (Linux: its `/proc` entry),
/// for telling a dead writer's leftovers (temporary files, locks) from a live one's.
pub fn pid_alive(pid: u32) -> bool {
    pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
}

/// This machine's host name, to tell whether a lock's holder is on this machine.
pub fn host_name() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".to_string())
}

fn io_what(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "file not found".to_string(),
        std::io::ErrorKind::PermissionDenied => "cannot be read: permission denied".to_string(),
        _ => format!("cannot be read ({e})"),
    }
}

/// Parses JSON bytes into `T`. Syntax errors give line and column; type errors give the
/// path of the offending field (`[3].time_range[1]`).
pub fn parse_json<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, FileError> {
    // Most files are well formed: parse without tracking the path (it costs a third of the
    // time on large runs) and only parse again with it to describe an error.
    if let Ok(v) = serde_json::from_slice(bytes) {
        return Ok(v);
    }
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
    let bytes = read_bytes(path, FileKind::Json)?;
    parse_json(path, &bytes)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then a rename,
/// so a reader (or a crash) only ever sees the old or the new content.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    stage(path, bytes)?.commit()
}

/// A file written under a temporary name beside its destination, waiting for
/// [`Staged::commit`] to rename it into place (dropped uncommitted, it is removed).
///
/// Batches stage every file first and commit them afterwards: on ext4, creating a file
/// right after replacing others makes the inode allocator step over every inode just freed
/// (`recently_deleted`), so interleaving creates and replaces over a large run costs time
/// that grows with the number of files; all creates first keeps each one cheap.
#[derive(Debug)]
#[must_use = "a staged file is only written by commit"]
pub struct Staged {
    tmp: PathBuf,
    path: PathBuf,
    done: bool,
    /// Length and modification time the destination must still have at commit.
    unchanged: Option<(u64, Option<std::time::SystemTime>)>,
}

/// What [`Staged::if_unchanged_since`] compares: a file's length and modification time.
pub fn file_stamp(path: &Path) -> Option<(u64, Option<std::time::SystemTime>)> {
    fs::metadata(path)
        .ok()
        .map(|m| (m.len(), m.modified().ok()))
}

impl Staged {
    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Commits only if the destination still has this stamp (see [`file_stamp`]): a file
    /// another program rewrote after we read it is left alone rather than replaced by a
    /// version made from the old content.
    pub fn if_unchanged_since(mut self, stamp: (u64, Option<std::time::SystemTime>)) -> Self {
        self.unchanged = Some(stamp);
        self
    }

    /// Renames the file into place.
    pub fn commit(mut self) -> Result<(), FileError> {
        if let Some(stamp) = self.unchanged
            && file_stamp(&self.path) != Some(stamp)
        {
            return Err(FileError::new(
                &self.path,
                "changed while it was being evaluated, so it was left as it is: evaluate again",
            ));
        }
        self.done = true;
        fs::rename(&self.tmp, &self.path).map_err(|e| {
            let _ = fs::remove_file(&self.tmp);
            FileError::new(&self.path, format!("cannot be written ({e})"))
        })
    }
}

impl Staged {
    /// Puts the file in place only if the destination does not exist yet, complete (a hard
    /// link of the finished temporary file, which fails when the name is taken): `Ok(false)`
    /// when another writer got there first, whose file is then left as it is.
    pub fn commit_new(self) -> Result<bool, FileError> {
        match fs::hard_link(&self.tmp, &self.path) {
            Ok(()) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(FileError::new(
                &self.path,
                format!("cannot be created ({e}); the file system must support hard links"),
            )),
        }
        // Dropped here uncommitted: the temporary name is removed.
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Commits every staged file, several at a time, and returns the failures.
///
/// More threads than cores: replacing an existing file makes ext4 start writing the new
/// one out (`auto_da_alloc`), and much of that is spent waiting for the disk queue and the
/// journal rather than computing, so eight renames in flight finish sooner than two.
pub fn commit_all(staged: Vec<Staged>) -> Vec<FileError> {
    const IN_FLIGHT: usize = 8;
    let threads = staged.len().min(IN_FLIGHT);
    if threads <= 1 {
        return staged
            .into_iter()
            .filter_map(|w| w.commit().err())
            .collect();
    }
    // Same-named files together, so renames in flight are in different folders: a rename
    // holds its folder's lock while ext4 writes the new file out, and a second rename in
    // that folder would only wait for it.
    let mut staged = staged;
    staged.sort_by(|a, b| a.path.file_name().cmp(&b.path.file_name()));
    let queue = std::sync::Mutex::new(staged);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut errors = Vec::new();
                    loop {
                        let next = queue.lock().unwrap_or_else(|e| e.into_inner()).pop();
                        let Some(w) = next else { break errors };
                        errors.extend(w.commit().err());
                    }
                })
            })
            .collect();
        let mut errors: Vec<FileError> = workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect();
        // Reported in path order whichever thread met them.
        errors.sort_by(|a, b| a.path.cmp(&b.path));
        errors
    })
}

/// Writes `bytes` to a temporary file beside `path` (creating the folder); see [`Staged`].
pub fn stage(path: &Path, bytes: &[u8]) -> Result<Staged, FileError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(
        ".{name}.{}.{}.tmp-agrivln",
        std::process::id(),
        unique_suffix()
    ));
    // The folder usually exists: create it only when the file cannot be (one system call
    // per file saved, thousands in an evaluation).
    let created = match fs::File::create(&tmp) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            fs::create_dir_all(&dir)
                .map_err(|e| FileError::new(&dir, format!("cannot create folder ({e})")))?;
            fs::File::create(&tmp)
        }
        other => other,
    };
    let result = created.and_then(|mut f| {
        f.write_all(bytes)?;
        f.flush()
    });
    match result {
        Ok(()) => Ok(Staged {
            tmp,
            path: path.to_path_buf(),
            done: false,
            unchanged: None,
        }),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(FileError::new(path, format!("cannot be written ({e})")))
        }
    }
}

/// [`stage`], unless the file already holds exactly `bytes` (then `None`).
pub fn stage_if_changed(path: &Path, bytes: &[u8]) -> Result<Option<Staged>, FileError> {
    if let Ok(Some(old)) = read_optional_bytes(path, FileKind::Json)
        && old == bytes
    {
        return Ok(None);
    }
    stage(path, bytes).map(Some)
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

    #[test]
    fn refuses_what_is_not_a_regular_file_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("info.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.map(|s| s.success()).unwrap_or(false) {
            let e = read_bytes(&fifo, FileKind::Json).unwrap_err();
            assert!(e.what.contains("FIFO"), "{e}");
        }
        let e = read_bytes(dir.path(), FileKind::Json).unwrap_err();
        assert!(e.what.contains("a folder"), "{e}");
        let link = dir.path().join("frame_0'0.jpg");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = read_bytes(&link, FileKind::Jpeg).unwrap_err();
        assert!(e.what.contains("a device"), "{e}");
    }

    #[test]
    fn refuses_a_file_over_its_kind_limit_before_reading_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("user.txt");
        // Sparse: costs no disk, and reading it would allocate the whole size.
        fs::File::create(&p)
            .unwrap()
            .set_len(FileKind::Text.limit() + 1)
            .unwrap();
        let e = read_bytes(&p, FileKind::Text).unwrap_err();
        assert!(e.what.contains("over the 4 MiB limit"), "{e}");
        fs::write(&p, b"fine").unwrap();
        assert_eq!(read_bytes(&p, FileKind::Text).unwrap(), b"fine");
        assert_eq!(
            read_optional_bytes(&dir.path().join("absent"), FileKind::Text).unwrap(),
            None
        );
    }

    #[test]
    fn unreadable_is_worded_apart_from_missing() {
        // Root reads past chmod 000, so the wording is checked on the error itself.
        let denied = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        assert_eq!(io_what(&denied), "cannot be read: permission denied");
        let absent = std::io::Error::from(std::io::ErrorKind::NotFound);
        assert_eq!(io_what(&absent), "file not found");
    }

    #[test]
    fn knows_its_own_process_is_alive() {
        assert!(pid_alive(std::process::id()));
        assert!(!pid_alive(0));
        assert!(!host_name().is_empty());
    }

    #[test]
    fn staged_files_appear_only_on_commit() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/a.json");
        let files = |d: &Path| {
            let mut v: Vec<String> = fs::read_dir(d.join("sub"))
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        write_atomic(&p, b"old").unwrap();
        let s = stage(&p, b"new").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"old", "not replaced before commit");
        assert_eq!(s.path(), p);
        s.commit().unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new");
        assert_eq!(files(d.path()), vec!["a.json"], "no temporary file left");
        // Dropped without commit: the old file stays, the temporary one goes.
        drop(stage(&p, b"newer").unwrap());
        assert_eq!(fs::read(&p).unwrap(), b"new");
        assert_eq!(files(d.path()), vec!["a.json"]);
        // Guarded: not committed over a file changed since it was read.
        let stamp = file_stamp(&p).unwrap();
        let s = stage(&p, b"from the old content")
            .unwrap()
            .if_unchanged_since(stamp);
        std::thread::sleep(std::time::Duration::from_millis(10));
        fs::write(&p, b"written meanwhile by someone else").unwrap();
        assert!(s.commit().is_err());
        assert_eq!(fs::read(&p).unwrap(), b"written meanwhile by someone else");
        write_atomic(&p, b"new").unwrap();
        assert!(stage_if_changed(&p, b"new").unwrap().is_none());
        assert!(stage_if_changed(&p, b"other").unwrap().is_some());
        assert_eq!(files(d.path()), vec!["a.json"]);
    }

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
