//! SVG to PNG: the same document the SVG output holds, rasterised by resvg with the shipped
//! font alone, so a PNG is identical on every machine.

use resvg::tiny_skia;
use resvg::usvg;

use super::font;

/// The largest PNG side drawn (a figure is a page, not a poster; this bounds memory).
pub(crate) const MAX_SIDE: u32 = 8192;

/// Why an SVG could not be rendered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The document did not parse (a defect of the figure code, reported, not panicked).
    #[error("the figure's SVG does not parse: {0}")]
    Parse(String),
    /// The requested size is 0 or above [`MAX_SIDE`].
    #[error("a {0}×{1} px picture is outside 1 to {MAX_SIDE} px a side: choose a smaller --width")]
    Size(u32, u32),
}

/// Parses an SVG with the shipped font.
pub fn parse(svg: &str) -> Result<usvg::Tree, RenderError> {
    let opt = usvg::Options {
        fontdb: font::database(),
        font_family: font::FAMILY.into(),
        ..Default::default()
    };
    usvg::Tree::from_str(svg, &opt).map_err(|e| RenderError::Parse(e.to_string()))
}

/// Renders an SVG to an RGBA pixmap `width` px wide (height from the aspect ratio).
pub fn pixmap(svg: &str, width: u32) -> Result<tiny_skia::Pixmap, RenderError> {
    let tree = parse(svg)?;
    let size = tree.size();
    let scale = width as f32 / size.width();
    let height = (size.height() * scale).round() as u32;
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::Size(width, height));
    }
    let mut pm = tiny_skia::Pixmap::new(width, height).ok_or(RenderError::Size(width, height))?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pm.as_mut(),
    );
    Ok(pm)
}

/// Renders an SVG to PNG bytes `width` px wide. Figures paint an opaque background, so the
/// pixels are plain RGB (alpha 255), written as an RGB PNG.
pub fn png(svg: &str, width: u32) -> Result<Vec<u8>, RenderError> {
    let pm = pixmap(svg, width)?;
    Ok(encode(&to_rgb(&pm)))
}

/// PNG bytes of an RGB image, compressed well: figures go into papers and repositories.
pub fn encode(img: &image::RgbImage) -> Vec<u8> {
    use image::ImageEncoder as _;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut buf = Vec::new();
    let enc =
        PngEncoder::new_with_quality(&mut buf, CompressionType::Default, FilterType::Adaptive);
    // Encoding a well-formed in-memory RGB8 buffer cannot fail.
    enc.write_image(
        img.as_raw(),
        img.width(),
        img.height(),
        image::ExtendedColorType::Rgb8,
    )
    .expect("PNG encode in memory");
    buf
}

/// The pixmap's pixels as RGB, over white where not opaque.
pub(crate) fn to_rgb(pm: &tiny_skia::Pixmap) -> image::RgbImage {
    let mut out = Vec::with_capacity((pm.width() * pm.height() * 3) as usize);
    for p in pm.pixels() {
        let c = p.demultiply();
        let a = c.alpha() as u32;
        let over = |v: u8| ((v as u32 * a + 255 * (255 - a) + 127) / 255) as u8;
        out.extend_from_slice(&[over(c.red()), over(c.green()), over(c.blue())]);
    }
    image::RgbImage::from_raw(pm.width(), pm.height(), out).expect("buffer size")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_text_with_the_shipped_font() {
        let svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"100\" height=\"40\" viewBox=\"0 0 100 40\"><rect width=\"100\" height=\"40\" fill=\"#ffffff\"/><text x=\"5\" y=\"30\" font-family=\"{}\" font-size=\"24\" fill=\"#000000\">Hg</text></svg>",
            font::FAMILY
        );
        let img = to_rgb(&pixmap(&svg, 100).unwrap());
        let dark = img.pixels().filter(|p| p.0[0] < 100).count();
        assert!(dark > 50, "text was drawn: {dark} dark pixels");
        assert!(matches!(pixmap(&svg, 0), Err(RenderError::Size(..))));
        assert!(matches!(parse("<svg"), Err(RenderError::Parse(_))));
    }
}
