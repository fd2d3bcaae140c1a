//! The IPC corpus benchmark (`gasp bench corpus`): every problem of a corpus directory
//! (`ipc/` of `../shared/pddl`: one directory a family, its `domain.pddl` and its problems)
//! run by each planner configuration under the same per-run time limit, one at a time,
//! every plan replayed by GASP's validator; the coverage of each family and the plan lengths
//! against a reference planner (Fast Downward's `lama-first` when it runs, else the first
//! configuration), as a table and as CSV.
//!
//! A configuration is `gbfs-ff` (`gasp plan --search gbfs-ff` with its defaults) followed by
//! `:`-separated options that override them (`gbfs-ff:eager:fifo:neighbourhood=0`), or
//! `lama-first`.
//!
//! Rationale: a run's wall time is the planner's whole work on the problem's files (reading,
//! parsing, grounding, search, shortening), in process for GASP and as Fast Downward's whole
//! process (translator included), so both are timed alike; validation is not timed.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use gasp_runtime::budget::Budget;
use gasp_runtime::plan::format_plan;
use gasp_runtime::search::{Evaluation, TieBreak};

use crate::engine::{self, Algorithm, SearchConfig};
use crate::error::Error;
use crate::eval::{
    checked, classical, csv_field, lama_first, limit_status, median, plan_is_valid, run_each,
    status_name, Outcome,
};
use crate::files;

/// One problem of the corpus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CorpusProblem {
    /// The directory's name.
    pub family: String,
    /// The problem file's stem.
    pub name: String,
    pub domain: PathBuf,
    pub problem: PathBuf,
}

/// The problems under `root`, by family then file name: in every directory holding a
/// `domain.pddl`, each other `.pddl` file; only the families named in `families` if it is
/// not empty (a name that is not a family is a usage error).
pub fn discover(root: &Path, families: &[String]) -> Result<Vec<CorpusProblem>, Error> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| Error::Io { path, source }
    };
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(io(root))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()
        .map_err(io(root))?;
    dirs.retain(|d| d.join("domain.pddl").is_file());
    dirs.sort();
    let family = |d: &Path| d.file_name().map(|n| n.to_string_lossy().into_owned());
    if let Some(unknown) = families.iter().find(|f| {
        !dirs
            .iter()
            .any(|d| family(d).as_deref() == Some(f.as_str()))
    }) {
        return Err(Error::Usage(format!(
            "--families: {} has no family `{unknown}` (a directory with a domain.pddl)",
            root.display()
        )));
    }
    let mut out = Vec::new();
    for dir in dirs {
        let Some(name) = family(&dir) else { continue };
        if !families.is_empty() && !families.contains(&name) {
            continue;
        }
        let mut problems: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(io(&dir))?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()
            .map_err(io(&dir))?;
        problems.retain(|p| {
            p.extension().is_some_and(|e| e == "pddl")
                && p.file_name().is_some_and(|n| n != "domain.pddl")
        });
        problems.sort();
        for problem in problems {
            out.push(CorpusProblem {
                family: name.clone(),
                name: problem
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
                domain: dir.join("domain.pddl"),
                problem,
            });
        }
    }
    if out.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no problems (directories with a domain.pddl and other .pddl files)",
            root.display()
        )));
    }
    Ok(out)
}

/// A planner configuration of the benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct CorpusPlanner {
    /// As given, the name in the table.
    pub name: String,
    pub kind: PlannerKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum PlannerKind {
    /// GASP's greedy search with h_FF, its defaults overridden by these options.
    GbfsFf(GreedyOptions),
    LamaFirst,
}

/// Overrides of `gasp plan --search gbfs-ff`'s defaults (`None`: the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GreedyOptions {
    pub evaluation: Option<Evaluation>,
    pub ties: Option<TieBreak>,
    /// The states of plan neighbourhood graph search (0: none).
    pub neighbourhood: Option<usize>,
    /// Alternate with the landmark-count heuristic.
    pub landmarks: Option<bool>,
    /// Start over with the other ties after this many expansions (0: never).
    pub restart_after: Option<u64>,
}

impl GreedyOptions {
    /// The search `gasp plan` would run within `budget`, with these overrides (eager
    /// evaluation without landmarks, as `gasp plan --evaluation eager` runs).
    pub fn config(&self, budget: Budget) -> SearchConfig {
        let mut config = classical(Algorithm::GbfsFf, budget);
        if let Some(e) = self.evaluation {
            config.evaluation = e;
            if e == Evaluation::Eager {
                config.landmarks = false;
                config.restart_after = None;
            }
        }
        if let Some(t) = self.ties {
            config.ties = t;
        }
        if let Some(n) = self.neighbourhood {
            config.neighbourhood.max_states = n;
        }
        if let Some(l) = self.landmarks {
            config.landmarks = l;
            config.restart_after = l.then_some(engine::RESTART_AFTER);
        }
        if let Some(r) = self.restart_after {
            config.restart_after = (r > 0).then_some(r);
        }
        config
    }
}

impl CorpusPlanner {
    /// Parses `gbfs-ff[:OPTION...]` or `lama-first`.
    pub fn parse(text: &str) -> Result<CorpusPlanner, Error> {
        let usage = |m: String| Error::Usage(format!("--planners: {m}"));
        let mut parts = text.split(':');
        let kind = match parts.next() {
            Some("lama-first") if !text.contains(':') => PlannerKind::LamaFirst,
            Some("gbfs-ff") => {
                let mut options = GreedyOptions::default();
                for option in parts {
                    match option {
                        "lazy" => options.evaluation = Some(Evaluation::Lazy),
                        "eager" => options.evaluation = Some(Evaluation::Eager),
                        "lifo" => options.ties = Some(TieBreak::Lifo),
                        "fifo" => options.ties = Some(TieBreak::Fifo),
                        "landmarks" => options.landmarks = Some(true),
                        "no-landmarks" => options.landmarks = Some(false),
                        other if other.starts_with("restart=") => {
                            match other["restart=".len()..].parse::<u64>() {
                                Ok(n) => options.restart_after = Some(n),
                                Err(_) => {
                                    return Err(usage(format!(
                                        "`{other}` in `{text}`: restart=EXPANSIONS"
                                    )))
                                }
                            }
                        }
                        other => match other
                            .strip_prefix("neighbourhood=")
                            .map(str::parse::<usize>)
                        {
                            Some(Ok(n)) => options.neighbourhood = Some(n),
                            _ => {
                                return Err(usage(format!(
                                    "`{other}` in `{text}` is not an option of gbfs-ff \
                                     (lazy, eager, lifo, fifo, landmarks, no-landmarks, \
                                     restart=EXPANSIONS, neighbourhood=STATES)"
                                )))
                            }
                        },
                    }
                }
                if options.landmarks == Some(true) && options.evaluation == Some(Evaluation::Eager)
                {
                    return Err(usage(format!("`{text}`: landmarks need lazy evaluation")));
                }
                PlannerKind::GbfsFf(options)
            }
            _ => {
                return Err(usage(format!(
                    "`{text}` is not a planner (gbfs-ff[:OPTION...] or lama-first)"
                )))
            }
        };
        Ok(CorpusPlanner {
            name: text.to_string(),
            kind,
        })
    }
}

pub struct CorpusConfig {
    pub planners: Vec<CorpusPlanner>,
    /// Each run's time limit.
    pub time_limit: Option<Duration>,
    /// A `fast-downward` executable, needed by `lama-first`.
    pub fast_downward: Option<PathBuf>,
    /// Where Fast Downward runs (its `output.sas` and plan file).
    pub work_dir: PathBuf,
    /// The whole benchmark's budget: a run gets what is left of it, at most `time_limit`.
    pub budget: Budget,
}

impl CorpusConfig {
    /// Refuses an empty or repeated planner list, and `lama-first` without Fast Downward.
    pub fn check(&self) -> Result<(), Error> {
        let usage = |m: String| Err(Error::Usage(format!("--planners: {m}")));
        if self.planners.is_empty() {
            return usage("name at least one planner".into());
        }
        if let Some(i) = (1..self.planners.len()).find(|&i| {
            self.planners[..i]
                .iter()
                .any(|p| p.name == self.planners[i].name)
        }) {
            return usage(format!("{} is given twice", self.planners[i].name));
        }
        if self.fast_downward.is_none()
            && self
                .planners
                .iter()
                .any(|p| p.kind == PlannerKind::LamaFirst)
        {
            return usage("lama-first needs a `fast-downward` executable on PATH".into());
        }
        Ok(())
    }

    /// The planner plan lengths are compared with: `lama-first` if it runs, else the first.
    pub fn reference(&self) -> usize {
        self.planners
            .iter()
            .position(|p| p.kind == PlannerKind::LamaFirst)
            .unwrap_or(0)
    }
}

/// One planner on one problem.
#[derive(Clone, Debug, PartialEq)]
pub struct CorpusRecord {
    pub planner: String,
    pub family: String,
    pub problem: String,
    pub status: String,
    /// A plan was found and the validator accepted it.
    pub solved: bool,
    pub expanded: Option<u64>,
    pub wall_s: f64,
    pub plan_length: Option<usize>,
}

/// Runs `planner` on `problem`: a planner stopped by a limit, finding no plan or a plan the
/// validator refuses is a record; an error is the benchmark's own.
pub fn run(
    config: &CorpusConfig,
    planner: &CorpusPlanner,
    problem: &CorpusProblem,
) -> Result<CorpusRecord, Error> {
    let budget = config.budget.share(config.time_limit);
    let start = Instant::now();
    let attempt = match &planner.kind {
        PlannerKind::GbfsFf(options) => gasp(options, problem, budget),
        PlannerKind::LamaFirst => {
            let exe = config.fast_downward.as_deref().ok_or_else(|| {
                Error::Usage("lama-first needs a `fast-downward` executable on PATH".into())
            })?;
            let plan_file = config.work_dir.join("lama.plan");
            lama_first(exe, &problem.domain, &problem.problem, &plan_file, &budget)
        }
    };
    let (status, expanded, plan) = match attempt {
        Ok(found) => found,
        Err(e) => match limit_status(&e) {
            Some(status) => (status.to_string(), None, None),
            None => return Err(e),
        },
    };
    let wall_s = start.elapsed().as_secs_f64();
    let valid = match &plan {
        Some(steps) => valid(problem, &format_plan(steps))?,
        None => false,
    };
    let (status, plan_length) = checked(status, plan.as_deref(), valid);
    Ok(CorpusRecord {
        planner: planner.name.clone(),
        family: problem.family.clone(),
        problem: problem.name.clone(),
        status,
        solved: valid,
        expanded,
        wall_s,
        plan_length,
    })
}

fn gasp(
    options: &GreedyOptions,
    problem: &CorpusProblem,
    budget: Budget,
) -> Result<Outcome, Error> {
    let domain = files::load_domain(&problem.domain, &budget)?;
    let parsed = files::load_problem(&domain, &problem.problem, &budget)?;
    let report = engine::solve(&domain, &parsed, &options.config(budget))?;
    Ok((
        status_name(report.status),
        Some(report.stats.expanded),
        report.plan,
    ))
}

/// The validator's verdict on the plan `text` for `problem`.
fn valid(problem: &CorpusProblem, text: &str) -> Result<bool, Error> {
    let domain = files::load_domain(&problem.domain, &Budget::UNLIMITED)?;
    let parsed = files::load_problem(&domain, &problem.problem, &Budget::UNLIMITED)?;
    Ok(plan_is_valid(&domain, &parsed, text))
}

/// Every planner on every problem, one run at a time (runs in parallel would share the cores
/// and distort each other's times), `done` told of each record as it is made. Once the whole
/// benchmark's budget is spent, the runs left are recorded as `not-run`.
pub fn benchmark(
    config: &CorpusConfig,
    problems: &[CorpusProblem],
    done: impl FnMut(&CorpusRecord),
) -> Result<Vec<CorpusRecord>, Error> {
    config.check()?;
    run_each(
        problems,
        &config.planners,
        &config.budget,
        |planner, problem| run(config, planner, problem),
        |planner, problem| CorpusRecord {
            planner: planner.name.clone(),
            family: problem.family.clone(),
            problem: problem.name.clone(),
            status: "not-run".into(),
            solved: false,
            expanded: None,
            wall_s: 0.0,
            plan_length: None,
        },
        done,
    )
}

/// One planner on a set of problems (a family, or all of them).
#[derive(Clone, Debug, PartialEq)]
pub struct Coverage {
    pub planner: String,
    pub solved: usize,
    /// Plan length over the reference's on each problem both solved, in the problems' order
    /// (empty for the reference itself).
    pub ratios: Vec<f64>,
    /// Summed wall time of the runs.
    pub wall_s: f64,
}

impl Coverage {
    pub fn median_ratio(&self) -> Option<f64> {
        median(&self.ratios)
    }

    pub fn ratio_range(&self) -> Option<(f64, f64)> {
        let min = self.ratios.iter().copied().reduce(f64::min)?;
        let max = self.ratios.iter().copied().reduce(f64::max)?;
        Some((min, max))
    }
}

/// A line of the table: a family (or `None`: all of them), its problems and each planner's
/// coverage of them.
#[derive(Clone, Debug, PartialEq)]
pub struct FamilySummary {
    pub family: Option<String>,
    pub problems: usize,
    pub planners: Vec<Coverage>,
}

/// The table of `records`: a line a family in the problems' order, then the totals; plan
/// lengths compared with `planners[reference]`.
pub fn summarize(
    records: &[CorpusRecord],
    planners: &[CorpusPlanner],
    reference: usize,
) -> Vec<FamilySummary> {
    let mut families: Vec<&str> = Vec::new();
    for r in records {
        if !families.contains(&r.family.as_str()) {
            families.push(&r.family);
        }
    }
    let line = |family: Option<&str>| {
        let in_scope = |r: &&CorpusRecord| family.is_none_or(|f| r.family == f);
        let mut problems: Vec<(&str, &str)> = Vec::new();
        for r in records.iter().filter(in_scope) {
            if !problems.contains(&(&r.family, &r.problem)) {
                problems.push((&r.family, &r.problem));
            }
        }
        let length = |planner: &str, (family, problem): (&str, &str)| {
            records
                .iter()
                .find(|r| r.planner == planner && r.family == family && r.problem == problem)
                .and_then(|r| r.plan_length.filter(|_| r.solved))
        };
        let coverage = planners
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let runs: Vec<&CorpusRecord> = records
                    .iter()
                    .filter(in_scope)
                    .filter(|r| r.planner == p.name)
                    .collect();
                let ratios = if i == reference {
                    Vec::new()
                } else {
                    problems
                        .iter()
                        .filter_map(|&key| {
                            let mine = length(&p.name, key)?;
                            let theirs = length(&planners[reference].name, key)?;
                            Some(match theirs {
                                0 => 1.0,
                                t => mine as f64 / t as f64,
                            })
                        })
                        .collect()
                };
                Coverage {
                    planner: p.name.clone(),
                    solved: runs.iter().filter(|r| r.solved).count(),
                    ratios,
                    wall_s: runs.iter().map(|r| r.wall_s).sum(),
                }
            })
            .collect();
        FamilySummary {
            family: family.map(String::from),
            problems: problems.len(),
            planners: coverage,
        }
    };
    let mut out: Vec<FamilySummary> = families.iter().map(|&f| line(Some(f))).collect();
    out.push(line(None));
    out
}

/// The table as aligned text: a column of coverage a planner, and of the median plan length
/// over the reference's (with the problems it is over) for every other planner.
pub fn summary_table(rows: &[FamilySummary], reference: usize) -> String {
    let Some(first) = rows.first() else {
        return String::new();
    };
    let mut header = vec!["family".to_string(), "problems".to_string()];
    for (i, p) in first.planners.iter().enumerate() {
        header.push(p.planner.clone());
        if i != reference {
            header.push(format!("len/{}", first.planners[reference].planner));
        }
    }
    let mut lines = vec![header];
    for row in rows {
        let mut line = vec![
            row.family.clone().unwrap_or_else(|| "total".into()),
            row.problems.to_string(),
        ];
        for (i, c) in row.planners.iter().enumerate() {
            line.push(c.solved.to_string());
            if i != reference {
                line.push(match c.median_ratio() {
                    Some(m) => format!("{m:.2} ({})", c.ratios.len()),
                    None => String::new(),
                });
            }
        }
        lines.push(line);
    }
    let mut out = crate::eval::align_columns(&lines, 0);
    if let Some(total) = rows.last() {
        for (i, c) in total.planners.iter().enumerate() {
            let range = match (i == reference, c.ratio_range()) {
                (false, Some((lo, hi))) => format!(
                    "; plan length over {}'s {lo:.2}x-{hi:.2}x",
                    total.planners[reference].planner
                ),
                _ => String::new(),
            };
            out.push_str(&format!(
                "{}: {}/{} solved in {:.1} s{range}\n",
                c.planner, c.solved, total.problems, c.wall_s
            ));
        }
    }
    out
}

/// The runs as CSV, one line a run.
pub fn runs_csv(records: &[CorpusRecord]) -> String {
    let mut out =
        String::from("planner,family,problem,status,solved,expanded,wall_s,plan_length\n");
    for r in records {
        out.push_str(&format!(
            "{},{},{},{},{},{},{:.6},{}\n",
            csv_field(&r.planner),
            csv_field(&r.family),
            csv_field(&r.problem),
            r.status,
            r.solved,
            r.expanded.map_or(String::new(), |e| e.to_string()),
            r.wall_s,
            r.plan_length.map_or(String::new(), |l| l.to_string()),
        ));
    }
    out
}

#[cfg(test)]
mod tests;
