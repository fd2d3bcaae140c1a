//! `gasp bench`: measurements printed as one JSON line each.

use std::time::Instant;

use gasp_runtime::search::Status;
use serde_json::json;

use super::engine;
use super::CommandOutcome;
use crate::cli::{BenchCommand, BenchSearchArgs};
use crate::error::CliError;
use crate::files;

pub fn run(cmd: BenchCommand) -> Result<CommandOutcome, CliError> {
    match cmd {
        BenchCommand::Search(args) => search(args),
        BenchCommand::Memory(args) => {
            let max_bytes = args.max_bytes;
            super::learn_bench::memory(args, max_bytes)
        }
        BenchCommand::Forward(args) => {
            let max_bytes = args.max_bytes;
            super::learn_bench::forward(args, max_bytes)
        }
    }
}

fn search(args: BenchSearchArgs) -> Result<CommandOutcome, CliError> {
    let t = Instant::now();
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let parse_s = t.elapsed().as_secs_f64();
    let report = engine::solve(&domain, &problem, &args.search, args.exhaust)?;
    let s = &report.stats;
    let line = json!({
        "engine": report.engine,
        "engine_fallback": report.fallback,
        "search": args.search.search.name(),
        "exhaust": args.exhaust,
        "problem": problem.name,
        "status": report.status,
        "expanded": s.expanded,
        "generated": s.generated,
        "states": s.states,
        "plan_length": s.plan_length,
        "wall_s": s.wall_s,
        "expansions_per_sec": s.expanded as f64 / s.wall_s.max(1e-9),
        "parse_s": parse_s,
        "ground_s": report.ground_s,
        "state_bytes": report.state_words * 8,
        "search_mb": s.search_bytes as f64 / (1024.0 * 1024.0),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    println!("{line}");
    Ok(if report.status == Status::Solved || args.exhaust {
        CommandOutcome::Success
    } else {
        CommandOutcome::Failure
    })
}
