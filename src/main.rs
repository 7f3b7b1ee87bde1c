//! The `agrivln` binary.

fn main() -> std::process::ExitCode {
    agrivln::cli::main()
}
