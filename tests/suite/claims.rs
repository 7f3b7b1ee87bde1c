//! The claims module on real-looking thoughts: extraction (values, ranges, units, regions,
//! objects, spans), resolution against a printed matrix and the verdicts.

use agrivln_claims::{Band, FrameTruth, TrueObject, Unit, Verdict, analyse, extract, resolve};

/// (thought, expected claims as (value lo, hi, unit, region description, object text)).
type Want = (f64, f64, Unit, &'static str, &'static str);

fn table() -> Vec<(&'static str, Vec<Want>)> {
    use Unit::*;
    vec![
        // The paper's failure, paraphrased: the value is pinned on the person ahead.
        (
            "The closest depth value is approximately 0.44 meters, which must be the person standing ahead of me, so I should stop now.",
            vec![(0.44, 0.44, Metres, "ahead", "the person")],
        ),
        // The paper's success, paraphrased: a range in the centre, on the target.
        (
            "The depth matrix shows 1.27-to-1.49 meters in the centre, meaning the blue box is still some distance away.",
            vec![(1.27, 1.49, Metres, "ahead", "the blue box")],
        ),
        (
            "The farmer is about 44 cm away on the left.",
            vec![(0.44, 0.44, Centimetres, "left", "The farmer")],
        ),
        (
            "Between 2 and 3 m ahead there is a tree.",
            vec![(2.0, 3.0, Metres, "ahead", "a tree")],
        ),
        (
            "The top-left corner shows 0.44m, a corn plant, while the centre reads 2.1 m.",
            vec![
                (0.44, 0.44, Metres, "top-left", "a corn plant"),
                (2.1, 2.1, Metres, "ahead", "–"),
            ],
        ),
        (
            "I should turn left because the wall is 0.6 m in front.",
            vec![(0.6, 0.6, Metres, "ahead", "the wall")],
        ),
        (
            "A depth value of 0.8 in row 3, column 5 is the fence.",
            vec![(0.8, 0.8, Matrix, "row 3, column 5", "the fence")],
        ),
        (
            "The path is clear for 5 meters.",
            vec![(5.0, 5.0, Metres, "–", "The path")],
        ),
        (
            "Obstacles at 1.2 - 1.5 m on the lower right; the sky above reads 80 m.",
            vec![
                (1.2, 1.5, Metres, "bottom-right", "Obstacles"),
                (80.0, 80.0, Metres, "top", "the sky"),
            ],
        ),
        (
            "The robot has walked for 2.4 s and 3 subtasks remain.",
            vec![],
        ),
        ("Moving at 1.3 m/s, each step takes 0.2 seconds.", vec![]),
        (
            "Subtask NO.2 changes from pending to doing. Turn 45 degrees.",
            vec![],
        ),
        ("About 30% of the view is sky, rows 1 to 3.", vec![]),
        ("The model qwen2.5 m is not a distance.", vec![]),
    ]
}

#[test]
fn extracts_the_table() {
    for (text, want) in table() {
        let got = extract(text, &[]);
        assert_eq!(got.len(), want.len(), "{text}: {got:#?}");
        for (c, (lo, hi, unit, region, object)) in got.iter().zip(&want) {
            assert!(
                (c.value.lo - lo).abs() < 1e-9 && (c.value.hi - hi).abs() < 1e-9,
                "{text}: {:?}",
                c.value
            );
            assert_eq!(c.unit, *unit, "{text}");
            let r = c.region.as_ref().map_or("–".to_string(), |r| r.describe());
            assert_eq!(r, *region, "{text}: region");
            let o = c.object.as_ref().map_or("–", |o| o.text.as_str());
            assert_eq!(o, *object, "{text}: object");
            // Spans point at the text they stand for.
            if let Some(o) = &c.object {
                assert_eq!(&text[o.span.clone()], o.text);
            }
            assert!(text[c.span.clone()].chars().any(|ch| ch.is_ascii_digit()));
            assert!(c.clause.start <= c.span.start && c.span.end <= c.clause.end);
        }
    }
}

#[test]
fn spans_and_hedges() {
    let t = "The closest depth value is approximately 0.44 meters.";
    let c = &extract(t, &[])[0];
    assert_eq!(&t[c.span.clone()], "approximately 0.44 meters");
    assert!(c.hedged);
    let t = "Crates at 0.9 m.";
    let c = &extract(t, &[])[0];
    assert_eq!(&t[c.span.clone()], "0.9 m");
    assert!(!c.hedged);
    assert_eq!(c.object.as_ref().unwrap().noun, "crate");
    // Words the caller adds (a target's name) name objects too.
    let c = &extract("The scarecrow is 2 m away.", &["scarecrow".into()])[0];
    assert_eq!(c.object.as_ref().unwrap().text, "The scarecrow");
    // Text that is not ASCII near a region word does not trip the look-back.
    let c = &extract("Überall — 0.5 m links, ééé right", &[])[0];
    assert_eq!(c.region.as_ref().unwrap().horizontal, Some(Band::High));
}

/// A 16×9 matrix: 5.0 everywhere, a near plant in the top-left corner, the target ahead.
fn matrix() -> Vec<Vec<f64>> {
    let mut m = vec![vec![5.0; 16]; 9];
    m[0][0] = 0.44;
    m[1][0] = 0.44;
    m[4][7] = 1.3;
    m[4][8] = 1.31;
    m[5][7] = 1.4;
    m
}

#[test]
fn resolves_exactly_in_ranges_and_approximately() {
    let m = matrix();
    let c = &extract("0.44 m", &[])[0];
    let r = resolve(&c.value, &m);
    assert!(!r.approximate);
    assert_eq!(
        r.cells.iter().map(|c| (c.row, c.col)).collect::<Vec<_>>(),
        [(0, 0), (1, 0)]
    );
    let c = &extract("1.3-1.4 m", &[])[0];
    let r = resolve(&c.value, &m);
    assert_eq!(r.cells.len(), 3);
    // 0.42 is not printed; 0.44 is within max(0.05, 5 %).
    let c = &extract("0.42 m", &[])[0];
    let r = resolve(&c.value, &m);
    assert!(r.approximate);
    assert_eq!(r.cells.len(), 2);
    // 3 m is 1.6 m from the nearest value: nothing.
    let c = &extract("3 m", &[])[0];
    assert!(resolve(&c.value, &m).cells.is_empty());
}

#[test]
fn verdicts() {
    let m = matrix();
    let v = |t: &str| {
        analyse(t, &m, None)
            .iter()
            .map(|f| f.verdict)
            .collect::<Vec<_>>()
    };
    // The paper's failure: the value sits in the top-left corner, the thought says ahead.
    assert_eq!(
        v("The nearest value is 0.44 m, the person right ahead."),
        [Verdict::RegionMismatch]
    );
    assert_eq!(
        v("0.44 m in the upper left corner is a plant."),
        [Verdict::Consistent]
    );
    assert_eq!(v("The box ahead is at 1.3 m."), [Verdict::Consistent]);
    assert_eq!(v("Everything is about 5 m away."), [Verdict::Ambiguous]);
    assert_eq!(
        v("The wall is 5 m away on the right."),
        [Verdict::Consistent]
    );
    assert_eq!(v("The tree is 20 m away."), [Verdict::Unresolved]);
    // Rows and columns count from 1.
    assert_eq!(v("Row 5, column 8 reads 1.3 m."), [Verdict::Consistent]);
    assert_eq!(v("Row 1, column 1 reads 1.3 m."), [Verdict::RegionMismatch]);
    // A named region narrows the cited cells to those inside it.
    let f = &analyse("The top-left shows 5 m.", &m, None)[0];
    assert_eq!(f.verdict, Verdict::Consistent);
    assert!(f.cells.iter().all(|c| c.row < 3 && c.col < 5));
    assert!(f.matched.len() > f.cells.len());
}

#[test]
fn object_mismatch_and_distance_error_from_the_truth() {
    let m = matrix();
    let obj = |class: &str, name: &str, target, nearest| TrueObject {
        class: class.into(),
        name: name.into(),
        target,
        nearest,
        marked_by: None,
    };
    // 0 ground, 1 plant (top-left), 2 the farmer (ahead), 3 a box nobody sees.
    let mut cells = vec![vec![0u32; 16]; 9];
    cells[0][0] = 1;
    cells[1][0] = 1;
    cells[4][7] = 2;
    cells[4][8] = 2;
    cells[5][7] = 2;
    let truth = FrameTruth {
        cells,
        objects: vec![
            obj("ground", "ground", false, Some(0.5)),
            obj("plant", "plant", false, Some(0.43)),
            obj("person", "the farmer in the red shirt", true, Some(1.28)),
            obj("box", "box", false, None),
        ],
    };
    let one = |t: &str| analyse(t, &m, Some(&truth)).remove(0);
    // Cites the plant's value, names the target: an object mismatch, 0.84 m off.
    let f = one("The closest value is 0.44 m, which is the farmer in front of me.");
    assert_eq!(f.verdict, Verdict::ObjectMismatch);
    let t = f.truth.as_ref().unwrap();
    assert_eq!(t.cited_names, ["plant"]);
    assert_eq!(t.named, [2]);
    assert!((t.true_distance.unwrap() - 1.28).abs() < 1e-9);
    assert!((t.error.unwrap() - 0.84).abs() < 1e-9);
    // The target's own cells: consistent, and the error is small.
    let f = one("The person is 1.3 m ahead.");
    assert_eq!(f.verdict, Verdict::Consistent);
    assert!((f.truth.unwrap().error.unwrap() - 0.02).abs() < 1e-9);
    // The target's words from its name count ("shirt"), and so does its class.
    assert_eq!(
        one("The red shirt is at 0.44 m.").verdict,
        Verdict::ObjectMismatch
    );
    // An object not in view gives no object verdict.
    assert_eq!(one("The box is 1.3 m ahead.").verdict, Verdict::Consistent);
    assert!(
        one("The box is 1.3 m ahead.")
            .truth
            .unwrap()
            .object_match
            .is_none()
    );
}

#[test]
fn the_partition_is_symmetric_and_ahead_is_the_centre_columns() {
    use agrivln_claims::Region;
    let bands = |n: usize| {
        let mut c = [0usize; 3];
        for i in 0..n {
            c[Band::of(i, n) as usize] += 1;
        }
        c
    };
    assert_eq!(bands(16), [5, 6, 5]);
    assert_eq!(bands(9), [3, 3, 3]);
    assert_eq!(bands(32), [10, 12, 10]);
    assert_eq!(bands(18), [6, 6, 6]);
    assert_eq!(Region::of_cell(0, 0, 9, 16).name(), "top-left");
    assert_eq!(Region::of_cell(8, 15, 9, 16).name(), "bottom-right");
    assert!(Region::of_cell(4, 5, 9, 16).ahead());
    assert!(!Region::of_cell(4, 4, 9, 16).ahead());
}
