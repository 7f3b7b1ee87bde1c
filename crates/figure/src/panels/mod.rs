//! The panels of a step figure, each drawn into a box of the page: pictures (frame, depth
//! map with its colour bar, depth matrix), the actions against the labels, the thoughts.

pub mod actions;
pub mod images;
pub mod thought;

use super::svg::Rgb;
use super::theme::Palette;

/// What every panel draws with.
#[derive(Debug, Clone, Copy)]
pub struct Style {
    pub palette: Palette,
    /// Body font size in user units; titles and captions scale from it.
    pub font: f32,
}

impl Style {
    /// A panel title's size.
    pub fn title(&self) -> f32 {
        self.font * 1.05
    }

    /// The height a panel title takes above its content.
    pub(crate) fn title_band(&self) -> f32 {
        (self.title() * 1.6).round()
    }

    /// Text colour readable over `fill`.
    pub(crate) fn ink_over(&self, fill: Rgb) -> Rgb {
        if fill.luminance() > 0.55 {
            Rgb(0, 0, 0)
        } else {
            Rgb(255, 255, 255)
        }
    }
}
