//! Episode identity: the scene (`place`) and number, as in folder names `{place}_{id}`.

use std::fmt;
use std::str::FromStr;

/// The six A2A scene classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Place {
    /// Open fields with crop rows.
    Farm,
    /// Frames, walls and planting boxes.
    Greenhouse,
    /// Trees and undergrowth.
    Forest,
    /// Slopes and rocks.
    Mountain,
    /// Beds, bushes and paths.
    Garden,
    /// Houses and lanes.
    Village,
}

impl Place {
    /// All scenes in the order reports list them.
    pub const ALL: [Place; 6] = [
        Place::Farm,
        Place::Greenhouse,
        Place::Forest,
        Place::Mountain,
        Place::Garden,
        Place::Village,
    ];

    /// The lowercase name used in folder names.
    pub fn as_str(self) -> &'static str {
        match self {
            Place::Farm => "farm",
            Place::Greenhouse => "greenhouse",
            Place::Forest => "forest",
            Place::Mountain => "mountain",
            Place::Garden => "garden",
            Place::Village => "village",
        }
    }
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Place {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Place::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| {
                format!("unknown scene {s:?}: expected farm, greenhouse, forest, mountain, garden or village")
            })
    }
}

/// An episode's identity, e.g. `greenhouse_12`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct EpisodeId {
    /// The scene.
    pub place: Place,
    /// The number within the scene, from 1.
    pub num: u32,
}

impl fmt::Display for EpisodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}_{}", self.place, self.num)
    }
}

impl FromStr for EpisodeId {
    type Err = String;
    /// Parses a folder name `{place}_{id}` with id ≥ 1.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (p, n) = s.rsplit_once('_').ok_or_else(|| {
            format!("{s:?} is not an episode name: expected {{place}}_{{id}}, like farm_3")
        })?;
        let place: Place = p.parse()?;
        let num: u32 = n
            .parse()
            .ok()
            .filter(|&v| v >= 1 && !n.starts_with('0') && n.bytes().all(|c| c.is_ascii_digit()))
            .ok_or_else(|| format!("{s:?} has id {n:?}: expected a whole number from 1"))?;
        Ok(EpisodeId { place, num })
    }
}

impl serde::Serialize for EpisodeId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_folder_names() {
        let id: EpisodeId = "greenhouse_12".parse().unwrap();
        assert_eq!(id.place, Place::Greenhouse);
        assert_eq!(id.num, 12);
        assert_eq!(id.to_string(), "greenhouse_12");
        for bad in [
            "farm", "farm_0", "farm_x", "barn_1", "farm_01", "farm_-1", "Farm_1",
        ] {
            assert!(bad.parse::<EpisodeId>().is_err(), "{bad}");
        }
    }

    #[test]
    fn sorts_by_scene_then_number() {
        let mut v: Vec<EpisodeId> = ["village_1", "farm_10", "farm_2", "greenhouse_1"]
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        v.sort();
        let s: Vec<String> = v.iter().map(ToString::to_string).collect();
        assert_eq!(s, ["farm_2", "farm_10", "greenhouse_1", "village_1"]);
    }
}
