//! `gasp generate`: droneworld problems by the project's conventions.

use super::CommandOutcome;
use crate::cli::{DroneDomainArg, GenerateArgs};
use crate::error::CliError;
use crate::files;
use crate::generators::droneworld::{generate, DroneDomain, DroneworldConfig};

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
    let problem = generate(&config)?;
    match &args.output {
        Some(path) => files::write_atomic(path, problem.pddl.as_bytes())?,
        None => print!("{}", problem.pddl),
    }
    Ok(CommandOutcome::Success)
}
