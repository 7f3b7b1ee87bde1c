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
REF_DIR is a local checkout of the reference implementation (the folder holding mde_agrivln/). \
Its own functions build the texts: get_system_prompt for each representation and matrix size, \
get_user_prompt, and STL, whose request to ollama.chat is recorded instead of sent. They run \
in your Python (--python, default python3) with `ollama` and any module that is not installed \
(numpy, matplotlib, ...) stood in for, in a private temporary folder. agrivln ships none of \
these texts.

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
        /// The Python that runs the checkout's code.
        #[arg(long, value_name = "PATH", default_value = "python3")]
        python: PathBuf,
        /// Replace template files already in DIR.
        #[arg(long)]
        force: bool,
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
        } => {
            let imported = agrivln_agent::prompt_import::import(&reference, &python)?;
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
