//! `gasp bench rollout`: the rollouts of training measured: episodes of an untrained policy on
//! generated drone problems, sampled and played in lock-step batches as training plays them,
//! and the environment steps per second they run at (every step an encoding per episode in
//! flight and one inference pass over them all).

use std::time::Instant;

use gasp::generators::droneworld::DroneDomain;
use gasp::phase::{in_phase, Phase};
use gasp::sources::Generated;
use gasp::Error;
use gasp_runtime::budget::Budget;
use gasp_runtime::graph::{ActionLayout, GraphConfig};
use gasp_runtime::model::{ModelConfig, Policy};
use gasp_runtime::rl::rollout::Choice;
use gasp_runtime::rl::train::{Played, Setting};
use gasp_runtime::rl::{Ending, EnvConfig};
use rayon::prelude::*;
use serde_json::json;

use super::CommandOutcome;
use crate::cli::{BenchRolloutArgs, RolloutDomain};

pub fn run(args: BenchRolloutArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let which = match args.domain {
        RolloutDomain::DroneworldSimple => DroneDomain::Simple,
        RolloutDomain::DroneworldScan => DroneDomain::Scan,
    };
    let domain = gasp::builtin::domain(which)?;
    let spatial = gasp::builtin::sidecar(which, &domain)?.config;
    let layout =
        gasp::engine::feature_layout(&domain, Some(spatial.clone()), GraphConfig::default());
    let actions = ActionLayout::new(&domain);
    let config = ModelConfig {
        hidden: args.hidden,
        ..ModelConfig::default()
    };
    let parameters =
        config.parameter_bytes(gasp_runtime::model::InputWidths::of(&layout, &actions))?;
    super::within_budget(parameters.saturating_mul(2), &budget, || {
        format!("a policy of hidden {}", args.hidden)
    })?;
    let policy = Policy::new(config, &layout, &actions)?;
    let targets = match which {
        DroneDomain::Simple => (0, 0),
        DroneDomain::Scan => (args.targets, args.targets),
    };
    let source = Generated::drones(domain.clone(), which, 0.1, targets)?;
    let threads = crate::limits::worker_threads(args.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(format!("--threads: {e}")))?;
    let setting = Setting {
        source: &source,
        domain: &domain,
        spatial: Some(&spatial),
        layout: &layout,
        actions: &actions,
        budget,
    };
    let setup = Instant::now();
    let played = in_phase(Phase::Generating, || {
        pool.install(|| {
            (0..args.episodes as u64)
                .into_par_iter()
                .map(|e| setting.play(args.width, args.seed.wrapping_add(e)))
                .collect::<Result<Vec<_>, _>>()
        })
    })?;
    let setup_s = setup.elapsed().as_secs_f64();
    let start = Instant::now();
    let games: Vec<(&Played, Choice)> = played
        .iter()
        .enumerate()
        .map(|(e, p)| {
            let seed = args.seed.wrapping_add(e as u64);
            (p, Choice::Sample { seed })
        })
        .collect();
    let results = in_phase(Phase::Playing, || {
        pool.install(|| setting.episodes(&policy, &games, EnvConfig::default()))
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    let steps: usize = results.iter().map(|t| t.steps.len()).sum();
    let line = json!({
        "domain": domain.name,
        "width": args.width,
        "episodes": args.episodes,
        "hidden": args.hidden,
        "threads": threads,
        "env_steps": steps,
        "goals": results.iter().filter(|t| t.ending == Ending::Goal).count(),
        "setup_s": setup_s,
        "wall_s": wall_s,
        "env_steps_per_sec": steps as f64 / wall_s.max(1e-9),
        "ms_per_step_per_thread": wall_s * 1e3 * threads as f64 / steps.max(1) as f64,
    });
    crate::report::print(&format!("{line}\n"))?;
    Ok(CommandOutcome::Success)
}
