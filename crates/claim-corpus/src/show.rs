//! One family's thoughts printed with their labels and what the finder made of them
//! (`claim-corpus --family NAME`), to see why a family scores as it does.

use std::fmt::Write;

use super::Corpus;
use super::label::ClaimLabel;
use super::score::grade;

/// Every thought of family `name`, with labels and findings.
pub fn family(corpus: &Corpus, name: &str) -> String {
    let mut out = String::new();
    let Some(f) = corpus.family(name) else {
        return out;
    };
    let _ = writeln!(
        out,
        "family {} ({}): {}\n",
        f.name,
        f.style.name(),
        f.covers
    );
    for t in corpus.thoughts.iter().filter(|t| t.family == name) {
        let frame = &corpus.frames[t.frame];
        let g = grade(t, frame);
        let _ = writeln!(out, "== {}\n{}\n", t.id, t.text);
        for l in &t.claims {
            let _ = writeln!(out, "  label {}", describe(&t.text, l));
        }
        for n in &t.non_claims {
            let _ = writeln!(
                out,
                "  label {:?}: no claim ({})",
                &t.text[n.span.clone()],
                n.what
            );
        }
        for (what, fs) in [
            ("found", &g.findings),
            ("found without labels", &g.label_free),
        ] {
            for x in fs {
                let _ = writeln!(
                    out,
                    "  {what} {:?}: {}..{} m, object {:?}, region {:?}, {:?}",
                    t.text.get(x.claim.span.clone()).unwrap_or("?"),
                    x.claim.value.lo,
                    x.claim.value.hi,
                    x.claim.object.as_ref().map(|o| o.noun.as_str()),
                    x.claim.region,
                    x.verdict
                );
            }
        }
        let c = g.counts;
        let _ = writeln!(
            out,
            "  => found {} of {} claims, {} false findings, {} misaligned flagged of {}, {} aligned flagged, {} negations flagged\n",
            c.found,
            c.claims,
            c.false_findings,
            c.misaligned_flagged,
            c.misaligned,
            c.aligned_flagged,
            c.negations_flagged
        );
    }
    out
}

fn describe(text: &str, l: &ClaimLabel) -> String {
    let value = if l.hi.is_infinite() {
        format!("more than {} m", l.lo)
    } else if l.lo == l.hi {
        format!("{} m", l.lo)
    } else {
        format!("{}..{} m", l.lo, l.hi)
    };
    let mut s = format!("{:?}: {value}", &text[l.span.clone()]);
    if let Some(o) = &l.object {
        let _ = write!(s, ", about {}", o.phrase);
    }
    if let Some(r) = &l.region {
        let _ = write!(
            s,
            ", {r} ({})",
            if l.region_ok == Some(true) {
                "true"
            } else {
                "false"
            }
        );
    }
    let _ = write!(s, ", {:?}", l.truth);
    if l.negation {
        s.push_str(", negation");
        if let Some(d) = &l.denied {
            let _ = write!(s, " of {}", d.phrase);
        }
    }
    let _ = write!(s, ", cells {:?}", l.cited);
    s
}
