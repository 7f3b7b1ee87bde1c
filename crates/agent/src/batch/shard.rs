//! Choosing episodes: `--episodes GLOB` on `{place}_{id}` names and `--shard K/N`.

use std::str::FromStr;

use globset::{Glob, GlobSet, GlobSetBuilder};

use agrivln_core::episode::EpisodeDir;

/// Part `k` (1-based) of `n`: episode number `i` of the whole sorted dataset belongs to
/// shard `i mod n + 1`, so every machine computes the same split from the same dataset,
/// whatever `--episodes` filter it adds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which part, from 1.
    pub k: usize,
    /// How many parts.
    pub n: usize,
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard {s:?} is not K/N with 1 ≤ K ≤ N, e.g. 2/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

/// Compiles `--episodes` patterns (`farm_*`, `{farm,forest}_1?`).
pub fn globs(patterns: &[String]) -> anyhow::Result<Option<GlobSet>> {
    if patterns.is_empty() {
        return Ok(None);
    }
    let mut b = GlobSetBuilder::new();
    for p in patterns {
        b.add(Glob::new(p).map_err(|e| anyhow::anyhow!("--episodes {p:?} is not a valid pattern ({e}); use shell-style patterns such as farm_* or {{farm,garden}}_1?"))?);
    }
    Ok(Some(b.build()?))
}

/// The episodes of `all` (sorted) in the shard and matching the patterns.
pub fn select(
    all: &[EpisodeDir],
    globs: Option<&GlobSet>,
    shard: Option<Shard>,
) -> Vec<EpisodeDir> {
    all.iter()
        .enumerate()
        .filter(|(i, _)| shard.is_none_or(|s| i % s.n == s.k - 1))
        .filter(|(_, e)| globs.is_none_or(|g| g.is_match(e.id.to_string())))
        .map(|(_, e)| e.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dirs(names: &[&str]) -> Vec<EpisodeDir> {
        names
            .iter()
            .map(|n| EpisodeDir {
                id: n.parse().unwrap(),
                dir: n.into(),
            })
            .collect()
    }

    #[test]
    fn shards_partition_the_dataset() {
        let all = dirs(&["farm_1", "farm_2", "farm_3", "forest_1", "garden_1"]);
        let mut seen = Vec::new();
        for k in 1..=3 {
            seen.extend(
                select(&all, None, Some(Shard { k, n: 3 }))
                    .into_iter()
                    .map(|e| e.id),
            );
        }
        seen.sort();
        assert_eq!(seen, all.iter().map(|e| e.id).collect::<Vec<_>>());
        let g = globs(&["farm_*".into()]).unwrap();
        assert_eq!(select(&all, g.as_ref(), None).len(), 3);
        assert!(
            "0/2".parse::<Shard>().is_err()
                && "3/2".parse::<Shard>().is_err()
                && "x".parse::<Shard>().is_err()
        );
        assert!(globs(&["[".into()]).is_err());
    }
}
