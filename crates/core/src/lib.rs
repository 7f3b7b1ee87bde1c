//! What every layer of agrivln shares: the A2A dataset (episodes, labels, time keys), the run
//! folder's files, safe file I/O, and the numeric helpers that reproduce Python's output.

/// `eprintln!` that never panics: a line for stderr is dropped when stderr is gone (a
/// closed pipe, `agrivln run … 2>&1 | head`), so a long run is never cut short by its
/// progress output.
///
/// Every stderr line quotes someone's text (a model's error body, a dataset's file names and
/// JSON), and stderr is a terminal, so control characters are made visible here, once for
/// all commands ([`text::visible_lines`]); agrivln itself writes none there but newlines.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let line = format!($($arg)*);
        let _ = writeln!(std::io::stderr(), "{}", $crate::text::visible_lines(&line));
    }};
}

/// `println!` that never panics (see [`say!`]): `agrivln check … | head` ends quietly.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that never panics (see [`say!`]).
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

pub mod check;
pub mod csv;
pub mod episode;
pub mod fsio;
pub mod hash;
pub mod jpeg;
pub mod notice;
pub mod numeric;
pub mod problem;
pub mod process;
pub mod pyfloat;
pub mod run;
pub mod text;
