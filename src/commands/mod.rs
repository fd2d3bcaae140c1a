//! One module a subcommand.

mod bench;
mod compile;
mod demo;
mod eval;
mod generate;
mod inspect;
mod learn_bench;
mod model;
mod plan;
mod plot;
mod rollout_bench;
mod train;
mod validate;

use gasp::engine::{Algorithm, EngineChoice, SearchConfig};
use gasp::error::within_budget;
use gasp::phase::{set_phase, Phase};
use gasp::Error;
use gasp_runtime::budget::Budget;
use gasp_runtime::search::{Evaluation, Limits, NeighbourhoodConfig, ShortenConfig, TieBreak};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::cli::{
    Cli, Command, EngineArg, EvaluationArg, SearchArgs, SearchKind, SwitchArg, TiesArg,
};
use crate::limits::CommandLimits;

/// A progress bar on standard error of `total` steps, named `prefix` (hidden when standard
/// error is not a terminal).
pub fn progress_bar(total: u64, prefix: &'static str) -> Result<ProgressBar, Error> {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:24}] {pos}/{len} · {msg} · {elapsed} (ETA {eta})",
        )
        .map_err(|e| Error::Usage(format!("progress bar: {e}")))?
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix);
    Ok(bar)
}

/// How a command ended, as the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandOutcome {
    Success = 0,
    Failure = 1,
}

pub fn run(cli: Cli) -> Result<CommandOutcome, Error> {
    let raw: Vec<std::ffi::OsString> = std::env::args_os().collect();
    crate::cli::LimitArgs::check_given_once(&raw).map_err(Error::Usage)?;
    let mut max_memory = cli
        .limits
        .max_memory
        .map_or_else(crate::limits::default_memory, |m| {
            m.0.unwrap_or_else(crate::limits::unlimited_memory)
        });
    if let Some((used, warning)) = crate::limits::beyond_ceiling(max_memory) {
        eprintln!("warning: {warning}");
        max_memory = used;
    }
    let limits = CommandLimits::start(cli.limits.time_limit.and_then(|s| s.0), max_memory);
    limits.install();
    set_phase(Phase::Working);
    let budget = limits.budget;
    match cli.command {
        Command::Demo(args) => demo::run(args, budget),
        Command::Plan(args) => plan::run(args, budget),
        Command::Validate(args) => validate::run(args, budget),
        Command::Generate(args) => generate::run(args),
        Command::Inspect(args) => inspect::run(args, budget),
        Command::Bench(args) => bench::run(args, budget),
        Command::Compile(args) => compile::run(args, budget),
        Command::Model(cmd) => model::run(cmd, budget),
        Command::Train(args) => train::run(args, budget),
        Command::Plot(args) => plot::run(args, budget),
        Command::Eval(args) => eval::run(args, budget),
    }
}

/// The validated search configuration of `args` under `budget`.
pub fn search_config(
    args: &SearchArgs,
    budget: Budget,
    exhaust: bool,
) -> Result<SearchConfig, Error> {
    let algorithm = match args.search {
        SearchKind::Bfs => Algorithm::Bfs,
        SearchKind::AstarHmax => Algorithm::AstarHmax,
        SearchKind::GbfsHadd => Algorithm::GbfsHadd,
        SearchKind::GbfsFf => Algorithm::GbfsFf,
        SearchKind::Policy | SearchKind::GbfsGnn => {
            return Err(Error::Usage(
                "--search policy and gbfs-gnn run in gasp plan".into(),
            ))
        }
    };
    if args.no_descent {
        return Err(gbfs_gnn_only());
    }
    if args.neighbourhood.is_some() && algorithm.is_optimal() {
        return Err(greedy_only());
    }
    let landmarks = match args.landmarks {
        Some(_) if algorithm != Algorithm::GbfsFf => {
            return Err(Error::Usage(
                "--landmarks applies to --search gbfs-ff only".into(),
            ))
        }
        Some(SwitchArg::On) => true,
        Some(SwitchArg::Off) => false,
        None => algorithm == Algorithm::GbfsFf && args.evaluation != Some(EvaluationArg::Eager),
    };
    if landmarks && args.evaluation == Some(EvaluationArg::Eager) {
        return Err(Error::Usage(
            "--landmarks on needs lazy evaluation, not --evaluation eager".into(),
        ));
    }
    if exhaust && algorithm != Algorithm::Bfs {
        return Err(Error::Usage(
            "--exhaust applies to --search bfs only".into(),
        ));
    }
    Ok(SearchConfig {
        algorithm,
        engine: match args.engine.unwrap_or(EngineArg::Auto) {
            EngineArg::Auto => EngineChoice::Auto,
            EngineArg::Compiled => EngineChoice::Compiled,
            EngineArg::Interpreted => EngineChoice::Interpreted,
            EngineArg::Unpacked => EngineChoice::Unpacked,
            EngineArg::Unindexed => EngineChoice::Unindexed,
        },
        limits: Limits {
            budget,
            max_expansions: args.max_expansions,
        },
        shorten: ShortenConfig {
            depth: if algorithm.is_optimal() {
                0
            } else {
                args.shorten
            },
            budget,
            ..ShortenConfig::default()
        },
        neighbourhood: NeighbourhoodConfig {
            max_states: if algorithm.is_optimal() {
                0
            } else {
                args.neighbourhood
                    .unwrap_or(NeighbourhoodConfig::default().max_states)
            },
            budget,
        },
        evaluation: match args.evaluation {
            None => Evaluation::default(),
            Some(EvaluationArg::Lazy) => Evaluation::Lazy,
            Some(EvaluationArg::Eager) => Evaluation::Eager,
        },
        ties: match args.ties {
            None => TieBreak::default(),
            Some(TiesArg::Lifo) => TieBreak::Lifo,
            Some(TiesArg::Fifo) => TieBreak::Fifo,
        },
        landmarks,
        restart_after: match args.restart_after {
            Some(0) => None,
            Some(n) => Some(n),
            None => landmarks.then_some(gasp::engine::RESTART_AFTER),
        },
        exhaust,
    })
}

/// `--no-descent` given to a search other than GBFS-GNN.
pub fn gbfs_gnn_only() -> Error {
    Error::Usage("--no-descent applies to --search gbfs-gnn only".into())
}

/// `--neighbourhood` given to a search whose plans it cannot shorten (optimal ones) or that
/// does not improve its plans (the greedy policy).
pub fn greedy_only() -> Error {
    Error::Usage("--neighbourhood applies to --search gbfs-ff, gbfs-hadd and gbfs-gnn only".into())
}
