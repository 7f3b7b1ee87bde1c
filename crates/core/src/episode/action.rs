//! The A2A action vocabulary.

use std::fmt;
use std::str::FromStr;

/// One of the five label actions, spelled with brackets in every file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    /// Walk forward at 1.3 m/s.
    Forward,
    /// Rotate the body left in place.
    LeftRotate,
    /// Rotate the body right in place.
    RightRotate,
    /// Stop at the destination.
    Stop,
    /// A pause between two movements; only in labels.
    Wait,
}

impl Action {
    /// Every action, in the order the reference lists them.
    pub const ALL: [Action; 5] = [
        Action::Forward,
        Action::LeftRotate,
        Action::RightRotate,
        Action::Stop,
        Action::Wait,
    ];

    /// The four actions a model may choose.
    pub const MOVES: [Action; 4] = [
        Action::Forward,
        Action::LeftRotate,
        Action::RightRotate,
        Action::Stop,
    ];

    /// The exact string used in A2A files, e.g. `[LEFT ROTATE]`.
    pub fn as_str(self) -> &'static str {
        match self {
            Action::Forward => "[FORWARD]",
            Action::LeftRotate => "[LEFT ROTATE]",
            Action::RightRotate => "[RIGHT ROTATE]",
            Action::Stop => "[STOP]",
            Action::Wait => "[WAIT]",
        }
    }

    /// Parses the exact file spelling; anything else is `None`.
    pub fn from_file_str(s: &str) -> Option<Action> {
        Action::ALL.into_iter().find(|a| a.as_str() == s)
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Error for a string that is not one of the five actions.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown action {0:?}: expected one of [FORWARD], [LEFT ROTATE], [RIGHT ROTATE], [STOP], [WAIT]"
)]
pub struct UnknownAction(pub String);

impl FromStr for Action {
    type Err = UnknownAction;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Action::from_file_str(s).ok_or_else(|| UnknownAction(s.to_string()))
    }
}

impl serde::Serialize for Action {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> serde::Deserialize<'de> for Action {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_every_spelling() {
        for a in Action::ALL {
            assert_eq!(a.as_str().parse::<Action>().unwrap(), a);
        }
        assert!("FORWARD".parse::<Action>().is_err());
        assert!("[forward]".parse::<Action>().is_err());
    }
}
