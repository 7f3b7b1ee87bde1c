//! The corpus's labels checked against its own frames: each span reads back as its value,
//! every number of the text is labelled, an aligned claim's value is in a cell of its
//! object, a misaligned one's is in none of the named object's cells, and region labels
//! agree with the cells. Returns one line per problem.

use agrivln_core::pyfloat;

use super::Corpus;
use super::frames::Frame;
use super::label::{ClaimLabel, Thought, Truth};
use super::parse;
use super::regions;
use super::writer::digit_runs;

const EPS: f64 = 1e-9;

/// Every problem of the corpus, or none.
pub fn check(corpus: &Corpus) -> Vec<String> {
    let mut out = Vec::new();
    for f in &corpus.frames {
        if f.matrix
            .iter()
            .flatten()
            .any(|&v| pyfloat::round(v, 2) != v)
        {
            out.push(format!(
                "{}: the matrix holds a value the prompt would not print",
                f.id
            ));
        }
    }
    for t in &corpus.thoughts {
        let frame = &corpus.frames[t.frame];
        for p in thought(t, frame) {
            out.push(format!("{}: {p}", t.id));
        }
    }
    out
}

fn thought(t: &Thought, frame: &Frame) -> Vec<String> {
    let mut out = Vec::new();
    let mut spans: Vec<std::ops::Range<usize>> = t
        .claims
        .iter()
        .map(|c| c.span.clone())
        .chain(t.non_claims.iter().map(|n| n.span.clone()))
        .collect();
    spans.sort_by_key(|s| s.start);
    for w in spans.windows(2) {
        if w[0].end > w[1].start {
            out.push(format!("labels {:?} and {:?} overlap", w[0], w[1]));
        }
    }
    for r in digit_runs(&t.text) {
        if !spans.iter().any(|s| s.start <= r.start && r.end <= s.end) {
            out.push(format!("the number {:?} has no label", &t.text[r]));
        }
    }
    for c in &t.claims {
        if let Some(p) = claim(t, frame, c) {
            out.push(format!("claim {:?}: {p}", t.text.get(c.written.clone())));
        }
    }
    out
}

fn claim(t: &Thought, frame: &Frame, c: &ClaimLabel) -> Option<String> {
    let Some(text) = t.text.get(c.span.clone()) else {
        return Some("its span is not in the text".into());
    };
    if !(c.written.start <= c.span.start && c.span.end <= c.written.end) {
        return Some("its number is outside its written value".into());
    }
    match parse::interval(text, c.unit, c.bound_above) {
        Some((lo, hi)) if close(lo, c.lo) && close(hi, c.hi) => {}
        other => {
            return Some(format!(
                "{text:?} reads as {other:?}, labelled {}..{}",
                c.lo, c.hi
            ));
        }
    }
    let holds = |v: f64| v >= c.lo - c.precision - EPS && v <= c.hi + c.precision + EPS;
    let cells_of = |i: u32| frame.cells[i as usize].iter().map(|&p| frame.value(p));
    if !c.cited.iter().all(|&p| holds(frame.value(p))) {
        return Some("a cited cell does not hold the value".into());
    }
    if c.cited
        .iter()
        .any(|&(r, col)| frame.truth.cells[r][col] != c.cited_object)
    {
        return Some("a cited cell does not show the cited object".into());
    }
    if let Some(o) = &c.object {
        let ok = cells_of(o.index).any(holds);
        if c.object_ok == Some(true) && !ok {
            return Some(format!(
                "aligned, but no cell of {} holds the value",
                o.phrase
            ));
        }
        if c.truth == Truth::MisalignedObject && o.referents.iter().any(|&i| cells_of(i).any(holds))
        {
            return Some(format!(
                "misaligned, but a cell {} could mean holds it",
                o.phrase
            ));
        }
    } else if c.truth == Truth::MisalignedObject {
        return Some("misaligned by object, but it names none".into());
    }
    if let Some(d) = &c.denied
        && d.referents.iter().any(|&i| cells_of(i).any(holds))
    {
        return Some(format!(
            "denies {} a value one of its cells holds",
            d.phrase
        ));
    }
    if c.negation && c.truth.is_misaligned() {
        return Some("a negation labelled misaligned".into());
    }
    let (rows, cols) = (frame.rows(), frame.cols());
    match (c.region_dir, c.region_ok) {
        (Some(d), Some(true)) => {
            if !c.cited.iter().all(|&p| regions::surely(d, p, rows, cols)) {
                return Some("its region is labelled true, but a cited cell is outside it".into());
            }
        }
        (Some(d), Some(false)) => {
            if frame
                .all_cells()
                .any(|p| holds(frame.value(p)) && regions::possibly(d, p, rows, cols))
            {
                return Some(
                    "its region is labelled false, but a cell there holds the value".into(),
                );
            }
        }
        (None, None) => {}
        _ => return Some("a region without its truth".into()),
    }
    None
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() < 1e-9
}
