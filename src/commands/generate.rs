//! `gasp generate`: droneworld problems by the project's conventions.

use super::CommandOutcome;
use crate::cli::{DroneDomainArg, GenerateArgs};
use gasp::files::OutputFile;
use gasp::generators::droneworld::{generate, DroneDomain, DroneworldConfig};
use gasp::phase::{in_phase, Phase};
use gasp::Error;

pub fn run(args: GenerateArgs) -> Result<CommandOutcome, Error> {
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
        None => crate::report::print(&problem.pddl)?,
    }
    Ok(CommandOutcome::Success)
}
