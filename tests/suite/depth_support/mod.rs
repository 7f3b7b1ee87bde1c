//! Shared helpers for the depth integration tests: a tiny A2A dataset and the tiny model.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use agrivln_depth::onnx::tiny;
use agrivln_depth::preset::{OutputKind, Preset};

/// Writes `root/{name}/` episodes with `frames` flat-coloured 64×36 JPEG frames each; frame
/// `i` of every episode has grey level `40 + 20·i`.
pub fn make_dataset(root: &Path, episodes: &[(&str, usize)]) {
    for (name, frames) in episodes {
        let ep = root.join(name);
        std::fs::create_dir_all(ep.join("frames")).unwrap();
        std::fs::write(
            ep.join("info.json"),
            r#"{"instruction": "go to the tree", "length": 3.0}"#,
        )
        .unwrap();
        std::fs::write(
            ep.join("label.json"),
            r#"[{"action": "[FORWARD]", "time_range": [0.0, 0.4]}, {"action": "[STOP]", "time_range": [0.4, 1.0]}]"#,
        )
        .unwrap();
        for i in 0..*frames {
            let key = format!("{}'{}", (i * 2) / 10, (i * 2) % 10);
            let g = grey(i);
            let img = image::RgbImage::from_pixel(64, 36, image::Rgb([g, g, g]));
            img.save(ep.join("frames").join(format!("frame_{key}.jpg")))
                .unwrap();
        }
    }
}

/// Grey level of frame `i`.
pub fn grey(i: usize) -> u8 {
    (40 + 20 * i) as u8
}

/// What the tiny model gives for a flat grey frame under [`tiny_preset`].
pub fn tiny_depth(grey: u8) -> f32 {
    tiny::TINY_SCALE * (f32::from(grey) / 255.0) + tiny::TINY_OFFSET
}

/// Writes the tiny model (dynamic H and W) to `dir/tiny.onnx`.
pub fn write_tiny_model(dir: &Path) -> PathBuf {
    let p = dir.join("tiny.onnx");
    std::fs::write(&p, tiny::tiny_model(None)).unwrap();
    p
}

/// A custom preset for the tiny model: 36×64 input, no normalisation, metres.
pub fn tiny_preset() -> Preset {
    Preset {
        name: "custom".into(),
        input_names: Vec::new(),
        height: 36,
        width: 64,
        mean: [0.0; 3],
        std: [1.0; 3],
        output: OutputKind::Metres,
        output_name: None,
        max_depth: None,
    }
}

/// Writes the tiny preset as TOML for the command line.
pub fn write_tiny_preset(dir: &Path) -> PathBuf {
    let p = dir.join("tiny.toml");
    std::fs::write(
        &p,
        "height = 36\nwidth = 64\nmean = [0.0, 0.0, 0.0]\nstd = [1.0, 1.0, 1.0]\noutput = \"metres\"\n",
    )
    .unwrap();
    p
}
