//! Model presets: what a depth network expects and what it returns, so users need not get
//! input names, sizes, normalisation or output units right by hand.

use std::path::Path;

use super::estimator::Units;
use super::preprocess::InputSpec;

/// ImageNet mean (RGB), used by Depth Anything V2.
pub(crate) const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet standard deviation (RGB).
pub(crate) const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// What a model's (first) output holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputKind {
    /// Relative values (affine-invariant depth or disparity): labelled relative.
    Relative,
    /// Metric depth in metres.
    Metres,
    /// Depth Pro: canonical inverse depth plus a second output with the focal length in
    /// pixels at the network width (name containing `focal`) or the field of view in degrees
    /// (name containing `fov`); converted to metres as `depth = f_px / (W · inverse)`.
    InverseDepthFocal,
}

impl OutputKind {
    /// The units of the depth this output becomes.
    pub fn units(self) -> Units {
        match self {
            OutputKind::Relative => Units::Relative,
            OutputKind::Metres | OutputKind::InverseDepthFocal => Units::Metres,
        }
    }
}

/// A depth model preset.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Preset {
    /// Preset name (`depth-anything-v2`, …, `custom`).
    #[serde(default = "custom_name")]
    pub name: String,
    /// Accepted input names; empty accepts the model's only image input.
    #[serde(default)]
    pub input_names: Vec<String>,
    /// Network input height used when the model's height is dynamic.
    pub height: usize,
    /// Network input width used when the model's width is dynamic.
    pub width: usize,
    /// Per-channel mean (RGB) after scaling pixels to [0, 1].
    pub mean: [f32; 3],
    /// Per-channel standard deviation (RGB).
    pub std: [f32; 3],
    /// What the output holds.
    pub output: OutputKind,
    /// The depth output's name; `None` takes the first output.
    #[serde(default)]
    pub output_name: Option<String>,
    /// Metric models: the largest depth the model can give (values are clamped to it).
    #[serde(default)]
    pub max_depth: Option<f32>,
}

fn custom_name() -> String {
    "custom".into()
}

/// Names of the built-in presets.
pub const PRESET_NAMES: [&str; 5] = [
    "depth-anything-v2",
    "depth-anything-v2-metric-indoor",
    "depth-anything-v2-metric-outdoor",
    "depth-pro",
    "pixel-perfect-depth",
];

/// Depth Anything V2 on 16:9 frames: the upstream rule (short side 518, the other side kept in
/// proportion and rounded up to a multiple of 14) gives 518×924.
const DA_V2_HEIGHT: usize = 518;
const DA_V2_WIDTH: usize = 924;

impl Preset {
    /// A built-in preset by name.
    pub fn builtin(name: &str) -> Option<Preset> {
        let da = |name: &str, output, max_depth| Preset {
            name: name.into(),
            input_names: vec!["image".into(), "pixel_values".into(), "input".into()],
            height: DA_V2_HEIGHT,
            width: DA_V2_WIDTH,
            mean: IMAGENET_MEAN,
            std: IMAGENET_STD,
            output,
            output_name: None,
            max_depth,
        };
        Some(match name {
            // Relative disparity (larger = nearer).
            "depth-anything-v2" => da(name, OutputKind::Relative, None),
            // Metric fine-tunes: sigmoid × max depth inside the graph, in metres.
            "depth-anything-v2-metric-indoor" => da(name, OutputKind::Metres, Some(20.0)),
            "depth-anything-v2-metric-outdoor" => da(name, OutputKind::Metres, Some(80.0)),
            "depth-pro" => Preset {
                name: name.into(),
                input_names: vec!["pixel_values".into(), "image".into(), "input".into()],
                height: 1536,
                width: 1536,
                mean: [0.5; 3],
                std: [0.5; 3],
                output: OutputKind::InverseDepthFocal,
                output_name: None,
                max_depth: None,
            },
            // Relative (affine-invariant) depth; the upstream inference resolution 768×1024.
            "pixel-perfect-depth" => Preset {
                name: name.into(),
                input_names: vec!["image".into(), "pixel_values".into(), "input".into()],
                height: 768,
                width: 1024,
                mean: IMAGENET_MEAN,
                std: IMAGENET_STD,
                output: OutputKind::Relative,
                output_name: None,
                max_depth: None,
            },
            _ => return None,
        })
    }

    /// Reads a `custom` preset from a TOML file (the fields of [`Preset`]).
    pub fn from_toml_file(path: &Path) -> anyhow::Result<Preset> {
        let bytes = agrivln_core::fsio::read_bytes(path, agrivln_core::fsio::FileKind::Text)?;
        let text = String::from_utf8(bytes).map_err(|_| {
            anyhow::anyhow!("{}: the preset file is not UTF-8 text", path.display())
        })?;
        let p: Preset = toml::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "{}: not a valid preset ({}); expected fields height, width, mean, std, output = \"relative\" | \"metres\" | \"inverse-depth-focal\", and optionally input_names, output_name, max_depth",
                path.display(),
                e.message()
            )
        })?;
        p.validate()
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        Ok(p)
    }

    /// Checks sizes and standard deviations.
    pub fn validate(&self) -> Result<(), String> {
        if self.height == 0 || self.width == 0 {
            return Err(format!(
                "input size {}x{} must be positive",
                self.height, self.width
            ));
        }
        if self.std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format!("std {:?} must be positive", self.std));
        }
        Ok(())
    }

    /// The units of this preset's depth.
    pub fn units(&self) -> Units {
        self.output.units()
    }

    /// The input spec at a given network size.
    pub(crate) fn input_spec(&self, height: usize, width: usize) -> InputSpec {
        InputSpec {
            height,
            width,
            mean: self.mean,
            std: self.std,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_carry_units_and_sizes() {
        for n in PRESET_NAMES {
            let p = Preset::builtin(n).unwrap();
            assert_eq!(p.name, n);
            p.validate().unwrap();
        }
        assert_eq!(
            Preset::builtin("depth-anything-v2").unwrap().units(),
            Units::Relative
        );
        assert_eq!(
            Preset::builtin("pixel-perfect-depth").unwrap().units(),
            Units::Relative
        );
        let outdoor = Preset::builtin("depth-anything-v2-metric-outdoor").unwrap();
        assert_eq!(
            (outdoor.units(), outdoor.max_depth),
            (Units::Metres, Some(80.0))
        );
        let pro = Preset::builtin("depth-pro").unwrap();
        assert_eq!(
            (pro.height, pro.width, pro.units()),
            (1536, 1536, Units::Metres)
        );
        assert_eq!(DA_V2_WIDTH % 14, 0);
        assert!(Preset::builtin("midas").is_none());
    }

    #[test]
    fn reads_custom_toml() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.toml");
        std::fs::write(
            &p,
            "input_names = [\"x\"]\nheight = 64\nwidth = 96\nmean = [0.5, 0.5, 0.5]\nstd = [0.5, 0.5, 0.5]\noutput = \"metres\"\nmax_depth = 10.0\n",
        )
        .unwrap();
        let preset = Preset::from_toml_file(&p).unwrap();
        assert_eq!(
            (preset.name.as_str(), preset.height, preset.width),
            ("custom", 64, 96)
        );
        assert_eq!(preset.units(), Units::Metres);
        std::fs::write(&p, "height = 64\nwidth = 96\n").unwrap();
        let e = Preset::from_toml_file(&p).unwrap_err().to_string();
        assert!(
            e.contains("not a valid preset") && e.contains("expected fields"),
            "{e}"
        );
    }
}
