//! One thought from a family and a frame: each claim drawn (choose.rs), then the text
//! written slot by slot, recording the byte span of every number it writes.

use std::collections::{BTreeMap, BTreeSet};

use agrivln_synth::rng::Rng;

use super::choose::{self, Choice};
use super::draw::Uses;
use super::family::{Align, Family};
use super::frames::Frame;
use super::label::{ClaimLabel, ObjectLabel, Thought, Truth};
use super::objects::{self, Naming};
use super::regions;
use super::template::{Field, Part};
use super::writer::Writer;

/// How many thoughts a family gives per frame: one with its first claim aligned and one
/// with it misaligned when the family leaves that open, else one.
pub fn variants(family: &Family) -> usize {
    match family.claims.values().next() {
        Some(s) if s.align == Align::Either && !s.negated => 2,
        _ => 1,
    }
}

/// Writes variant `variant` of `family` on `frame` (index `fi` in the corpus); `None`
/// when the frame offers no claim the family needs.
pub fn thought(
    frame: &Frame,
    fi: usize,
    family: &Family,
    variant: usize,
    rng: &mut Rng,
) -> Option<Thought> {
    let uses = uses(family);
    let mut choices: BTreeMap<&str, Choice> = BTreeMap::new();
    let mut taken = choose::Taken::default();
    for (k, (id, spec)) in family.claims.iter().enumerate() {
        let first = k == 0;
        let order = match spec.align {
            Align::Aligned => vec![false],
            Align::Misaligned => vec![true],
            Align::Either if first => vec![variant == 1],
            Align::Either => {
                let m = rng.chance(0.5);
                vec![m, !m]
            }
        };
        let u = &uses[id.as_str()];
        let c = order
            .into_iter()
            .find_map(|m| choose::choose(frame, spec, u, m, &taken, rng))?;
        if let Some((n, _)) = &c.named {
            taken.objects.push(*n);
        }
        taken.values.extend(c.cells.iter().map(|&p| frame.value(p)));
        choices.insert(id.as_str(), c);
    }
    let mut w = Writer::default();
    let mut value_no: BTreeMap<&str, usize> = BTreeMap::new();
    let mut region_text: BTreeMap<&str, String> = BTreeMap::new();
    let mut cites: BTreeSet<&str> = BTreeSet::new();
    let mut named_written: BTreeSet<&str> = BTreeSet::new();
    for part in &family.parts {
        match part {
            Part::Lit(s) => w.literal(s),
            Part::Target { capital } => w.push(&cap(&frame.target, *capital)),
            Part::Number { lo, hi, decimals } => {
                let x = f64::from(rng.range(*lo as f32, *hi as f32));
                let s = if *decimals == 0 {
                    format!("{}", x.round() as i64)
                } else {
                    format!("{x:.1}")
                };
                w.non_claim(&s, "number");
            }
            Part::Claim { id, field } => {
                let c = &choices[id.as_str()];
                match field {
                    Field::Named { bare, capital } => {
                        named_written.insert(id.as_str());
                        let (_, n) = c
                            .named
                            .as_ref()
                            .expect("validated: the claim names an object");
                        let p = if *bare {
                            objects::bare(&n.phrase)
                        } else {
                            &n.phrase
                        };
                        w.push(&cap(p, *capital));
                    }
                    Field::Cited { capital } => {
                        cites.insert(id.as_str());
                        w.push(&cap(&c.cited.1.phrase, *capital));
                    }
                    Field::Value(_) => {
                        let k = value_no.entry(id.as_str()).or_default();
                        let written = &c.written[*k];
                        *k += 1;
                        let at = w.text.len();
                        w.text.push_str(&written.text);
                        w.claims.push(label(frame, id, c, written, at));
                    }
                    Field::Region {
                        group,
                        capital,
                        short,
                    } => {
                        let (dir, _) = c.region.expect("chosen with the claim's region slot");
                        let options = if *short {
                            regions::short(dir)
                        } else {
                            group.phrases(dir)
                        };
                        let p = *rng.pick(options);
                        region_text.insert(id.as_str(), p.to_string());
                        w.push(&cap(p, *capital));
                    }
                    Field::Cell(form) => w.cell(*form, c.cells[0]),
                    Field::Row { base } => {
                        w.non_claim(&(c.cells[0].0 + base).to_string(), "row index")
                    }
                }
            }
        }
    }
    for l in &mut w.claims {
        let c = &choices[l.id.as_str()];
        l.region = region_text.get(l.id.as_str()).cloned();
        l.region_dir = c.region.map(|r| r.0);
        l.region_ok = c.region.map(|r| r.1);
        if !named_written.contains(l.id.as_str())
            && let Some(o) = &mut l.object
        {
            // Named by the instruction's words and a pronoun ("Its region ...").
            o.phrase = frame.target.clone();
        }
        let negated = family.claims[&l.id].negated;
        if negated {
            l.negation = true;
            l.denied = c.named.as_ref().map(|(i, n)| object_label(frame, *i, n));
            l.object = cites
                .contains(l.id.as_str())
                .then(|| object_label(frame, c.cited.0, &c.cited.1));
            l.object_ok = l.object.as_ref().map(|_| true);
        }
        l.truth = if l.object_ok == Some(false) {
            Truth::MisalignedObject
        } else if l.region_ok == Some(false) {
            Truth::MisalignedRegion
        } else {
            Truth::Aligned
        };
    }
    Some(Thought {
        id: format!("{}/{}/{variant}", family.name, frame.id),
        family: family.name.clone(),
        style: family.style,
        frame: fi,
        text: w.text,
        claims: w.claims,
        non_claims: w.non_claims,
    })
}

/// What each claim id of the family writes.
fn uses(family: &Family) -> BTreeMap<&str, Uses> {
    let mut out: BTreeMap<&str, Uses> = family
        .claims
        .keys()
        .map(|k| (k.as_str(), Uses::default()))
        .collect();
    for p in &family.parts {
        if let Part::Claim { id, field } = p {
            let u = out.entry(id.as_str()).or_default();
            match field {
                Field::Value(f) => u.formats.push(*f),
                Field::Region { group, .. } => u.region = Some(*group),
                _ => {}
            }
        }
    }
    out
}

fn label(
    frame: &Frame,
    id: &str,
    c: &Choice,
    w: &super::formats::Written,
    at: usize,
) -> ClaimLabel {
    ClaimLabel {
        id: id.to_string(),
        span: at + w.number.start..at + w.number.end,
        written: at..at + w.text.len(),
        lo: w.lo,
        hi: w.hi,
        precision: w.precision,
        unit: w.unit,
        bound_above: w.bound_above,
        object: c.named.as_ref().map(|(i, n)| object_label(frame, *i, n)),
        cited: c.cells.clone(),
        cited_object: c.cited.0,
        region: None,
        region_dir: None,
        region_ok: None,
        object_ok: c.object_ok(),
        truth: Truth::Aligned,
        negation: false,
        denied: None,
    }
}

fn object_label(frame: &Frame, i: u32, n: &Naming) -> ObjectLabel {
    ObjectLabel {
        phrase: n.phrase.clone(),
        index: i,
        class: frame.truth.objects[i as usize].class.clone(),
        referents: n.referents.clone(),
    }
}

fn cap(s: &str, capital: bool) -> String {
    let mut c = s.chars();
    match (capital, c.next()) {
        (true, Some(f)) => f.to_uppercase().chain(c).collect(),
        _ => s.to_string(),
    }
}
