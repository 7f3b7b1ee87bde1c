//! The folders one run's episodes are read from: a run folder, or the folders that the
//! shards of one run wrote separately (`agrivln run --shard K/N --out` each into its own),
//! merged by `agrivln eval --merge` into one run with each episode taken from one folder.
//!
//! Merging refuses folders that are not shards of one run: their run.json files must agree
//! on what makes results differ (the fields `agrivln run` compares before continuing a
//! folder, crates/core/src/run/manifest.rs), and an episode found in several folders must
//! not have two ended copies with different predictions.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::dir::{RunDir, names};
use super::manifest::RunManifest;
use super::status::RunStatus;
use super::unfinished::unfinished;
use crate::episode::EpisodeId;
use crate::fsio::{self, FileKind};
use crate::problem::Problem;

/// A run as its episodes are read.
#[derive(Debug, Clone)]
pub struct Shards {
    /// The folders, in the order given (never empty).
    pub folders: Vec<RunDir>,
    /// The run's name: the folder's, or for merged folders what their names share and how
    /// many there are (`mde-matrix (3 folders)`).
    pub name: String,
    /// Read with [`Shards::merge`].
    pub merged: bool,
    /// Each episode folder, sorted by id, with the index in `folders` of the copy read.
    episodes: Vec<(EpisodeId, usize)>,
    /// Folders skipped for their names.
    pub warnings: Vec<Problem>,
    /// Episodes found in more than one folder, each with which copy is read and why.
    pub duplicates: Vec<(EpisodeId, String)>,
}

impl Shards {
    /// One run folder as it is.
    pub fn one(run: RunDir) -> Shards {
        let (ids, warnings) = run.episodes();
        Shards {
            name: run.name.clone(),
            folders: vec![run],
            merged: false,
            episodes: ids.into_iter().map(|id| (id, 0)).collect(),
            warnings,
            duplicates: Vec::new(),
        }
    }

    /// The folders `roots` as shards of one run. Refused, in one sentence naming the two
    /// folders and what differs, when their run.json files disagree (or some have one and
    /// others none), or when an episode has two ended copies whose predictions differ.
    /// Of an episode in several folders the copy that ended is read (its identical copies
    /// are fine); when none has ended, the one with the most steps, so that the episode is
    /// named as not ended.
    pub fn merge(roots: &[PathBuf]) -> anyhow::Result<Shards> {
        if roots.is_empty() {
            anyhow::bail!("--merge needs the shard folders to merge: pass each with --run");
        }
        let folders: Vec<RunDir> = roots
            .iter()
            .map(|r| RunDir::open(r))
            .collect::<Result<_, _>>()?;
        agree(&folders)?;
        let mut found: BTreeMap<EpisodeId, Vec<usize>> = BTreeMap::new();
        let mut warnings = Vec::new();
        for (i, f) in folders.iter().enumerate() {
            let (ids, w) = f.episodes();
            warnings.extend(w);
            for id in ids {
                found.entry(id).or_default().push(i);
            }
        }
        let mut episodes = Vec::with_capacity(found.len());
        let mut duplicates = Vec::new();
        for (id, copies) in found {
            let taken = match copies.as_slice() {
                [only] => *only,
                _ => {
                    let (i, why) = pick(&folders, id, &copies)?;
                    duplicates.push((id, why));
                    i
                }
            };
            episodes.push((id, taken));
        }
        Ok(Shards {
            name: merged_name(&folders),
            folders,
            merged: true,
            episodes,
            warnings,
            duplicates,
        })
    }

    /// Every episode folder's id, sorted.
    pub fn ids(&self) -> Vec<EpisodeId> {
        self.episodes.iter().map(|(id, _)| *id).collect()
    }

    /// The folder whose copy of episode `id` is read, if any holds it.
    pub fn folder(&self, id: EpisodeId) -> Option<&RunDir> {
        let i = self.episodes.binary_search_by_key(&id, |(e, _)| *e).ok()?;
        self.folders.get(self.episodes[i].1)
    }

    /// The episode folder read for `id`, if any holds it.
    pub fn episode_dir(&self, id: EpisodeId) -> Option<PathBuf> {
        self.folder(id).map(|f| f.episode_dir(id))
    }

    /// [`unfinished`] for each of `ids` the run holds, in the order of `ids` (read in
    /// parallel: one lock and one status file per episode of a large run); of merged
    /// folders each line starts with the folder the episode is read from.
    pub fn unfinished(&self, ids: &[EpisodeId]) -> Vec<String> {
        use rayon::prelude::*;
        ids.par_iter()
            .filter_map(|&id| {
                let folder = self.folder(id)?;
                let line = unfinished(&folder.episode_dir(id))?;
                Some(if self.merged {
                    format!("{}/{line}", folder.root.display())
                } else {
                    line
                })
            })
            .collect()
    }

    /// How messages name the run: its folder, or the merged run's name.
    pub fn label(&self) -> String {
        if self.merged {
            self.name.clone()
        } else {
            self.folders[0].root.display().to_string()
        }
    }
}

/// Refuses folders whose run.json files say they are not one run's shards.
fn agree(folders: &[RunDir]) -> anyhow::Result<()> {
    let manifests: Vec<Option<RunManifest>> = folders
        .iter()
        .map(|f| RunManifest::load(&f.root))
        .collect::<Result<_, _>>()?;
    let with = manifests.iter().position(Option::is_some);
    let without = manifests.iter().position(Option::is_none);
    if let (Some(a), Some(b)) = (with, without) {
        anyhow::bail!(
            "{} has a run.json and {} has none, so nothing says they are shards of one run: --merge takes folders that all have run.json (each written by `agrivln run`) or none (the reference tools write none); merge folders of one kind",
            folders[a].root.display(),
            folders[b].root.display()
        );
    }
    let Some(Some(first)) = manifests.first() else {
        return Ok(());
    };
    let first_name = folders[0].root.display().to_string();
    for (f, m) in folders.iter().zip(&manifests).skip(1) {
        let Some(m) = m else { continue };
        let name = f.root.display().to_string();
        let diff = first.differences_as(m, &first_name, &name);
        if !diff.is_empty() {
            anyhow::bail!(
                "{first_name} and {name} are not shards of one run: their run.json files differ in {}; merge only the folders that one run's shards wrote (`agrivln run --shard K/N` with the same settings)",
                diff.join("; ")
            );
        }
    }
    Ok(())
}

/// Which of the folders `copies` holding episode `id` is read, and why.
fn pick(folders: &[RunDir], id: EpisodeId, copies: &[usize]) -> anyhow::Result<(usize, String)> {
    let dir = |i: usize| folders[i].episode_dir(id);
    let shown = |i: usize| folders[i].root.display().to_string();
    let all = copies
        .iter()
        .map(|&i| shown(i))
        .collect::<Vec<_>>()
        .join(", ");
    // Ended as `eval` and `check --run` tell it: no lock and a status that says so, or no
    // status at all (the reference tools write none).
    let ended: Vec<usize> = copies
        .iter()
        .copied()
        .filter(|&i| unfinished(&dir(i)).is_none())
        .collect();
    if let Some(&first) = ended.first() {
        for &other in &ended[1..] {
            if !same_predictions(&dir(first), &dir(other))? {
                anyhow::bail!(
                    "{id} is in both {} and {}, and the two copies, both ended, differ in {}, so the merged scores would depend on which is read: keep the copy that belongs to the run (move the other episode folder away) and merge again",
                    shown(first),
                    shown(other),
                    names::PREDICT
                );
            }
        }
        let why = if ended.len() == copies.len() {
            format!("the same in {all}; {}'s copy is read", shown(first))
        } else {
            format!(
                "in {all}; the copy in {}, which has ended, is read",
                shown(first)
            )
        };
        return Ok((first, why));
    }
    let steps = |i: usize| {
        RunStatus::load(&dir(i))
            .ok()
            .flatten()
            .map_or(0, |s| s.steps)
    };
    // The first of the furthest: max_by_key would keep the last of equals.
    let mut best = copies[0];
    for &i in &copies[1..] {
        if steps(i) > steps(best) {
            best = i;
        }
    }
    Ok((
        best,
        format!(
            "in {all}, ended in none; the copy in {}, with the most steps ({}), is read",
            shown(best),
            steps(best)
        ),
    ))
}

/// Whether two copies of an episode predicted the same: the same predict.json, or the same
/// entries but for `judge` (the evaluator's, filled in by `eval --write-evaluate` in one
/// folder and not the other). Neither having one is the same too.
fn same_predictions(a: &Path, b: &Path) -> anyhow::Result<bool> {
    let (pa, pb) = (a.join(names::PREDICT), b.join(names::PREDICT));
    match (pa.exists(), pb.exists()) {
        (false, false) => return Ok(true),
        (true, true) => {}
        _ => return Ok(false),
    }
    let x = fsio::read_bytes(&pa, FileKind::Json)?;
    let y = fsio::read_bytes(&pb, FileKind::Json)?;
    if x == y {
        return Ok(true);
    }
    Ok(match (without_judges(&x), without_judges(&y)) {
        (Some(u), Some(v)) => u == v,
        _ => false,
    })
}

fn without_judges(bytes: &[u8]) -> Option<serde_json::Value> {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    for e in v.as_array_mut()? {
        if let Some(o) = e.as_object_mut() {
            o.remove("judge");
        }
    }
    Some(v)
}

/// What the folders' names share, without a trailing separator or a cut-off number, and
/// how many they are: `mde-matrix-1`, `mde-matrix-2`, `mde-matrix-3` give
/// `mde-matrix (3 folders)`; names sharing nothing give the first's.
fn merged_name(folders: &[RunDir]) -> String {
    let first = &folders[0].name;
    let mut len = first.len();
    for f in &folders[1..] {
        len = first
            .char_indices()
            .zip(f.name.chars())
            .take_while(|((i, a), b)| *i < len && a == b)
            .map(|((i, a), _)| i + a.len_utf8())
            .last()
            .unwrap_or(0);
    }
    let mut base = &first[..len];
    // `run-10` and `run-11` share `run-1`, which is neither.
    if first[len..].starts_with(|c: char| c.is_ascii_digit()) {
        base = base.trim_end_matches(|c: char| c.is_ascii_digit());
    }
    let base = base.trim_end_matches(['-', '_', '.', ' ']);
    let base = if base.is_empty() {
        first.as_str()
    } else {
        base
    };
    let n = folders.len();
    format!("{base} ({n} folder{})", if n == 1 { "" } else { "s" })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(names: &[&str]) -> Vec<RunDir> {
        names
            .iter()
            .map(|n| RunDir::new(Path::new("/runs").join(n).as_path()))
            .collect()
    }

    #[test]
    fn the_merged_run_is_named_by_what_its_folders_share() {
        let n = |names: &[&str]| merged_name(&named(names));
        assert_eq!(
            n(&["mde-matrix-1", "mde-matrix-2", "mde-matrix-3"]),
            "mde-matrix (3 folders)"
        );
        assert_eq!(n(&["run-10", "run-11"]), "run (2 folders)");
        assert_eq!(n(&["depth2-a", "depth2-b"]), "depth2 (2 folders)");
        assert_eq!(n(&["shard", "shard"]), "shard (2 folders)");
        assert_eq!(n(&["alpha", "beta"]), "alpha (2 folders)");
        assert_eq!(n(&["früh-1", "früh-2"]), "früh (2 folders)");
        assert_eq!(n(&["only"]), "only (1 folder)");
    }
}
