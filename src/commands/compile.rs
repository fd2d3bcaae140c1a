//! `gasp compile`: the generated module for any domain file, as `generated/build.rs` would
//! write it for a file in `domains/`.

use super::CommandOutcome;
use crate::cli::CompileArgs;
use gasp::files;
use gasp::Error;
use gasp_runtime::budget::Budget;

pub fn run(args: CompileArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let domain = files::load_domain(&args.domain, &budget)?;
    if let Some((schema, items)) = gasp_compiler::codegen::too_large(&domain) {
        return Err(Error::Usage(format!(
            "action `{}` has {items} parameters, literals and effects; the code generator \
             takes at most {} (`gasp plan` runs the domain on the interpreted engine)",
            gasp_compiler::diagnostics::excerpt(schema),
            gasp_compiler::codegen::MAX_SCHEMA_ITEMS
        )));
    }
    let origin = args.domain.display().to_string();
    crate::report::print(&gasp_compiler::codegen::compile_domain(&domain, &origin))?;
    Ok(CommandOutcome::Success)
}
