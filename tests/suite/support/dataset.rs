//! Tiny A2A datasets written on the fly.

use std::path::Path;

use serde_json::json;

/// Writes episode `name` (e.g. `farm_1`) with labels `(action, start, end)` and a frame for
/// every step up to the label stop + 0.4 s, each `w`×`h` pixels.
pub fn episode(root: &Path, name: &str, labels: &[(&str, f64, f64)], w: u32, h: u32) {
    let dir = root.join(name);
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    std::fs::write(
        dir.join("info.json"),
        json!({"instruction": "Walk to the gate and stop there.", "length": 8.0}).to_string(),
    )
    .unwrap();
    let l: Vec<_> = labels
        .iter()
        .map(|(a, s, e)| json!({"action": a, "time_range": [s, e]}))
        .collect();
    std::fs::write(dir.join("label.json"), serde_json::to_string(&l).unwrap()).unwrap();
    let stop = labels.iter().find(|l| l.0 == "[STOP]").unwrap().1;
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    });
    let mut jpeg = std::io::Cursor::new(Vec::new());
    img.write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    let jpeg = jpeg.into_inner();
    for k in agrivln_core::episode::episode::step_keys(stop) {
        std::fs::write(dir.join("frames").join(k.frame_name()), &jpeg).unwrap();
    }
}

/// Three small episodes.
pub fn tiny(root: &Path) {
    episode(
        root,
        "farm_1",
        &[("[FORWARD]", 0.0, 3.0), ("[STOP]", 3.0, 4.0)],
        64,
        36,
    );
    episode(
        root,
        "farm_2",
        &[
            ("[FORWARD]", 0.0, 2.0),
            ("[LEFT ROTATE]", 2.0, 2.6),
            ("[FORWARD]", 2.6, 4.0),
            ("[STOP]", 4.0, 5.0),
        ],
        64,
        36,
    );
    episode(
        root,
        "garden_1",
        &[("[FORWARD]", 0.0, 2.4), ("[STOP]", 2.4, 3.0)],
        64,
        36,
    );
}
