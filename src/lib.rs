//! agrivln: a terminal tool for agricultural Vision-and-Language Navigation research on the
//! A2A benchmark — dataset and run formats, the exact A2A evaluator, and the command line.

/// `eprintln!` that never panics: a line for stderr is dropped when stderr is gone (a
/// closed pipe, `agrivln run … 2>&1 | head`), so a long run is never cut short by its
/// progress output.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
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

pub mod agent;
pub mod annotate;
pub mod batch;
pub mod check;
pub mod claims;
pub mod cli;
pub mod depth;
pub mod episode;
pub mod eval;
pub mod figure;
pub mod fsio;
pub mod jpeg;
pub mod notice;
pub mod numeric;
pub mod problem;
pub mod pyfloat;
pub mod run;
pub mod stats;
pub mod synth;
pub mod tui;
