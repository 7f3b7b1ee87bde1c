//! The object a depth claim is about: the noun phrases of a stretch of text, which of them
//! the thought denies the value to ("the tank is not at 0.54 m", "rather than the hut"),
//! and the place words inside a phrase ("the person ahead", "the crate on the left").

use std::ops::Range;
use std::sync::LazyLock;

use regex::Regex;

use super::NamedObject;
use super::nouns::{NOT_ADJECTIVES, NOT_OBJECTS, OBJECT_NOUNS};

/// Nouns that are other words too ("as well", "I figure", "a sign of"): they name an object
/// only after an article or a determiner.
const NEED_ARTICLE: &[&str] = &[
    "well", "figure", "sign", "bed", "table", "plant", "log", "marker", "post", "goal", "hedge",
    "target", "track", "path", "frame", "row",
];

const ARTICLES: &[&str] = &[
    "the", "a", "an", "this", "that", "my", "our", "its", "these", "those", "some",
];

static WORD: LazyLock<Regex> =
    LazyLock::new(|| Regex::new(r"[A-Za-z][A-Za-z'-]*").expect("static regex"));

/// The known noun `w` names, singular, if any.
fn known(w: &str, extra: &[String]) -> Option<String> {
    let forms = [
        Some(w),
        w.strip_suffix("es"),
        w.strip_suffix('s'),
        (w == "leaves").then_some("leaf"),
        (w == "people").then_some("person"),
    ];
    forms.into_iter().flatten().find_map(|f| {
        (!NOT_OBJECTS.contains(&f)
            && (crate::classes::class_of(f).is_some()
                || OBJECT_NOUNS.contains(&f)
                || extra.iter().any(|e| e == f)))
        .then(|| f.to_string())
    })
}

/// Every object noun phrase in `text[span]`, with its head noun (a compound's last noun:
/// "the box plant pot" names the pot).
pub(crate) fn phrases(text: &str, span: Range<usize>, extra: &[String]) -> Vec<NamedObject> {
    let words: Vec<(Range<usize>, String)> = WORD
        .find_iter(&text[span.clone()])
        .map(|m| {
            (
                span.start + m.start()..span.start + m.end(),
                m.as_str().to_ascii_lowercase(),
            )
        })
        .collect();
    // Each word is looked up once: a compound's test asks about the word after.
    let mut nouns: Vec<Option<String>> = words.iter().map(|(_, w)| known(w, extra)).collect();
    let mut out = Vec::new();
    for (i, (r, w)) in words.iter().enumerate() {
        let Some(noun) = nouns[i].take() else {
            continue;
        };
        if words
            .get(i + 1)
            .is_some_and(|(r2, _)| r2.start == r.end + 1 && nouns[i + 1].is_some())
        {
            continue;
        }
        let mut start = r.start;
        let mut next = r.start;
        for j in (i.saturating_sub(4)..i).rev() {
            let wj = words[j].1.as_str();
            // Words across punctuation or a line break are not this phrase's.
            if !text[words[j].0.end..next]
                .chars()
                .all(|c| c == ' ' || c == '-')
            {
                break;
            }
            if ARTICLES.contains(&wj) {
                start = words[j].0.start;
                break;
            }
            if NOT_ADJECTIVES.contains(&wj) {
                break;
            }
            next = words[j].0.start;
        }
        if NEED_ARTICLE.contains(&noun.as_str())
            && start == r.start
            && !w.ends_with('s')
            && !modified(text, &words, i, r.start)
        {
            continue;
        }
        out.push(NamedObject {
            text: text[start..r.end].to_string(),
            noun,
            span: start..r.end,
        });
    }
    out
}

/// Whether the noun at word `i` (starting at `at`) stands as a noun without an article: after
/// an adjective ("green plant"), or opening a line, a sentence, a label or a cell ("Target:
/// target", "| post |").
fn modified(text: &str, words: &[(Range<usize>, String)], i: usize, at: usize) -> bool {
    const NOT_MODIFIERS: &[&str] = &[
        "i", "we", "you", "it", "they", "he", "she", "to", "will", "would", "should", "can",
        "could", "must", "may", "might", "as", "so", "very",
    ];
    let before = text[..at].trim_end_matches([' ', '*', '_']);
    let opens = before.chars().next_back().is_none_or(|c| {
        matches!(
            c,
            '\n' | '.' | ':' | '|' | '-' | '(' | '•' | '>' | ';' | '!' | '?'
        )
    });
    let adjective = i > 0
        && words[i - 1].0.end + 1 == at
        && !NOT_MODIFIERS.contains(&words[i - 1].1.as_str())
        && !NOT_ADJECTIVES.contains(&words[i - 1].1.as_str());
    opens || adjective
}

/// A denial between a phrase and the value (`is not at`, `does not belong to`, `not`,
/// `rather than`, `instead of`), or right before the phrase.
fn denied(text: &str, phrase: &Range<usize>, value: &Range<usize>) -> bool {
    static NOT: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:not|never|no longer|rather than|instead of|unlike|isn't|aren't|doesn't|don't|wasn't|cannot|can't)\b|n't\b")
            .expect("static regex")
    });
    static BEFORE: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)\b(?:not|rather than|instead of|unlike|than|except|other than)\s+(?:\w+\s+){0,2}$")
            .expect("static regex")
    });
    let gap = if phrase.end <= value.start {
        phrase.end..value.start
    } else {
        value.end..phrase.start
    };
    static AFTER: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)^(?:\s+[\w-]+){0,2}?\s+(?:is|are|was|were)\s+(?:not|n't)\s+(?:at|on|in|the|that|this|where|what|from|part|located|what)\b|^\s+(?:isn't|aren't|wasn't)\s+(?:at|the|that|this|where|from)\b|^\s+(?:does|do|did)\s*(?:not|n't)\s+(?:have|show|correspond|belong|match|sit|stand)\b")
            .expect("static regex")
    });
    // A sentence that opens with "Not" denies what it names before the value.
    // Looked for a little way back only: a scan to the sentence's start for every phrase
    // made a long sentence quadratic.
    let at = phrase.start.min(value.start);
    let back = super::values::before(text, at, 120);
    let line_start = back
        .rfind(['\n', '.', '!', '?', ';'])
        .map(|i| at - back.len() + i + 1)
        .or((back.len() == at).then_some(0));
    let opens_not = phrase.end <= value.start
        && line_start.is_some_and(|l| {
            super::values::starts_with_ignore_case(text[l..].trim_start(), "not ")
        });
    let near = opens_not || gap.len() <= 60 && NOT.is_match(&text[gap]);
    let back = super::values::before(text, phrase.start, 32);
    let mut end = (phrase.end + 40).min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    near || BEFORE.is_match(back) || AFTER.is_match(&text[phrase.end..end])
}

/// The phrase of `text[span]` nearest to the value, preferring ones the text does not deny
/// the value to; with the nearest denied phrase when that is all there is.
pub(crate) fn nearest(
    text: &str,
    span: Range<usize>,
    value: &Range<usize>,
    extra: &[String],
) -> (Option<NamedObject>, Option<NamedObject>) {
    let gap = |r: &Range<usize>| {
        if r.end <= value.start {
            value.start - r.end
        } else {
            r.start.saturating_sub(value.end) + 1
        }
    };
    let mut best: Option<(usize, NamedObject)> = None;
    let mut best_denied: Option<(usize, NamedObject)> = None;
    for p in phrases(text, span, extra) {
        if p.span.start < value.end && value.start < p.span.end {
            continue;
        }
        let g = gap(&p.span);
        let slot = if denied(text, &p.span, value) {
            &mut best_denied
        } else {
            &mut best
        };
        if slot.as_ref().is_none_or(|(og, _)| g < *og) {
            *slot = Some((g, p));
        }
    }
    (best.map(|b| b.1), best_denied.map(|b| b.1))
}

/// The place words right after a phrase (`the person ahead`, `the crate on the left`,
/// `the target right ahead of me`), as the span they cover.
pub(crate) fn trailing_place(text: &str, phrase_end: usize) -> Option<Range<usize>> {
    static PLACE: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?i)^\s*,?\s*(?:(?:right|straight|directly|just|dead)\s+)?(?:ahead|in\s+front)\b|^\s+(?:(?:on|to|at|in|towards?)\s+)(?:the\s+)?(?:far\s+|very\s+)?(?:(?:top|upper|bottom|lower)[- ]?)?(?:left|right|centre|center|middle|top|bottom|foreground|background|distance)\b")
            .expect("static regex")
    });
    let mut end = (phrase_end + 40).min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    PLACE
        .find(&text[phrase_end..end])
        .map(|m| phrase_end + m.start()..phrase_end + m.end())
}

/// A denial between `from` and a phrase ("this does not mean the hut").
pub(crate) fn denied_before(text: &str, phrase: &Range<usize>, from: usize) -> bool {
    let at = phrase.start.max(from);
    denied(text, &(at..at), &(from..from))
}
