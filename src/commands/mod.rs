//! One module a subcommand.

mod bench;
mod compile;
mod demo;
mod engine;
mod generate;
mod inspect;
mod learn_bench;
mod model;
mod plan;
mod validate;

use std::time::Duration;

use gasp_runtime::heuristics::{Heuristic, Relaxation};
use gasp_runtime::search::{
    self, BfsConfig, Evaluation, GbfsConfig, Limits, Outcome, SearchTask, TieBreak,
};

use crate::cli::{Cli, Command, EvaluationArg, SearchArgs, SearchKind, TiesArg};
use crate::error::CliError;

/// The feature layout of `domain`: the compiled domain's column table when `domain` has the
/// structure of a compiled one, else the same table computed at run time.
pub fn feature_layout(
    domain: &gasp_compiler::Domain,
    spatial: Option<gasp_runtime::graph::SpatialConfig>,
    config: gasp_runtime::graph::GraphConfig,
) -> gasp_runtime::graph::FeatureLayout {
    let compiled = engine::compiled_match(domain).ok().map(|spec| spec.layout);
    gasp_runtime::graph::FeatureLayout::new(domain, compiled, spatial, config)
}

/// Refuses what `what` describes when its estimated peak of `needed` bytes exceeds the
/// memory budget of `max_bytes`.
pub fn within_budget(
    needed: u64,
    max_bytes: u64,
    what: impl FnOnce() -> String,
) -> Result<(), CliError> {
    if needed > max_bytes {
        return Err(CliError::Budget {
            what: what(),
            needed,
            budget: max_bytes,
        });
    }
    Ok(())
}

/// How a command ended, as the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandOutcome {
    Success = 0,
    Failure = 1,
}

pub fn run(cli: Cli) -> Result<CommandOutcome, CliError> {
    match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Compile(args) => compile::run(args),
        Command::Model(cmd) => model::run(cmd),
    }
}

fn limits(args: &SearchArgs) -> Result<Limits, CliError> {
    let time = match args.time_limit {
        None => None,
        Some(t) if t == f64::INFINITY => None,
        Some(t) if t.is_finite() && t > 0.0 => Some(Duration::from_secs_f64(t)),
        Some(t) => {
            return Err(CliError::Usage(format!(
                "--time-limit must be a positive number of seconds (or inf), got {t}"
            )))
        }
    };
    Ok(Limits {
        time,
        max_expansions: args.max_expansions,
    })
}

/// Runs the chosen search on `task`; `heuristic` makes the relaxation heuristics.
fn search<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    args: &SearchArgs,
    exhaust: bool,
) -> Result<Outcome<T::Action>, CliError> {
    match args.search {
        SearchKind::Bfs => blind_search(task, args, exhaust),
        _ if exhaust => Err(CliError::Usage(
            "--exhaust applies to --search bfs only".into(),
        )),
        _ => heuristic_search(task, heuristic, args),
    }
}

/// Breadth-first search (the only search that needs no heuristic).
fn blind_search<T: SearchTask>(
    task: &T,
    args: &SearchArgs,
    exhaust: bool,
) -> Result<Outcome<T::Action>, CliError> {
    Ok(search::bfs(
        task,
        &BfsConfig {
            limits: limits(args)?,
            exhaust,
        },
    ))
}

fn heuristic_search<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    args: &SearchArgs,
) -> Result<Outcome<T::Action>, CliError> {
    let limits = limits(args)?;
    let greedy = |preferred_operators| GbfsConfig {
        limits,
        preferred_operators,
        evaluation: match args.evaluation {
            EvaluationArg::Lazy => Evaluation::Lazy,
            EvaluationArg::Eager => Evaluation::Eager,
        },
        ties: match args.ties {
            TiesArg::Lifo => TieBreak::Lifo,
            TiesArg::Fifo => TieBreak::Fifo,
        },
    };
    Ok(match args.search {
        SearchKind::Bfs => search::bfs(
            task,
            &BfsConfig {
                limits,
                exhaust: false,
            },
        ),
        SearchKind::AstarHmax => search::astar(task, &mut heuristic(Relaxation::Max), limits),
        SearchKind::GbfsHadd => search::gbfs(task, &mut heuristic(Relaxation::Add), &greedy(false)),
        SearchKind::GbfsFf => search::gbfs(task, &mut heuristic(Relaxation::FF), &greedy(true)),
    })
}
