//! `gasp plan`: parse, choose the engine, search, write the plan and the statistics.

use std::time::Instant;

use gasp_runtime::budget::Budget;
use gasp_runtime::plan::format_plan;
use gasp_runtime::search::Status;
use serde_json::json;

use gasp::engine;
use gasp::learned::{self, LearnedConfig, LearnedSearch, Model};
use gasp_runtime::search::{Limits, NeighbourhoodConfig, ShortenConfig};

use super::CommandOutcome;
use crate::cli::{PlanArgs, SearchKind};
use gasp::files::{self, OutputFile, ResultKind};
use gasp::phase::{in_phase, Phase};
use gasp::trace::TraceStep;
use gasp::Error;

/// What finds the plan.
enum Planner {
    Search(gasp::engine::SearchConfig),
    /// A trained policy: a checkpoint's, or without one the checkpoint shipped for the
    /// domain's structure.
    Learned(LearnedConfig),
}

pub fn run(args: PlanArgs, budget: Budget) -> Result<CommandOutcome, Error> {
    let start = Instant::now();
    let learned = match args.search.search {
        SearchKind::Policy => Some(LearnedSearch::Policy),
        SearchKind::GbfsGnn => Some(LearnedSearch::GbfsGnn),
        _ => None,
    };
    let s = &args.search;
    if learned.is_some()
        && (s.engine.is_some()
            || s.evaluation.is_some()
            || s.ties.is_some()
            || s.landmarks.is_some())
    {
        return Err(Error::Usage(
            "--engine, --evaluation, --ties and --landmarks apply to the classical searches only"
                .into(),
        ));
    }
    if learned.is_none() && args.trace.is_some() {
        return Err(Error::Usage(
            "--trace applies to --search policy and gbfs-gnn only".into(),
        ));
    }
    if learned.is_none() && args.sidecar.is_some() {
        return Err(Error::Usage(
            "--sidecar applies to --search policy and gbfs-gnn only".into(),
        ));
    }
    if learned == Some(LearnedSearch::Policy) {
        if s.neighbourhood.is_some() {
            return Err(super::greedy_only());
        }
        if s.no_descent {
            return Err(super::gbfs_gnn_only());
        }
    }
    let planner = match (learned, &args.model) {
        (Some(search), _) => Planner::Learned(LearnedConfig {
            search,
            limits: Limits {
                budget,
                max_expansions: args.search.max_expansions,
            },
            shorten: ShortenConfig {
                depth: args.search.shorten,
                budget,
                ..ShortenConfig::default()
            },
            neighbourhood: NeighbourhoodConfig {
                budget,
                max_states: s
                    .neighbourhood
                    .unwrap_or(NeighbourhoodConfig::default().max_states),
            },
            descent: !s.no_descent,
            trace: args.trace.is_some(),
        }),
        (None, Some(_)) => {
            return Err(Error::Usage(
                "--model applies to --search policy and gbfs-gnn only".into(),
            ))
        }
        (None, None) => Planner::Search(super::search_config(&args.search, budget, false)?),
    };
    let search_name = match &planner {
        Planner::Search(config) => config.algorithm.name(),
        Planner::Learned(config) => config.search.name(),
    };
    let output = args
        .output
        .as_deref()
        .map(OutputFile::prepare)
        .transpose()?;
    let stats_json = args
        .stats_json
        .as_deref()
        .map(OutputFile::prepare)
        .transpose()?;
    let trace = args.trace.as_deref().map(OutputFile::prepare).transpose()?;
    let outputs: Vec<(&str, &OutputFile)> = [
        ("-o", output.as_ref()),
        ("--stats-json", stats_json.as_ref()),
        ("--trace", trace.as_ref()),
    ]
    .into_iter()
    .filter_map(|(flag, out)| out.map(|o| (flag, o)))
    .collect();
    let mut inputs = vec![
        ("domain file", args.domain.as_path()),
        ("problem file", args.problem.as_path()),
    ];
    inputs.extend(args.sidecar.as_deref().map(|s| ("--sidecar", s)));
    files::check_distinct(&outputs, &inputs)?;
    if let Some(out) = &output {
        out.replaced_on_success(ResultKind::Plan);
    }
    if let Some(out) = &stats_json {
        out.replaced_on_success(ResultKind::Stats);
    }
    let domain = files::load_domain(&args.domain, &budget)?;
    let problem = files::load_problem(&domain, &args.problem, &budget)?;
    let parse_s = start.elapsed().as_secs_f64();
    let (report, guide, model, steps) = match &planner {
        Planner::Search(config) => (
            engine::solve(&domain, &problem, config)?,
            None,
            None,
            Vec::new(),
        ),
        Planner::Learned(config) => {
            let sidecar =
                files::load_sidecar(&args.domain, args.sidecar.as_deref(), &domain, &budget)?;
            let model = Model::load(args.model.as_deref(), &domain, sidecar)?;
            if args.model.is_none() {
                eprintln!(
                    "using {}, the checkpoint shipped for the structure of domain `{}`",
                    model.origin.display(),
                    domain.name
                );
            }
            let solved = learned::solve(&model, &domain, &problem, config)?;
            (
                solved.report,
                Some(solved.guide),
                Some(model.origin),
                solved.trace,
            )
        }
    };
    let solved = report.status == Status::Solved;
    let s = &report.stats;
    let stats = json!({
        "solved": solved,
        "status": report.status,
        "search": search_name,
        "engine": report.engine,
        "engine_fallback": report.fallback,
        "packing": report.packing,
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
        "gnn_evaluations": guide.map(|g| g.gnn_evaluations),
        "gnn_s": guide.map(|g| g.gnn_s),
        "model": model.map(|m| m.display().to_string()),
        "wall_s": start.elapsed().as_secs_f64(),
        "peak_rss_mb": files::peak_rss_mb(),
    });
    let plan_text = report.plan.as_deref().map(format_plan);
    let stats_text = format!("{stats:#}\n");
    let trace_text = trace_lines(&steps)?;
    in_phase(Phase::Writing, || -> Result<(), Error> {
        let mut writes: Vec<(&OutputFile, &[u8])> = Vec::new();
        if let (Some(out), Some(text)) = (&output, &plan_text) {
            writes.push((out, text.as_bytes()));
        }
        if let Some(out) = &stats_json {
            writes.push((out, stats_text.as_bytes()));
        }
        if let Some(out) = &trace {
            writes.push((out, trace_text.as_bytes()));
        }
        files::write_all(&writes)?;
        match (&output, &plan_text) {
            (None, Some(text)) => crate::report::print(text),
            _ => Ok(()),
        }
    })?;
    let removed = files::remove_stale_results();
    if args.verbose {
        let why = report
            .fallback
            .as_deref()
            .map(|w| format!(" ({w})"))
            .unwrap_or_default();
        let packing = report
            .packing
            .as_ref()
            .map(|p| {
                format!(
                    " ({} of {} fluents in {} fields, {} bits)",
                    p.packed_fluents, p.fluents, p.fields, p.bits
                )
            })
            .unwrap_or_default();
        eprintln!(
            "engine {}{why}; parsed in {parse_s:.3} s; {} in {:.3} s; states of {} bytes{packing}",
            report.engine,
            if report.engine == "compiled" {
                "instantiated"
            } else {
                "grounded"
            },
            report.ground_s,
            report.state_words * 8
        );
        for reason in report.packing.iter().flat_map(|p| &p.unpacked) {
            eprintln!("unpacked: {reason}");
        }
    }
    let status = match report.status {
        Status::Solved => format!(
            "solved, plan length {} ({} as found)",
            s.plan_length.unwrap_or(0),
            report.found_length.unwrap_or(0)
        ),
        Status::Unsolvable => "no plan exists (search space exhausted)".to_string(),
        Status::DeadEnd => "no plan found: the policy reached a state with no action".to_string(),
        Status::TimeLimit => "no plan found: time limit reached".to_string(),
        Status::NodeLimit => "no plan found: expansion limit reached".to_string(),
        Status::MemoryLimit => "no plan found: memory limit reached".to_string(),
    };
    let status = match removed.first() {
        Some(stale) => format!("{status} ({})", stale.summary()),
        None => status,
    };
    eprintln!(
        "{}: {status}; {} expanded, {} generated, {} evaluated in {:.3} s",
        search_name, s.expanded, s.generated, s.evaluated, s.wall_s
    );
    Ok(if solved {
        CommandOutcome::Success
    } else {
        CommandOutcome::Failure
    })
}

/// The trace as JSON lines, each numbered by its step.
fn trace_lines(steps: &[TraceStep]) -> Result<String, Error> {
    let mut text = String::new();
    for (i, step) in steps.iter().enumerate() {
        let mut line = serde_json::to_value(step)
            .map_err(|e| Error::Usage(format!("the trace cannot be written: {e}")))?;
        if let serde_json::Value::Object(fields) = &mut line {
            fields.insert("step".into(), i.into());
        }
        text.push_str(&line.to_string());
        text.push('\n');
    }
    Ok(text)
}
