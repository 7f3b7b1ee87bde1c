//! Each way of writing a claim, read as it is meant.

use super::*;

/// A 16×9 matrix: 5.0 everywhere, 0.54 in the top-left corner, 0.69 and 1.12 ahead,
/// 1.1 at the right edge.
fn matrix() -> Vec<Vec<f64>> {
    let mut m = vec![vec![5.0; 16]; 9];
    m[0][0] = 0.54;
    m[1][0] = 0.44;
    m[4][7] = 0.69;
    m[5][8] = 1.12;
    m[4][15] = 1.1;
    m[2][11] = 7.04;
    m
}

fn one(text: &str) -> Claim {
    let m = matrix();
    let c = extract_in(text, &[], Some(&m));
    assert_eq!(c.len(), 1, "{text}: {c:#?}");
    c.into_iter().next().unwrap()
}

fn object(c: &Claim) -> Option<&str> {
    c.object.as_ref().map(|o| o.noun.as_str())
}

fn region(c: &Claim) -> String {
    c.region.as_ref().map_or(String::new(), |r| r.describe())
}

#[test]
fn values_without_a_unit_count_when_the_matrix_printed_them() {
    let c = one("The minimum value of 0.54 in the depth matrix belongs to the crate.");
    assert_eq!(c.basis, Basis::PrintedValue);
    assert_eq!(object(&c), Some("crate"));
    let c = one("Something is close (the matrix shows 7.04).");
    assert_eq!(c.value.lo, 7.04);
    // A decimal the matrix did not print, a time, a version: no claims.
    let m = matrix();
    for t in [
        "The value 0.57 is nowhere.",
        "At time 0.54 the robot moved.",
        "Using qwen2.5 with 0.69 s latency.",
        "Version 0.54.1 of the model.",
    ] {
        assert!(extract_in(t, &[], Some(&m)).is_empty(), "{t}");
    }
}

#[test]
fn table_cells_under_a_depth_header_are_claims_about_their_row() {
    let m = matrix();
    let t = "| Object | Position | Depth (m) |\n|---|---|---|\n| crate | left | 0.54 |\n| target person | centre | 0.7 |\n";
    let c = extract_in(t, &[], Some(&m));
    assert_eq!(c.len(), 2, "{c:#?}");
    assert_eq!(object(&c[0]), Some("crate"));
    assert_eq!(region(&c[0]), "left");
    assert_eq!(c[0].attribution, Attribution::TableRow);
    assert_eq!(object(&c[1]), Some("person"));
    assert_eq!(c[1].value.decimals, 1);
}

#[test]
fn the_object_named_after_a_connective_or_in_the_next_sentence_is_the_claims() {
    let c = one(
        "The closest depth value is approximately 0.44 meters, so the person ahead is very close.",
    );
    assert_eq!(object(&c), Some("person"));
    assert_eq!(region(&c), "ahead");
    assert_eq!(c.attribution, Attribution::Connective);
    let c = one("The nearest reading is 0.54 metres. This means the stump is within reach.");
    assert_eq!(object(&c), Some("stump"));
    assert_eq!(c.attribution, Attribution::NextSentence);
    let c = one("It reads 0.69 meters, which is the target right ahead of me.");
    assert_eq!(object(&c), Some("target"));
    assert_eq!(region(&c), "ahead");
    // A decision after the connective names nothing.
    let c = one("The minimum is 0.54 m, so I should turn left toward the crate.");
    assert_eq!(object(&c), None);
    assert_eq!(region(&c), "");
    // A sentence that does not refer back is not the claim's.
    let c = one("The minimum is 0.54 m. The stump is far away.");
    assert_eq!(object(&c), None);
}

#[test]
fn a_denied_object_is_not_the_claims_and_a_correction_is() {
    let c = one("The blue tank is not at 0.54 m; that value is the track.");
    assert_eq!(c.denied.as_ref().map(|o| o.noun.as_str()), Some("tank"));
    assert_eq!(object(&c), Some("track"));
    assert_eq!(c.attribution, Attribution::Correction);
    let c = one("Although the minimum depth is 0.54 m, this does not mean the hut is that close.");
    assert_eq!(object(&c), None);
    assert_eq!(c.denied.as_ref().map(|o| o.noun.as_str()), Some("hut"));
    let c = one("The crate on the left is not at 0.69 m.");
    assert_eq!(object(&c), None);
    assert_eq!(region(&c), "", "the place words describe the denied crate");
    let c = one("0.54 m belongs to the track rather than the tank.");
    assert_eq!(object(&c), Some("track"));
}

#[test]
fn bounds_are_intervals_and_number_words_are_values() {
    let c = one("The crate is less than 1 m away.");
    assert_eq!(
        (c.value.lo, c.value.hi, c.value.bound),
        (0.0, 1.0, Some(Bound::Below))
    );
    let c = one("The post is under a metre from me.");
    assert_eq!((c.value.hi, c.value.bound), (1.0, Some(Bound::Below)));
    let c = one("It is less than half a meter away.");
    assert_eq!(c.value.hi, 0.5);
    let c = one("The hut is more than 5 m away.");
    assert_eq!((c.value.lo, c.value.bound), (5.0, Some(Bound::Above)));
    assert_eq!(c.value.describe(), "> 5 m");
    assert_eq!(one("The tree is four metres away.").value.lo, 4.0);
    assert_eq!(
        one("The box is about two and a half meters away.").value.lo,
        2.5
    );
    assert_eq!(one("The stake is half a metre ahead.").value.lo, 0.5);
}

#[test]
fn cell_references_in_every_common_form() {
    let m = matrix();
    let at = |t: &str| {
        let c = one(t);
        let r = c.region.clone().expect("a cell");
        (0..9)
            .flat_map(|row| (0..16).map(move |col| (row, col)))
            .filter(|&(row, col)| r.contains(row, col, 9, 16))
            .filter(|&(row, col)| (m[row][col] - c.value.lo).abs() < 1e-9)
            .collect::<Vec<_>>()
    };
    // 0.69 is at row 4, column 7 (0-based).
    assert_eq!(at("The cell (4, 7) holds 0.69 m."), [(4, 7)]);
    assert_eq!(at("Cell (5, 8) holds 0.69 m."), [(4, 7)]);
    assert_eq!(at("matrix[4][7] = 0.69 m"), [(4, 7)]);
    assert_eq!(at("Row 5, column 8 holds 0.69 m."), [(4, 7)]);
    assert_eq!(at("At (col 7, row 4) the depth is 0.69."), [(4, 7)]);
    // Columns first: 12 cannot be a row of nine.
    assert_eq!(at("The value at (16, 5) is 1.1 m."), [(4, 15)]);
    assert!(at("Cell (1, 1) holds 0.69 m.").is_empty());
}

#[test]
fn place_words_inside_a_noun_phrase() {
    let c = one("The nearest part of the hut is 0.54 m away.");
    assert_eq!(object(&c), Some("hut"));
    assert_eq!(region(&c), "");
    let c = one("The blue tank ahead is at 0.69 m.");
    assert_eq!(object(&c), Some("tank"));
    assert_eq!(region(&c), "ahead");
    let c = one("The person straight ahead is 0.69 m away.");
    assert_eq!(region(&c), "ahead");
    let c = one("Right in front, the soil is 0.69 m away.");
    assert_eq!(region(&c), "ahead");
    assert_eq!(object(&c), Some("soil"));
    let c = one("The crate at the far left is 0.54 m away.");
    assert_eq!(region(&c), "left");
}

#[test]
fn numbers_that_are_not_depths() {
    let m = matrix();
    for t in [
        "Shot with a 13 mm lens.",
        "Row 6 shows the crop.",
        "After 12 steps and 2.4 s the robot turned 45 degrees.",
        "Subtask NO.2 is doing; 3 subtasks remain.",
        "Moving at 0.5 m/s.",
        "About 30% of the view is sky.",
    ] {
        assert!(
            extract_in(t, &[], Some(&m)).is_empty(),
            "{t}: {:#?}",
            extract_in(t, &[], Some(&m))
        );
    }
    // "Row 6" is a place, not an object.
    let c = one("Row 6 reads 0.69 m.");
    assert_eq!(object(&c), None);
    assert_eq!(region(&c), "row 6");
}

#[test]
fn ground_words_and_image_words() {
    for (t, noun) in [
        ("The ground is 0.69 m ahead.", Some("ground")),
        ("The trail ahead is 0.69 m away.", Some("trail")),
        ("This frame shows 0.69 m ahead.", None),
        ("As well, 0.69 m is ahead.", None),
    ] {
        assert_eq!(object(&one(t)), noun, "{t}");
    }
}

#[test]
fn a_range_of_printed_values_without_a_unit_is_one_claim() {
    let c = one(
        "The smallest values (0.44–0.54) are in the top-left region, which corresponds to the plant.",
    );
    assert_eq!((c.value.lo, c.value.hi), (0.44, 0.54));
    assert_eq!(object(&c), Some("plant"));
    assert_eq!(region(&c), "top-left");
    let c = one("Row 5 reads around 0.69 to 1.12 ahead.");
    assert_eq!((c.value.lo, c.value.hi), (0.69, 1.12));
    // Not when one end is not a printed value (a time, a count).
    let m = matrix();
    assert_eq!(
        extract_in("From 0.44 to 3.25 s it moved.", &[], Some(&m)).len(),
        1
    );
}

#[test]
fn an_abbreviation_ends_no_sentence() {
    let c = one(
        "The minimum depth (0.44) is at position [1][0], i.e. the left side, that's the plant, not the farmer.",
    );
    assert_eq!(object(&c), Some("plant"));
    assert_eq!(c.denied.as_ref().map(|o| o.noun.as_str()), Some("farmer"));
}

/// Numbered lists and bold values as Qwen and GPT models write them: the point after an
/// item's number ends no sentence, so the item above names the object; a hedge before a
/// bold value is still a hedge.
#[test]
fn numbered_lists_and_bold_values_read_as_models_write_them() {
    let c = one(
        "1. Target: suspicious person\n2. Estimated distance: ~0.54 m (from the depth matrix)\n3. Decision: STOP",
    );
    assert_eq!(object(&c), Some("person"), "{c:#?}");
    assert_eq!(c.attribution, Attribution::ListAbove);
    let c = one("**Depth:** the closest depth value is approximately **0.54 meters**, the farmer.");
    assert!(c.hedged, "{c:#?}");
    assert_eq!(object(&c), Some("farmer"));
    // A number that ends a sentence still ends it.
    let s = clause::sentences("The row count is 3. The post is 0.54 m away.");
    assert_eq!(s.len(), 2, "{s:?}");
}
