//! `misalign --explain`: for one case, the words the finder read and why the verdict
//! followed, so that a researcher can audit a number before citing it.

use std::fmt::Write as _;

use super::cases::{Case, cited_objects, clause_text};
use super::region::describe_regions;
use super::resolve::tolerance;
use super::verdict::AMBIGUOUS_REGIONS;
use super::{Finding, Verdict, cell_label, extract::trim};
use agrivln_core::text::visible;

fn quoted(s: &str) -> String {
    format!("\"{}\"", visible(s))
}

/// The cells, at most six, as `(row,col)=value`.
fn cells(list: &[super::Cell]) -> String {
    let mut parts: Vec<String> = list
        .iter()
        .take(6)
        .map(|c| format!("{}={}", cell_label(c.row, c.col), trim(c.value)))
        .collect();
    if list.len() > 6 {
        parts.push(format!("and {} more", list.len() - 6));
    }
    parts.join(" ")
}

/// Why the verdict followed from what was read.
fn because(f: &Finding) -> String {
    let region = f.claim.region.as_ref().map(|r| r.describe());
    match f.verdict {
        Verdict::Unresolved => format!(
            "no cell prints the value, and none lies within {} m of it",
            trim(tolerance(&f.claim.value))
        ),
        Verdict::ObjectMismatch => {
            let t = f.truth.as_ref();
            let named = f.claim.object.as_ref().map_or("", |o| o.text.as_str());
            format!(
                "{} is in view{}, and none of the cited cells shows it (they show {})",
                quoted(named),
                t.and_then(|t| t.true_distance)
                    .map_or(String::new(), |d| format!(" (nearest at {} m)", trim(d))),
                cited_objects(f).unwrap_or_else(|| "nothing known".into())
            )
        }
        Verdict::RegionMismatch => format!(
            "the named region ({}) holds none of the {} matched cell{} (they lie {})",
            region.unwrap_or_default(),
            f.matched.len(),
            if f.matched.len() == 1 { "" } else { "s" },
            describe_regions(&f.regions)
        ),
        Verdict::Ambiguous => format!(
            "the value lies in {} of the 9 regions ({} or more is ambiguous) and neither a region nor a known object narrows it",
            f.regions.len(),
            AMBIGUOUS_REGIONS
        ),
        Verdict::Consistent => match (&region, f.truth.as_ref().and_then(|t| t.object_match)) {
            (_, Some(true)) => "the cited cells show the named object".into(),
            (Some(r), _) => format!("the named region ({r}) holds cited cells"),
            (None, _) => "nothing the thought names contradicts the cited cells".into(),
        },
    }
}

/// The explanation of case number `n` (0: no heading number), one fact per line.
pub(crate) fn explain(n: usize, c: &Case<'_>, markdown: bool) -> String {
    let f = c.finding;
    let claim = &f.claim;
    let mut s = String::new();
    let head = if n > 0 {
        format!("#{n} {} {} {}", c.run, c.episode, c.step.time)
    } else {
        format!("{} {} {}", c.run, c.episode, c.step.time)
    };
    let bullet = if markdown { "- " } else { "  " };
    let why = if c.tier_name() == f.verdict.name() {
        String::new()
    } else {
        format!(" ({})", c.tier_name())
    };
    let _ = writeln!(
        s,
        "{}{}: {}{why}",
        if markdown { "**" } else { "" },
        visible(&head),
        f.verdict.name(),
    );
    if markdown {
        s.insert_str(s.len() - 1, "**");
    }
    let line = |s: &mut String, label: &str, text: String| {
        let _ = writeln!(s, "{bullet}{label:<9} {text}");
    };
    line(&mut s, "clause", quoted(clause_text(c)));
    let mut value = format!(
        "{} = {}, a depth because of {}",
        quoted(c.text.get(claim.span.clone()).unwrap_or("")),
        claim.value.describe(),
        claim.basis.describe()
    );
    if claim.hedged {
        value.push_str(", hedged");
    }
    if claim.value.decimals < 2 && !claim.value.is_range() {
        let _ = write!(
            value,
            ", rounded: any cell within {} m",
            trim(super::resolve::rounding(&claim.value).unwrap_or(0.0))
        );
    }
    line(&mut s, "value", value);
    line(
        &mut s,
        "region",
        claim.region.as_ref().map_or("none named".into(), |r| {
            format!("{} → {}", quoted(&r.text), r.describe())
        }),
    );
    line(
        &mut s,
        "object",
        claim.object.as_ref().map_or("none named".into(), |o| {
            format!(
                "{} (noun {}, read {})",
                quoted(&o.text),
                o.noun,
                claim.attribution.describe()
            )
        }),
    );
    if let Some(d) = &claim.denied {
        line(
            &mut s,
            "denied",
            format!("{}: the thought says the value is not it", quoted(&d.text)),
        );
    }
    line(
        &mut s,
        "matched",
        if f.matched.is_empty() {
            "no cell".into()
        } else {
            format!(
                "{}{} in {}",
                cells(&f.matched),
                if f.approximate { " (nearest, ≈)" } else { "" },
                describe_regions(&f.regions)
            )
        },
    );
    if f.cells.len() < f.matched.len() {
        line(
            &mut s,
            "cited",
            format!("{} (those in the named region)", cells(&f.cells)),
        );
    }
    line(&mut s, "because", because(f));
    s
}
