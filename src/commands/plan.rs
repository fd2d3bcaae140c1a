//! `gasp plan`: parse, choose the engine, search, write the plan and the statistics.

use std::time::Instant;

use gasp_runtime::plan::format_plan;
use gasp_runtime::search::Status;
use serde_json::json;

use super::engine;
use super::CommandOutcome;
use crate::cli::PlanArgs;
use crate::error::CliError;
use crate::files;

pub fn run(args: PlanArgs) -> Result<CommandOutcome, CliError> {
    let start = Instant::now();
    let domain = files::load_domain(&args.domain)?;
    let problem = files::load_problem(&domain, &args.problem)?;
    let parse_s = start.elapsed().as_secs_f64();
    let report = engine::solve(&domain, &problem, &args.search, false)?;
    let solved = report.status == Status::Solved;
    if let Some(plan) = &report.plan {
        let text = format_plan(plan);
        match &args.output {
            Some(path) => files::write_atomic(path, text.as_bytes())?,
            None => print!("{text}"),
        }
    }
    let s = &report.stats;
    let stats = json!({
        "solved": solved,
        "status": report.status,
        "search": args.search.search.name(),
        "engine": report.engine,
        "engine_fallback": report.fallback,
        "domain": domain.name,
        "problem": problem.name,
        "expanded": s.expanded,
        "generated": s.generated,
        "evaluated": s.evaluated,
        "states": s.states,
        "plan_length": s.plan_length,
        "plan_length_found": report.found_length,
        "state_bytes": report.state_words * 8,
        "parse_s": parse_s,
        "ground_s": report.ground_s,
        "search_s": s.wall_s,
        "shorten_s": report.shorten_s,
        "wall_s": start.elapsed().as_secs_f64(),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    if let Some(path) = &args.stats_json {
        files::write_atomic(path, format!("{stats:#}\n").as_bytes())?;
    }
    if args.verbose {
        let why = report
            .fallback
            .as_deref()
            .map(|w| format!(" ({w})"))
            .unwrap_or_default();
        eprintln!(
            "engine {}{why}; parsed in {parse_s:.3} s; {} in {:.3} s; states of {} bytes",
            report.engine,
            if report.engine == "compiled" {
                "instantiated"
            } else {
                "grounded"
            },
            report.ground_s,
            report.state_words * 8
        );
    }
    let status = match report.status {
        Status::Solved => format!(
            "solved, plan length {} ({} as found)",
            s.plan_length.unwrap_or(0),
            report.found_length.unwrap_or(0)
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
