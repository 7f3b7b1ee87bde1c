//! Colormaps for depth maps as 256-entry byte tables, indexed the way matplotlib indexes a
//! 256-colour map: `min(int(x·256), 255)` for x in [0, 1].

use std::fmt;
use std::str::FromStr;

use super::turbo_table::TURBO_R;

/// A selectable colormap. `turbo_r` (the reference's) is matplotlib's exact table; the
/// others come from colorous (close to matplotlib's, not byte-identical).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Colormap {
    base: Base,
    reversed: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Base {
    Turbo,
    Viridis,
    Magma,
    Inferno,
    Plasma,
    Spectral,
    Greys,
}

const NAMES: [(&str, Base); 7] = [
    ("turbo", Base::Turbo),
    ("viridis", Base::Viridis),
    ("magma", Base::Magma),
    ("inferno", Base::Inferno),
    ("plasma", Base::Plasma),
    ("spectral", Base::Spectral),
    ("greys", Base::Greys),
];

impl Colormap {
    /// matplotlib's `turbo_r`: near (small depth) red, far blue. The reference default.
    pub const TURBO_R: Colormap = Colormap {
        base: Base::Turbo,
        reversed: true,
    };

    /// The 256 RGB entries; entry 0 colours the smallest value.
    pub fn table(self) -> [[u8; 3]; 256] {
        let mut t = match self.base {
            // matplotlib's turbo, exactly: the reversed table read backwards.
            Base::Turbo => {
                let mut t = TURBO_R;
                t.reverse();
                t
            }
            Base::Viridis => sample(colorous::VIRIDIS),
            Base::Magma => sample(colorous::MAGMA),
            Base::Inferno => sample(colorous::INFERNO),
            Base::Plasma => sample(colorous::PLASMA),
            Base::Spectral => sample(colorous::SPECTRAL),
            Base::Greys => sample(colorous::GREYS),
        };
        if self.reversed {
            t.reverse();
        }
        t
    }

    /// Names accepted by `FromStr` (each also with `_r`).
    pub fn names() -> impl Iterator<Item = &'static str> {
        NAMES.iter().map(|(n, _)| *n)
    }
}

impl Default for Colormap {
    fn default() -> Self {
        Colormap::TURBO_R
    }
}

/// 256 evenly spaced samples from 0 to 1, as matplotlib's 256-entry maps are built.
fn sample(g: colorous::Gradient) -> [[u8; 3]; 256] {
    let mut t = [[0u8; 3]; 256];
    for (i, e) in t.iter_mut().enumerate() {
        let c = g.eval_rational(i, 256);
        *e = [c.r, c.g, c.b];
    }
    t
}

impl fmt::Display for Colormap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = NAMES
            .iter()
            .find(|(_, b)| *b == self.base)
            .map_or("?", |(n, _)| *n);
        write!(f, "{name}{}", if self.reversed { "_r" } else { "" })
    }
}

impl FromStr for Colormap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.to_ascii_lowercase();
        let (name, reversed) = match lower.strip_suffix("_r") {
            Some(n) => (n, true),
            None => (lower.as_str(), false),
        };
        NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, base)| Colormap {
                base: *base,
                reversed,
            })
            .ok_or_else(|| {
                let all: Vec<&str> = Colormap::names().collect();
                format!(
                    "unknown colormap {s:?}: expected one of {} (each may end in _r)",
                    all.join(", ")
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turbo_r_matches_matplotlib() {
        // matplotlib 3.11.2: colormaps['turbo_r'](np.arange(256), bytes=True)[:, :3].
        let t = Colormap::TURBO_R.table();
        assert_eq!(t[0], [122, 4, 2]);
        assert_eq!(t[1], [125, 5, 2]);
        assert_eq!(t[64], [251, 128, 34]);
        assert_eq!(t[100], [229, 216, 56]);
        assert_eq!(t[127], [164, 252, 59]);
        assert_eq!(t[128], [161, 252, 61]);
        assert_eq!(t[200], [56, 165, 251]);
        assert_eq!(t[254], [49, 21, 66]);
        assert_eq!(t[255], [48, 18, 59]);
        // turbo is the same table the other way round.
        assert_eq!(
            "turbo".parse::<Colormap>().unwrap().table()[0],
            [48, 18, 59]
        );
    }

    /// Every entry, not a sample of them: an FNV-1a 64 digest of the 768 bytes as matplotlib
    /// gives them, computed from matplotlib itself (not from this table) with
    /// `t = matplotlib.colormaps['turbo_r'](numpy.arange(256), bytes=True)[:, :3]`, FNV-1a
    /// over `bytes(t.flatten())` (matplotlib 3.11.2). One unit off in one entry changes it.
    #[test]
    fn every_turbo_r_entry_is_matplotlibs() {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in Colormap::TURBO_R.table().iter().flatten() {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        assert_eq!(h, 0xf93d_d7e3_e64e_c78c);
    }

    #[test]
    fn parses_names() {
        assert_eq!("turbo_r".parse::<Colormap>(), Ok(Colormap::TURBO_R));
        assert_eq!(
            "Viridis".parse::<Colormap>().unwrap().to_string(),
            "viridis"
        );
        assert_eq!(
            "greys_r".parse::<Colormap>().unwrap().to_string(),
            "greys_r"
        );
        assert!("jet".parse::<Colormap>().unwrap_err().contains("viridis"));
        let v = "viridis".parse::<Colormap>().unwrap().table();
        assert_eq!(v[0], [68, 1, 84]); // viridis starts dark purple
    }
}
