//! The finder graded on the corpus: each thought analysed with its frame's truth and once
//! without (as on a real run), findings matched to labels by overlap with the number.

use std::collections::BTreeMap;
use std::ops::Range;

use rayon::prelude::*;

use agrivln_claims::marks::{EpisodeMarks, Mark, Marker};
use agrivln_claims::{Finding, FrameTruth, analyse};
use agrivln_core::episode::EpisodeId;

use super::Corpus;
use super::family::Style;
use super::frames::Frame;
use super::label::{Thought, Truth};

/// What the finder did on some thoughts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Counts {
    pub thoughts: usize,
    /// Labelled depth claims (negations among them).
    pub claims: usize,
    /// Claims with a finding on their number.
    pub found: usize,
    /// Labelled numbers that are no depth claim.
    pub non_claims: usize,
    pub findings: usize,
    /// Findings on no labelled claim.
    pub false_findings: usize,
    /// False findings on a labelled non-claim number.
    pub on_non_claims: usize,
    pub misaligned: usize,
    pub misaligned_flagged: usize,
    pub misaligned_object: usize,
    pub misaligned_object_flagged: usize,
    pub misaligned_region: usize,
    pub misaligned_region_flagged: usize,
    /// Aligned claims that are not negations.
    pub aligned: usize,
    pub aligned_flagged: usize,
    pub negations: usize,
    pub negations_flagged: usize,
    /// Misaligned claims flagged without the frame's truth.
    pub misaligned_flagged_label_free: usize,
    /// Misaligned claims flagged without the frame's truth but with a person's marks of
    /// the objects the thought names (`agrivln marks`), as on real A2A data.
    pub misaligned_flagged_marked: usize,
    /// Aligned claims flagged with those marks.
    pub aligned_flagged_marked: usize,
}

impl Counts {
    pub fn add(&mut self, o: &Counts) {
        macro_rules! sum {
            ($($f:ident),*) => { $(self.$f += o.$f;)* };
        }
        sum!(
            thoughts,
            claims,
            found,
            non_claims,
            findings,
            false_findings,
            on_non_claims,
            misaligned,
            misaligned_flagged,
            misaligned_object,
            misaligned_object_flagged,
            misaligned_region,
            misaligned_region_flagged,
            aligned,
            aligned_flagged,
            negations,
            negations_flagged,
            misaligned_flagged_label_free,
            misaligned_flagged_marked,
            aligned_flagged_marked
        );
    }

    /// Claims found / claims.
    pub fn recall(&self) -> Option<f64> {
        rate(self.found, self.claims)
    }

    /// Findings on a claim / findings.
    pub fn precision(&self) -> Option<f64> {
        rate(self.findings - self.false_findings, self.findings)
    }

    pub fn misaligned_rate(&self) -> Option<f64> {
        rate(self.misaligned_flagged, self.misaligned)
    }

    pub fn aligned_rate(&self) -> Option<f64> {
        rate(self.aligned_flagged, self.aligned)
    }

    pub fn label_free_rate(&self) -> Option<f64> {
        rate(self.misaligned_flagged_label_free, self.misaligned)
    }

    pub fn marked_rate(&self) -> Option<f64> {
        rate(self.misaligned_flagged_marked, self.misaligned)
    }

    pub fn marked_aligned_rate(&self) -> Option<f64> {
        rate(self.aligned_flagged_marked, self.aligned)
    }
}

fn rate(n: usize, d: usize) -> Option<f64> {
    (d > 0).then(|| n as f64 / d as f64)
}

/// One thought as the finder saw it.
#[derive(Debug, Clone)]
pub struct Graded {
    pub counts: Counts,
    /// With the frame's truth.
    pub findings: Vec<Finding>,
    /// Without it.
    pub label_free: Vec<Finding>,
    /// Without it, with marks of the objects the thought names.
    pub marked: Vec<Finding>,
}

/// The marks a person would make for a thought on a label-free frame: each object its
/// claims name, on every cell the object covers, under the phrase the thought uses.
fn marks_for(t: &Thought, frame: &Frame) -> Option<FrameTruth> {
    let mut m = EpisodeMarks::new(EpisodeId {
        place: frame.place,
        num: 1,
    });
    for o in t.claims.iter().filter_map(|c| c.object.as_ref()) {
        let Some(cells) = frame.cells.get(o.index as usize) else {
            continue;
        };
        if cells.is_empty() {
            continue;
        }
        m.put(Mark {
            time: frame.key.to_string(),
            object: o.phrase.clone(),
            target: frame
                .truth
                .objects
                .get(o.index as usize)
                .is_some_and(|x| x.target),
            cells: cells.iter().map(|&(r, c)| [r + 1, c + 1]).collect(),
            bbox: None,
            absent: false,
            by: Marker::Human,
        });
    }
    let (rows, cols) = (frame.rows() as f64, frame.cols() as f64);
    let points = |r: usize, c: usize| ((c as f64 + 0.5) / cols, (r as f64 + 0.5) / rows);
    m.truth(frame.key, &frame.matrix, &points)
}

/// The whole corpus.
#[derive(Debug, Clone)]
pub struct Scores {
    pub overall: Counts,
    pub by_style: BTreeMap<Style, Counts>,
    /// In the order of the family file.
    pub by_family: Vec<(String, Style, Counts)>,
}

fn overlaps(a: &Range<usize>, b: &Range<usize>) -> bool {
    a.start < b.end && b.start < a.end
}

/// Grades one thought.
pub fn grade(t: &Thought, frame: &Frame) -> Graded {
    let findings = analyse(&t.text, &frame.matrix, Some(&frame.truth));
    let label_free = analyse(&t.text, &frame.matrix, None);
    let marked = analyse(&t.text, &frame.matrix, marks_for(t, frame).as_ref());
    let mut c = Counts {
        thoughts: 1,
        claims: t.claims.len(),
        non_claims: t.non_claims.len(),
        findings: findings.len(),
        ..Counts::default()
    };
    for f in &findings {
        if !t.claims.iter().any(|l| overlaps(&f.claim.span, &l.span)) {
            c.false_findings += 1;
            if t.non_claims
                .iter()
                .any(|n| overlaps(&f.claim.span, &n.span))
            {
                c.on_non_claims += 1;
            }
        }
    }
    let flagged = |fs: &[Finding], span: &Range<usize>| {
        fs.iter()
            .any(|f| overlaps(&f.claim.span, span) && f.verdict.is_mismatch())
    };
    for l in &t.claims {
        let hit = findings.iter().any(|f| overlaps(&f.claim.span, &l.span));
        let flag = flagged(&findings, &l.span);
        c.found += usize::from(hit);
        if l.negation {
            c.negations += 1;
            c.negations_flagged += usize::from(flag);
        } else if l.truth == Truth::Aligned {
            c.aligned += 1;
            c.aligned_flagged += usize::from(flag);
            c.aligned_flagged_marked += usize::from(flagged(&marked, &l.span));
        }
        if l.truth.is_misaligned() {
            c.misaligned += 1;
            c.misaligned_flagged += usize::from(flag);
            c.misaligned_flagged_label_free += usize::from(flagged(&label_free, &l.span));
            c.misaligned_flagged_marked += usize::from(flagged(&marked, &l.span));
            if l.truth == Truth::MisalignedObject {
                c.misaligned_object += 1;
                c.misaligned_object_flagged += usize::from(flag);
            } else {
                c.misaligned_region += 1;
                c.misaligned_region_flagged += usize::from(flag);
            }
        }
    }
    Graded {
        counts: c,
        findings,
        label_free,
        marked,
    }
}

/// Grades the corpus.
pub fn score(corpus: &Corpus) -> Scores {
    let graded: Vec<Counts> = corpus
        .thoughts
        .par_iter()
        .map(|t| grade(t, &corpus.frames[t.frame]).counts)
        .collect();
    let mut overall = Counts::default();
    let mut by_style: BTreeMap<Style, Counts> = BTreeMap::new();
    let mut fam: BTreeMap<&str, Counts> = BTreeMap::new();
    for (t, c) in corpus.thoughts.iter().zip(&graded) {
        overall.add(c);
        by_style.entry(t.style).or_default().add(c);
        fam.entry(t.family.as_str()).or_default().add(c);
    }
    let by_family = corpus
        .families
        .iter()
        .map(|f| {
            (
                f.name.clone(),
                f.style,
                fam.get(f.name.as_str()).copied().unwrap_or_default(),
            )
        })
        .collect();
    Scores {
        overall,
        by_style,
        by_family,
    }
}
