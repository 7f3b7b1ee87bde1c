//! The one CSV cell escaper every CSV report uses (`agrivln misalign --format csv`,
//! `agrivln eval --format csv`), so model and dataset text cannot become a spreadsheet
//! formula.

/// Characters that make a spreadsheet read a cell as a formula (or, for tab and carriage
/// return, as the start of one after its own trimming), as OWASP's CSV-injection advice
/// lists them.
const FORMULA_START: [char; 6] = ['=', '+', '-', '@', '\t', '\r'];

/// One CSV cell: RFC 4180 quoting (a cell holding `,`, `"`, a newline or a carriage return
/// is quoted, inner quotes doubled), and a text cell that begins with `=`, `+`, `-`, `@`,
/// tab or carriage return gets a leading `'` inside the quotes, which spreadsheets show as
/// text rather than evaluate.
///
/// Only text is guarded: a cell that parses as a finite `f64` (`-0.5`, `+1`, `-3e-2`) stays
/// a number, as scripts and spreadsheets reading the report expect. `-inf` and `-NaN` are
/// not finite and are guarded.
///
/// Apart from the guard the text stays exact, control characters included: a CSV's reader
/// is a program or a spreadsheet, which take the text as written (escape sequences only act
/// on a terminal; `agrivln misalign --format table` makes them visible).
pub fn field(s: &str) -> String {
    let guard = s.starts_with(FORMULA_START) && !s.parse::<f64>().is_ok_and(f64::is_finite);
    if guard {
        format!("\"'{}\"", s.replace('"', "\"\""))
    } else if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::field;

    #[test]
    fn plain_cells_stay_as_they_are() {
        assert_eq!(field("abc"), "abc");
        assert_eq!(field(""), "");
        assert_eq!(field("0.5"), "0.5");
        assert_eq!(field("–"), "–");
        assert_eq!(field("a=b"), "a=b");
    }

    #[test]
    fn rfc_4180_quoting() {
        assert_eq!(field("a,b"), "\"a,b\"");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(field("two\nlines"), "\"two\nlines\"");
        assert_eq!(field("cr\rhere"), "\"cr\rhere\"");
    }

    #[test]
    fn formula_starts_are_guarded_inside_quotes() {
        assert_eq!(
            field("=HYPERLINK(\"http://x\",\"y\")"),
            "\"'=HYPERLINK(\"\"http://x\"\",\"\"y\"\")\""
        );
        assert_eq!(field("=1+1"), "\"'=1+1\"");
        assert_eq!(field("+cmd"), "\"'+cmd\"");
        assert_eq!(field("-2+3"), "\"'-2+3\"");
        assert_eq!(field("@SUM(A1)"), "\"'@SUM(A1)\"");
        assert_eq!(field("\t=1"), "\"'\t=1\"");
        assert_eq!(field("\r=1"), "\"'\r=1\"");
        assert_eq!(field("-"), "\"'-\"");
        assert_eq!(field("-0.5 m"), "\"'-0.5 m\"");
        assert_eq!(field("-inf"), "\"'-inf\"");
    }

    #[test]
    fn numbers_stay_numbers() {
        for n in ["-0.5", "+1", "-3e-2", "-0", "-12.3400"] {
            assert_eq!(field(n), n);
        }
    }
}
