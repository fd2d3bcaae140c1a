//! `gasp bench`: measurements printed as one JSON line each.

use std::time::Instant;

use gasp_runtime::budget::Budget;
use gasp_runtime::search::Status;
use serde_json::json;

use gasp::corpus::{self, CorpusConfig, CorpusPlanner};
use gasp::engine;

use super::CommandOutcome;
use crate::cli::{BenchCommand, BenchCorpusArgs, BenchSearchArgs};
use gasp::files;
use gasp::Error;

pub fn run(cmd: BenchCommand, budget: Budget) -> Result<CommandOutcome, Error> {
    match cmd {
        BenchCommand::Search(args) => search(args, budget),
        BenchCommand::Memory(args) => super::learn_bench::memory(args, budget),
        BenchCommand::Forward(args) => super::learn_bench::forward(args, budget),
        BenchCommand::Rollout(args) => super::rollout_bench::run(args, budget),
        BenchCommand::Corpus(args) => corpus(args, budget),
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

/// The corpus benchmark ([`gasp::corpus`]): a line on standard error a run, the table on
/// standard output, the runs as CSV if asked.
fn corpus(args: BenchCorpusArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let fast_downward = super::eval::fast_downward();
    let names = args.planners.clone().unwrap_or_else(|| {
        let mut names = vec!["gbfs-ff".to_string()];
        if fast_downward.is_some() {
            names.push("lama-first".into());
        }
        names
    });
    let planners = names
        .iter()
        .map(|n| CorpusPlanner::parse(n))
        .collect::<Result<Vec<_>, _>>()?;
    let csv = args
        .csv
        .as_deref()
        .map(files::OutputFile::prepare)
        .transpose()?;
    let problems = corpus::discover(&args.corpus, &args.families)?;
    let work_dir = std::env::temp_dir().join(format!("gasp-corpus-{}", std::process::id()));
    let config = CorpusConfig {
        planners,
        time_limit: args.run_time_limit.0,
        fast_downward,
        work_dir: work_dir.clone(),
        budget,
    };
    config.check()?;
    std::fs::create_dir_all(&work_dir).map_err(|source| Error::Io {
        path: work_dir.clone(),
        source,
    })?;
    let total = problems.len() * config.planners.len();
    let mut n = 0;
    let records = corpus::benchmark(&config, &problems, |r| {
        n += 1;
        eprintln!(
            "[{n}/{total}] {} {}/{}: {}{} in {:.2} s",
            r.planner,
            r.family,
            r.problem,
            r.status,
            r.plan_length
                .map_or(String::new(), |l| format!(", {l} steps")),
            r.wall_s
        );
    });
    let _ = std::fs::remove_dir_all(&work_dir);
    let records = records?;
    let reference = config.reference();
    let rows = corpus::summarize(&records, &config.planners, reference);
    crate::report::print(&corpus::summary_table(&rows, reference))?;
    if let Some(out) = csv {
        out.write(corpus::runs_csv(&records).as_bytes())?;
    }
    Ok(CommandOutcome::Success)
}
