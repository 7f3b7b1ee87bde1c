//! The one font every figure uses, shipped with the project (assets/fonts/, DejaVu Sans,
//! licence beside it), so an SVG opened anywhere and a PNG rendered anywhere look the same
//! and no system font is ever looked up.

use std::sync::{Arc, OnceLock};

use resvg::usvg::fontdb;
use skrifa::instance::{LocationRef, Size};
use skrifa::raw::TableProvider as _;
use skrifa::{FontRef, MetadataProvider};

/// The font file, built into the binary.
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name written into every SVG `font-family`.
pub(crate) const FAMILY: &str = "DejaVu Sans";

/// A font database holding the shipped font alone (no system fonts), shared by all renders.
pub(crate) fn database() -> Arc<fontdb::Database> {
    static DB: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = fontdb::Database::new();
        db.load_font_data(FONT_BYTES.to_vec());
        db.set_sans_serif_family(FAMILY);
        Arc::new(db)
    })
    .clone()
}

/// Advance widths of the shipped font, for laying text out before it is drawn.
pub struct Metrics {
    /// Advance per character in em (chars absent from the font take the width of `?`).
    advance: Box<dyn Fn(char) -> f32 + Send + Sync>,
}

impl Metrics {
    /// The shared metrics.
    pub fn get() -> &'static Metrics {
        static M: OnceLock<Metrics> = OnceLock::new();
        M.get_or_init(|| {
            // The font is compiled in and known to be valid; a failure here is a build defect.
            let font = FontRef::new(FONT_BYTES).expect("the shipped font parses");
            let upem = font
                .head()
                .map(|h| h.units_per_em() as f32)
                .unwrap_or(2048.0);
            let charmap = font.charmap();
            let glyphs = font.glyph_metrics(Size::unscaled(), LocationRef::default());
            let fallback = charmap
                .map('?')
                .and_then(|g| glyphs.advance_width(g))
                .unwrap_or(upem * 0.6);
            // The ASCII range is most of any figure's text: looked up once.
            let ascii: Vec<f32> = (0u8..128)
                .map(|b| {
                    charmap
                        .map(b as char)
                        .and_then(|g| glyphs.advance_width(g))
                        .unwrap_or(fallback)
                        / upem
                })
                .collect();
            let other: std::collections::HashMap<char, f32> = [
                '✓', '✗', '▼', '◆', '·', '—', '–', '…', '×', '≤', '≥', '−', '±', '→', 'Δ', '°',
                '‘', '’', '“', '”',
            ]
            .into_iter()
            .map(|c| {
                let w = charmap
                    .map(c)
                    .and_then(|g| glyphs.advance_width(g))
                    .unwrap_or(fallback);
                (c, w / upem)
            })
            .collect();
            let fallback = fallback / upem;
            Metrics {
                advance: Box::new(move |c| {
                    if (c as u32) < 128 {
                        ascii[c as usize]
                    } else {
                        other.get(&c).copied().unwrap_or(fallback)
                    }
                }),
            }
        })
    }

    /// Width of `s` at `size` (same units as `size`).
    pub fn width(&self, s: &str, size: f32) -> f32 {
        s.chars().map(|c| (self.advance)(c)).sum::<f32>() * size
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_font_is_the_only_one() {
        let db = database();
        assert_eq!(db.len(), 1);
        let face = db.faces().next().unwrap();
        assert!(face.families.iter().any(|(n, _)| n == FAMILY));
    }

    #[test]
    fn widths_grow_with_text_and_size() {
        let m = Metrics::get();
        let a = m.width("i", 10.0);
        let b = m.width("W", 10.0);
        assert!(a > 0.0 && b > a * 2.0, "{a} {b}");
        assert!((m.width("WW", 20.0) - 4.0 * b).abs() < 1e-3);
        assert!(m.width("✓", 10.0) > 0.0);
    }
}
