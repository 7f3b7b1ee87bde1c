//! The size budget of the ground-truth depth cache: files are evicted least recently used
//! first once the cache outgrows it (each frame is about 0.9 MB, a whole benchmark's worth
//! tens of GB).
//!
//! Only `{root}/ground-truth/` is budgeted: it is re-rendered on demand in a fraction of a
//! second a frame (docs/commands.md, "`agrivln cache`", gives the bench). ONNX estimates (`{root}/depth/`, from `run --estimator PRESET`) cost minutes to
//! hours to recompute, so they are never evicted; `agrivln cache info` shows them apart.
//!
//! Recency is the file's modification time, set again on every read ([`touch`]): access
//! times are not kept on most mounts (relatime, noatime). A reader that loses a file to
//! eviction renders it again (see `GroundTruth::depth`), and a file open for reading stays
//! readable after it is removed, so evicting under another process is safe; a writer whose
//! folder is removed meanwhile makes it again (`fsio::write_atomic_retrying`).
//!
//! Eviction removes only the cache's own files (`.npz`, `.png`), never follows a link, and
//! runs only below a root marked as the cache (`cache_tag`).

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use std::time::SystemTime;

/// The budget when none is set: room for about 4,500 frames (a fifth of the benchmark).
pub const DEFAULT_BUDGET: u64 = 4 << 30;

/// The environment variable that sets the budget.
pub const ENV: &str = "AGRIVLN_CACHE_MAX";

/// Where the ground-truth files live below the cache root.
pub const GROUND_TRUTH_DIR: &str = "ground-truth";

/// Eviction goes down to this share of the budget, so a full cache is not scanned again
/// at every frame written.
const LOW_WATER: f64 = 0.9;

static OVERRIDE: OnceLock<u64> = OnceLock::new();

/// Parses a size such as `4G`, `500M`, `1.5GiB`, `2048K` or `1000000` (bytes); the units
/// are powers of 1024.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let unit = unit.trim().to_ascii_uppercase();
    let shift = match unit.trim_end_matches("IB").trim_end_matches('B') {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        "T" => 40,
        _ => return Err(size_error(s)),
    };
    let value: f64 = num.parse().map_err(|_| size_error(s))?;
    let bytes = value * (1u64 << shift) as f64;
    if !bytes.is_finite() || bytes < 0.0 || bytes > u64::MAX as f64 / 2.0 {
        return Err(size_error(s));
    }
    Ok(bytes as u64)
}

fn size_error(s: &str) -> String {
    format!("{s:?} is not a size: write it like 4G, 500M or 2048K (powers of 1024)")
}

/// Sets the budget for this process (the `--cache-max` flag), over [`ENV`].
pub fn set_budget(bytes: u64) {
    let _ = OVERRIDE.set(bytes);
}

/// Whether `--cache-max` set the budget.
pub fn overridden() -> bool {
    OVERRIDE.get().is_some()
}

/// The budget: `--cache-max`, else [`ENV`], else [`DEFAULT_BUDGET`]; a bad [`ENV`] is an
/// error naming it.
pub fn budget() -> Result<u64, String> {
    if let Some(&b) = OVERRIDE.get() {
        return Ok(b);
    }
    match std::env::var(ENV) {
        Ok(v) if !v.trim().is_empty() => parse_size(&v).map_err(|e| format!("{ENV}: {e}")),
        _ => Ok(DEFAULT_BUDGET),
    }
}

/// Marks a cached file as just used (its modification time, see the module docs). A file
/// gone meanwhile is no error.
pub(crate) fn touch(path: &Path) {
    if let Ok(f) = fs::OpenOptions::new().write(true).open(path) {
        let _ = f.set_modified(SystemTime::now());
    }
}

/// One cached file.
#[derive(Debug, Clone)]
struct Entry {
    path: PathBuf,
    size: u64,
    used: SystemTime,
}

/// Whether a file below `ground-truth/` is one the cache writes there (depth arrays and
/// label maps): eviction removes nothing else, whoever put it there.
pub fn is_cached_file(name: &str) -> bool {
    !name.starts_with('.') && (name.ends_with(".npz") || name.ends_with(".png"))
}

/// The depth files below `dir` (temporary files of writers in progress are not counted).
/// Links are never followed, `dir` itself included: what one points to is not the cache's.
fn entries(dir: &Path) -> Vec<Entry> {
    let mut out = Vec::new();
    if !fs::symlink_metadata(dir).is_ok_and(|m| m.is_dir()) {
        return out;
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(list) = fs::read_dir(&d) else { continue };
        for ent in list.flatten() {
            let Ok(t) = ent.file_type() else { continue };
            if t.is_dir() {
                stack.push(ent.path());
            } else if t.is_file()
                && is_cached_file(&ent.file_name().to_string_lossy())
                && let Ok(m) = ent.metadata()
            {
                out.push(Entry {
                    path: ent.path(),
                    size: m.len(),
                    used: m.modified().unwrap_or(SystemTime::UNIX_EPOCH),
                });
            }
        }
    }
    out
}

/// What a trim did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Trimmed {
    /// Files removed.
    pub files: usize,
    /// Bytes they held.
    pub freed: u64,
    /// Bytes left.
    pub left: u64,
}

/// Removes the least recently used files below `dir` until at most `target` bytes remain.
/// Only the cache's own files go (see [`entries`]); callers check that the cache root is
/// marked (`cache_tag`) before trimming.
pub fn trim(dir: &Path, target: u64) -> Trimmed {
    let mut all = entries(dir);
    let mut total: u64 = all.iter().map(|e| e.size).sum();
    let mut done = Trimmed::default();
    if total > target {
        all.sort_by(|a, b| a.used.cmp(&b.used).then_with(|| a.path.cmp(&b.path)));
        for e in all {
            if total <= target {
                break;
            }
            // Another process may have removed it first: then it is gone all the same.
            match fs::remove_file(&e.path) {
                Ok(()) => {
                    done.files += 1;
                    done.freed += e.size;
                    total -= e.size;
                }
                Err(err) if err.kind() == std::io::ErrorKind::NotFound => total -= e.size,
                Err(_) => {}
            }
            if let Some(parent) = e.path.parent() {
                // Only succeeds once the episode's folder is empty.
                let _ = fs::remove_dir(parent);
            }
        }
    }
    done.left = total;
    done
}

/// Bytes and files of the cache below `dir` (links not followed).
pub fn usage(dir: &Path) -> (u64, usize) {
    let all = entries(dir);
    (all.iter().map(|e| e.size).sum(), all.len())
}

/// What this process believes each budgeted folder holds, so a write costs no scan; the
/// folder is scanned once, on the first write, and again at each eviction.
static HELD: Mutex<Option<HashMap<PathBuf, u64>>> = Mutex::new(None);

/// Accounts for `added` bytes just written below `dir` and evicts down to the low-water
/// mark once the budget is passed.
pub(crate) fn after_write(dir: &Path, added: u64, budget: u64) {
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    let map = held.get_or_insert_with(HashMap::new);
    let total = match map.get_mut(dir) {
        Some(t) => {
            *t += added;
            *t
        }
        None => {
            let (t, _) = usage(dir);
            map.insert(dir.to_path_buf(), t);
            t
        }
    };
    if total > budget {
        let left = trim(dir, (budget as f64 * LOW_WATER) as u64).left;
        map.insert(dir.to_path_buf(), left);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn sizes_read_like_people_write_them() {
        assert_eq!(parse_size("4G"), Ok(4 << 30));
        assert_eq!(parse_size("500M"), Ok(500 << 20));
        assert_eq!(parse_size("500mb"), Ok(500 << 20));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size(" 2048K "), Ok(2 << 20));
        assert_eq!(parse_size("1000"), Ok(1000));
        assert_eq!(parse_size("0"), Ok(0));
        for bad in ["", "G", "4X", "-1G", "4 G B", "1e9", "99999999999T", "four"] {
            let e = parse_size(bad).unwrap_err();
            assert!(e.contains("is not a size"), "{bad}: {e}");
        }
    }

    #[test]
    fn the_least_recently_used_go_first() {
        let d = tempfile::tempdir().unwrap();
        let base = SystemTime::now() - Duration::from_secs(1000);
        for (i, name) in ["a/1.npz", "a/2.npz", "b/3.npz", "b/4.npz"]
            .iter()
            .enumerate()
        {
            let p = d.path().join(name);
            fs::create_dir_all(p.parent().unwrap()).unwrap();
            fs::write(&p, vec![0u8; 100]).unwrap();
            let f = fs::File::options().write(true).open(&p).unwrap();
            f.set_modified(base + Duration::from_secs(i as u64 * 10))
                .unwrap();
        }
        fs::write(d.path().join("b/.4.npz.1.0.tmp-agrivln"), [0u8; 500]).unwrap();
        // Neither a file the cache did not write nor what a link points to is counted or
        // evicted.
        fs::write(d.path().join("b/notes.txt"), [0u8; 900]).unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        fs::write(elsewhere.path().join("photo.png"), [0u8; 900]).unwrap();
        std::os::unix::fs::symlink(elsewhere.path(), d.path().join("pictures")).unwrap();
        std::os::unix::fs::symlink(elsewhere.path().join("photo.png"), d.path().join("a/0.npz"))
            .unwrap();
        assert_eq!(usage(&d.path().join("pictures")), (0, 0));
        // Reading 1 makes it the most recent: 2 and 3 go.
        touch(&d.path().join("a/1.npz"));
        let t = trim(d.path(), 250);
        assert_eq!((t.files, t.freed, t.left), (2, 200, 200));
        assert!(d.path().join("a/1.npz").exists() && d.path().join("b/4.npz").exists());
        assert!(!d.path().join("a/2.npz").exists() && !d.path().join("b/3.npz").exists());
        assert_eq!(usage(d.path()), (200, 2));
        // Within the budget nothing goes.
        assert_eq!(trim(d.path(), 200).files, 0);
        assert_eq!(trim(d.path(), 0).files, 2);
        assert!(d.path().join("b/notes.txt").exists());
        assert!(elsewhere.path().join("photo.png").exists());
        assert_eq!(trim(&d.path().join("pictures"), 0).files, 0);
        assert!(elsewhere.path().join("photo.png").exists());
        touch(&d.path().join("gone.npz"));
    }
}
