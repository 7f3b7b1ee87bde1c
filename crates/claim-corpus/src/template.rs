//! A family's text cut into literal runs and slots (`{A.m}`, `{n:4-30}`, `{target}`), so
//! the generator can fill each slot and know the byte span of what it wrote.

use super::formats::Format;
use super::regions::Group;

/// One piece of a template.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    /// Text written as it stands.
    Lit(String),
    /// A slot of claim `id`.
    Claim { id: String, field: Field },
    /// A number that is no depth claim: `decimals` 0 or 1, drawn from `lo..=hi`.
    Number { lo: f64, hi: f64, decimals: usize },
    /// The instruction's words for the target.
    Target { capital: bool },
}

/// What a claim slot writes.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// The object the claim names.
    Named { bare: bool, capital: bool },
    /// The object the value came from.
    Cited { capital: bool },
    /// The value in a format: one labelled claim.
    Value(Format),
    /// A region phrase; `short` for a table word.
    Region {
        group: Group,
        capital: bool,
        short: bool,
    },
    /// The cited cell in one of the usual notations.
    Cell(CellForm),
    /// The cited cell's row index.
    Row { base: usize },
}

/// Ways of writing a cell reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellForm {
    /// `(r, c)`
    RowCol { base: usize },
    /// `[r][c]`
    Brackets { base: usize },
    /// `row r, column c`
    Words { base: usize },
    /// `(col c, row r)`
    ColRow { base: usize },
}

/// Cuts `text` into parts; the error names the slot it could not read.
pub fn parse(text: &str) -> Result<Vec<Part>, String> {
    let mut parts = Vec::new();
    let mut rest = text;
    while let Some(open) = rest.find('{') {
        if open > 0 {
            parts.push(Part::Lit(rest[..open].to_string()));
        }
        let close = rest[open..]
            .find('}')
            .ok_or_else(|| format!("a slot opened at {:?} is never closed", &rest[open..]))?;
        parts.push(slot(&rest[open + 1..open + close])?);
        rest = &rest[open + close + 1..];
    }
    if !rest.is_empty() {
        parts.push(Part::Lit(rest.to_string()));
    }
    Ok(parts)
}

fn slot(inner: &str) -> Result<Part, String> {
    let bad = |why: &str| format!("slot {{{inner}}}: {why}");
    match inner {
        "target" => return Ok(Part::Target { capital: false }),
        "Target" => return Ok(Part::Target { capital: true }),
        _ => {}
    }
    if let Some(range) = inner
        .strip_prefix("n:")
        .or_else(|| inner.strip_prefix("f:"))
    {
        let (lo, hi) = range
            .split_once('-')
            .and_then(|(a, b)| Some((a.parse::<f64>().ok()?, b.parse::<f64>().ok()?)))
            .filter(|(a, b)| a <= b)
            .ok_or_else(|| bad("expected LO-HI"))?;
        let decimals = usize::from(inner.starts_with('f'));
        return Ok(Part::Number { lo, hi, decimals });
    }
    let (id, field) = inner
        .split_once('.')
        .ok_or_else(|| bad("expected ID.FIELD"))?;
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_uppercase()) {
        return Err(bad("claim ids are capital letters"));
    }
    let (name, arg) = match field.split_once(':') {
        Some((n, a)) => (n, Some(a)),
        None => (field, None),
    };
    let capital = name.starts_with(|c: char| c.is_ascii_uppercase());
    let field = match name.to_ascii_lowercase().as_str() {
        "obj" => Field::Named {
            bare: false,
            capital,
        },
        "noun" => Field::Named {
            bare: true,
            capital,
        },
        "cited" => Field::Cited { capital },
        "region" | "where" => Field::Region {
            group: match arg {
                None => Group::Any,
                Some(g) => g.parse().map_err(|e: String| bad(&e))?,
            },
            capital,
            short: name == "where",
        },
        "cell" => Field::Cell(cell_form(arg.unwrap_or("")).ok_or_else(|| {
            bad("cell forms are rc0, rc1, idx0, idx1, words0, words1, colrow0, colrow1")
        })?),
        "row0" => Field::Row { base: 0 },
        "row1" => Field::Row { base: 1 },
        other => Field::Value(Format::parse(other, arg).map_err(|e| bad(&e))?),
    };
    Ok(Part::Claim {
        id: id.to_string(),
        field,
    })
}

fn cell_form(s: &str) -> Option<CellForm> {
    let (kind, base) = s.split_at(s.len().checked_sub(1)?);
    let base = match base {
        "0" => 0,
        "1" => 1,
        _ => return None,
    };
    Some(match kind {
        "rc" => CellForm::RowCol { base },
        "idx" => CellForm::Brackets { base },
        "words" => CellForm::Words { base },
        "colrow" => CellForm::ColRow { base },
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_slots_and_literals() {
        let p = parse("{A.Obj} is {A.m} away, step {n:2-9}.").unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(
            p[0],
            Part::Claim {
                id: "A".into(),
                field: Field::Named {
                    bare: false,
                    capital: true
                }
            }
        );
        assert_eq!(p[1], Part::Lit(" is ".into()));
        assert_eq!(
            p[4],
            Part::Number {
                lo: 2.0,
                hi: 9.0,
                decimals: 0
            }
        );
        assert!(parse("{A.nonsense}").is_err());
        assert!(parse("{A.m").is_err());
        assert!(parse("{a.m}").is_err());
    }
}
