//! A finished figure and how it is written: SVG keeps text as text and embeds the images;
//! PNG renders that same SVG. The format comes from the file's extension.

use std::path::Path;

use anyhow::bail;

use super::render::{self, RenderError};
use super::svg::Svg;
use agrivln_core::fsio;

/// What a file name asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.svg`.
    Svg,
    /// `.png`.
    Png,
}

impl Format {
    /// The format of `path` by its extension (any case); anything else is refused.
    pub fn of(path: &Path, flag: &str) -> anyhow::Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ if path.is_dir() => bail!(
                "{flag} {}: is a folder; name the figure's file inside it, e.g. {}",
                path.display(),
                path.join("figure.png").display()
            ),
            _ => bail!(
                "{flag} {}: unknown picture format; name the file .png or .svg",
                path.display()
            ),
        }
    }
}

/// A drawn figure: the document in user units, at its natural size.
#[derive(Debug, Clone)]
pub struct Figure {
    doc: Svg,
}

impl Figure {
    /// Wraps a finished document.
    pub fn new(doc: Svg) -> Figure {
        Figure { doc }
    }

    /// Its natural size in user units (one unit = one PNG pixel at the natural size).
    pub fn size(&self) -> (f32, f32) {
        self.doc.size()
    }

    /// The SVG text, `width` pt wide (default: the natural width, one pt per unit).
    pub fn svg(&self, width: Option<f32>) -> String {
        let (w, h) = self.doc.size();
        let out_w = width.unwrap_or(w);
        self.doc.finish(out_w, h * out_w / w, "pt")
    }

    /// The PNG bytes, `width` px wide (default: the natural width, where the depth map's
    /// pixels are exactly `agrivln depth render`'s).
    pub fn png(&self, width: Option<u32>) -> Result<Vec<u8>, RenderError> {
        let (w, h) = self.doc.size();
        let px = width.unwrap_or(w.round() as u32);
        render::png(&self.doc.finish(w, h, ""), px)
    }

    /// The rendered pixels (for animations), `width` px wide.
    pub fn pixmap(&self, width: Option<u32>) -> Result<resvg::tiny_skia::Pixmap, RenderError> {
        let (w, h) = self.doc.size();
        render::pixmap(
            &self.doc.finish(w, h, ""),
            width.unwrap_or(w.round() as u32),
        )
    }

    /// The bytes of the figure in `format`; `width` is pt for SVG and px for PNG.
    pub fn bytes(&self, format: Format, width: Option<u32>) -> anyhow::Result<Vec<u8>> {
        Ok(match format {
            Format::Svg => self.svg(width.map(|w| w as f32)).into_bytes(),
            Format::Png => self.png(width)?,
        })
    }

    /// Writes the figure atomically to `path`, in the format its extension names.
    pub fn write(&self, path: &Path, width: Option<u32>) -> anyhow::Result<()> {
        let format = Format::of(path, "--out")?;
        write_bytes(path, &self.bytes(format, width)?)
    }
}

/// Refuses, before any drawing, a target whose folder does not exist or that is a folder.
pub fn check_target(path: &Path) -> anyhow::Result<()> {
    if path.is_dir() {
        bail!(
            "{}: is a folder; name the figure's file, e.g. {}",
            path.display(),
            path.join("figure.png").display()
        );
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty())
        && !parent.is_dir()
    {
        bail!(
            "{}: cannot write the figure: the folder {} does not exist; create it or choose another path",
            path.display(),
            parent.display()
        );
    }
    Ok(())
}

/// Writes output bytes atomically (docs/architecture.md, "Files and safety"), with a
/// sentence that names the file when it cannot.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    check_target(path)?;
    fsio::write_atomic(path, bytes).map_err(|e| {
        anyhow::anyhow!(
            "{}: cannot write the figure ({}); choose a writable path",
            path.display(),
            e.what
        )
    })
}
