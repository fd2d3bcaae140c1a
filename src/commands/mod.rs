//! One module a subcommand.

mod bench;
mod demo;
mod generate;
mod inspect;
mod plan;
mod validate;

use std::time::Duration;

use gasp_runtime::heuristics::{Relaxation, RelaxedHeuristic};
use gasp_runtime::search::{self, BfsConfig, Evaluation, GbfsConfig, Limits, Outcome, TieBreak};
use gasp_runtime::Task;

use crate::cli::{Cli, Command, EvaluationArg, SearchArgs, SearchKind, TiesArg};
use crate::error::CliError;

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

/// Runs the chosen search on the interpreted task.
fn search(task: &Task, args: &SearchArgs, exhaust: bool) -> Result<Outcome, CliError> {
    let limits = limits(args)?;
    if exhaust && args.search != SearchKind::Bfs {
        return Err(CliError::Usage(
            "--exhaust applies to --search bfs only".into(),
        ));
    }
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
        SearchKind::Bfs => search::bfs(task, &BfsConfig { limits, exhaust }),
        SearchKind::AstarHmax => search::astar(
            task,
            &mut RelaxedHeuristic::new(task, Relaxation::Max),
            limits,
        ),
        SearchKind::GbfsHadd => search::gbfs(
            task,
            &mut RelaxedHeuristic::new(task, Relaxation::Add),
            &greedy(false),
        ),
        SearchKind::GbfsFf => search::gbfs(
            task,
            &mut RelaxedHeuristic::new(task, Relaxation::FF),
            &greedy(true),
        ),
    })
}
