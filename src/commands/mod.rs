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

use gasp_runtime::budget::Budget;
use gasp_runtime::heuristics::{Heuristic, Relaxation};
use gasp_runtime::search::{
    self, BfsConfig, Evaluation, GbfsConfig, Limits, Outcome, SearchTask, ShortenConfig, TieBreak,
};

use crate::cli::{Cli, Command, EngineArg, EvaluationArg, SearchArgs, SearchKind, TiesArg};
use crate::error::CliError;
use crate::limits::{in_phase, CommandLimits, Phase};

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

/// Refuses what `what` describes when its estimated peak of `needed` bytes, on top of the
/// memory in use, would exceed the budget's limit.
pub fn within_budget(
    needed: u64,
    budget: &Budget,
    what: impl FnOnce() -> String,
) -> Result<(), CliError> {
    match (budget.check_memory(needed), budget.max_bytes) {
        (Err(_), Some(limit)) => Err(CliError::Budget {
            what: what(),
            needed,
            budget: limit,
        }),
        _ => Ok(()),
    }
}

/// How a command ended, as the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandOutcome {
    Success = 0,
    Failure = 1,
}

pub fn run(cli: Cli) -> Result<CommandOutcome, CliError> {
    let raw: Vec<std::ffi::OsString> = std::env::args_os().collect();
    crate::cli::LimitArgs::check_given_once(&raw).map_err(CliError::Usage)?;
    let limits = CommandLimits::start(
        cli.limits.time_limit.and_then(|s| s.0),
        cli.limits
            .max_memory
            .map_or_else(crate::limits::default_memory, |m| {
                m.0.unwrap_or_else(crate::limits::machine_memory)
            }),
    );
    if let Some(warning) = crate::limits::beyond_machine(limits.max_memory) {
        eprintln!("warning: {warning}");
    }
    limits.install();
    crate::limits::set_phase(Phase::Working);
    let budget = limits.budget;
    match cli.command {
        Command::Demo(args) => demo::run(args, budget),
        Command::Plan(args) => plan::run(args, budget),
        Command::Validate(args) => validate::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Inspect(args) => inspect::run(args, budget),
        Command::Bench(args) => bench::run(args, budget),
        Command::Compile(args) => compile::run(args),
        Command::Model(cmd) => model::run(cmd, budget),
    }
}

/// A validated search configuration: the algorithm, its limits and what follows it.
#[derive(Clone, Copy, Debug)]
pub struct SearchConfig {
    pub kind: SearchKind,
    pub engine: EngineArg,
    pub limits: Limits,
    /// Plan shortening (depth 0 after an optimal search: its plan cannot get shorter).
    pub shorten: ShortenConfig,
    pub evaluation: Evaluation,
    pub ties: TieBreak,
    /// Breadth-first search only: expand the whole reachable space.
    pub exhaust: bool,
}

impl SearchConfig {
    pub fn new(args: &SearchArgs, budget: Budget, exhaust: bool) -> Result<SearchConfig, CliError> {
        if exhaust && args.search != SearchKind::Bfs {
            return Err(CliError::Usage(
                "--exhaust applies to --search bfs only".into(),
            ));
        }
        let optimal = matches!(args.search, SearchKind::Bfs | SearchKind::AstarHmax);
        Ok(SearchConfig {
            kind: args.search,
            engine: args.engine,
            limits: Limits {
                budget,
                max_expansions: args.max_expansions,
            },
            shorten: ShortenConfig {
                depth: if optimal { 0 } else { args.shorten },
                budget,
                ..ShortenConfig::default()
            },
            evaluation: match args.evaluation {
                EvaluationArg::Lazy => Evaluation::Lazy,
                EvaluationArg::Eager => Evaluation::Eager,
            },
            ties: match args.ties {
                TiesArg::Lifo => TieBreak::Lifo,
                TiesArg::Fifo => TieBreak::Fifo,
            },
            exhaust,
        })
    }
}

/// Runs the chosen search on `task`; `heuristic` makes the relaxation heuristics.
fn search<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    config: &SearchConfig,
) -> Outcome<T::Action> {
    in_phase(Phase::Searching, || match config.kind {
        SearchKind::Bfs => blind_search(task, config),
        _ => heuristic_search(task, heuristic, config),
    })
}

/// Breadth-first search (the only search that needs no heuristic).
fn blind_search<T: SearchTask>(task: &T, config: &SearchConfig) -> Outcome<T::Action> {
    search::bfs(
        task,
        &BfsConfig {
            limits: config.limits,
            exhaust: config.exhaust,
        },
    )
}

fn heuristic_search<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    heuristic: impl Fn(Relaxation) -> H,
    config: &SearchConfig,
) -> Outcome<T::Action> {
    let limits = config.limits;
    let greedy = |preferred_operators| GbfsConfig {
        limits,
        preferred_operators,
        evaluation: config.evaluation,
        ties: config.ties,
    };
    match config.kind {
        SearchKind::Bfs => blind_search(task, config),
        SearchKind::AstarHmax => search::astar(task, &mut heuristic(Relaxation::Max), limits),
        SearchKind::GbfsHadd => search::gbfs(task, &mut heuristic(Relaxation::Add), &greedy(false)),
        SearchKind::GbfsFf => search::gbfs(task, &mut heuristic(Relaxation::FF), &greedy(true)),
    }
}
