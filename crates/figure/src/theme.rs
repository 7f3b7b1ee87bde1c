//! Light and dark looks of a figure. Action colours differ in lightness as well as hue, so a
//! figure printed in greyscale still tells them apart.

use super::svg::Rgb;
use agrivln_core::episode::Action;

/// `--theme light|dark`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Look {
    /// Dark text on white (papers).
    #[default]
    Light,
    /// Light text on near-black (slides).
    Dark,
}

/// The colours of one look.
#[derive(Debug, Clone, Copy)]
pub struct Palette {
    /// Page background.
    pub background: Rgb,
    /// Main text.
    pub text: Rgb,
    /// Secondary text (captions, axes).
    pub(crate) muted: Rgb,
    /// Panel frames and grid lines.
    pub rule: Rgb,
    /// A correct judge.
    pub right: Rgb,
    /// A wrong judge.
    pub wrong: Rgb,
    /// The mark of the current step.
    pub now: Rgb,
    /// Default colour of a marked claim.
    pub claim: Rgb,
}

impl Look {
    pub fn palette(self) -> Palette {
        match self {
            Look::Light => Palette {
                background: Rgb(255, 255, 255),
                text: Rgb(20, 20, 20),
                muted: Rgb(95, 95, 95),
                rule: Rgb(190, 190, 190),
                right: Rgb(26, 120, 60),
                wrong: Rgb(190, 30, 30),
                now: Rgb(0, 0, 0),
                claim: Rgb(170, 60, 0),
            },
            Look::Dark => Palette {
                background: Rgb(18, 18, 22),
                text: Rgb(235, 235, 235),
                muted: Rgb(165, 165, 170),
                rule: Rgb(80, 80, 88),
                right: Rgb(110, 210, 130),
                wrong: Rgb(255, 110, 100),
                now: Rgb(255, 255, 255),
                claim: Rgb(255, 180, 80),
            },
        }
    }
}

/// The fill of an action in timelines: five lightness steps (greyscale-safe), `None` for a
/// missing or unknown action.
pub(crate) fn action_colour(a: Option<Action>) -> Rgb {
    match a {
        Some(Action::Forward) => Rgb(120, 190, 240),
        Some(Action::LeftRotate) => Rgb(240, 200, 60),
        Some(Action::RightRotate) => Rgb(200, 110, 30),
        Some(Action::Stop) => Rgb(120, 20, 30),
        Some(Action::Wait) => Rgb(210, 210, 210),
        None => Rgb(60, 60, 60),
    }
}
