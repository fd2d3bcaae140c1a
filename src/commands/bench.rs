//! `gasp bench`: measurements printed as one JSON line each.

use std::time::Instant;

use gasp_compiler::syntax;
use gasp_runtime::budget::Budget;
use gasp_runtime::compiled::Instance;
use gasp_runtime::search::Status;
use gasp_runtime::Task;
use serde_json::json;

use gasp::corpus::{self, CorpusConfig, CorpusPlanner};
use gasp::engine;

use super::CommandOutcome;
use crate::cli::{BenchCommand, BenchCorpusArgs, BenchLoadArgs, BenchSearchArgs};
use gasp::files;
use gasp::Error;

pub fn run(cmd: BenchCommand, budget: Budget) -> Result<CommandOutcome, Error> {
    match cmd {
        BenchCommand::Search(args) => search(args, budget),
        BenchCommand::Load(args) => load(args, budget),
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

/// The least wall time of `repeat` runs of `f`, and the last result.
fn least<T>(repeat: u32, mut f: impl FnMut() -> Result<T, Error>) -> Result<(f64, T), Error> {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let value = f()?;
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(value);
    }
    Ok((best, last.expect("at least one repeat")))
}

/// `gasp bench load`: the phases between a problem file and a search, each timed alone.
fn load(args: BenchLoadArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let domain = files::load_domain(&args.domain, &budget)?;
    let source = files::read_source(&args.problem, &budget)?;
    let bytes = source.text().len() as f64;
    let n = args.repeat;
    let (syntax_s, ast) = least(n, || Ok(syntax::parse_problem(&source)?))?;
    let (precise_s, _) = least(n, || {
        Ok(syntax::parse_problem_with(&source, syntax::Path::Precise)?)
    })?;
    let (semantic_s, problem) = least(n, || {
        Ok(gasp_compiler::check_problem(&domain, &source, &ast)?)
    })?;
    let (ground_s, _) = least(n, || Ok(Task::ground_within(&domain, &problem, &budget)?))?;
    // `None` with the reason when the compiled engine does not apply.
    let (instantiate_s, compiled_error) = match engine::compiled_match(&domain) {
        Ok(spec) => match least(n, || Ok(Instance::new(spec, &domain, &problem)))? {
            (s, Ok(_)) => (Some(s), None),
            (_, Err(e)) => (None, Some(e.to_string())),
        },
        Err(reason) => (None, Some(reason)),
    };
    let load_s = syntax_s + semantic_s;
    let mb_s = |s: f64| bytes / 1e6 / s.max(1e-9);
    let line = json!({
        "problem": problem.name,
        "bytes": bytes,
        "repeat": n,
        "syntax_s": syntax_s,
        "syntax_mb_s": mb_s(syntax_s),
        "precise_syntax_s": precise_s,
        "precise_syntax_mb_s": mb_s(precise_s),
        "semantic_s": semantic_s,
        "load_s": load_s,
        "load_mb_s": mb_s(load_s),
        "ground_s": ground_s,
        "instantiate_s": instantiate_s,
        "compiled_error": compiled_error,
        "interpreted_load_ground_s": load_s + ground_s,
        "compiled_load_instantiate_s": instantiate_s.map(|i| load_s + i),
    });
    crate::report::print(&format!("{line}\n"))?;
    Ok(CommandOutcome::Success)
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
