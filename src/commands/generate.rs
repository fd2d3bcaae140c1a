//! `gasp generate`: droneworld problems by the project's conventions, random-towers
//! blocksworld problems.

use gasp::files::OutputFile;
use gasp::generators::blocksworld::{self, BlocksworldConfig};
use gasp::generators::droneworld::{self, DroneDomain, DroneworldConfig};
use gasp::phase::{in_phase, Phase};
use gasp::Error;

use super::CommandOutcome;
use crate::cli::{GenerateArgs, GenerateDomain};

pub fn run(args: GenerateArgs) -> Result<CommandOutcome, Error> {
    let output = args
        .output
        .as_deref()
        .map(OutputFile::prepare)
        .transpose()?;
    let pddl = match args.domain {
        GenerateDomain::Blocksworld => blocks(&args)?,
        GenerateDomain::DroneworldSimple => drones(&args, DroneDomain::Simple)?,
        GenerateDomain::DroneworldScan => drones(&args, DroneDomain::Scan)?,
    };
    match &output {
        Some(out) => out.write(pddl.as_bytes())?,
        None => crate::report::print(&pddl)?,
    }
    Ok(CommandOutcome::Success)
}

/// Refuses the flags of `given` that do not apply to the domain.
fn not_for(domain: &str, given: &[(&str, bool)]) -> Result<(), Error> {
    match given.iter().find(|(_, given)| *given) {
        Some((flag, _)) => Err(Error::Usage(format!("{flag} does not apply to {domain}"))),
        None => Ok(()),
    }
}

fn blocks(args: &GenerateArgs) -> Result<String, Error> {
    not_for(
        "blocksworld",
        &[
            ("--width", args.width.is_some()),
            ("--height", args.height.is_some()),
            ("--obstacles", args.obstacles.is_some()),
            ("--targets", args.targets.is_some()),
        ],
    )?;
    let blocks = args
        .blocks
        .ok_or_else(|| Error::Usage("blocksworld needs --blocks N".into()))?;
    let config = BlocksworldConfig {
        blocks,
        seed: args.seed,
    };
    Ok(in_phase(Phase::Generating, || blocksworld::generate(&config))?.pddl)
}

fn drones(args: &GenerateArgs, domain: DroneDomain) -> Result<String, Error> {
    not_for(domain.pddl_name(), &[("--blocks", args.blocks.is_some())])?;
    let width = args
        .width
        .ok_or_else(|| Error::Usage(format!("{} needs --width W", domain.pddl_name())))?;
    let config = DroneworldConfig {
        domain,
        width,
        height: args.height.unwrap_or(width),
        obstacles: args.obstacles.unwrap_or(0.1),
        targets: args.targets.unwrap_or(match domain {
            DroneDomain::Simple => 0,
            DroneDomain::Scan => 1,
        }),
        seed: args.seed,
    };
    Ok(in_phase(Phase::Generating, || droneworld::generate(&config))?.pddl)
}
