//! `gasp demo`: the main job on a built-in default. Trains a small policy on
//! droneworld_simple with the size curriculum (the fast preset, `--iterations` of it), or
//! with `--quick` takes the checkpoint shipped in `models/`, then evaluates it with `gasp
//! eval` against gbfs-ff and breadth-first search on unseen grids larger than any it trained
//! on, and prints the table and where the files are.

use gasp::training::{Open, Run, Subject};
use gasp::Error;
use gasp_runtime::budget::Budget;
use gasp_runtime::rl::{Preset, TrainConfig};

use super::CommandOutcome;
use crate::cli::{DemoArgs, EvalArgs, GenerateDomain, Seconds};
use gasp::phase::{in_phase, Phase};

pub fn run(args: DemoArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let mut evaluation = EvalArgs {
        domain: GenerateDomain::DroneworldSimple,
        widths: args.widths,
        n: args.n,
        targets: None,
        obstacles: 0.1,
        run_time_limit: Seconds(Some(std::time::Duration::from_secs(30))),
        model: None,
        out: args.out.join("eval"),
    };
    super::eval::config(&evaluation, budget)?;
    evaluation.model = if args.quick {
        None
    } else {
        let dir = args.out.join("train");
        std::fs::create_dir_all(&args.out).map_err(|source| Error::Io {
            path: args.out.clone(),
            source,
        })?;
        let mut config = TrainConfig::preset(Preset::Fast);
        config.problems.domain = "droneworld_simple".into();
        config.iterations = args.iterations;
        config.validate().map_err(Error::Usage)?;
        let recorded = gasp::training::recorded(&dir, &config)?;
        let subject = Subject::new(&config, &budget, recorded.as_ref())?;
        let mut run = Run::open(&dir, config, &subject, budget, Open::Out)?;
        in_phase(Phase::Training, || {
            super::train::train(&mut run, &dir, budget)
        })?;
        eprintln!(
            "trained {} (curves: gasp plot {})",
            dir.join("model").display(),
            dir.display()
        );
        Some(dir.join("model"))
    };
    super::eval::run(evaluation, budget)
}
