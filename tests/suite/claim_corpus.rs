//! The labelled claim corpus (crates/claim-corpus) and the misalignment finder graded on it:
//! the corpus is as large and as varied as promised, its labels agree with its own frames,
//! another seed draws a held-out corpus, and the finder's scores stay at or above the
//! floors below.

use std::sync::OnceLock;
use std::time::Instant;

use agrivln_claim_corpus::report::{self, Format};
use agrivln_claim_corpus::{Corpus, REGRESSION_SEED, Truth, check, parse, score};

// ---------------------------------------------------------------------------------------
// FLOORS — raise these as the finder improves; never lower them to make a change pass.
//
// The targets are recall >= 0.95 at precision >= 0.98, misaligned flagged >= 0.90,
// aligned flagged <= 0.03, no correct negation flagged, and with marks on label-free data
// misaligned flagged >= 0.80. When the corpus was added the finder scored recall 80.7%,
// precision 98.6%, misaligned flagged 65.6%, aligned flagged 5.7%, 213 of 252 negations
// flagged. Now (seed 1): recall 100%, precision 99.8%, misaligned flagged 98.9%, aligned
// flagged 0.03%, no negation flagged, 10.0% flagged without labels, 99.3% with marks.
// The floors sit a little below, so a regression of a family or two fails here.
const MIN_RECALL: f64 = 0.99;
const MIN_PRECISION: f64 = 0.99;
const MIN_MISALIGNED_FLAGGED: f64 = 0.95;
const MAX_ALIGNED_FLAGGED: f64 = 0.01;
const MIN_MISALIGNED_FLAGGED_LABEL_FREE: f64 = 0.09;
const MIN_MISALIGNED_FLAGGED_MARKED: f64 = 0.95;
const MAX_ALIGNED_FLAGGED_MARKED: f64 = 0.01;
// ---------------------------------------------------------------------------------------

/// The regression corpus, generated once for all the tests here.
fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let t = Instant::now();
        let c = Corpus::generate(REGRESSION_SEED).unwrap();
        eprintln!(
            "claim corpus: {} thoughts on {} frames generated in {:.1} s",
            c.thoughts.len(),
            c.frames.len(),
            t.elapsed().as_secs_f64()
        );
        c
    })
}

#[test]
fn the_corpus_is_large_and_varied() {
    let c = corpus();
    assert!(c.thoughts.len() >= 800, "{} thoughts", c.thoughts.len());
    let families: std::collections::BTreeSet<&str> =
        c.thoughts.iter().map(|t| t.family.as_str()).collect();
    assert!(families.len() >= 40, "{} families", families.len());
    assert_eq!(
        families.len(),
        c.families.len(),
        "every family gives thoughts"
    );
    let styles: std::collections::BTreeSet<_> = c.thoughts.iter().map(|t| t.style).collect();
    assert!(styles.len() >= 4, "{styles:?}");
    let claims = c.thoughts.iter().flat_map(|t| &t.claims);
    let (mut object, mut region, mut negations, mut aligned) = (0, 0, 0, 0);
    for l in claims {
        match (l.negation, l.truth) {
            (true, _) => negations += 1,
            (_, Truth::MisalignedObject) => object += 1,
            (_, Truth::MisalignedRegion) => region += 1,
            (_, Truth::Aligned) => aligned += 1,
        }
    }
    let non_claims: usize = c.thoughts.iter().map(|t| t.non_claims.len()).sum();
    assert!(
        object > 500 && region > 20 && negations > 100 && aligned > 500 && non_claims > 500,
        "{object} misaligned by object, {region} by region, {negations} negations, {aligned} aligned, {non_claims} non-claims"
    );
}

#[test]
fn the_labels_agree_with_the_frames() {
    let c = corpus();
    for t in &c.thoughts {
        let frame = &c.frames[t.frame];
        for l in &t.claims {
            // The span reads back as the labelled value.
            let text = &t.text[l.span.clone()];
            let (lo, hi) = parse::interval(text, l.unit, l.bound_above)
                .unwrap_or_else(|| panic!("{}: {text:?} is no number", t.id));
            assert!(
                (lo - l.lo).abs() < 1e-9 && (hi == l.hi || (hi - l.hi).abs() < 1e-9),
                "{}: {text:?} reads as {lo}..{hi}, labelled {}..{}",
                t.id,
                l.lo,
                l.hi
            );
            let holds = |v: f64| v >= l.lo - l.precision - 1e-9 && v <= l.hi + l.precision + 1e-9;
            let in_cells_of = |i: u32| {
                frame.cells[i as usize]
                    .iter()
                    .any(|&p| holds(frame.value(p)))
            };
            match (&l.object, l.truth) {
                // An aligned claim's value is in a cell of its object.
                (Some(o), Truth::Aligned | Truth::MisalignedRegion) => assert!(
                    in_cells_of(o.index),
                    "{}: no cell of {} holds {text:?}\n{}",
                    t.id,
                    o.phrase,
                    t.text
                ),
                // A misaligned one's is in no cell of anything its noun could mean.
                (Some(o), Truth::MisalignedObject) => assert!(
                    !o.referents.iter().any(|&i| in_cells_of(i)),
                    "{}: {text:?} is in a cell of {}\n{}",
                    t.id,
                    o.phrase,
                    t.text
                ),
                (None, truth) => assert_ne!(truth, Truth::MisalignedObject, "{}", t.id),
            }
            // A negation denies its object a value none of its cells holds.
            if let Some(d) = &l.denied {
                assert!(l.negation && !l.truth.is_misaligned(), "{}", t.id);
                assert!(!d.referents.iter().any(|&i| in_cells_of(i)), "{}", t.id);
            }
        }
    }
    // The rest: every number labelled, spans apart, cited cells, regions, printed values.
    let problems = check::check(c);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn another_seed_draws_a_held_out_corpus() {
    let c = corpus();
    let again = Corpus::generate(REGRESSION_SEED).unwrap();
    let texts = |c: &Corpus| {
        c.thoughts
            .iter()
            .map(|t| t.text.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        texts(&again),
        texts(c),
        "the same seed gives the same corpus"
    );
    let held_out = Corpus::generate(REGRESSION_SEED + 1).unwrap();
    assert!(held_out.thoughts.len() >= 800);
    let seen: std::collections::BTreeSet<String> = texts(c).into_iter().collect();
    let new = texts(&held_out)
        .into_iter()
        .filter(|t| !seen.contains(t))
        .count();
    assert!(
        new * 10 >= held_out.thoughts.len() * 9,
        "only {new} of {} held-out thoughts are new",
        held_out.thoughts.len()
    );
    let frames = |c: &Corpus| {
        c.frames
            .iter()
            .map(|f| f.matrix.clone())
            .collect::<Vec<_>>()
    };
    assert!(frames(&held_out).iter().all(|m| !frames(c).contains(m)));
    let problems = check::check(&held_out);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_finder_scores_at_least_the_floors() {
    let c = corpus();
    let t = Instant::now();
    let s = score(c);
    eprintln!("claim corpus scored in {:.1} s", t.elapsed().as_secs_f64());
    let table = report::render(c, &s, Format::Table);
    let o = &s.overall;
    let rate = |r: Option<f64>| r.unwrap_or(0.0);
    let mut low = Vec::new();
    let mut floor = |name: &str, ok: bool, got: String| {
        if !ok {
            low.push(format!("{name}: {got}"));
        }
    };
    floor(
        "recall",
        rate(o.recall()) >= MIN_RECALL,
        format!("{:?} < {MIN_RECALL}", o.recall()),
    );
    floor(
        "precision",
        rate(o.precision()) >= MIN_PRECISION,
        format!("{:?} < {MIN_PRECISION}", o.precision()),
    );
    floor(
        "misaligned flagged",
        rate(o.misaligned_rate()) >= MIN_MISALIGNED_FLAGGED,
        format!("{:?} < {MIN_MISALIGNED_FLAGGED}", o.misaligned_rate()),
    );
    floor(
        "aligned flagged",
        rate(o.aligned_rate()) <= MAX_ALIGNED_FLAGGED,
        format!("{:?} > {MAX_ALIGNED_FLAGGED}", o.aligned_rate()),
    );
    floor(
        "negations flagged",
        o.negations_flagged == 0,
        format!("{} > 0", o.negations_flagged),
    );
    floor(
        "misaligned flagged without labels",
        rate(o.label_free_rate()) >= MIN_MISALIGNED_FLAGGED_LABEL_FREE,
        format!(
            "{:?} < {MIN_MISALIGNED_FLAGGED_LABEL_FREE}",
            o.label_free_rate()
        ),
    );
    floor(
        "misaligned flagged with marks",
        rate(o.marked_rate()) >= MIN_MISALIGNED_FLAGGED_MARKED,
        format!("{:?} < {MIN_MISALIGNED_FLAGGED_MARKED}", o.marked_rate()),
    );
    floor(
        "aligned flagged with marks",
        rate(o.marked_aligned_rate()) <= MAX_ALIGNED_FLAGGED_MARKED,
        format!(
            "{:?} > {MAX_ALIGNED_FLAGGED_MARKED}",
            o.marked_aligned_rate()
        ),
    );
    assert!(low.is_empty(), "{}\n\n{table}", low.join("\n"));
    // The other formats carry the same figures.
    let json: serde_json::Value =
        serde_json::from_str(&report::render(c, &s, Format::Json)).unwrap();
    assert_eq!(json["overall"]["claims"], o.claims);
    assert_eq!(
        json["by_family"].as_array().unwrap().len(),
        c.families.len()
    );
    let md = report::render(c, &s, Format::Markdown);
    assert!(
        md.contains("| **all** |") && md.contains("| `unit-m-spaced` |"),
        "{md}"
    );
}
