//! Which text belongs to which claim: sentences, the clause of each claim, and the
//! discourse after it where the object may be named.

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

use super::object::{self, nearest, phrases, trailing_place};
use super::{Attribution, NamedObject};

/// Sentences of `text`: ends at `.`, `!`, `?` or `;` followed by white space (a decimal
/// point is not an end), and at line breaks.
pub(crate) fn sentences(text: &str) -> Vec<Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut start = 0;
    for i in 0..b.len() {
        let end_here = match b[i] {
            b'\n' => true,
            b'.' | b'!' | b'?' | b';' => {
                b.get(i + 1).is_none_or(|c| c.is_ascii_whitespace())
                    && !(b[i] == b'.' && (abbreviation(&b[start..i]) || list_number(&b[start..i])))
            }
            _ => false,
        };
        if end_here {
            if i + 1 > start {
                out.push(start..i + 1);
            }
            start = i + 1;
        }
    }
    if start < b.len() {
        out.push(start..b.len());
    }
    out
}

/// Whether `before` is only a list item's number ("1" of "1. Target: the farmer"): its
/// point opens the item, it ends no sentence.
fn list_number(before: &[u8]) -> bool {
    let n = before.trim_ascii_start();
    (1..=3).contains(&n.len()) && n.iter().all(u8::is_ascii_digit)
}

/// Whether `before` ends with an abbreviation whose point ends no sentence ("i.e.", "e.g.",
/// "approx.", "vs.").
fn abbreviation(before: &[u8]) -> bool {
    const ABBREVIATIONS: &[&[u8]] = &[b"i.e", b"e.g", b"approx", b"vs", b"cf"];
    ABBREVIATIONS.iter().any(|a| {
        before.len() >= a.len()
            && before[before.len() - a.len()..].eq_ignore_ascii_case(a)
            && before
                .len()
                .checked_sub(a.len() + 1)
                .is_none_or(|k| !before[k].is_ascii_alphanumeric())
    })
}

/// The index of the sentence holding `at` (sentences are sorted and disjoint: a binary
/// search, since a scan per claim made a thought with many claims quadratic).
fn sentence_of(sentences: &[Range<usize>], at: usize) -> Option<usize> {
    let i = sentences.partition_point(|s| s.end <= at);
    sentences.get(i).filter(|s| s.start <= at).map(|_| i)
}

/// A claim's own clause, and the rest of its sentence that no later claim owns.
pub(crate) struct Own {
    pub start: usize,
    /// Where a connective or a decision begins ("so", "which means", "I should").
    pub end: usize,
    /// The end of the claim's part of the sentence, past the connective.
    pub limit: usize,
    /// The claim's sentence, when it is the sentence's last claim.
    pub last_in: Option<usize>,
}

/// The own clause of claim `i` among `spans` (sorted).
pub(crate) fn own(text: &str, sentences: &[Range<usize>], spans: &[Range<usize>], i: usize) -> Own {
    let span = &spans[i];
    let at = sentence_of(sentences, span.start);
    let sentence = at.map_or(0..text.len(), |a| sentences[a].clone());
    let prev_end = i
        .checked_sub(1)
        .map(|j| spans[j].end)
        .filter(|&e| e > sentence.start && e <= span.start)
        .unwrap_or(sentence.start);
    let next_start = spans
        .get(i + 1)
        .map(|n| n.start)
        .filter(|&s| s < sentence.end)
        .unwrap_or(sentence.end);
    // Between two claims the last clause break decides who owns what; the text before it
    // belongs to the earlier claim.
    let start = if prev_end > sentence.start {
        clause_break(text, prev_end, span.start).unwrap_or(prev_end)
    } else {
        sentence.start
    };
    let limit = if next_start < sentence.end {
        clause_break(text, span.end, next_start).unwrap_or(span.end)
    } else {
        sentence.end
    };
    let end = decision_cut(text, span.end, limit);
    Own {
        start,
        end: end.max(span.end),
        limit: limit.max(span.end),
        last_in: at.filter(|_| next_start >= sentence.end),
    }
}

/// The last clause break (`,`, `while`, `whereas`, `but`, `and`) in `text[from..to]`,
/// as the position after it: what follows a claim up to there (an apposition, "0.44 m, a
/// corn plant,") is still about it.
fn clause_break(text: &str, from: usize, to: usize) -> Option<usize> {
    static BREAK: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i),|\b(?:while|whereas|but|and|with)\b").expect("static regex")
    });
    if from >= to {
        return None;
    }
    BREAK
        .find_iter(&text[from..to])
        .last()
        .map(|m| from + m.end())
}

static CONNECTIVE: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(
        r"(?i)\b(?:so|therefore|thus|hence|then|which means|this means|that means|meaning|indicating|suggesting|implying|I should|I will|I'll|I need|I must|I can|let me|we should|the robot should)\b",
    )
    .expect("static regex")
});

/// Where a connective or what the robot decides begins after a claim: the clause ends
/// there, so the decision's words ("so I should turn left") are not read as the claim's
/// region.
fn decision_cut(text: &str, from: usize, to: usize) -> usize {
    if from >= to {
        return to;
    }
    CONNECTIVE
        .find(&text[from..to])
        .map_or(to, |m| from + m.start())
}

/// Words that make what follows a connective a decision, not a statement about the claim.
fn decides(words: &str) -> bool {
    static DECIDES: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:I|I'm|I'll|we|you|robot|should|will|need|must|can|let|turn|turning|move|moving|go|going|stop|stopping|continue|proceed|head|approach|reach|keep|avoid|rotate|walk|step)\b")
            .expect("static regex")
    });
    DECIDES.is_match(words)
}

/// A list of one stretch, to which more are added.
fn one(r: Range<usize>) -> Vec<Range<usize>> {
    let mut v = Vec::with_capacity(2);
    v.push(r);
    v
}

/// What a claim is attached to.
pub(crate) struct Attached {
    pub clause: Range<usize>,
    /// Where its region words are read.
    pub region_spans: Vec<Range<usize>>,
    pub object: Option<NamedObject>,
    pub attribution: Attribution,
    pub denied: Option<NamedObject>,
}

/// The subject of `text[from..to]` after its connective or reference back: its first
/// phrase, when no decision comes before it. A denied subject ("this does not mean the
/// hut", "this is not the target but the crate") is returned apart, with the phrase that
/// corrects it.
fn subject(
    text: &str,
    from: usize,
    to: usize,
    extra: &[String],
) -> (Option<NamedObject>, Option<NamedObject>) {
    let mut to = to.min(from + 160);
    while !text.is_char_boundary(to) {
        to -= 1;
    }
    let found = phrases(text, from..to, extra);
    let Some(first) = found.first() else {
        return (None, None);
    };
    let lead = &text[from..first.span.start];
    if lead.split_whitespace().count() > 9 || decides(lead) {
        return (None, None);
    }
    if !object::denied_before(text, &first.span, from) {
        return (Some(first.clone()), None);
    }
    let correction = found.windows(2).find_map(|w| {
        (!object::denied_before(text, &w[1].span, w[0].span.end)).then(|| w[1].clone())
    });
    (correction, Some(first.clone()))
}

/// The words that open a sentence referring back to the claim before it ("This means
/// …", "Looking at the image, this region belongs to …", "In the image that position
/// shows …").
static BACK: LazyLock<Regex> = LazyLock::new(|| {
    Regex::new(r"(?i)^\s*(?:[-*•]\s*)?(?:this|that|it|which|these|those|so|therefore|thus|hence|here|such|the value|the reading)\b|^\W*(?:[\w'-]+\W+){0,7}?(?:(?:this|that|these|those)\s+(?:region|value|reading|cell|position|area|distance|number|depth|spot|part|patch|one|point|location)\b|(?:it|this|that|which)\s+(?:is|'s|belongs|corresponds|means|shows|comes|must|should|could|would|seems|appears|indicates|matches|represents|refers)\b)")
        .expect("static regex")
});

/// Words before a claim's value that refer to what the sentence before named ("Its region
/// … has values from …", "The depth there is …").
static BEFORE_REF: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"(?i)\b(?:its|their|it|there|the same)\b").expect("static regex"));

/// A belief taken back: "At first I thought the 1.40 m reading was the farmer, but
/// looking again it belongs to the box". Returns where the taking back begins and ends.
fn taken_back(text: &str, span: Range<usize>, value: &Range<usize>) -> Option<(usize, usize)> {
    static BELIEF: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:thought|assumed|believed|guessed|mistook|at first|initially|seemed to be|looked like)\b")
            .expect("static regex")
    });
    static CONTRAST: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:but|however|actually|in fact|in reality|looking (?:again|closer)|on (?:closer|second) (?:look|inspection|thought))\b(?:\s*,?\s*(?:looking (?:again|closer)|on (?:closer|second) (?:look|inspection)|actually|in fact))?")
            .expect("static regex")
    });
    let t = &text[span.clone()];
    let b = BELIEF.find(t)?;
    let c = CONTRAST.find_at(t, b.end())?;
    let (cs, ce) = (span.start + c.start(), span.start + c.end());
    (value.end <= cs).then_some((cs, ce))
}

/// The stretches of the list items right above the claim's line, then right below it, up to
/// one that states a depth itself: "- **Target:** the farmer\n- **Position:** top\n-
/// **Depth:** 1.81 m".
fn list_around(
    text: &str,
    sentences: &[Range<usize>],
    spans: &[Range<usize>],
    at: usize,
) -> Vec<Range<usize>> {
    static ITEM: LazyLock<Regex> =
        LazyLock::new(|| Regex::new(r"^\s*(?:[-*•+]|\d+[.)])\s").expect("static regex"));
    let mut out = Vec::new();
    if !ITEM.is_match(&text[sentences[at].clone()]) {
        return out;
    }
    for s in sentences[..at].iter().rev().take(4) {
        if states_depth(spans, s) || !ITEM.is_match(&text[s.clone()]) {
            break;
        }
        out.push(s.clone());
    }
    // Then the items below ("- Depth: 1.17 m\n- Object: target").
    for s in sentences[at + 1..].iter().take(4) {
        if states_depth(spans, s) || !ITEM.is_match(&text[s.clone()]) {
            break;
        }
        out.push(s.clone());
    }
    out
}

/// Whether a claim's value starts in `s`: a binary search of the sorted spans, since a scan
/// for every claim made a long list quadratic.
fn states_depth(spans: &[Range<usize>], s: &Range<usize>) -> bool {
    let i = spans.partition_point(|v| v.start < s.start);
    spans.get(i).is_some_and(|v| v.start < s.end)
}

/// Attaches claim `i` (its own clause `own`) to an object and regions.
pub(crate) fn attach(
    text: &str,
    sentences: &[Range<usize>],
    spans: &[Range<usize>],
    i: usize,
    own: Own,
    extra: &[String],
) -> Attached {
    let value = &spans[i];
    if let Some((cs, ce)) = taken_back(text, own.start..own.end, value) {
        // Whatever the belief named is what the thought takes back.
        let (believed, denied_there) = nearest(text, own.start..cs, value, extra);
        let (right, _) = nearest(text, ce..own.end, value, extra);
        let denied = denied_there.or(believed);
        if denied.is_some() {
            let mut region_spans = one(ce..own.end);
            if let Some(p) = &right
                && let Some(r) = trailing_place(text, p.span.end)
            {
                region_spans.push(r);
            }
            return Attached {
                clause: own.start..own.end,
                region_spans,
                attribution: if right.is_some() {
                    Attribution::Correction
                } else {
                    Attribution::None
                },
                object: right,
                denied,
            };
        }
    }
    let (found, denied) = nearest(text, own.start..own.end, value, extra);
    let mut out = Attached {
        clause: own.start..own.end,
        region_spans: one(own.start..own.end),
        object: None,
        attribution: Attribution::None,
        denied: denied.clone(),
    };
    if let Some(o) = found {
        out.object = Some(o);
        out.attribution = Attribution::Clause;
        return out;
    }
    if denied.is_some() {
        // The clause's place words describe what the value is denied to.
        out.region_spans.clear();
    }
    let follow = |from: usize, to: usize, how: Attribution, out: &mut Attached| -> bool {
        let (p, negated) = subject(text, from, to, extra);
        if p.is_none() && negated.is_none() {
            return false;
        }
        out.clause = out.clause.start..to;
        if let Some(n) = negated {
            out.denied.get_or_insert(n);
        }
        let Some(p) = p else { return false };
        let how = if out.denied.is_some() {
            Attribution::Correction
        } else {
            how
        };
        let mut spans = one(p.span.clone());
        if let Some(r) = trailing_place(text, p.span.end) {
            spans.push(r);
        }
        if out.denied.is_some() {
            out.region_spans = spans;
        } else {
            out.region_spans.extend(spans);
        }
        out.object = Some(p);
        out.attribution = how;
        true
    };
    if own.end < own.limit && follow(own.end, own.limit, Attribution::Connective, &mut out) {
        return out;
    }
    if out.denied.is_some() && out.object.is_none() {
        out.region_spans.clear();
    }
    // The next sentence, when it refers back and states no depth of its own.
    if let Some(s) = own.last_in
        && let Some(next) = sentences.get(s + 1)
        && BACK.is_match(&text[next.clone()])
        && spans.get(i + 1).is_none_or(|n| n.start >= next.end)
        && follow(next.start, next.end, Attribution::NextSentence, &mut out)
    {
        return out;
    }
    if out.denied.is_some() {
        return out;
    }
    let Some(at) = sentence_of(sentences, value.start) else {
        return out;
    };
    // The list items above ("- **Target:** the farmer").
    for s in list_around(text, sentences, spans, at) {
        let (o, _) = nearest(text, s.clone(), value, extra);
        out.region_spans.push(s);
        if let Some(o) = o {
            out.object = Some(o);
            out.attribution = Attribution::ListAbove;
            return out;
        }
    }
    // The sentence before, when the claim refers back to it and it states no depth.
    if at > 0
        && BEFORE_REF.is_match(&text[own.start..value.start])
        && !states_depth(&spans[..i], &(sentences[at - 1].start..value.start))
    {
        let prev = sentences[at - 1].clone();
        if let Some(p) = phrases(text, prev, extra).into_iter().next() {
            out.object = Some(p);
            out.attribution = Attribution::SentenceBefore;
        }
    }
    out
}

/// Attaches a table cell's claim to the other cells of its row.
pub(crate) fn attach_in_row(
    text: &str,
    row: &Range<usize>,
    context: &[Range<usize>],
    value: &Range<usize>,
    extra: &[String],
) -> Attached {
    let mut object = None;
    let mut denied = None;
    for c in context {
        let (o, d) = nearest(text, c.clone(), value, extra);
        if object.is_none() {
            object = o;
        }
        if denied.is_none() {
            denied = d;
        }
    }
    Attached {
        clause: row.clone(),
        region_spans: context.to_vec(),
        attribution: if object.is_some() {
            Attribution::TableRow
        } else {
            Attribution::None
        },
        object,
        denied,
    }
}
