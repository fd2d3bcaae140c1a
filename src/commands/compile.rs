//! `gasp compile`: the generated module for any domain file, as `generated/build.rs` would
//! write it for a file in `domains/`.

use super::CommandOutcome;
use crate::cli::CompileArgs;
use crate::error::CliError;
use crate::files;

pub fn run(args: CompileArgs) -> Result<CommandOutcome, CliError> {
    let domain = files::load_domain(&args.domain)?;
    let origin = args.domain.display().to_string();
    files::print(&gasp_compiler::codegen::compile_domain(&domain, &origin))?;
    Ok(CommandOutcome::Success)
}
