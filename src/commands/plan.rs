//! `gasp plan`: parse, ground, search, write the plan and the statistics.

use std::time::Instant;

use gasp_runtime::plan::format_plan;
use gasp_runtime::search::{self, Status};
use gasp_runtime::Task;
use serde_json::json;

use super::CommandOutcome;
use crate::cli::PlanArgs;
use crate::error::CliError;
use crate::files;

pub fn run(args: PlanArgs) -> Result<CommandOutcome, CliError> {
    let start = Instant::now();
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let parse_s = start.elapsed().as_secs_f64();
    let t = Instant::now();
    let task = Task::ground(&domain, &problem);
    let ground_s = t.elapsed().as_secs_f64();
    let mut outcome = super::search(&task, &args.search, false)?;
    let solved = outcome.status == Status::Solved;
    let found_length = outcome.plan.as_ref().map(Vec::len);
    let t = Instant::now();
    if let Some(plan) = &mut outcome.plan {
        *plan = search::shorten(&task, plan, args.search.shorten);
        outcome.stats.plan_length = Some(plan.len());
    }
    let shorten_s = t.elapsed().as_secs_f64();
    if let Some(plan) = &outcome.plan {
        let text = format_plan(&task, plan);
        match &args.output {
            Some(path) => files::write_atomic(path, text.as_bytes())?,
            None => print!("{text}"),
        }
    }
    let s = &outcome.stats;
    let stats = json!({
        "solved": solved,
        "status": outcome.status,
        "search": args.search.search.name(),
        "engine": "interpreted",
        "domain": task.names.domain,
        "problem": task.names.problem,
        "expanded": s.expanded,
        "generated": s.generated,
        "evaluated": s.evaluated,
        "states": s.states,
        "plan_length": s.plan_length,
        "plan_length_found": found_length,
        "shorten_s": shorten_s,
        "fluents": task.num_fluents(),
        "ground_actions": task.actions.len(),
        "parse_s": parse_s,
        "ground_s": ground_s,
        "search_s": s.wall_s,
        "wall_s": start.elapsed().as_secs_f64(),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    if let Some(path) = &args.stats_json {
        files::write_atomic(path, format!("{stats:#}\n").as_bytes())?;
    }
    if args.verbose {
        eprintln!(
            "engine interpreted; parsed in {parse_s:.3} s; grounded {} fluents, {} actions in {ground_s:.3} s",
            task.num_fluents(),
            task.actions.len()
        );
    }
    let status = match outcome.status {
        Status::Solved => format!(
            "solved, plan length {} ({} as found)",
            s.plan_length.unwrap_or(0),
            found_length.unwrap_or(0)
        ),
        Status::Unsolvable => "no plan exists (search space exhausted)".to_string(),
        Status::TimeLimit => "no plan found: time limit reached".to_string(),
        Status::NodeLimit => "no plan found: expansion limit reached".to_string(),
    };
    eprintln!(
        "{}: {status}; {} expanded, {} generated, {} evaluated in {:.3} s",
        args.search.search.name(),
        s.expanded,
        s.generated,
        s.evaluated,
        s.wall_s
    );
    Ok(if solved {
        CommandOutcome::Success
    } else {
        CommandOutcome::Failure
    })
}
