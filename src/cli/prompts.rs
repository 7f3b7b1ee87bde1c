//! `agrivln prompts`: prompt folders for `agrivln run --prompts`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `agrivln prompts`.
#[derive(Debug, clap::Args)]
pub struct PromptsArgs {
    #[command(subcommand)]
    command: PromptsCommand,
}

#[derive(Debug, clap::Subcommand)]
enum PromptsCommand {
    /// Read the prompts of your own MDE-AgriVLN checkout and write them as a --prompts folder,
    /// so `agrivln run` sends the reference's texts byte for byte.
    #[command(after_help = "\
This runs REF_DIR's own Python code. REF_DIR is a local checkout of the reference \
implementation (the folder holding mde_agrivln/); agrivln starts your Python (--python, default \
python3) on a short script of its own that imports mde_agrivln.decide and mde_agrivln.STL from \
REF_DIR and calls get_system_prompt for each representation and matrix size, get_user_prompt, \
and STL. Whatever those modules do when imported or called, they do with your permissions, \
like any program you start: read the code first if it is not yours. agrivln says so on \
standard error each time.

What agrivln changes for that code: `ollama` is replaced by a recorder, so STL's request is \
recorded instead of sent, and modules that are not installed (numpy, matplotlib, ...) by inert \
stand-ins; the script and the episode files STL reads are written to a temporary folder; the \
code gets an empty standard input; it and every process it starts are stopped after \
--time-limit (60s unless told), or as soon as it is done. What it prints is kept apart from \
the prompts; when it fails, the last line it printed to standard error is quoted. agrivln ships \
none of these texts.

Written: system_matrix_16x9.txt, system_matrix_32x18.txt, system_matrix_64x36.txt, \
system_map.txt, system_hybrid.txt, user_matrix.txt, user_map.txt, user_hybrid.txt, \
stl_system.txt and stl_user.txt: literal templates where only {subtask_list}, {matrix} and \
{instruction} are filled in. Each is checked by rendering an example with both the \
reference's function and the template.

Then: agrivln run DATASET --method mde-matrix --prompts DIR --vlm ... (see \
docs/reproducing.md).")]
    Import {
        /// Your MDE-AgriVLN checkout.
        #[arg(value_name = "REF_DIR")]
        reference: PathBuf,
        /// The folder to write the templates into.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// The Python that runs the checkout's code (with your permissions).
        #[arg(long, value_name = "PATH", default_value = "python3")]
        python: PathBuf,
        /// Replace template files already in DIR.
        #[arg(long)]
        force: bool,
        /// How long the checkout's code may run, every process it starts included: `90`,
        /// `90s`, `2m` or `1h`, as the run's durations are written.
        #[arg(long, value_name = "DURATION", default_value = "60s", value_parser = crate::cli::numbers::duration)]
        time_limit: std::time::Duration,
    },
}

/// Runs the command.
pub fn run(a: PromptsArgs) -> anyhow::Result<ExitCode> {
    match a.command {
        PromptsCommand::Import {
            reference,
            out,
            python,
            force,
            time_limit,
        } => {
            let runner = agrivln_agent::prompt_import::Runner {
                python: &python,
                time_limit,
            };
            let imported = agrivln_agent::prompt_import::import(&reference, &runner, |s| {
                agrivln_core::say!("{s}")
            })?;
            agrivln_agent::prompt_import::write(&imported, &out, force)?;
            agrivln_core::say!(
                "wrote {} templates from {} to {}{}",
                imported.files.len(),
                reference.display(),
                out.display(),
                if imported.stubbed.is_empty() {
                    String::new()
                } else {
                    format!(
                        " (stood in for modules not installed: {})",
                        imported.stubbed.join(", ")
                    )
                }
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
