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
/// limits are far above what a real file of the kind holds; they are listed in docs/limits.md.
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

/// A destination is replaced by renaming a new file over it: only a regular file (or
/// nothing) may be there. A FIFO or a device would be replaced by a plain file, and a link
/// would be replaced itself rather than the file it points to.
fn check_replaceable(path: &Path) -> Result<(), FileError> {
    match not_a_plain_file(path) {
        None => Ok(()),
        Some(what) => Err(FileError::new(
            path,
            format!("is {what}; agrivln writes only regular files: give another output path"),
        )),
    }
}

/// What stands at `path` when it is neither absent nor a regular file (the link itself is
/// looked at, not what it points to): `a folder`, `a symbolic link (…)`, … Writers whose
/// destination the user did not name (a cache entry, a lock) say what it is with this, as
/// the "give another output path" of [`write_atomic`] would send them to a flag they never
/// passed.
pub fn not_a_plain_file(path: &Path) -> Option<&'static str> {
    let t = fs::symlink_metadata(path).ok()?.file_type();
    (!t.is_file()).then(|| kind_of(&t))
}

/// What a file type is, in the words the messages use: `a folder`, `a file`, `a FIFO
/// (named pipe)`, …
pub fn kind_of(t: &fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_file() {
        "a file"
    } else if t.is_symlink() {
        "a symbolic link (replacing it would replace the link, not the file it points to)"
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
    }
}

/// Refuses anything but a regular file (after following links), saying what it is.
pub fn check_regular(path: &Path, meta: &fs::Metadata) -> Result<(), FileError> {
    let t = meta.file_type();
    if t.is_file() {
        return Ok(());
    }
    let what = kind_of(&t);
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
pub(crate) fn pid_alive(pid: u32) -> bool {
    pid != 0 && Path::new("/proc").join(pid.to_string()).exists()
}

/// This machine's host name, to tell whether a lock's holder is on this machine and to
/// record where an episode was run (crates/core/src/run/writer.rs).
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
pub(crate) fn parse_json<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, FileError> {
    // Most files are well formed: parse without tracking the path (it costs a third of the
    // time on large runs) and only parse again with it to describe an error.
    if let Ok(v) = serde_json::from_slice(bytes) {
        return Ok(v);
    }
    // Broken JSON is reported as such, before any complaint about its shape (a cut-off
    // `[` would otherwise read as "invalid type").
    if let Err(e) = serde_json::from_slice::<serde::de::IgnoredAny>(bytes) {
        return Err(FileError::new(path, describe_json_error(".", &e)));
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

/// How many times [`write_atomic_retrying`] starts again when its folder vanishes.
const VANISHED_TRIES: usize = 4;

/// [`write_atomic`] into a folder that other processes may empty or remove meanwhile (the
/// depth cache, pruned by `agrivln cache clear` and by eviction while runs read it): when
/// the folder, or the temporary file in it, is gone between creating it and the rename,
/// the folder is made again and the whole write retried, up to [`VANISHED_TRIES`] times.
pub fn write_atomic_retrying(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    check_replaceable(path)?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut last = None;
    for _ in 0..VANISHED_TRIES {
        let tmp = temp_name(path);
        let attempt = fs::create_dir_all(&dir)
            .and_then(|()| {
                let mut f = fs::File::create(&tmp)?;
                f.write_all(bytes)?;
                f.flush()
            })
            .and_then(|()| fs::rename(&tmp, path));
        match attempt {
            Ok(()) => return Ok(()),
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                if e.kind() != std::io::ErrorKind::NotFound {
                    return Err(FileError::new(path, format!("cannot be written ({e})")));
                }
                last = Some(e);
            }
        }
    }
    Err(FileError::new(
        path,
        format!(
            "cannot be written ({}): its folder was removed {VANISHED_TRIES} times while it was being written",
            last.map(|e| e.to_string()).unwrap_or_default()
        ),
    ))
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

    /// The temporary file, until it is committed.
    pub(crate) fn tmp_path(&self) -> &Path {
        &self.tmp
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
    pub(crate) fn commit_new(self) -> Result<bool, FileError> {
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

/// A group of staged files that must land in order (an episode's judges, then its
/// verdict): when one cannot be committed, the ones after it are dropped, so a later file
/// never appears without the earlier ones. Two renames cannot be atomic together; this
/// order is what makes the pair safe to re-check.
#[derive(Debug, Default)]
pub struct StagedGroup(pub Vec<Staged>);

/// A group that did not land whole.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupFailure {
    /// Why the first file that failed did not land.
    pub error: FileError,
    /// The files of the group renamed into place before it.
    pub committed: Vec<PathBuf>,
    /// The files after it, dropped (their destinations are as they were).
    pub dropped: Vec<PathBuf>,
}

impl StagedGroup {
    fn commit(self) -> Result<(), GroupFailure> {
        let mut committed = Vec::new();
        let mut rest = self.0.into_iter();
        while let Some(s) = rest.next() {
            let path = s.path.clone();
            if let Err(error) = s.commit() {
                // Dropping the rest removes their temporary files.
                let dropped = rest.map(|s| s.path.clone()).collect();
                return Err(GroupFailure {
                    error,
                    committed,
                    dropped,
                });
            }
            committed.push(path);
        }
        Ok(())
    }
}

/// Commits every group, several at a time, and returns the groups that did not land whole.
///
/// More threads than cores: replacing an existing file makes ext4 start writing the new
/// one out (`auto_da_alloc`), and much of that is spent waiting for the disk queue and the
/// journal rather than computing, so eight renames in flight finish sooner than two. A
/// group is one folder and is committed by one thread, so renames in flight are in
/// different folders: a rename holds its folder's lock while ext4 writes the new file out,
/// and a second rename in that folder would only wait for it.
pub fn commit_groups(groups: Vec<StagedGroup>) -> Vec<GroupFailure> {
    const IN_FLIGHT: usize = 8;
    let mut groups: Vec<StagedGroup> = groups.into_iter().filter(|g| !g.0.is_empty()).collect();
    let threads = groups.len().min(IN_FLIGHT);
    if threads <= 1 {
        return groups
            .into_iter()
            .filter_map(|g| g.commit().err())
            .collect();
    }
    groups.reverse();
    let queue = std::sync::Mutex::new(groups);
    std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut failures = Vec::new();
                    loop {
                        let next = queue.lock().unwrap_or_else(|e| e.into_inner()).pop();
                        let Some(g) = next else { break failures };
                        failures.extend(g.commit().err());
                    }
                })
            })
            .collect();
        let mut failures: Vec<GroupFailure> = workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect();
        // Reported in path order whichever thread met them.
        failures.sort_by(|a, b| a.error.path.cmp(&b.error.path));
        failures
    })
}

/// Writes `bytes` to a temporary file beside `path` (creating the folder); see [`Staged`].
pub fn stage(path: &Path, bytes: &[u8]) -> Result<Staged, FileError> {
    check_replaceable(path)?;
    let tmp = temp_name(path);
    let dir = tmp.parent().map(Path::to_path_buf).unwrap_or_default();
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
pub(crate) fn stage_if_changed(path: &Path, bytes: &[u8]) -> Result<Option<Staged>, FileError> {
    if let Ok(Some(old)) = read_optional_bytes(path, FileKind::Json)
        && old == bytes
    {
        return Ok(None);
    }
    stage(path, bytes).map(Some)
}

/// How every temporary name agrivln writes ends (see [`temp_name`]).
pub(crate) const TEMP_SUFFIX: &str = ".tmp-agrivln";

/// A temporary name beside `path`: `.{name}.{pid}.{n}.tmp-agrivln`. The process id lets a
/// later command tell a dead writer's leftover from a file still being written.
pub fn temp_name(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir.join(format!(
        ".{name}.{}.{}{TEMP_SUFFIX}",
        std::process::id(),
        unique_suffix()
    ))
}

/// The process that wrote the temporary file or folder named `file_name`, or `None` when
/// the name is not one of ours.
pub fn temp_owner(file_name: &str) -> Option<u32> {
    let stem = file_name.strip_prefix('.')?.strip_suffix(TEMP_SUFFIX)?;
    let mut parts = stem.rsplitn(3, '.');
    let n = parts.next()?;
    let pid = parts.next()?;
    let name = parts.next()?;
    if name.is_empty() || n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Temporary files (or folders) left in one folder by agrivln processes that no longer
/// run: a SIGKILL or a power cut between writing and renaming leaves them behind.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Leftovers {
    /// Each leftover with its size in bytes (a folder: the files in it).
    pub items: Vec<(PathBuf, u64)>,
}

impl Leftovers {
    /// Bytes they hold.
    pub fn bytes(&self) -> u64 {
        self.items.iter().map(|(_, b)| b).sum()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Adds another folder's findings.
    pub fn extend(&mut self, other: Leftovers) {
        self.items.extend(other.items);
    }

    /// "3 temporary files (1.2 MiB)", for messages.
    pub fn describe(&self) -> String {
        let n = self.items.len();
        format!(
            "{n} temporary file{} ({})",
            if n == 1 { "" } else { "s" },
            human_bytes(self.bytes())
        )
    }
}

/// Sizes for people: `512 B`, `3.4 KiB`, `16.5 MiB`, `6.1 GiB`.
pub fn human_bytes(b: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if b < 1024 {
        return format!("{b} B");
    }
    let mut v = b as f64 / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// The leftovers of dead writers directly inside `dir` (not below it). A missing or
/// unreadable folder has none. Files of running processes, this one included, are not
/// leftovers: they are still being written.
pub fn stale_temps(dir: &Path) -> Leftovers {
    let mut found = Leftovers::default();
    let Ok(entries) = fs::read_dir(dir) else {
        return found;
    };
    for ent in entries.flatten() {
        let name = ent.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else {
            continue;
        };
        if pid == std::process::id() || pid_alive(pid) {
            continue;
        }
        let path = ent.path();
        let size = match ent.file_type() {
            Ok(t) if t.is_dir() => tree_size(&path),
            _ => ent.metadata().map(|m| m.len()).unwrap_or(0),
        };
        found.items.push((path, size));
    }
    found.items.sort();
    found
}

/// Removes the leftovers of dead writers directly inside `dir` and returns what went.
/// Commands call it on each folder they write into; a leftover that cannot be removed
/// (another process removed it first, no permission) is skipped.
pub fn sweep_stale_temps(dir: &Path) -> Leftovers {
    let mut found = stale_temps(dir);
    found.items.retain(|(path, _)| {
        let removed = match fs::symlink_metadata(path) {
            Ok(m) if m.is_dir() => fs::remove_dir_all(path),
            Ok(_) => fs::remove_file(path),
            Err(e) => Err(e),
        };
        removed.is_ok()
    });
    found
}

/// [`sweep_stale_temps`] on `root` and each folder directly inside it (a run folder and
/// its episode folders, a dataset and its episodes).
pub fn sweep_stale_temps_below(root: &Path) -> Leftovers {
    let mut found = sweep_stale_temps(root);
    if let Ok(entries) = fs::read_dir(root) {
        for ent in entries.flatten() {
            if ent.file_type().is_ok_and(|t| t.is_dir()) {
                found.extend(sweep_stale_temps(&ent.path()));
            }
        }
    }
    found
}

/// Puts the folder `tmp` (filled under a [`temp_name`]) in place of `dir`: a reader or a
/// crash sees the old folder or the new one, never a half-written one. An old `dir` is
/// first moved aside under a temporary name and removed afterwards (a kill in between
/// leaves it as a leftover that [`sweep_stale_temps`] removes).
pub fn replace_dir(tmp: &Path, dir: &Path) -> Result<(), FileError> {
    let old = match fs::symlink_metadata(dir) {
        Ok(_) => {
            let aside = temp_name(dir);
            fs::rename(dir, &aside)
                .map_err(|e| FileError::new(dir, format!("cannot be replaced ({e})")))?;
            Some(aside)
        }
        Err(_) => None,
    };
    fs::rename(tmp, dir).map_err(|e| FileError::new(dir, format!("cannot be written ({e})")))?;
    if let Some(old) = old {
        let _ = fs::remove_dir_all(&old).or_else(|_| fs::remove_file(&old));
    }
    Ok(())
}

/// Bytes in the regular files below `dir` (links are not followed).
pub(crate) fn tree_size(dir: &Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = fs::read_dir(&d) else {
            continue;
        };
        for ent in entries.flatten() {
            match ent.file_type() {
                Ok(t) if t.is_dir() => stack.push(ent.path()),
                Ok(t) if t.is_file() => total += ent.metadata().map(|m| m.len()).unwrap_or(0),
                _ => {}
            }
        }
    }
    total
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

/// JSON text with the given indent and a trailing newline. Floats are written as Python's
/// `json.dump` writes them (`1e-09`, `1e+16`; see [`crate::pyfloat::repr`]), so a file the
/// reference would write comes out the same.
pub fn to_json_bytes<T: Serialize + ?Sized>(value: &T, indent: usize) -> Vec<u8> {
    let pad = vec![b' '; indent];
    let fmt = PyFloats(serde_json::ser::PrettyFormatter::with_indent(&pad));
    let mut out = Vec::with_capacity(4096);
    let mut ser = serde_json::Serializer::with_formatter(&mut out, fmt);
    // Serialising our own types into a Vec cannot fail: every map key is a string.
    value
        .serialize(&mut ser)
        .expect("JSON serialisation of an in-memory value");
    out.push(b'\n');
    out
}

/// A JSON formatter writing floats with Python's `repr` and everything else as `F` does.
/// serde_json's own float text (`1e-9`, `1e16`) is the same number but not the same bytes
/// as the reference's files. Non-finite floats never reach it: serde_json writes them as
/// `null` before asking the formatter.
struct PyFloats<F>(F);

impl<F: serde_json::ser::Formatter> serde_json::ser::Formatter for PyFloats<F> {
    fn write_f64<W: ?Sized + std::io::Write>(
        &mut self,
        writer: &mut W,
        value: f64,
    ) -> std::io::Result<()> {
        writer.write_all(crate::pyfloat::repr(value).as_bytes())
    }

    fn write_f32<W: ?Sized + std::io::Write>(
        &mut self,
        writer: &mut W,
        value: f32,
    ) -> std::io::Result<()> {
        // Python has no f32: its float of the same value.
        self.write_f64(writer, f64::from(value))
    }

    fn begin_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_array(w)
    }

    fn end_array<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_array(w)
    }

    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.0.begin_array_value(w, first)
    }

    fn end_array_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_array_value(w)
    }

    fn begin_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_object(w)
    }

    fn end_object<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_object(w)
    }

    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        self.0.begin_object_key(w, first)
    }

    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.begin_object_value(w)
    }

    fn end_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.0.end_object_value(w)
    }
}

/// A short hash of a text (64-bit FNV-1a), written `fnv1a64:` + 16 hex digits: enough to
/// tell that a prompt changed, not meant to resist tampering.
pub fn text_hash(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::FileTypeExt;

    #[test]
    fn floats_are_written_as_python_writes_them() {
        let v = serde_json::json!({"a": 1e-9, "b": 1e16, "c": 5.0, "d": 5, "e": [0.1, -0.0]});
        let text = String::from_utf8(to_json_bytes(&v, 3)).unwrap();
        assert_eq!(
            text,
            "{\n   \"a\": 1e-09,\n   \"b\": 1e+16,\n   \"c\": 5.0,\n   \"d\": 5,\n   \"e\": [\n      0.1,\n      -0.0\n   ]\n}\n"
        );
    }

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
    fn broken_json_is_a_syntax_error_whatever_type_was_expected() {
        let e = parse_json::<Vec<u32>>(Path::new("label.json"), b"{").unwrap_err();
        assert!(e.what.starts_with("malformed JSON at line 1"), "{e}");
        let e = parse_json::<Vec<u32>>(Path::new("label.json"), b"{}").unwrap_err();
        assert!(!e.what.contains("malformed"), "{e}");
    }

    #[test]
    fn never_replaces_what_is_not_a_regular_file() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("out.png");
        if std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success())
        {
            let e = write_atomic(&fifo, b"png").unwrap_err();
            assert!(e.what.contains("a FIFO"), "{e}");
            assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        }
        let target = dir.path().join("target.png");
        fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.png");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = write_atomic(&link, b"new").unwrap_err();
        assert!(e.what.contains("symbolic link"), "{e}");
        assert_eq!(fs::read(&target).unwrap(), b"old");
        let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
        assert!(e.what.contains("a device"), "{e}");
        write_atomic(&target, b"new").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"new");
    }

    #[test]
    fn a_retried_write_makes_its_folder_again_and_says_what_is_in_the_way() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("gone/again/frame_0'0.npz");
        write_atomic_retrying(&p, b"one").unwrap();
        fs::remove_dir_all(d.path().join("gone")).unwrap();
        write_atomic_retrying(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        assert!(stale_temps(p.parent().unwrap()).is_empty());
        fs::remove_file(&p).unwrap();
        fs::create_dir(&p).unwrap();
        assert_eq!(not_a_plain_file(&p), Some("a folder"));
        assert!(write_atomic_retrying(&p, b"x").is_err());
        // A file where a folder should be is no vanished folder: one try, one error.
        let blocked = d.path().join("file");
        fs::write(&blocked, b"mine").unwrap();
        let e = write_atomic_retrying(&blocked.join("x.npz"), b"x").unwrap_err();
        assert!(e.what.starts_with("cannot be written ("), "{e}");
        assert!(!e.what.contains("removed"), "{e}");
        assert_eq!(not_a_plain_file(&blocked), None);
        assert_eq!(not_a_plain_file(&d.path().join("absent")), None);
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

    #[test]
    fn temporary_names_carry_their_writer() {
        let t = temp_name(Path::new("run/farm_1/predict.json"));
        let name = t.file_name().unwrap().to_str().unwrap();
        assert_eq!(temp_owner(name), Some(std::process::id()));
        assert_eq!(t.parent(), Some(Path::new("run/farm_1")));
        assert_eq!(temp_owner(".frame_0'2.jpg.77.3.tmp-agrivln"), Some(77));
        for other in [
            "predict.json",
            ".predict.json.tmp-agrivln",
            "..77.3.tmp-agrivln",
            ".a.x.3.tmp-agrivln",
            ".a.77.3.tmp-other",
        ] {
            assert_eq!(temp_owner(other), None, "{other}");
        }
    }

    #[test]
    fn sweeping_removes_only_dead_writers_leftovers() {
        let d = tempfile::tempdir().unwrap();
        let dead = d.path().join(".predict.json.4194305.0.tmp-agrivln");
        fs::write(&dead, b"12345").unwrap();
        let dead_dir = d.path().join(".farm_1.4194305.1.tmp-agrivln");
        fs::create_dir_all(dead_dir.join("frames")).unwrap();
        fs::write(dead_dir.join("frames/a.jpg"), b"123").unwrap();
        let mine = stage(&d.path().join("log.json"), b"x").unwrap();
        fs::write(d.path().join("keep.json"), b"x").unwrap();
        let found = stale_temps(d.path());
        assert_eq!(found.items.len(), 2);
        assert_eq!(found.bytes(), 8);
        assert_eq!(found.describe(), "2 temporary files (8 B)");
        let swept = sweep_stale_temps(d.path());
        assert_eq!(swept, found);
        assert!(!dead.exists() && !dead_dir.exists());
        assert!(d.path().join("keep.json").exists());
        mine.commit().unwrap();
        assert_eq!(fs::read(d.path().join("log.json")).unwrap(), b"x");
        assert!(sweep_stale_temps(&d.path().join("absent")).is_empty());
        assert_eq!(human_bytes(16_500_000), "15.7 MiB");
    }

    #[test]
    fn a_group_stops_at_its_first_failure() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("e/predict.json");
        let b = d.path().join("e/evaluate.json");
        write_atomic(&a, b"old").unwrap();
        let stamp = file_stamp(&a).unwrap();
        let first = stage(&a, b"new").unwrap().if_unchanged_since(stamp);
        let second = stage(&b, b"verdict").unwrap();
        std::thread::sleep(std::time::Duration::from_millis(10));
        fs::write(&a, b"changed meanwhile").unwrap();
        let failures = commit_groups(vec![StagedGroup(vec![first, second])]);
        assert_eq!(failures.len(), 1);
        assert_eq!(failures[0].error.path, a);
        assert!(failures[0].committed.is_empty());
        assert_eq!(failures[0].dropped, vec![b.clone()]);
        assert!(!b.exists(), "the later file is dropped");
        let groups = (0..20)
            .map(|i| {
                let p = d.path().join(format!("g{i}/x.json"));
                StagedGroup(vec![stage(&p, b"1").unwrap(), stage(&p, b"2").unwrap()])
            })
            .collect();
        assert!(commit_groups(groups).is_empty());
        assert_eq!(
            fs::read(d.path().join("g7/x.json")).unwrap(),
            b"2",
            "in order"
        );
        assert!(stale_temps(&d.path().join("e")).is_empty());
    }

    #[test]
    fn a_folder_is_replaced_whole() {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("farm_1");
        write_atomic(&dir.join("old.json"), b"1").unwrap();
        let tmp = temp_name(&dir);
        write_atomic(&tmp.join("new.json"), b"2").unwrap();
        replace_dir(&tmp, &dir).unwrap();
        assert!(dir.join("new.json").exists() && !dir.join("old.json").exists());
        let names: Vec<_> = fs::read_dir(d.path()).unwrap().flatten().collect();
        assert_eq!(names.len(), 1);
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

    /// A write is a new file renamed over the old one, never the old file rewritten: a
    /// second name of the old file (a hard link, or a reader's open handle) keeps the old
    /// bytes whole, which a write in place would change under it.
    #[test]
    fn every_atomic_writer_replaces_the_file_instead_of_rewriting_it() {
        use std::io::Read;
        use std::os::unix::fs::MetadataExt;
        let dir = tempfile::tempdir().unwrap();
        type Writer = fn(&Path, &[u8]) -> Result<(), FileError>;
        let writers: [(&str, Writer); 3] = [
            ("write_atomic", write_atomic),
            ("write_atomic_retrying", write_atomic_retrying),
            ("stage + commit", |p, b| stage(p, b)?.commit()),
        ];
        for (name, write) in writers {
            let p = dir.path().join(format!("{}.json", name.replace(' ', "_")));
            let twin = dir.path().join(format!("{}.twin", name.replace(' ', "_")));
            write(&p, b"old contents").unwrap();
            fs::hard_link(&p, &twin).unwrap();
            let mut open = fs::File::open(&p).unwrap();
            let before = fs::metadata(&p).unwrap().ino();
            write(&p, b"new").unwrap();
            assert_eq!(fs::read(&p).unwrap(), b"new", "{name}");
            assert_eq!(
                fs::read(&twin).unwrap(),
                b"old contents",
                "{name}: written in place"
            );
            let mut seen = String::new();
            open.read_to_string(&mut seen).unwrap();
            assert_eq!(seen, "old contents", "{name}: a reader saw the file change");
            assert_ne!(fs::metadata(&p).unwrap().ino(), before, "{name}");
        }
    }
}
