//! Where a value sits in the view, as thoughts say it: the direction words and the cells
//! they cover for certain (a true claim cites a cell there) or possibly (a false claim
//! has no matching cell anywhere there). The two zones leave a margin between them, so a
//! claim labelled false is false under any reasonable reading of "left" or "ahead".

use std::str::FromStr;

/// A direction a thought names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dir {
    Left,
    Right,
    Ahead,
    Top,
    Bottom,
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// The directions a region slot may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    Any,
    /// "ahead", "straight ahead", "right in front".
    Ahead,
    /// "in front of the robot".
    Front,
    /// Left or right.
    Side,
    /// Top or bottom.
    Vertical,
    /// The four corners.
    Corner,
}

impl FromStr for Group {
    type Err = String;
    fn from_str(s: &str) -> Result<Group, String> {
        Ok(match s {
            "ahead" => Group::Ahead,
            "front" => Group::Front,
            "side" => Group::Side,
            "vertical" => Group::Vertical,
            "corner" => Group::Corner,
            _ => {
                return Err(format!(
                    "unknown region group {s:?}: ahead, front, side, vertical or corner"
                ));
            }
        })
    }
}

use Dir::*;

impl Group {
    pub fn dirs(self) -> &'static [Dir] {
        match self {
            Group::Any => &[
                Left, Right, Ahead, Top, Bottom, UpperLeft, UpperRight, LowerLeft, LowerRight,
            ],
            Group::Ahead | Group::Front => &[Ahead],
            Group::Side => &[Left, Right],
            Group::Vertical => &[Top, Bottom],
            Group::Corner => &[UpperLeft, UpperRight, LowerLeft, LowerRight],
        }
    }

    /// The phrases for `dir` in a sentence.
    pub fn phrases(self, dir: Dir) -> &'static [&'static str] {
        match (self, dir) {
            (Group::Front, _) => &[
                "in front of the robot",
                "in front of me",
                "right in front of the camera",
            ],
            (Group::Ahead, _) => &[
                "ahead",
                "straight ahead",
                "right ahead",
                "directly ahead",
                "right in front",
            ],
            (_, Left) => &[
                "on the left",
                "to the left",
                "at the left edge",
                "on the left side",
                "in the left part of the view",
            ],
            (_, Right) => &[
                "on the right",
                "to the right",
                "at the right edge",
                "on the right side",
                "in the right part of the view",
            ],
            (_, Ahead) => &[
                "straight ahead",
                "in the centre",
                "in the middle of the view",
                "right in front",
                "ahead",
            ],
            (_, Top) => &[
                "at the top of the view",
                "in the upper part of the view",
                "near the top",
            ],
            (_, Bottom) => &[
                "at the bottom of the view",
                "in the lower part of the frame",
                "near the bottom",
            ],
            (_, UpperLeft) => &[
                "in the upper left",
                "in the upper-left corner",
                "at the top left",
            ],
            (_, UpperRight) => &[
                "in the upper right",
                "in the upper-right corner",
                "at the top right",
            ],
            (_, LowerLeft) => &[
                "in the lower left",
                "in the bottom-left corner",
                "at the bottom left",
            ],
            (_, LowerRight) => &[
                "in the lower right",
                "in the lower-right corner",
                "at the bottom right",
            ],
        }
    }
}

/// Table words for a direction ("left", "centre", "bottom right").
pub fn short(dir: Dir) -> &'static [&'static str] {
    match dir {
        Left => &["left", "left edge"],
        Right => &["right", "right edge"],
        Ahead => &["centre", "ahead", "straight ahead"],
        Top => &["top"],
        Bottom => &["bottom"],
        UpperLeft => &["upper left", "top left"],
        UpperRight => &["upper right", "top right"],
        LowerLeft => &["lower left", "bottom left"],
        LowerRight => &["lower right", "bottom right"],
    }
}

/// A cell's centre as fractions of the view (x across, y down).
fn at(r: usize, c: usize, rows: usize, cols: usize) -> (f64, f64) {
    (
        (c as f64 + 0.5) / cols as f64,
        (r as f64 + 0.5) / rows as f64,
    )
}

/// True when the cell is in `dir` for certain.
pub fn surely(dir: Dir, (r, c): (usize, usize), rows: usize, cols: usize) -> bool {
    let (x, y) = at(r, c, rows, cols);
    let (left, right) = (x < 0.30, x > 0.70);
    let (top, bottom) = (y < 0.34, y > 0.66);
    match dir {
        Left => left,
        Right => right,
        Ahead => x > 0.38 && x < 0.62,
        Top => top,
        Bottom => bottom,
        UpperLeft => top && left,
        UpperRight => top && right,
        LowerLeft => bottom && left,
        LowerRight => bottom && right,
    }
}

/// True when some reading of `dir` could take in the cell.
pub fn possibly(dir: Dir, (r, c): (usize, usize), rows: usize, cols: usize) -> bool {
    let (x, y) = at(r, c, rows, cols);
    let (left, right) = (x < 0.5, x > 0.5);
    let (top, bottom) = (y < 0.56, y > 0.44);
    match dir {
        Left => left,
        Right => right,
        Ahead => x > 0.25 && x < 0.75,
        Top => top,
        Bottom => bottom,
        UpperLeft => top && left,
        UpperRight => top && right,
        LowerLeft => bottom && left,
        LowerRight => bottom && right,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones_on_the_prompt_grid() {
        let sure = |d, c| surely(d, (4, c), 9, 16);
        let may = |d, c| possibly(d, (4, c), 9, 16);
        assert!(sure(Left, 4) && !sure(Left, 5) && may(Left, 7) && !may(Left, 8));
        assert!(sure(Right, 11) && !sure(Right, 10) && may(Right, 8) && !may(Right, 7));
        assert!(sure(Ahead, 6) && sure(Ahead, 9) && !sure(Ahead, 5) && !sure(Ahead, 10));
        assert!(may(Ahead, 4) && may(Ahead, 11) && !may(Ahead, 3) && !may(Ahead, 12));
        assert!(surely(Bottom, (6, 0), 9, 16) && !surely(Bottom, (5, 0), 9, 16));
        assert!(possibly(Top, (4, 0), 9, 16) && !possibly(Top, (5, 0), 9, 16));
        // Every sure cell is a possible one.
        for d in Group::Any.dirs() {
            for r in 0..9 {
                for c in 0..16 {
                    assert!(!surely(*d, (r, c), 9, 16) || possibly(*d, (r, c), 9, 16));
                }
            }
        }
    }
}
