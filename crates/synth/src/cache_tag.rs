//! The mark that makes a folder agrivln's cache: `CACHEDIR.TAG` at its root, as the Cache
//! Directory Tagging convention (<https://bford.info/cachedir/>) writes it, so backup tools
//! skip the folder too.
//!
//! The cache removes files only below a root that carries the mark (`agrivln cache clear`,
//! `cache trim`, eviction): a cache root set by mistake to a project's folder, which has no
//! mark, loses nothing. The mark is written when the cache makes its root. A root left by
//! an earlier version (no mark yet) is adopted, marked, when it holds nothing but the
//! cache's own layout: `ground-truth/` with recipe folders, `depth/` with folders named
//! after a model and a hash, and temporary files. Anything else there is
//! [`Standing::Foreign`].

use std::fs;
use std::path::{Path, PathBuf};

use agrivln_core::fsio::{self, FileError};

use super::cache_budget::GROUND_TRUTH_DIR;

/// The marker's file name at the cache root.
pub const MARKER: &str = "CACHEDIR.TAG";

/// Where ONNX estimates made ahead by `run --estimator PRESET` go below the cache root.
pub const ESTIMATES_DIR: &str = "depth";

/// The first line the convention requires.
const SIGNATURE: &str = "Signature: 8a477f597d28d172789f06886806bc55";

/// The marker's contents: the signature, then who wrote it.
pub fn marker_text() -> String {
    format!(
        "{SIGNATURE}\n# This file is a cache directory tag created by agrivln (its depth cache).\n# For information about cache directory tags, see https://bford.info/cachedir/\n"
    )
}

/// What a cache root is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Standing {
    /// Not there yet.
    Absent,
    /// Carries agrivln's marker.
    Marked,
    /// No marker, but nothing in it the cache did not make (an earlier version's cache, or
    /// an empty folder): safe to mark.
    Adoptable,
    /// No marker, and it holds something the cache does not make: what, as a phrase.
    Foreign(String),
}

/// Whether `root` is agrivln's cache (see the module docs). The root itself may be a link
/// (the user named it); nothing below it is followed.
pub fn standing(root: &Path) -> Standing {
    let meta = match fs::metadata(root) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return if fs::symlink_metadata(root).is_ok() {
                Standing::Foreign("is a link to nothing".into())
            } else {
                Standing::Absent
            };
        }
        Err(e) => return Standing::Foreign(format!("cannot be read ({e})")),
    };
    if !meta.is_dir() {
        return Standing::Foreign("is a file, not a folder".into());
    }
    let marker = root.join(MARKER);
    if fs::symlink_metadata(&marker).is_ok_and(|m| m.is_file()) {
        // The size is checked first: the marker is a few lines, never a reason to read much.
        let text = fsio::read_bytes(&marker, fsio::FileKind::Text).unwrap_or_default();
        let text = String::from_utf8_lossy(&text);
        if text.starts_with(SIGNATURE) && text.contains("agrivln") {
            return Standing::Marked;
        }
        return Standing::Foreign(format!(
            "holds a {MARKER} that agrivln did not write (another program's cache)"
        ));
    }
    let list = match fs::read_dir(root) {
        Ok(l) => l,
        Err(e) => return Standing::Foreign(format!("cannot be listed ({e})")),
    };
    for ent in list.flatten() {
        let name = ent.file_name().to_string_lossy().into_owned();
        let Ok(t) = ent.file_type() else { continue };
        let misfit = if is_temp(&name) {
            None
        } else if t.is_dir() && name == GROUND_TRUTH_DIR {
            misfit(&ent.path(), is_recipe_folder)
        } else if t.is_dir() && name == ESTIMATES_DIR {
            misfit(&ent.path(), is_estimate_folder)
        } else {
            Some(ent.path())
        };
        if let Some(p) = misfit {
            return Standing::Foreign(format!(
                "holds {}, which agrivln's cache does not make",
                p.display()
            ));
        }
    }
    Standing::Adoptable
}

fn is_temp(name: &str) -> bool {
    fsio::temp_owner(name).is_some()
}

/// The first entry of `dir` that is neither a temporary file nor a real folder whose name
/// `fits`; `dir` itself when it cannot be listed.
fn misfit(dir: &Path, fits: fn(&str) -> bool) -> Option<PathBuf> {
    let Ok(list) = fs::read_dir(dir) else {
        return Some(dir.to_path_buf());
    };
    list.flatten()
        .find(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            !(is_temp(&name) || (e.file_type().is_ok_and(|t| t.is_dir()) && fits(&name)))
        })
        .map(|e| e.path())
}

/// `{scene}-{complexity}-s{seed}-v{version}[-d]`, as `SynthSpec::cache_key` names it.
fn is_recipe_folder(name: &str) -> bool {
    let parts: Vec<&str> = name.split('-').collect();
    let numbered = |p: &&str, c: char| {
        p.strip_prefix(c)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    };
    parts.len() >= 4
        && parts.iter().any(|p| numbered(p, 's'))
        && parts.iter().any(|p| numbered(p, 'v'))
}

/// `{preset}-{model stem}-{16 hex digits}`, as `run --estimator PRESET` names it.
fn is_estimate_folder(name: &str) -> bool {
    name.rsplit_once('-').is_some_and(|(head, hash)| {
        !head.is_empty() && hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit())
    })
}

/// Writes the marker into `root`.
pub fn mark(root: &Path) -> Result<(), FileError> {
    fsio::write_atomic(&root.join(MARKER), marker_text().as_bytes())
}

/// For writers: makes the root with its marker when it is absent, marks an adoptable one,
/// and says whether the root is marked now (only then may the cache evict there). A root
/// that cannot be made or marked (a full disk) is written into all the same, unmarked.
pub fn prepare(root: &Path) -> bool {
    match standing(root) {
        Standing::Marked => true,
        Standing::Absent => fs::create_dir_all(root).is_ok() && mark(root).is_ok(),
        Standing::Adoptable => mark(root).is_ok(),
        Standing::Foreign(_) => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_caches_own_layout_is_adopted() {
        let d = tempfile::tempdir().unwrap();
        let root = d.path().join("cache");
        assert_eq!(standing(&root), Standing::Absent);
        assert!(prepare(&root));
        assert_eq!(standing(&root), Standing::Marked);
        let text = fs::read_to_string(root.join(MARKER)).unwrap();
        assert!(text.starts_with("Signature: 8a477f597d28d172789f06886806bc55\n"));

        // An earlier version's cache: its layout only.
        let old = d.path().join("old");
        fs::create_dir_all(old.join("ground-truth/garden-low-s1-v3/garden_1")).unwrap();
        fs::create_dir_all(old.join("depth/depth-pro-model-0123456789abcdef")).unwrap();
        fs::write(old.join(".x.npz.4194305.0.tmp-agrivln"), b"").unwrap();
        assert_eq!(standing(&old), Standing::Adoptable);
        // A project folder with a depth folder of its own.
        let project = d.path().join("project");
        fs::create_dir_all(project.join("depth/depth_pro/output")).unwrap();
        assert!(matches!(standing(&project), Standing::Foreign(w) if w.contains("depth_pro")));
        fs::create_dir_all(project.join("ground-truth")).unwrap();
        fs::remove_dir_all(project.join("depth")).unwrap();
        fs::write(project.join("ground-truth/photo.png"), b"").unwrap();
        assert!(matches!(standing(&project), Standing::Foreign(_)));
        assert!(!prepare(&project), "never marked");
        assert!(!project.join(MARKER).exists());
        // A link where ground-truth/ would be is not the cache's.
        let linked = d.path().join("linked");
        fs::create_dir_all(&linked).unwrap();
        std::os::unix::fs::symlink(&project, linked.join("ground-truth")).unwrap();
        assert!(matches!(standing(&linked), Standing::Foreign(_)));
        // Another program's tag.
        let other = d.path().join("other");
        fs::create_dir_all(&other).unwrap();
        fs::write(other.join(MARKER), format!("{SIGNATURE}\n# made by foo\n")).unwrap();
        assert!(matches!(standing(&other), Standing::Foreign(w) if w.contains("did not write")));
        assert!(is_recipe_folder("garden-low-s12-v3-d"));
        assert!(!is_recipe_folder("depth_pro"));
        assert!(!is_estimate_folder("depth-pro-x"));
    }
}
