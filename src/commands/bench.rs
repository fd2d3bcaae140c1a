//! `gasp bench`: measurements printed as one JSON line each.

use std::time::Instant;

use gasp_runtime::search::Status;
use gasp_runtime::Task;
use serde_json::json;

use super::CommandOutcome;
use crate::cli::{BenchCommand, BenchSearchArgs};
use crate::error::CliError;
use crate::files;

pub fn run(cmd: BenchCommand) -> Result<CommandOutcome, CliError> {
    match cmd {
        BenchCommand::Search(args) => search(args),
    }
}

fn search(args: BenchSearchArgs) -> Result<CommandOutcome, CliError> {
    let t = Instant::now();
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let parse_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let task = Task::ground(&domain, &problem);
    let ground_s = t.elapsed().as_secs_f64();
    let outcome = super::search(&task, &args.search, args.exhaust)?;
    let s = &outcome.stats;
    let line = json!({
        "engine": "interpreted",
        "search": args.search.search.name(),
        "exhaust": args.exhaust,
        "problem": task.names.problem,
        "status": outcome.status,
        "expanded": s.expanded,
        "generated": s.generated,
        "states": s.states,
        "plan_length": s.plan_length,
        "wall_s": s.wall_s,
        "expansions_per_sec": s.expanded as f64 / s.wall_s.max(1e-9),
        "parse_s": parse_s,
        "ground_s": ground_s,
        "fluents": task.num_fluents(),
        "ground_actions": task.actions.len(),
        "search_mb": s.search_bytes as f64 / (1024.0 * 1024.0),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    println!("{line}");
    Ok(if outcome.status == Status::Solved || args.exhaust {
        CommandOutcome::Success
    } else {
        CommandOutcome::Failure
    })
}
