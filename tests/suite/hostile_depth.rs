//! Hostile depth files, built byte by byte in a temp dir and given to every reader: `depth
//! matrix`, `depth render`, `depth score`, `run --estimator cache` and the viewer. Each must
//! refuse with one sentence naming the file and what it found, never panic or abort, and the
//! float types numpy writes must read as the reference reads them.

use crate::support;
use crate::tui_support;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use agrivln_core::episode::TimeKey;
use agrivln_core::episode::episode::step_keys;
use agrivln_depth::npz::encode_depth;
use ndarray::Array2;
use ratatui::crossterm::event::KeyCode;

/// A `.npy` member: version 1 header padded to 64 bytes, as numpy writes it.
fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut text = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + text.len() + 1) % 64 != 0 {
        text.push(' ');
    }
    text.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((text.len() as u16).to_le_bytes());
    out.extend(text.as_bytes());
    out.extend(data);
    out
}

/// A zip of named members, stored (`numpy.savez`) or deflated (`savez_compressed`).
fn npz(members: &[(&str, Vec<u8>)], deflate: bool) -> Vec<u8> {
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let method = if deflate {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let opts = zip::write::SimpleFileOptions::default().compression_method(method);
    for (name, bytes) in members {
        w.start_file(*name, opts).unwrap();
        w.write_all(bytes).unwrap();
    }
    w.finish().unwrap().into_inner()
}

fn depth_npz(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    npz(&[("depth.npy", npy(descr, fortran, shape, data))], false)
}

/// The header of the report: 100000×100000 float32 claimed, 1 KB present.
fn lying(deflate: bool) -> Vec<u8> {
    npz(
        &[(
            "depth.npy",
            npy("<f4", false, "(100000, 100000)", &[0u8; 1024]),
        )],
        deflate,
    )
}

fn empty() -> Vec<u8> {
    depth_npz("<f4", false, "(0, 0)", &[])
}

fn le32(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The binary, isolated from the user's cache and config.
fn agrivln(home: &Path, args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .env("AGRIVLN_CACHE", home.join("cache"))
        .env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env_remove("RUST_BACKTRACE")
        .args(args)
        .output()
        .unwrap()
}

macro_rules! args {
    ($($a:expr),* $(,)?) => { &[$(std::ffi::OsStr::new(&$a)),*] };
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Non-zero, not a panic (101) nor a signal, no panic text, and every `want` in stderr.
fn assert_clean_failure(o: &Output, want: &[&str]) -> String {
    let e = stderr(o);
    let code = o.status.code();
    assert!(
        code.is_some() && code != Some(0) && code != Some(101),
        "{code:?}: {e}"
    );
    assert!(
        !e.contains("panicked")
            && !e.contains("RUST_BACKTRACE")
            && !e.contains("memory allocation"),
        "{e}"
    );
    for w in want {
        assert!(e.contains(w), "missing {w:?} in: {e}");
    }
    e
}

/// One sentence on one line: `error: PATH: what … fix`.
fn assert_one_sentence(o: &Output, file: &Path, want: &[&str]) {
    let e = assert_clean_failure(o, want);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(
        e.starts_with(&format!("error: {}: ", file.display())),
        "{e}"
    );
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// `dataset/farm_1` (label stop 1.0 s) and a reference-layout cache
/// `depth/depth_pro/output/farm_1/` with a good 360×640 frame at every step.
fn run_fixture(root: &Path) -> (PathBuf, PathBuf, Vec<TimeKey>) {
    let ds = root.join("dataset");
    support::dataset::episode(
        &ds,
        "farm_1",
        &[("[FORWARD]", 0.0, 1.0), ("[STOP]", 1.0, 2.0)],
        64,
        36,
    );
    let depth = root.join("depth");
    let ep = depth.join("depth_pro/output/farm_1");
    let keys = step_keys(1.0);
    let good = encode_depth(&Array2::from_elem((360, 640), 5.0f32));
    for k in &keys {
        write(&ep.join(format!("frame_{k}.npz")), &good);
    }
    (ds, depth, keys)
}

fn run_cache(root: &Path, ds: &Path, depth: &Path, extra: &[&str]) -> Output {
    let out = root.join(format!(
        "run-{}",
        extra.join("-").replace(['/', ' ', ':', '.'], "_")
    ));
    let mut a: Vec<&std::ffi::OsStr> = args![
        "run",
        ds,
        "--estimator",
        "cache",
        "--depth-dir",
        depth,
        "--headless",
        "--out",
        out
    ]
    .to_vec();
    if !extra.contains(&"--method") {
        a.extend(args!["--method", "depth-rule"]);
    }
    a.extend(extra.iter().map(std::ffi::OsStr::new));
    agrivln(root, &a)
}

#[test]
fn a_header_that_lies_about_its_shape_is_refused_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    for deflate in [false, true] {
        let bad = root.join(format!("lying-{deflate}/farm_1/frame_0'0.npz"));
        write(&bad, &lying(deflate));
        let want = ["entry depth.npy", "100000×100000", "1024 bytes of data"];
        let png = root.join("out.png");
        assert_one_sentence(&agrivln(root, args!["depth", "matrix", bad]), &bad, &want);
        assert_one_sentence(
            &agrivln(root, args!["depth", "render", bad, png]),
            &bad,
            &want,
        );
        assert!(!png.exists());
        // depth score: the lying file as an estimate against good truth.
        let truth = root.join(format!("truth-{deflate}/farm_1/frame_0'0.npz"));
        write(
            &truth,
            &encode_depth(&Array2::from_elem((360, 640), 5.0f32)),
        );
        assert_one_sentence(
            &agrivln(
                root,
                args![
                    "depth",
                    "score",
                    bad.parent().unwrap().parent().unwrap(),
                    "--truth",
                    truth.parent().unwrap().parent().unwrap(),
                    "--units",
                    "metres"
                ],
            ),
            &bad,
            &want,
        );
    }
    // run: the episode fails with the sentence; the batch exits 1.
    let (ds, depth, keys) = run_fixture(root);
    let bad = depth.join(format!("depth_pro/output/farm_1/frame_{}.npz", keys[2]));
    write(&bad, &lying(true));
    let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_clean_failure(
        &o,
        &[
            &bad.display().to_string(),
            "100000×100000",
            "farm_1: failed",
        ],
    );
}

/// A deflated member whose header and zip sizes agree on 10000×10000 float32 (400 MB)
/// while its data inflates to 1 KB: both numbers are patched into the archive.
fn lying_sizes() -> Vec<u8> {
    let claimed = npy("<f4", false, "(10000, 10000)", &[7u8; 1024]);
    let mut z = npz(&[("depth.npy", claimed.clone())], true);
    let header = claimed.len() as u32 - 1024;
    let size = (header + 400_000_000).to_le_bytes();
    let at = |z: &[u8], sig: &[u8]| z.windows(4).position(|w| w == sig).unwrap();
    let local = at(&z, b"PK\x03\x04") + 22;
    z[local..local + 4].copy_from_slice(&size);
    let central = at(&z, b"PK\x01\x02") + 24;
    z[central..central + 4].copy_from_slice(&size);
    z
}

#[test]
fn sizes_that_lie_together_with_the_header_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let f = root.join("sizes.npz");
    write(&f, &lying_sizes());
    let o = agrivln(root, args!["depth", "matrix", f]);
    assert_one_sentence(
        &o,
        &f,
        &[
            "entry depth.npy holds 1024 bytes of array data",
            "promise 400000000",
        ],
    );
}

#[test]
fn an_empty_array_is_refused_by_every_reader() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let bad = root.join("empty.npz");
    write(&bad, &empty());
    let want = ["empty 0×0 float32", "at least one value"];
    let png = root.join("out.png");
    assert_one_sentence(
        &agrivln(root, args!["depth", "render", bad, png]),
        &bad,
        &want,
    );
    assert!(!png.exists());
    assert_one_sentence(&agrivln(root, args!["depth", "matrix", bad]), &bad, &want);
    let (ds, depth, keys) = run_fixture(root);
    let frame = depth.join(format!("depth_pro/output/farm_1/frame_{}.npz", keys[0]));
    write(&frame, &empty());
    let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_clean_failure(&o, &[&frame.display().to_string(), "empty 0×0"]);
    assert!(!stderr(&o).contains("index out of bounds"));
}

/// A 9×16 array: the 16×9 matrix samples every pixel, so the printed text shows each value
/// as the reference rounds it.
fn cells(first: f64, rest: f64) -> Vec<f64> {
    (0..9 * 16)
        .map(|i| if i == 0 { first } else { rest })
        .collect()
}

#[test]
fn float64_float16_big_endian_and_fortran_order_read_like_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let v = cells(0.125000001, 2.675);
    let le64: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    let be64: Vec<u8> = v.iter().flat_map(|x| x.to_be_bytes()).collect();
    let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
    let be32: Vec<u8> = v32.iter().flat_map(|x| x.to_be_bytes()).collect();
    // float16: 0.125 is 0x3000; 2.675 rounds to 2.67578125 (0x415a).
    let f16: Vec<u8> = (0..9 * 16)
        .flat_map(|i| if i == 0 { 0x3000u16 } else { 0x415au16 }.to_le_bytes())
        .collect();
    // Fortran order: column by column; the first value is still (0, 0).
    let fortran: Vec<u8> = le32(&v32);
    // Python: round(0.125000001, 2) = 0.13 and round(2.675, 2) = 2.67 on float64; on the
    // float32 values 0.125 → 0.12 and 2.6749999523 → 2.67; on float16 2.67578125 → 2.68.
    let cases: [(&str, Vec<u8>, bool, &str); 5] = [
        ("<f8", le64, false, "[0.13, 2.67, 2.67,"),
        (">f8", be64, false, "[0.13, 2.67, 2.67,"),
        (">f4", be32, false, "[0.12, 2.67, 2.67,"),
        ("<f2", f16, false, "[0.12, 2.68, 2.68,"),
        ("<f4", fortran, true, "[0.12, 2.67, 2.67,"),
    ];
    for (descr, data, fortran, first_row) in cases {
        let f = root.join(format!("{}.npz", descr.replace(['<', '>'], "x")));
        let f = if fortran { root.join("fortran.npz") } else { f };
        write(&f, &depth_npz(descr, fortran, "(9, 16)", &data));
        let o = agrivln(root, args!["depth", "matrix", f]);
        assert!(o.status.success(), "{descr}: {}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("["), "{descr}: {text}");
        let row = lines.next().unwrap();
        assert!(row.starts_with(&format!("  {first_row}")), "{descr}: {row}");
        assert_eq!(text.lines().count(), 11, "{descr}: {text}");
        let png = root.join(format!("{descr}.png"));
        let o = agrivln(root, args!["depth", "render", f, png]);
        assert!(o.status.success(), "{descr}: {}", stderr(&o));
        let img = image::open(&png).unwrap();
        assert_eq!((img.width(), img.height()), (16, 9));
    }
}

#[test]
fn a_file_that_is_not_depth_says_what_it_holds() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let cases: Vec<(&str, Vec<u8>, Vec<&str>)> = vec![
        (
            "ints",
            depth_npz("<i4", false, "(9, 16)", &[0; 9 * 16 * 4]),
            vec!["9×16 int32 ('<i4') array", "float32"],
        ),
        (
            "3d",
            depth_npz("<f4", false, "(1, 9, 16)", &[0; 9 * 16 * 4]),
            vec!["1×9×16 float32 ('<f4') array", "2-D", "squeeze"],
        ),
        (
            "arr0",
            npz(
                &[("arr_0.npy", npy("<f4", false, "(1, 1)", &[0; 4]))],
                false,
            ),
            vec!["no array named \"depth\"", "it holds arr_0", "depth=array"],
        ),
        (
            "short",
            depth_npz("<f8", false, "(9, 16)", &[0; 100]),
            vec![
                "claims a 9×16 float64 ('<f8') array (1152 bytes)",
                "100 bytes",
            ],
        ),
        (
            "notzip",
            b"this is not a zip".to_vec(),
            vec!["is not an npz file", "numpy.savez"],
        ),
        (
            "badheader",
            npz(
                &[("depth.npy", b"\x93NUMPY\x01\x00\x04\x00{'a\n".to_vec())],
                true,
            ),
            vec!["entry depth.npy", "cannot be read"],
        ),
    ];
    for (name, bytes, want) in cases {
        let f = root.join(format!("{name}.npz"));
        write(&f, &bytes);
        assert_one_sentence(&agrivln(root, args!["depth", "matrix", f]), &f, &want);
        let png = root.join("x.png");
        assert_one_sentence(&agrivln(root, args!["depth", "render", f, png]), &f, &want);
    }
    // A FIFO in place of the npz is refused at once (it would block a reader for ever).
    let fifo = root.join("fifo.npz");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        assert_one_sentence(
            &agrivln(root, args!["depth", "matrix", fifo]),
            &fifo,
            &["FIFO"],
        );
    }
}

#[test]
fn run_reads_the_reference_layout_with_units_or_a_hand_written_meta_json() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (ds, depth, _) = run_fixture(root);
    let o = run_cache(root, &ds, &depth, &[]);
    assert_clean_failure(&o, &["no meta.json", "--units metres", "meta.json"]);
    let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let meta = depth.join("depth_pro/output/meta.json");
    write(&meta, br#"{"units": "metres"}"#);
    let o = run_cache(root, &ds, &depth, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run_cache(root, &ds, &depth, &["--units", "relative"]);
    assert_clean_failure(&o, &["meta.json says the depth is metres", "drop --units"]);
    write(&meta, br#"{"units": "feet"}"#);
    let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
    assert_clean_failure(&o, &[&meta.display().to_string(), "units", "hand-written"]);
    let o = agrivln(
        root,
        args![
            "run",
            ds,
            "--method",
            "depth-rule",
            "--estimator",
            "ground-truth",
            "--units",
            "relative",
            "--headless",
            "--out",
            root.join("gt")
        ],
    );
    assert_clean_failure(&o, &["--units", "--estimator cache"]);
}

#[test]
fn run_refuses_depth_too_small_for_a_prompt() {
    for (shape, values) in [("(9, 16)", 9 * 16), ("(1, 1)", 1), ("(360, 100)", 36_000)] {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let (ds, depth, keys) = run_fixture(root);
        let f = depth.join(format!("depth_pro/output/farm_1/frame_{}.npz", keys[1]));
        write(
            &f,
            &depth_npz("<f4", false, shape, &le32(&vec![3.0; values])),
        );
        let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
        assert_eq!(o.status.code(), Some(1), "{shape}: {}", stderr(&o));
        let found = shape.trim_matches(['(', ')']).replace(", ", "×");
        assert_clean_failure(
            &o,
            &[
                &f.display().to_string(),
                &format!("holds a {found} depth array"),
                "at least 36×64",
            ],
        );
    }
}

#[test]
fn run_warns_once_per_episode_about_negative_and_infinite_depth() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (ds, depth, keys) = run_fixture(root);
    let mut d = Array2::from_elem((360, 640), 5.0f32);
    d[[0, 2]] = -1.0;
    d[[10, 10]] = f32::INFINITY;
    for k in &keys {
        write(
            &depth.join(format!("depth_pro/output/farm_1/frame_{k}.npz")),
            &encode_depth(&d),
        );
    }
    let o = run_cache(root, &ds, &depth, &["--units", "metres"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let warnings: Vec<&str> = e.lines().filter(|l| l.starts_with("warning:")).collect();
    assert_eq!(warnings.len(), 1, "{e}");
    assert!(
        warnings[0].contains("1 negative and 1 infinite values (first at row 0, column 2)")
            && warnings[0].contains("frame_0'0.npz"),
        "{e}"
    );
}

#[test]
fn the_viewer_shows_a_bad_depth_file_in_its_panel() {
    let dir = tempfile::tempdir().unwrap();
    tui_support::write_fixture(dir.path());
    let f = dir.path().join("depth/farm_1/frame_0'0.npz");
    write(&f, &lying(false));
    let mut h = tui_support::Harness::new(
        &tui_support::args(
            &dir.path().join("dataset"),
            &[],
            Some(&dir.path().join("depth")),
        ),
        220,
        48,
    );
    h.key(KeyCode::Enter);
    let s = h.screen();
    assert!(s.contains("100000×100000"), "{s}");
    // The rest keeps working: the next step's depth is fine.
    h.keys("l");
    let s = h.screen();
    assert!(!s.contains("100000×100000"), "{s}");
}

#[test]
fn a_float64_cache_reaches_the_prompt_rounded_as_float64() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let (ds, depth, keys) = run_fixture(root);
    // 0.125000001 rounds to 0.13 as a float64; narrowed to float32 (0.125) it would be 0.12.
    let d = Array2::from_elem((360, 640), 0.125000001f64);
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut w = ndarray_npy::NpzWriter::new(&mut buf);
    w.add_array("depth", &d).unwrap();
    w.finish().unwrap();
    let bytes = buf.into_inner();
    for k in &keys {
        write(
            &depth.join(format!("depth_pro/output/farm_1/frame_{k}.npz")),
            &bytes,
        );
    }
    let srv = support::vlm_server::Server::start();
    let o = run_cache(
        root,
        &ds,
        &depth,
        &[
            "--units",
            "metres",
            "--method",
            "mde-matrix",
            "--vlm",
            &srv.ollama("qwen"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let prompts: Vec<String> = srv
        .requests
        .lock()
        .unwrap()
        .iter()
        .map(|r| r.text())
        .filter(|t| !t.contains("<instruction>"))
        .collect();
    assert!(!prompts.is_empty());
    for p in &prompts {
        assert!(p.contains("[0.13, 0.13, 0.13,"), "{p}");
        assert!(!p.contains("0.12"), "{p}");
    }
}

#[test]
fn the_viewer_shows_float64_depth_rounded_as_float64() {
    let dir = tempfile::tempdir().unwrap();
    tui_support::write_fixture(dir.path());
    let d = Array2::from_elem((360, 640), 0.125000001f64);
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut w = ndarray_npy::NpzWriter::new(&mut buf);
    w.add_array("depth", &d).unwrap();
    w.finish().unwrap();
    write(
        &dir.path().join("depth/farm_1/frame_0'0.npz"),
        &buf.into_inner(),
    );
    let mut h = tui_support::Harness::new(
        &tui_support::args(
            &dir.path().join("dataset"),
            &[],
            Some(&dir.path().join("depth")),
        ),
        220,
        60,
    );
    h.key(KeyCode::Enter);
    let s = h.screen();
    // All 16×9 cells of the matrix panel (the colour bar's range is float32: 0.12).
    assert_eq!(s.matches("0.13").count(), 16 * 9, "{s}");
}

#[test]
fn depth_matrix_refuses_shapes_its_grid_cannot_sample_and_render_takes_any() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let one = root.join("one.npz");
    write(&one, &depth_npz("<f4", false, "(1, 1)", &le32(&[2.0])));
    assert_one_sentence(
        &agrivln(root, args!["depth", "matrix", one]),
        &one,
        &["cannot sample 16 columns", "only 1 pixels wide"],
    );
    let small = root.join("small.npz");
    write(
        &small,
        &depth_npz("<f4", false, "(9, 16)", &le32(&[2.0; 144])),
    );
    assert_one_sentence(
        &agrivln(root, args!["depth", "matrix", small, "--size", "32x18"]),
        &small,
        &["cannot sample 32 columns"],
    );
    let png = root.join("one.png");
    let o = agrivln(root, args!["depth", "render", one, png]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(&png).unwrap().width(), 1);
}
