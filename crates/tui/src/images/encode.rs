//! Resizing a picture to its panel, drawing the misalignment outline into it, and encoding
//! it for the terminal's graphics protocol.

use image::{DynamicImage, Rgb, RgbImage, imageops};
use ratatui::layout::Size;
use ratatui_image::picker::{Picker, ProtocolType};
use ratatui_image::protocol::Protocol;
use ratatui_image::{FontSize, Resize};

use super::job::{Mark, Outline};

/// The largest sixel sent when the terminal does not say (xterm's default
/// `maxGraphicSize`); xterm drops a larger image without a word (a blank panel).
pub const SIXEL_MAX_SIDE: u32 = super::graphics_limit::DEFAULT_LIMIT.0;

/// An encoded image ready to draw.
pub struct Rendered {
    /// The encoded picture.
    pub protocol: Protocol,
    /// Its size in cells.
    pub size: Size,
    /// Estimated bytes held (halfblocks: cells; sixel/iTerm2: about a byte per pixel; kitty
    /// base64 RGBA: about 6 bytes per pixel).
    pub bytes: usize,
}

impl std::fmt::Debug for Rendered {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Rendered({}x{})", self.size.width, self.size.height)
    }
}

/// The pixel size an image of `cells` gets at `font`, shrunk (aspect kept) so that a sixel
/// never exceeds the terminal's graphics limit ([`super::graphics_limit::limit`]).
pub(crate) fn pixel_size(protocol: ProtocolType, font: FontSize, cells: (u16, u16)) -> (u32, u32) {
    pixel_size_within(protocol, font, cells, super::graphics_limit::limit())
}

/// [`pixel_size`] under an explicit sixel limit (width, height).
pub(crate) fn pixel_size_within(
    protocol: ProtocolType,
    font: FontSize,
    cells: (u16, u16),
    (lw, lh): (u32, u32),
) -> (u32, u32) {
    let (w, h) = (
        (cells.0 as u32 * font.width as u32).max(1),
        (cells.1 as u32 * font.height as u32).max(1),
    );
    if protocol != ProtocolType::Sixel || (w <= lw && h <= lh) {
        return (w, h);
    }
    let k = (lw as f64 / w as f64).min(lh as f64 / h as f64);
    (
        ((w as f64 * k).floor() as u32).clamp(1, lw),
        ((h as f64 * k).floor() as u32).clamp(1, lh),
    )
}

/// Resizes `src` to `cells` at the picker's font size, draws the outline, encodes.
pub fn encode(
    picker: &Picker,
    src: &RgbImage,
    cells: (u16, u16),
    outline: Option<Outline>,
    color: [u8; 3],
) -> Result<Rendered, String> {
    encode_marked(picker, src, cells, &[], outline, color)
}

/// [`encode`] with the cited cells' outlines drawn first, each in its own colour, so the
/// cursor's stays on top.
pub fn encode_marked(
    picker: &Picker,
    src: &RgbImage,
    cells: (u16, u16),
    marks: &[Mark],
    outline: Option<Outline>,
    color: [u8; 3],
) -> Result<Rendered, String> {
    let font = picker.font_size();
    let (w, h) = pixel_size(picker.protocol_type(), font, cells);
    // Through `DynamicImage`: its resize is instantiated inside the image crate, which is
    // optimised even in dev builds (a generic `imageops::resize` here would not be).
    // Shrinking (the usual case) uses the area-averaging thumbnail filter, several times
    // faster than a triangle filter at the same quality for downscaling.
    let dynamic = DynamicImage::ImageRgb8(src.clone());
    let mut img = if w <= src.width() && h <= src.height() {
        dynamic.thumbnail_exact(w, h)
    } else {
        dynamic.resize_exact(w, h, imageops::FilterType::Triangle)
    }
    .into_rgb8();
    for m in marks {
        draw_outline(&mut img, m.outline, font, m.rgb);
    }
    if let Some(o) = outline {
        draw_outline(&mut img, o, font, color);
    }
    // A capped sixel takes fewer cells than the panel offers: ask for what it covers.
    let size = Size::new(
        (w / font.width.max(1) as u32).clamp(1, cells.0 as u32) as u16,
        (h / font.height.max(1) as u32).clamp(1, cells.1 as u32) as u16,
    );
    let protocol = picker
        .new_protocol(DynamicImage::ImageRgb8(img), size, Resize::Fit(None))
        .map_err(|e| format!("cannot encode image: {e}"))?;
    let px = (w * h) as usize;
    let bytes = match picker.protocol_type() {
        ProtocolType::Halfblocks => cells.0 as usize * cells.1 as usize * 24,
        ProtocolType::Sixel | ProtocolType::Iterm2 => px,
        ProtocolType::Kitty => px * 6,
    };
    Ok(Rendered {
        size: protocol.size(),
        protocol,
        bytes,
    })
}

/// Draws the cursor rectangle into a resized image, thick enough to survive the terminal's
/// scaling (a quarter of a cell, at least 2 pixels). The line is the cursor colour between
/// a black and a white rim: sixel's palette quantiser keeps black and white exactly and the
/// colour as one flat entry, so no speckle of a neighbouring palette colour appears in it.
fn draw_outline(img: &mut RgbImage, o: Outline, font: FontSize, color: [u8; 3]) {
    let (w, h) = img.dimensions();
    let sx = |x: u32| (x as u64 * w as u64 / o.of_w.max(1) as u64) as u32;
    let sy = |y: u32| (y as u64 * h as u64 / o.of_h.max(1) as u64) as u32;
    let (x0, y0) = (sx(o.x0).min(w - 1), sy(o.y0).min(h - 1));
    let (x1, y1) = (sx(o.x1).clamp(x0 + 1, w), sy(o.y1).clamp(y0 + 1, h));
    let t = (font.width as u32 / 4).max(3);
    for y in y0..y1 {
        for x in x0..x1 {
            // Distance from the rectangle's edge, inwards.
            let d = (x - x0).min(x1 - 1 - x).min(y - y0).min(y1 - 1 - y);
            if d >= t {
                continue;
            }
            let c = if d == 0 {
                [0, 0, 0]
            } else if d + 1 == t {
                [255, 255, 255]
            } else {
                color
            };
            img.put_pixel(x, y, Rgb(c));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cited_cells_are_drawn_into_graphics_images_in_their_colours() {
        let picker = Picker::halfblocks();
        let src = RgbImage::from_pixel(640, 360, Rgb([40, 40, 40]));
        let of = |x0, y0| Outline {
            x0,
            y0,
            x1: x0 + 40,
            y1: y0 + 40,
            of_w: 640,
            of_h: 360,
        };
        let red = Mark {
            outline: of(0, 0),
            rgb: [255, 0, 0],
        };
        let green = Mark {
            outline: of(320, 160),
            rgb: [0, 255, 0],
        };
        let font = picker.font_size();
        let (w, h) = pixel_size(picker.protocol_type(), font, (64, 18));
        let mut img = DynamicImage::ImageRgb8(src.clone())
            .thumbnail_exact(w, h)
            .into_rgb8();
        for m in [red, green] {
            draw_outline(&mut img, m.outline, font, m.rgb);
        }
        let sx = |x: u32| x * w / 640;
        let sy = |y: u32| y * h / 360;
        // One pixel inside each rectangle's black rim carries the mark's colour.
        assert_eq!(img.get_pixel(sx(0) + 1, sy(20)).0, [255, 0, 0]);
        assert_eq!(img.get_pixel(sx(320) + 1, sy(180)).0, [0, 255, 0]);
        // And encoding with the marks succeeds at the panel's size.
        assert!(encode_marked(&picker, &src, (64, 18), &[red, green], None, [255, 0, 255]).is_ok());
    }

    #[test]
    fn a_terminal_that_reports_its_limit_gets_images_up_to_it() {
        let font = FontSize::new(10, 20);
        // XTSMGRAPHICS said 2048×1536: the 2000×1200 panel goes out whole.
        assert_eq!(
            pixel_size_within(ProtocolType::Sixel, font, (200, 60), (2048, 1536)),
            (2000, 1200)
        );
        // A wide but short limit: the height bounds it, the aspect is kept.
        assert_eq!(
            pixel_size_within(ProtocolType::Sixel, font, (200, 60), (4096, 600)),
            (1000, 600)
        );
    }

    #[test]
    fn sixel_images_never_exceed_xterms_limit() {
        let font = FontSize::new(10, 20);
        // A zoomed panel at 200×60 cells is 2000×1200 px: shrunk to fit 1000.
        let (w, h) = pixel_size(ProtocolType::Sixel, font, (200, 60));
        assert!(w <= SIXEL_MAX_SIDE && h <= SIXEL_MAX_SIDE, "{w}×{h}");
        assert_eq!((w, h), (1000, 600));
        // Other protocols and small sixels are left alone.
        assert_eq!(
            pixel_size(ProtocolType::Kitty, font, (200, 60)),
            (2000, 1200)
        );
        assert_eq!(pixel_size(ProtocolType::Sixel, font, (60, 20)), (600, 400));
        let mut picker = Picker::halfblocks();
        picker.set_protocol_type(ProtocolType::Sixel);
        let src = RgbImage::from_pixel(1280, 720, Rgb([10, 120, 40]));
        let r = encode(&picker, &src, (200, 60), None, [255, 0, 255]).unwrap();
        assert!(
            r.size.width as u32 * 10 <= SIXEL_MAX_SIDE
                && r.size.height as u32 * 20 <= SIXEL_MAX_SIDE,
            "{:?}",
            r.size
        );
    }

    #[test]
    fn the_outline_is_three_flat_colours() {
        let mut img = RgbImage::from_fn(160, 90, |x, y| Rgb([(x % 256) as u8, (y * 2) as u8, 90]));
        let o = Outline {
            x0: 40,
            y0: 20,
            x1: 80,
            y1: 60,
            of_w: 160,
            of_h: 90,
        };
        draw_outline(&mut img, o, FontSize::new(10, 20), [255, 0, 255]);
        let rim: Vec<[u8; 3]> = (40..80).map(|x| img.get_pixel(x, 20).0).collect();
        assert!(rim.iter().all(|c| *c == [0, 0, 0]), "outer rim black");
        assert_eq!(img.get_pixel(41, 40).0, [255, 0, 255], "the line itself");
        assert_eq!(img.get_pixel(42, 40).0, [255, 255, 255], "inner rim white");
        assert_ne!(img.get_pixel(50, 40).0, [255, 255, 255], "inside untouched");
    }
}

#[cfg(test)]
mod sixel_tests {
    use super::*;

    /// The decoded pixels of a sixel protocol's image.
    fn decoded(p: &Protocol) -> (Vec<u8>, usize, usize) {
        let Protocol::Sixel(s) = p else {
            panic!("not a sixel")
        };
        let at = s.data.find("\x1bP").expect("a DCS");
        let img =
            icy_sixel::SixelImage::decode(&s.data.as_bytes()[at..]).expect("the sixel decodes");
        (img.pixels, img.width, img.height)
    }

    /// Pixels of exactly `rgb` at least `margin` pixels away from the outline's band.
    fn strays(
        px: &[u8],
        w: usize,
        h: usize,
        rgb: [u8; 3],
        band: (usize, usize, usize, usize),
    ) -> usize {
        let (x0, y0, x1, y1) = band;
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| x + 2 < x0 || x > x1 + 2 || y + 2 < y0 || y > y1 + 2)
            .filter(|&(x, y)| px[(y * w + x) * 4..(y * w + x) * 4 + 3] == rgb)
            .count()
    }

    #[test]
    fn the_outline_colour_never_speckles_the_frame() {
        // Read back from the sixel sent: no pixel of the outline's palette entry away from
        // the outline (a dithering quantiser may pick it for frame pixels nearby).
        let mut picker = Picker::halfblocks();
        picker.set_protocol_type(ProtocolType::Sixel);
        // A frame of many colours near the cursor's magenta: what a dithering quantiser
        // turns into speckles of the outline's palette entry.
        let frame = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../episodes/village_1/frames/frame_0'0.jpg"
        );
        let src = image::open(frame).unwrap().into_rgb8();
        let magenta = [255, 0, 255];
        let o = Outline {
            x0: 100,
            y0: 100,
            x1: 200,
            y1: 180,
            of_w: 640,
            of_h: 360,
        };
        let r = encode(&picker, &src, (120, 34), Some(o), magenta).unwrap();
        let (px, w, h) = decoded(&r.protocol);
        let band = (100 * w / 640, 100 * h / 360, 200 * w / 640, 180 * h / 360);
        // The outline's colour as the palette holds it: a pixel in the middle of its band
        // (the band is black, the colour, white, from the outside in).
        let t = (picker.font_size().width as usize / 4).max(3);
        let (mx, my) = (band.0 + t / 2, (band.1 + band.3) / 2);
        let i = (my * w + mx) * 4;
        let drawn: [u8; 3] = [px[i], px[i + 1], px[i + 2]];
        let near = |c: [u8; 3]| c.iter().zip(magenta).all(|(a, b)| a.abs_diff(b) < 40);
        assert!(near(drawn), "the outline is drawn in {drawn:?}");
        let n = strays(&px, w, h, drawn, band);
        assert_eq!(
            n, 0,
            "{n} pixels of the outline's colour {drawn:?} outside the outline"
        );
    }
}
