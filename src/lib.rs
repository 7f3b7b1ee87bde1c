//! agrivln's command line: arguments resolved once into each command's plan, then handed to
//! the library crates under `crates/` (docs/architecture.md).

pub mod cli;
