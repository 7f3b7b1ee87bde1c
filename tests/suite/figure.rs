//! `agrivln figure` and `eval --plot`: the SVG's structure and texts, the depth map's pixels
//! against `agrivln depth render`, byte-identical repeats, strips, GIF frames, bad input.

use crate::common;

use std::path::{Path, PathBuf};

use base64::Engine as _;
use common::{agrivln, stderr};
use ndarray::Array2;
use serde_json::json;

fn episodes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("episodes")
}

/// A run of farm_1 (label: FORWARD to 5.081 s, then STOP): FORWARD everywhere but a wrong
/// LEFT ROTATE at 0'4, STOP at 5'2, each with a thought.
fn write_run(root: &Path, name: &str) -> PathBuf {
    let run = root.join(name);
    let ep = run.join("farm_1");
    std::fs::create_dir_all(&ep).unwrap();
    let preds: Vec<_> = (0..=31)
        .map(|i| {
            let key = format!("{}'{}", i * 2 / 10, i * 2 % 10);
            let action = match i {
                2 => "[LEFT ROTATE]",
                26.. => "[STOP]",
                _ => "[FORWARD]",
            };
            json!({"time": key, "action": action,
                   "thought": format!("Step {i}: the farmer in the red shirt is ahead between the crop rows, so I keep going."),
                   "state": null, "judge": "null"})
        })
        .collect();
    std::fs::write(
        ep.join("predict.json"),
        serde_json::to_string(&preds).unwrap(),
    )
    .unwrap();
    run
}

/// A depth folder for farm_1 with a known ramp at every step (fast: no ray casting).
fn write_depth(root: &Path) -> PathBuf {
    let dir = root.join("depth");
    for i in 0..=31u32 {
        let key = agrivln_core::episode::TimeKey::from_step(i as usize);
        let d = Array2::from_shape_fn((360, 640), |(y, x)| {
            1.0 + x as f32 * 0.05 + y as f32 * 0.01 + i as f32 * 0.1
        });
        agrivln_depth::npz::write_depth(&dir.join("farm_1").join(format!("frame_{key}.npz")), &d)
            .unwrap();
    }
    // A folder says what its values are (as `agrivln depth run` writes it).
    std::fs::write(dir.join("meta.json"), r#"{"units": "metres"}"#).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The attribute `name` of the first element with `id="{id}"`.
fn attr(svg: &str, id: &str, name: &str) -> String {
    let at = svg
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no {id}"));
    let tail = &svg[at..];
    let end = tail.find('>').unwrap();
    let el = &tail[..end];
    let k = el
        .find(&format!(" {name}=\""))
        .unwrap_or_else(|| panic!("no {name} on {id}"));
    let v = &el[k + name.len() + 3..];
    v[..v.find('"').unwrap()].to_string()
}

#[test]
fn a_step_figure_has_every_panel_and_the_exact_depth_map() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "depth-rule");
    let depth = write_depth(tmp.path());
    let svg_path = tmp.path().join("step.svg");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--at",
        "0'4",
        "--depth",
        s(&depth),
        "--out",
        s(&svg_path),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for id in [
        "panel-frame",
        "panel-depth",
        "colour-bar",
        "panel-matrix",
        "panel-actions",
        "panel-thought",
    ] {
        assert!(svg.contains(&format!("id=\"{id}\"")), "{id} missing");
    }
    for text in [
        "farm_1 · step 0'4",
        "Action at 0'4 vs label",
        "[LEFT ROTATE]",
        "✗ wrong",
        "[FORWARD]",
        "Thought — depth-rule",
        "Step 2: the farmer",
        "Depth map (turbo_r, m)",
        "Depth matrix 16×9 (m)",
        "font-family=\"DejaVu Sans\"",
    ] {
        assert!(svg.contains(text), "{text:?} missing");
    }
    // The matrix shows the values the model reads: D[20, 20] = 1 + 1 + 0.2 + 0.2 = 2.4.
    assert!(svg.contains(">2.4</text>"));
    // The embedded depth map is the very PNG `depth render` writes.
    let npz = depth.join("farm_1/frame_0'4.npz");
    let rendered = tmp.path().join("map.png");
    let o = agrivln(&["depth", "render", s(&npz), s(&rendered)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = std::fs::read(&rendered).unwrap();
    let href = attr(&svg, "depth-map", "xlink:href");
    let got = base64::engine::general_purpose::STANDARD
        .decode(href.strip_prefix("data:image/png;base64,").unwrap())
        .unwrap();
    assert_eq!(got, want, "embedded depth map differs from depth render");
    // And the PNG at its natural size shows those pixels exactly.
    let png_path = tmp.path().join("step.png");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--at",
        "0'4",
        "--depth",
        s(&depth),
        "--out",
        s(&png_path),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fig = image::open(&png_path).unwrap().to_rgb8();
    let map = image::load_from_memory(&want).unwrap().to_rgb8();
    let x: u32 = attr(&svg, "depth-map", "x").parse().unwrap();
    let y: u32 = attr(&svg, "depth-map", "y").parse().unwrap();
    let view_w: f32 = svg
        .split("viewBox=\"0 0 ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(fig.width() as f32, view_w);
    // The outline is drawn over the map's edge: compare inside it.
    let mut diff = 0;
    for yy in 1..map.height() - 1 {
        for xx in 1..map.width() - 1 {
            if fig.get_pixel(x + xx, y + yy) != map.get_pixel(xx, yy) {
                diff += 1;
            }
        }
    }
    assert_eq!(diff, 0, "{diff} depth map pixels differ");
}

#[test]
fn the_same_inputs_give_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r");
    let depth = write_depth(tmp.path());
    let mut outs = Vec::new();
    for i in 0..2 {
        for ext in ["png", "svg"] {
            let p = tmp.path().join(format!("f{i}.{ext}"));
            let o = agrivln(&[
                "figure",
                s(&episodes()),
                "--run",
                s(&run),
                "--episode",
                "farm_1",
                "--at",
                "1'0",
                "--depth",
                s(&depth),
                "--theme",
                "dark",
                "--out",
                s(&p),
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            outs.push(std::fs::read(&p).unwrap());
        }
    }
    assert_eq!(outs[0], outs[2], "PNG differs between two runs");
    assert_eq!(outs[1], outs[3], "SVG differs between two runs");
}

#[test]
fn panels_width_and_fonts_are_options() {
    let tmp = tempfile::tempdir().unwrap();
    let depth = write_depth(tmp.path());
    let p = tmp.path().join("small.png");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--episode",
        "farm_1",
        "--at",
        "0'0",
        "--depth",
        s(&depth),
        "--panels",
        "frame,depth",
        "--width",
        "800",
        "--out",
        s(&p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(&p).unwrap().width(), 800);
    let svg_p = tmp.path().join("small.svg");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--episode",
        "farm_1",
        "--at",
        "0'0",
        "--depth",
        s(&depth),
        "--panels",
        "frame,depth",
        "--width",
        "400",
        "--font-size",
        "24",
        "--out",
        s(&svg_p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&svg_p).unwrap();
    assert!(svg.contains("width=\"400pt\""));
    assert!(svg.contains("id=\"panel-depth\"") && !svg.contains("id=\"panel-matrix\""));
    assert!(!svg.contains("id=\"panel-thought\""));
    // Titles are 1.05 × the body size.
    assert!(svg.contains("font-size=\"25.2\""));
}

#[test]
fn a_strip_shows_each_step_with_its_action_and_label() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r");
    let depth = write_depth(tmp.path());
    let p = tmp.path().join("strip.svg");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--strip",
        "--times",
        "0'0,0'4,5'2",
        "--strip-depth",
        "--depth",
        s(&depth),
        "--out",
        s(&p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&p).unwrap();
    for k in ["0'0", "0'4", "5'2"] {
        assert!(svg.contains(&format!("id=\"frame-{k}\"")), "frame {k}");
        assert!(svg.contains(&format!("id=\"depth-{k}\"")), "depth {k}");
    }
    assert!(svg.contains("LEFT ROTATE ✗"));
    assert!(svg.contains("STOP ✓"));
    assert!(svg.contains("label FORWARD") && svg.contains("label STOP"));
    // --every picks every N-th step; PNG decodes.
    let p = tmp.path().join("strip.png");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--strip",
        "--every",
        "10",
        "--depth",
        s(&depth),
        "--out",
        s(&p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // farm_1's 28 steps every 10th: 0'0, 2'0, 4'0, three 320-unit columns 14 apart.
    let img = image::open(&p).unwrap();
    assert_eq!(img.width(), 2 * 24 + 3 * 320 + 2 * 14);
}

#[test]
fn an_animation_has_one_frame_per_step() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r");
    let depth = write_depth(tmp.path());
    let p = tmp.path().join("a.gif");
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--animate",
        s(&p),
        "--depth",
        s(&depth),
        "--width",
        "480",
        "--speed",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&p).unwrap();
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts.read_info(&bytes[..]).unwrap();
    assert_eq!(dec.width(), 480);
    let h = dec.height();
    let mut frames = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!((f.width, f.height), (480, h));
        assert_eq!(f.delay, 10, "0.2 s at speed 2");
        frames += 1;
    }
    // farm_1 steps while t < 5.081 + 0.4: 0'0 … 5'4, 28 steps.
    assert_eq!(frames, 28);
    // Every third step, each frame lasting its three steps in real time.
    let o = agrivln(&[
        "figure",
        s(&episodes()),
        "--run",
        s(&run),
        "--episode",
        "farm_1",
        "--animate",
        s(&p),
        "--depth",
        s(&depth),
        "--width",
        "320",
        "--every",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&p).unwrap();
    let mut dec = gif::DecodeOptions::new().read_info(&bytes[..]).unwrap();
    assert_eq!(dec.width(), 320);
    let mut frames = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        assert_eq!(f.delay, 60);
        frames += 1;
    }
    assert_eq!(frames, 10);
}

#[test]
fn bad_input_is_one_sentence_and_a_failure() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r");
    let other = tmp.path().join("other");
    std::fs::create_dir_all(other.join("garden_1")).unwrap();
    let out = tmp.path().join("x.png");
    let jpg = tmp.path().join("x.jpg");
    let mp4 = tmp.path().join("x.mp4");
    let ds = episodes();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--episode", "farm_9", "--at", "0'0", "--out", s(&out)],
            "has no such episode",
        ),
        (
            vec!["--episode", "farm_1", "--at", "9'0", "--out", s(&out)],
            "has no step at that time",
        ),
        (
            vec![
                "--episode",
                "farm_1",
                "--run",
                s(&other),
                "--at",
                "0'0",
                "--out",
                s(&out),
            ],
            "has no folder for farm_1",
        ),
        (
            vec![
                "--episode",
                "farm_1",
                "--at",
                "0'0",
                "--out",
                "/nonexistent-dir/x.png",
            ],
            "does not exist",
        ),
        (
            vec!["--episode", "farm_1", "--at", "0'0", "--out", s(&jpg)],
            "name the file .png or .svg",
        ),
        (
            vec!["--episode", "farm_1", "--animate", s(&mp4)],
            "name the file .gif",
        ),
        (vec!["--episode", "farm_1", "--out", s(&out)], "needs --at"),
    ];
    for (args, want) in cases {
        let mut all = vec!["figure", s(&ds), "--run", s(&run)];
        all.extend(args.iter().copied());
        let o = agrivln(&all);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        assert!(!out.exists());
    }
    // A read-only folder.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let ro = tmp.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let target = ro.join("x.svg");
        let o = agrivln(&[
            "figure",
            s(&ds),
            "--episode",
            "farm_1",
            "--at",
            "0'0",
            "--out",
            s(&target),
            "--panels",
            "actions",
        ]);
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        let root = std::process::Command::new("id")
            .arg("-u")
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
        if root {
            // Root ignores permissions: the write succeeds, and the figure is whole.
            assert!(o.status.success(), "{}", stderr(&o));
            assert!(std::fs::read_to_string(&target).unwrap().contains("</svg>"));
        } else {
            assert!(!o.status.success());
            let e = stderr(&o);
            assert!(
                e.contains("cannot write the figure") && e.trim().lines().count() == 1,
                "{e}"
            );
            assert!(!target.exists());
        }
        // A file where the folder goes fails for everyone, root included.
        let file = tmp.path().join("a-file");
        std::fs::write(&file, b"x").unwrap();
        let o = agrivln(&[
            "figure",
            s(&ds),
            "--episode",
            "farm_1",
            "--at",
            "0'0",
            "--out",
            s(&file.join("x.svg")),
            "--panels",
            "actions",
        ]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{e}");
        assert!(
            e.contains("cannot write the figure") && e.trim().lines().count() == 1,
            "{e}"
        );
        assert_eq!(
            std::fs::read(&file).unwrap(),
            b"x",
            "the file in the way is left as it was"
        );
    }
}

#[test]
fn eval_plot_draws_bars_intervals_and_distributions() {
    let tmp = tempfile::tempdir().unwrap();
    let a = write_run(tmp.path(), "run-a");
    let b = tmp.path().join("run-b");
    common::copy_dir(&a, &b);
    // run-b never stops.
    let preds: Vec<_> = (0..=27)
        .map(|i| json!({"time": format!("{}'{}", i * 2 / 10, i * 2 % 10), "action": "[FORWARD]", "judge": "null"}))
        .collect();
    std::fs::write(
        b.join("farm_1/predict.json"),
        serde_json::to_string(&preds).unwrap(),
    )
    .unwrap();
    let svg_p = tmp.path().join("plot.svg");
    let o = agrivln(&[
        "eval",
        "--dataset",
        s(&episodes()),
        "--run",
        s(&a),
        "--run",
        s(&b),
        "--resamples",
        "200",
        "--plot",
        s(&svg_p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&svg_p).unwrap();
    agrivln_figure::render::parse(&svg).expect("the plot parses");
    for t in [
        "protocol a2a",
        "run-a",
        "run-b",
        "95% percentile-bootstrap intervals (200 resamples, seed 0)",
        "Success rate (SR) by scene",
        "NE (m) by complexity",
        "NE per episode (m)",
        "Stop-time error",
        ">farm</text>",
        ">village</text>",
        ">low complexity</text>",
        "url(#run1)",
        // Episodes without a stop (run-b never stops; the episodes with no folder neither)
        // count as 0 m in NE: marked as the table marks them.
        "‡ NE counts episodes with no stop seen as 0 m",
        "run-b (6 of 6)",
    ] {
        assert!(
            svg.contains(t),
            "{t:?} missing: {}",
            svg.lines()
                .filter(|l| l.contains('‡'))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    let ne = svg.split("<g id=\"ne-by-complexity\"").nth(1).unwrap();
    let ne = &ne[..ne.find("</g>").unwrap()];
    assert!(ne.contains("‡</text>"), "an NE bar of run-b is marked");
    let sr = svg.split("<g id=\"sr-by-scene\"").nth(1).unwrap();
    assert!(
        !sr[..sr.find("</g>").unwrap()].contains('‡'),
        "SR bars carry no ‡"
    );
    // Under the strict protocol a no-stop episode scores its distance: no mark.
    let strict = tmp.path().join("strict.svg");
    let o = agrivln(&[
        "eval",
        "--dataset",
        s(&episodes()),
        "--run",
        s(&a),
        "--run",
        s(&b),
        "--resamples",
        "200",
        "--protocol",
        "strict",
        "--plot",
        s(&strict),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!std::fs::read_to_string(&strict).unwrap().contains('‡'));
    // PNG decodes.
    let png_p = tmp.path().join("plot.png");
    let o = agrivln(&[
        "eval",
        "--dataset",
        s(&episodes()),
        "--run",
        s(&a),
        "--ci",
        "none",
        "--plot",
        s(&png_p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&png_p).unwrap();
    assert!(img.width() > 1000);
    // An unknown extension is refused before any work.
    let o = agrivln(&[
        "eval",
        "--dataset",
        s(&episodes()),
        "--run",
        s(&a),
        "--plot",
        "x.pdf",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("name the file .png or .svg"));
}

#[test]
fn claim_spans_are_marked_in_the_thought() {
    use agrivln_figure::{EpisodeData, Mark, StepOptions, step_figure, svg::Rgb};
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r");
    let depth = write_depth(tmp.path());
    let data = EpisodeData::load(&episodes(), &[run], "farm_1", Some(&depth), None, None).unwrap();
    let key = "0'2".parse().unwrap();
    let thought = data.runs[0].at(key).unwrap().0.thought.clone().unwrap();
    let start = thought.find("red shirt").unwrap();
    let opts = StepOptions {
        claims: vec![vec![Mark {
            start,
            end: start + "red shirt".len(),
            colour: Rgb(200, 0, 0),
        }]],
        ..Default::default()
    };
    let fig = step_figure(&data, key, &opts).unwrap();
    let svg = fig.svg(None);
    assert!(svg.contains("<tspan class=\"claim\" fill=\"#c80000\" text-decoration=\"underline\">red shirt</tspan>"), "{}", &svg[svg.find("panel-thought").unwrap()..][..2000]);
    // PNG bytes come from the same document.
    let png = fig.png(Some(700)).unwrap();
    assert_eq!(image::load_from_memory(&png).unwrap().width(), 700);
}

/// The outline of an SVG: each group's id and each text's content, in document order.
fn outline(svg: &str) -> String {
    let mut out = String::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<g id=\"") {
            let id = &r[..r.find('"').unwrap()];
            out.push_str(&format!("group {id}\n"));
        } else if rest.starts_with("<text ") {
            let body_start = rest.find('>').unwrap() + 1;
            let body_end = rest.find("</text>").unwrap();
            let mut text = String::new();
            let mut inside = false;
            for c in rest[body_start..body_end].chars() {
                match c {
                    '<' => inside = true,
                    '>' => inside = false,
                    c if !inside => text.push(c),
                    _ => {}
                }
            }
            out.push_str(&format!("  text {text}\n"));
            rest = &rest[body_end..];
            continue;
        }
        rest = &rest[1..];
    }
    out
}

#[test]
fn the_step_figure_structure_is_stable() {
    use agrivln_figure::{EpisodeData, StepOptions, step_figure};
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "depth-rule");
    let depth = write_depth(tmp.path());
    let data = EpisodeData::load(&episodes(), &[run], "farm_1", Some(&depth), None, None).unwrap();
    let fig = step_figure(&data, "0'4".parse().unwrap(), &StepOptions::default()).unwrap();
    insta::assert_snapshot!("figure_step_outline", outline(&fig.svg(None)));
}

/// Through the binary: a step figure of the shipped sample run marks each depth claim of the
/// thought in its verdict's colour (the depth-rule's claims are all consistent: green), and
/// `--no-claims` marks none.
#[test]
fn the_figure_command_marks_the_misalignment_finders_claims() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = root.join("sample-runs/depth-rule");
    let svg = tmp.path().join("step.svg");
    let eps = episodes();
    let args = |extra: &[&str]| {
        let mut v = vec![
            "figure",
            s(&eps),
            "--run",
            s(&run),
            "--episode",
            "farm_1",
            "--at",
            "2'4",
            "--out",
            s(&svg),
        ];
        v.extend_from_slice(extra);
        v.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let a = args(&[]);
    let o = agrivln(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    // "left 0.67, centre 2.12, right 1.26": three claims, each consistent.
    assert_eq!(text.matches("class=\"claim\"").count(), 3, "{text}");
    assert_eq!(text.matches("class=\"claim\" fill=\"#00783c\"").count(), 3);
    let a = args(&["--no-claims"]);
    let o = agrivln(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches("class=\"claim\"").count(), 0);
}

/// A step figure with claims marked resolves the claims of the step it draws, not of the
/// whole episode: with a cold cache only that frame's label map is rendered and
/// summarised, and the marks are those of the whole-episode analysis.
#[test]
fn a_step_figure_reads_the_label_map_of_its_step_only() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let run = root.join("sample-runs/depth-rule");
    let svg = tmp.path().join("step.svg");
    let eps = episodes();
    let o = crate::common::agrivln_in_cache(
        &[
            "figure",
            s(&eps),
            "--run",
            s(&run),
            "--episode",
            "farm_1",
            "--at",
            "2'4",
            "--out",
            s(&svg),
        ],
        &cache,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert_eq!(text.matches("class=\"claim\" fill=\"#00783c\"").count(), 3);
    let mut labels = Vec::new();
    let mut stack = vec![cache.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with(".labels.png") {
                labels.push(p.file_name().unwrap().to_string_lossy().into_owned());
            }
        }
    }
    assert_eq!(labels, ["frame_2'4.labels.png"], "label maps rendered");
}

/// An existing folder given as the output is named as a folder, not as an unknown format.
#[test]
fn a_folder_as_the_output_is_named_as_one() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = episodes();
    let o = agrivln(&[
        "figure",
        s(&eps),
        "--episode",
        "farm_1",
        "--at",
        "2'4",
        "--out",
        s(tmp.path()),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is a folder"), "{}", stderr(&o));
}

#[test]
fn a_thought_with_characters_xml_forbids_still_gives_a_document_that_parses() {
    let tmp = tempfile::tempdir().unwrap();
    let run = write_run(tmp.path(), "r\u{fffe}");
    let depth = write_depth(tmp.path());
    let preds = run.join("farm_1/predict.json");
    let text = std::fs::read_to_string(&preds).unwrap().replace(
        "Step 2: the farmer",
        "Step 2: \u{fffe}\\u0001\u{ffff} the farmer",
    );
    std::fs::write(&preds, text).unwrap();
    for ext in ["svg", "png"] {
        let out = tmp.path().join(format!("step.{ext}"));
        let o = agrivln(&[
            "figure",
            s(&episodes()),
            "--run",
            s(&run),
            "--episode",
            "farm_1",
            "--at",
            "0'4",
            "--depth",
            s(&depth),
            "--out",
            s(&out),
        ]);
        assert!(o.status.success(), "{ext}: {}", stderr(&o));
        if ext == "svg" {
            let svg = std::fs::read_to_string(&out).unwrap();
            let doc = roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{e}"));
            let texts: String = doc.descendants().filter_map(|n| n.text()).collect();
            assert!(
                texts.contains("Step 2: \u{fffd} \u{fffd} the farmer"),
                "{texts}"
            );
            assert!(texts.contains("Thought — r\u{fffd}"), "{texts}");
        } else {
            image::open(&out).unwrap();
        }
    }
}

/// The value of attribute `name` in one SVG element's text.
fn number_attr(el: &str, name: &str) -> f64 {
    let key = format!(" {name}=\"");
    let at = el.find(&key).unwrap_or_else(|| panic!("{name} in {el}")) + key.len();
    el[at..].split('"').next().unwrap().parse().unwrap()
}

/// Bars and whiskers stand where the evaluator's numbers put them on the panel's axis: NE
/// by complexity, each run's bar at its mean and its whisker at its interval, read back
/// from the SVG's coordinates.
#[test]
fn the_plots_bars_and_whiskers_stand_at_the_evaluators_values() {
    let tmp = tempfile::tempdir().unwrap();
    let a = write_run(tmp.path(), "run-a");
    let b = tmp.path().join("run-b");
    common::copy_dir(&a, &b);
    let preds: Vec<_> = (0..=20)
        .map(|i| json!({"time": format!("{}'{}", i * 2 / 10, i * 2 % 10), "action": if i == 20 { "[STOP]" } else { "[FORWARD]" }, "judge": "null"}))
        .collect();
    std::fs::write(
        b.join("farm_1/predict.json"),
        serde_json::to_string(&preds).unwrap(),
    )
    .unwrap();
    let svg_p = tmp.path().join("plot.svg");
    let args = |extra: &[&str]| {
        let mut v = vec![
            "eval",
            "--dataset",
            s(&episodes()),
            "--run",
            s(&a),
            "--run",
            s(&b),
            "--resamples",
            "200",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
        v.extend(extra.iter().map(|e| e.to_string()));
        v
    };
    let run = |extra: &[&str]| {
        let v = args(extra);
        let v: Vec<&str> = v.iter().map(String::as_str).collect();
        let o = agrivln(&v);
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    run(&["--plot", s(&svg_p)]);
    let json: serde_json::Value =
        serde_json::from_slice(&run(&["--format", "json"]).stdout).unwrap();
    let svg = std::fs::read_to_string(&svg_p).unwrap();
    let panel = svg.split("<g id=\"ne-by-complexity\"").nth(1).unwrap();
    let panel = &panel[..panel.find("</g>").unwrap()];
    let lines: Vec<&str> = panel.lines().collect();
    // The axis: the baseline (tick "0") and the top tick, each a label under its grid line.
    let ticks: Vec<(f64, f64)> = lines
        .windows(2)
        .filter(|w| {
            w[0].starts_with("<line")
                && w[1].starts_with("<text")
                && w[1].contains("text-anchor=\"end\"")
        })
        .map(|w| {
            let v: f64 = w[1]
                .rsplit('>')
                .nth(1)
                .unwrap()
                .split('<')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            (v, number_attr(w[0], "y1"))
        })
        .collect();
    let (zero, top) = (ticks[0], *ticks.last().unwrap());
    assert_eq!(zero.0, 0.0, "{ticks:?}");
    let value = |y: f64| top.0 * (zero.1 - y) / (zero.1 - top.1);
    let mut drawn = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if l.starts_with("<rect") && l.contains("url(#run") {
            let whisker = lines[i + 1];
            drawn.push((
                value(number_attr(l, "y")),
                value(number_attr(whisker, "y1")),
                value(number_attr(whisker, "y2")),
            ));
        }
    }
    let mut want = Vec::new();
    for split in ["low", "high"] {
        for r in json["runs"].as_array().unwrap() {
            let ci = &r["intervals"][split]["NE"];
            want.push((
                r["aggregates"][split]["NE"].as_f64().unwrap(),
                ci[0].as_f64().unwrap(),
                ci[1].as_f64().unwrap(),
            ));
        }
    }
    assert_eq!(drawn.len(), want.len(), "{drawn:?} vs {want:?}");
    let tol = top.0 * 0.005;
    for (d, w) in drawn.iter().zip(&want) {
        assert!(
            (d.0 - w.0).abs() < tol && (d.1 - w.1).abs() < tol && (d.2 - w.2).abs() < tol,
            "drawn (mean, lo, hi) {d:?}, evaluated {w:?}"
        );
    }
    // The two runs differ, so a plot drawing one run's numbers for both would be caught.
    assert!(
        want.chunks(2).any(|p| (p[0].0 - p[1].0).abs() > tol),
        "{want:?}"
    );
}
