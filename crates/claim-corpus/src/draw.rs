//! A claim's value drawn from one object's cells: the cells, the value written in each of
//! the claim's formats, and the truth of its region phrase. Misaligned draws (`other`)
//! keep clear of the named objects ([`margin`](super::margin)).

use agrivln_synth::rng::Rng;

use super::family::{ClaimSpec, Pick, RegionTruth};
use super::formats::{Format, Shape, Written};
use super::frames::Frame;
use super::margin::{FAR, clear_of, hull_of, margin, reach};
use super::regions::{self, Dir, Group};
use super::shuffle::shuffle;

/// What the text does with one claim: its value formats in text order and its region
/// slot's group, if it has one.
#[derive(Debug, Clone, Default)]
pub struct Uses {
    pub formats: Vec<Format>,
    pub region: Option<Group>,
}

/// Values under this are "near": what misattributed values mostly are.
const NEAR: f64 = 3.0;

type Cells = Vec<(usize, usize)>;

/// What a draw found: the cells, the written values, the region's direction and truth.
pub type Found = (Cells, Vec<Written>, Option<(Dir, bool)>);

/// One claim's draw.
pub struct Draw<'a> {
    pub frame: &'a Frame,
    pub spec: &'a ClaimSpec,
    pub uses: &'a Uses,
    /// The span of the named objects' values (`None`: no object named).
    pub hull: Option<(f64, f64)>,
    /// The value must come from another object than the named one.
    pub other: bool,
    /// Values the thought already cited.
    pub taken: &'a [f64],
}

impl Draw<'_> {
    /// The claim written from the cells of object `c`, if they allow it.
    pub fn from_object(&self, c: u32, rng: &mut Rng) -> Option<Found> {
        let f = self.frame;
        let mut own: Cells = f.cells[c as usize]
            .iter()
            .copied()
            .filter(|&p| f.value(p) < FAR && !self.taken.contains(&f.value(p)))
            .collect();
        shuffle(&mut own, rng);
        if self.other && rng.chance(0.75) {
            // A model that takes another object's value mostly takes a near one.
            own.sort_by_key(|&p| f.value(p) >= NEAR);
        }
        if matches!(self.spec.pick, Pick::Nearest | Pick::GlobalMin) {
            let min = own
                .iter()
                .map(|&p| f.value(p))
                .fold(f64::INFINITY, f64::min);
            own.retain(|&p| f.value(p) == min);
            if self.spec.pick == Pick::GlobalMin {
                let g = f.global_min();
                own.retain(|p| g.contains(p));
            }
        }
        let tries = match self.uses.formats.first()?.shape() {
            Shape::Point => self.points(&own, rng),
            Shape::Range => self.ranges(&own, rng),
            Shape::Bound { above } => self.bounds(c, &own, above, rng),
        };
        for (cells, written) in tries {
            let Some(group) = self.uses.region else {
                return Some((cells, written, None));
            };
            if let Some(r) = self.region(group, &cells, &written, rng) {
                return Some((cells, written, Some(r)));
            }
        }
        None
    }

    fn points(&self, own: &[(usize, usize)], rng: &mut Rng) -> Vec<(Cells, Vec<Written>)> {
        let mut out = Vec::new();
        for &p in own {
            let v = self.frame.value(p);
            if !self.uses.formats.iter().all(|f| f.fits(v)) {
                continue;
            }
            let written: Vec<Written> = self.uses.formats.iter().map(|f| f.point(v, rng)).collect();
            if self.other && !written.iter().all(|w| clear_of(w, self.hull)) {
                continue;
            }
            out.push((vec![p], written));
        }
        out
    }

    fn ranges(&self, own: &[(usize, usize)], rng: &mut Rng) -> Vec<(Cells, Vec<Written>)> {
        let mut out = Vec::new();
        for (k, &a) in own.iter().enumerate() {
            for &b in own.iter().skip(k + 1).take(6) {
                let (va, vb) = (self.frame.value(a), self.frame.value(b));
                if va == vb {
                    continue;
                }
                let (lo, hi) = if va < vb { (a, b) } else { (b, a) };
                let w = self.uses.formats[0].range(va.min(vb), va.max(vb), rng);
                if self.other && !clear_of(&w, self.hull) {
                    continue;
                }
                out.push((vec![lo, hi], vec![w]));
            }
            if out.len() >= 8 {
                break;
            }
        }
        out
    }

    fn bounds(
        &self,
        c: u32,
        own: &[(usize, usize)],
        above: bool,
        rng: &mut Rng,
    ) -> Vec<(Cells, Vec<Written>)> {
        let f = self.uses.formats[0];
        let mut xs = f.bounds();
        shuffle(&mut xs, rng);
        let mut out = Vec::new();
        for x in xs {
            let w = f.bound(x, rng);
            let inside: Cells = own
                .iter()
                .copied()
                .filter(|&p| {
                    let v = self.frame.value(p);
                    if above { v > x } else { v < x }
                })
                .collect();
            if inside.is_empty() {
                continue;
            }
            let ok = if self.other {
                clear_of(&w, self.hull)
            } else {
                // True of the object: its nearest value clearly under the bound, or all of
                // it clearly beyond.
                let (lo, _) = hull_of(self.frame, c);
                if above {
                    lo > x + margin(x)
                } else {
                    lo < x - 0.05
                }
            };
            if ok {
                out.push((inside, vec![w]));
            }
        }
        out
    }

    /// A direction for the region slot, true or false of `cells` as the spec asks.
    fn region(
        &self,
        group: Group,
        cells: &[(usize, usize)],
        written: &[Written],
        rng: &mut Rng,
    ) -> Option<(Dir, bool)> {
        let f = self.frame;
        let (rows, cols) = (f.rows(), f.cols());
        let order = match self.spec.region {
            RegionTruth::True => vec![true],
            RegionTruth::False => vec![false],
            RegionTruth::Either if rng.chance(0.75) => vec![true, false],
            RegionTruth::Either => vec![false, true],
        };
        // Every cell the value could be read from, whoever it shows.
        let could: Cells = f
            .all_cells()
            .filter(|&p| {
                let v = f.value(p);
                written.iter().any(|w| {
                    let (a, b) = reach(w);
                    v >= a && v <= b
                })
            })
            .collect();
        for truth in order {
            let mut dirs: Vec<Dir> = group
                .dirs()
                .iter()
                .copied()
                .filter(|&d| {
                    if truth {
                        cells.iter().all(|&p| regions::surely(d, p, rows, cols))
                    } else {
                        !could.iter().any(|&p| regions::possibly(d, p, rows, cols))
                    }
                })
                .collect();
            if !dirs.is_empty() {
                shuffle(&mut dirs, rng);
                return Some((dirs[0], truth));
            }
        }
        None
    }
}
