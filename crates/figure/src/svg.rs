//! A small SVG document builder: every figure is written through it, so the SVG output and
//! the PNG rendered from it (crates/figure/src/render.rs) are one drawing. Numbers are written with
//! fixed precision, so the same inputs give the same bytes.

use std::fmt::Write as _;

use base64::Engine as _;

use super::font::FAMILY;

/// An RGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`.
    pub fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }

    /// From a byte triple.
    pub(crate) fn from_bytes(b: [u8; 3]) -> Rgb {
        Rgb(b[0], b[1], b[2])
    }

    /// Relative luminance (0 dark … 1 light), to pick readable text over a fill.
    pub(crate) fn luminance(self) -> f32 {
        (0.299 * self.0 as f32 + 0.587 * self.1 as f32 + 0.114 * self.2 as f32) / 255.0
    }
}

/// Horizontal anchor of a text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// Left edge at x.
    Start,
    /// Centre at x.
    Middle,
    /// Right edge at x.
    End,
}

impl Anchor {
    fn as_str(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// A run of text within a line, optionally marked (coloured and underlined).
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    pub text: String,
    /// The mark colour, if marked.
    pub mark: Option<Rgb>,
}

/// Writes `v` with at most two decimals and no trailing zeros (stable across platforms).
pub fn num(v: f32) -> String {
    let r = (v * 100.0).round() / 100.0;
    let r = if r == 0.0 { 0.0 } else { r };
    let mut s = format!("{r:.2}");
    while s.ends_with('0') {
        s.pop();
    }
    if s.ends_with('.') {
        s.pop();
    }
    s
}

/// Escapes text for XML content and attribute values, so the document parses whatever a
/// model or a dataset wrote: C0 controls (which XML 1.0 cannot hold; tab, newline and
/// carriage return would be normalised away in attributes) become spaces, and U+FFFE and
/// U+FFFF (not XML 1.0 characters either) become U+FFFD. Rust strings hold no lone
/// surrogates, so every other character is allowed.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c if (c as u32) < 0x20 => out.push(' '),
            '\u{fffe}' | '\u{ffff}' => out.push(char::REPLACEMENT_CHARACTER),
            c => out.push(c),
        }
    }
    out
}

/// An SVG document being built, in user units (`viewBox 0 0 width height`).
#[derive(Debug, Clone)]
pub struct Svg {
    width: f32,
    height: f32,
    defs: String,
    body: String,
}

impl Svg {
    /// An empty document of the given size in user units.
    pub fn new(width: f32, height: f32) -> Svg {
        Svg {
            width,
            height,
            defs: String::new(),
            body: String::new(),
        }
    }

    /// The size in user units.
    pub fn size(&self) -> (f32, f32) {
        (self.width, self.height)
    }

    /// Changes the height (layouts that learn it while drawing).
    pub(crate) fn set_height(&mut self, h: f32) {
        self.height = h;
    }

    /// Adds raw markup to `<defs>` (patterns).
    pub fn def(&mut self, markup: &str) {
        self.defs.push_str(markup);
        self.defs.push('\n');
    }

    /// Opens a group with an id (the panels; tests and editors find them by it).
    pub(crate) fn open_group(&mut self, id: &str) {
        let _ = writeln!(self.body, "<g id=\"{}\">", escape(id));
    }

    /// Closes the last group.
    pub(crate) fn close_group(&mut self) {
        self.body.push_str("</g>\n");
    }

    /// A filled rectangle, optionally stroked.
    pub fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, fill: &str, stroke: Option<(Rgb, f32)>) {
        let _ = write!(
            self.body,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"",
            num(x),
            num(y),
            num(w.max(0.0)),
            num(h.max(0.0)),
            fill
        );
        if let Some((c, sw)) = stroke {
            let _ = write!(
                self.body,
                " stroke=\"{}\" stroke-width=\"{}\"",
                c.hex(),
                num(sw)
            );
        }
        self.body.push_str("/>\n");
    }

    /// A straight line.
    pub fn line(&mut self, x1: f32, y1: f32, x2: f32, y2: f32, c: Rgb, w: f32) {
        let _ = writeln!(
            self.body,
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"{}\"/>",
            num(x1),
            num(y1),
            num(x2),
            num(y2),
            c.hex(),
            num(w)
        );
    }

    /// A polygon outline or fill.
    pub(crate) fn polygon(&mut self, points: &[(f32, f32)], fill: &str) {
        let pts: Vec<String> = points
            .iter()
            .map(|(x, y)| format!("{},{}", num(*x), num(*y)))
            .collect();
        let _ = writeln!(
            self.body,
            "<polygon points=\"{}\" fill=\"{fill}\"/>",
            pts.join(" ")
        );
    }

    /// One line of text (baseline at y).
    pub fn text(&mut self, x: f32, y: f32, size: f32, fill: Rgb, anchor: Anchor, s: &str) {
        self.spans(
            x,
            y,
            size,
            fill,
            anchor,
            &[Span {
                text: s.to_string(),
                mark: None,
            }],
        );
    }

    /// One line of text made of spans; marked spans are coloured and underlined, so they
    /// read in greyscale too.
    pub fn spans(&mut self, x: f32, y: f32, size: f32, fill: Rgb, anchor: Anchor, spans: &[Span]) {
        let _ = write!(
            self.body,
            "<text x=\"{}\" y=\"{}\" font-family=\"{FAMILY}\" font-size=\"{}\" fill=\"{}\" text-anchor=\"{}\" xml:space=\"preserve\">",
            num(x),
            num(y),
            num(size),
            fill.hex(),
            anchor.as_str()
        );
        for s in spans {
            match s.mark {
                None => self.body.push_str(&escape(&s.text)),
                Some(c) => {
                    let _ = write!(
                        self.body,
                        "<tspan class=\"claim\" fill=\"{}\" text-decoration=\"underline\">{}</tspan>",
                        c.hex(),
                        escape(&s.text)
                    );
                }
            }
        }
        self.body.push_str("</text>\n");
    }

    /// An embedded raster image (`mime` image/png or image/jpeg). `pixelated` keeps every
    /// source pixel a sharp square (the depth map, whose pixels are data).
    #[allow(clippy::too_many_arguments)]
    pub fn image(
        &mut self,
        id: &str,
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        mime: &str,
        bytes: &[u8],
        pixelated: bool,
    ) {
        let data = base64::engine::general_purpose::STANDARD.encode(bytes);
        let _ = writeln!(
            self.body,
            "<image id=\"{}\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" preserveAspectRatio=\"none\"{} xlink:href=\"data:{mime};base64,{data}\"/>",
            escape(id),
            num(x),
            num(y),
            num(w),
            num(h),
            if pixelated {
                " image-rendering=\"optimizeSpeed\""
            } else {
                ""
            }
        );
    }

    /// The document, `width`×`height` given in `unit` ("" for px, or "pt"); the drawing keeps
    /// its own user units through the viewBox.
    pub fn finish(&self, width: f32, height: f32, unit: &str) -> String {
        let mut s = String::with_capacity(self.body.len() + self.defs.len() + 512);
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" version=\"1.1\" width=\"{}{unit}\" height=\"{}{unit}\" viewBox=\"0 0 {} {}\">",
            num(width),
            num(height),
            num(self.width),
            num(self.height)
        );
        if !self.defs.is_empty() {
            s.push_str("<defs>\n");
            s.push_str(&self.defs);
            s.push_str("</defs>\n");
        }
        s.push_str(&self.body);
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_text_are_written_stably() {
        assert_eq!(num(1.0), "1");
        assert_eq!(num(1.256), "1.26");
        assert_eq!(num(-0.001), "0");
        assert_eq!(escape("a<b & \"c\"\u{1}"), "a&lt;b &amp; &quot;c&quot; ");
        assert_eq!(escape("\u{fffe}\u{ffff}\u{1}x"), "\u{fffd}\u{fffd} x");
        let mut s = Svg::new(10.0, 20.0);
        s.text(1.0, 2.0, 3.0, Rgb(0, 0, 0), Anchor::Start, "x<y");
        let doc = s.finish(10.0, 20.0, "pt");
        assert!(doc.contains("width=\"10pt\""));
        assert!(doc.contains(">x&lt;y</text>"));
    }
}
