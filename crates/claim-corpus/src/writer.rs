//! The text of a thought as it is written, with the byte span of every number in it: the
//! claims the generator adds, and the numbers that are no claim (literal digits, cell
//! indices, times and counts).

use super::label::{ClaimLabel, NonClaim};
use super::template::CellForm;

/// The text as it grows, with its labels.
#[derive(Default)]
pub struct Writer {
    pub text: String,
    pub claims: Vec<ClaimLabel>,
    pub non_claims: Vec<NonClaim>,
}

impl Writer {
    pub fn push(&mut self, s: &str) {
        self.text.push_str(s);
    }

    /// Literal text; its digits are numbers the family wrote on purpose, none of them a
    /// depth claim.
    pub fn literal(&mut self, s: &str) {
        let at = self.text.len();
        self.text.push_str(s);
        for r in digit_runs(s) {
            self.non_claims.push(NonClaim {
                span: at + r.start..at + r.end,
                what: "literal number",
            });
        }
    }

    pub fn non_claim(&mut self, s: &str, what: &'static str) {
        let at = self.text.len();
        self.text.push_str(s);
        self.non_claims.push(NonClaim {
            span: at..at + s.len(),
            what,
        });
    }

    pub fn cell(&mut self, form: CellForm, (r, c): (usize, usize)) {
        let (open, mid, close, base, rows_first) = match form {
            CellForm::RowCol { base } => ("(", ", ", ")", base, true),
            CellForm::Brackets { base } => ("[", "][", "]", base, true),
            CellForm::Words { base } => ("row ", ", column ", "", base, true),
            CellForm::ColRow { base } => ("(col ", ", row ", ")", base, false),
        };
        let (a, b) = if rows_first { (r, c) } else { (c, r) };
        self.push(open);
        self.non_claim(&(a + base).to_string(), "cell index");
        self.push(mid);
        self.non_claim(&(b + base).to_string(), "cell index");
        self.push(close);
    }
}

/// Byte ranges of the numbers in `s` (digits, with a decimal point between digits).
pub fn digit_runs(s: &str) -> Vec<std::ops::Range<usize>> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let start = i;
            while i < b.len()
                && (b[i].is_ascii_digit()
                    || b[i] == b'.' && i + 1 < b.len() && b[i + 1].is_ascii_digit())
            {
                i += 1;
            }
            out.push(start..i);
        } else {
            i += 1;
        }
    }
    out
}
