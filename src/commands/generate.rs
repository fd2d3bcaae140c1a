//! `gasp generate`: droneworld problems by the project's conventions.

use super::CommandOutcome;
use crate::cli::{DroneDomainArg, GenerateArgs};
use crate::error::CliError;
use crate::files::{self, OutputFile};
use crate::generators::droneworld::{generate, DroneDomain, DroneworldConfig};
use crate::limits::{in_phase, Phase};

pub fn run(args: GenerateArgs) -> Result<CommandOutcome, CliError> {
    let domain = match args.domain {
        DroneDomainArg::DroneworldSimple => DroneDomain::Simple,
        DroneDomainArg::DroneworldScan => DroneDomain::Scan,
    };
    let targets = args.targets.unwrap_or(match domain {
        DroneDomain::Simple => 0,
        DroneDomain::Scan => 1,
    });
    let config = DroneworldConfig {
        domain,
        width: args.width,
        height: args.height.unwrap_or(args.width),
        obstacles: args.obstacles,
        targets,
        seed: args.seed,
    };
    let output = args
        .output
        .as_deref()
        .map(OutputFile::prepare)
        .transpose()?;
    if let Some(out) = &output {
        out.replaced_on_success();
    }
    let problem = in_phase(Phase::Generating, || generate(&config))?;
    match &output {
        Some(out) => out.write(problem.pddl.as_bytes())?,
        None => files::print(&problem.pddl)?,
    }
    Ok(CommandOutcome::Success)
}
