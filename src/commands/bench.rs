//! `gasp bench`: measurements printed as one JSON line each.

use std::time::Instant;

use gasp_runtime::budget::Budget;
use gasp_runtime::search::Status;
use serde_json::json;

use gasp::engine;

use super::CommandOutcome;
use crate::cli::{BenchCommand, BenchSearchArgs};
use gasp::files;
use gasp::Error;

pub fn run(cmd: BenchCommand, budget: Budget) -> Result<CommandOutcome, Error> {
    match cmd {
        BenchCommand::Search(args) => search(args, budget),
        BenchCommand::Memory(args) => super::learn_bench::memory(args, budget),
        BenchCommand::Forward(args) => super::learn_bench::forward(args, budget),
        BenchCommand::Rollout(args) => super::rollout_bench::run(args, budget),
    }
}

fn search(args: BenchSearchArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let t = Instant::now();
    let config = super::search_config(&args.search, budget, args.exhaust)?;
    let domain = files::load_domain(&args.domain, &budget)?;
    let problem = files::load_problem(&domain, &args.problem, &budget)?;
    let parse_s = t.elapsed().as_secs_f64();
    let report = engine::solve(&domain, &problem, &config)?;
    let s = &report.stats;
    let line = json!({
        "engine": report.engine,
        "engine_fallback": report.fallback,
        "packing": report.packing,
        "search": config.algorithm.name(),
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
    crate::report::print(&format!("{line}\n"))?;
    let complete = matches!(report.status, Status::Solved | Status::Unsolvable);
    Ok(
        if report.status == Status::Solved || (args.exhaust && complete) {
            CommandOutcome::Success
        } else {
            CommandOutcome::Failure
        },
    )
}
