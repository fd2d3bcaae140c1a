//! Figures of training runs, like the paper's Figs. 3-6: one figure a metric ([`Metric::ALL`]),
//! one curve a run, so that a curriculum run and a random-sizes run share a plot.
//!
//! A run directory, as `gasp train` writes it, holds `config.toml` (the resolved
//! [`TrainConfig`], which tells curriculum from random sizes) and `metrics.jsonl` (one line an
//! iteration, read by [`metrics`]). [`plot`] finds the runs and checks the outputs before it
//! reads them, draws every figure (`draw`), then writes them all at once, next to the runs:
//! in their common parent directory unless told another. The horizontal axis is the
//! iteration, the environment steps so far (the running sum of each iteration's `env_steps`)
//! or the seconds since the run started (`elapsed_s`).
//!
//! Invariant: the runs' labels differ: a directory name that two runs share is lengthened by
//! its parent directories until each label is its run's own.
//!
//! Rationale: text is measured (SVG) and drawn (PNG) with DejaVu Sans compiled into the binary
//! (the `dejavu` crate, through plotters' `ab_glyph`), never a system font: the figures render
//! the same on a fresh machine without fontconfig or freetype.

pub mod draw;
pub mod metrics;

use std::path::{Component, Path, PathBuf};

use gasp_runtime::budget::Budget;
use gasp_runtime::rl::TrainConfig;

use crate::error::Error;
use crate::files::{self, OutputFile};
use crate::phase::{in_phase, Phase};
use metrics::Iteration;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{}: {why}", path.display())]
    NotARun { path: PathBuf, why: String },
    #[error("cannot write the figures to {}: {why}", path.display())]
    OutDir { path: PathBuf, why: String },
    #[error("{} and {} are the same run", first.display(), second.display())]
    SameRun { first: PathBuf, second: PathBuf },
    #[error("{path}:{line}: {message}")]
    Line {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{path}: no iterations")]
    Empty { path: String },
    #[error("the embedded font cannot be read")]
    Font,
    #[error("cannot draw {figure}: {message}")]
    Draw { figure: String, message: String },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// The horizontal axis of every figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XAxis {
    Iteration,
    EnvSteps,
    Seconds,
}

impl XAxis {
    fn description(self) -> &'static str {
        match self {
            XAxis::Iteration => "iteration",
            XAxis::EnvSteps => "environment steps",
            XAxis::Seconds => "seconds since the start",
        }
    }

    /// The position of each iteration of a run.
    fn positions(self, iterations: &[Iteration]) -> Vec<f64> {
        let mut steps = 0u64;
        iterations
            .iter()
            .map(|it| match self {
                XAxis::Iteration => it.iteration as f64,
                XAxis::EnvSteps => {
                    steps = steps.saturating_add(it.env_steps);
                    steps as f64
                }
                XAxis::Seconds => it.elapsed_s,
            })
            .collect()
    }
}

/// What is drawn: one figure each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    TrainSuccess,
    EvalSuccess,
    EvalLargerSuccess,
    TrainReward,
    EvalReward,
    EvalPlanLength,
    Size,
    PolicyLoss,
    ValueLoss,
    Kl,
    Entropy,
    StepsPerSecond,
}

impl Metric {
    pub const ALL: [Metric; 12] = [
        Metric::TrainSuccess,
        Metric::EvalSuccess,
        Metric::EvalLargerSuccess,
        Metric::TrainReward,
        Metric::EvalReward,
        Metric::EvalPlanLength,
        Metric::Size,
        Metric::PolicyLoss,
        Metric::ValueLoss,
        Metric::Kl,
        Metric::Entropy,
        Metric::StepsPerSecond,
    ];

    /// The field of `metrics.jsonl` drawn, and the figure's file name.
    pub fn field(self) -> &'static str {
        match self {
            Metric::TrainSuccess => "train_success",
            Metric::EvalSuccess => "eval_success",
            Metric::EvalLargerSuccess => "eval_larger_success",
            Metric::TrainReward => "train_mean_reward",
            Metric::EvalReward => "eval_mean_reward",
            Metric::EvalPlanLength => "eval_plan_length",
            Metric::Size => "size",
            Metric::PolicyLoss => "policy_loss",
            Metric::ValueLoss => "value_loss",
            Metric::Kl => "kl",
            Metric::Entropy => "entropy",
            Metric::StepsPerSecond => "steps_per_s",
        }
    }

    fn title(self) -> &'static str {
        match self {
            Metric::TrainSuccess => "Training success rate",
            Metric::EvalSuccess => "Evaluation success rate at the current size",
            Metric::EvalLargerSuccess => "Evaluation success rate at the larger size",
            Metric::TrainReward => "Training mean reward",
            Metric::EvalReward => "Evaluation mean reward at the current size",
            Metric::EvalPlanLength => "Evaluation plan length at the current size",
            Metric::Size => "Curriculum size",
            Metric::PolicyLoss => "Policy loss",
            Metric::ValueLoss => "Value loss",
            Metric::Kl => "KL divergence from the rollout policy",
            Metric::Entropy => "Policy entropy",
            Metric::StepsPerSecond => "Environment steps per second",
        }
    }

    fn y_description(self) -> &'static str {
        match self {
            Metric::TrainSuccess | Metric::EvalSuccess | Metric::EvalLargerSuccess => {
                "episodes solved (%)"
            }
            Metric::TrainReward | Metric::EvalReward => "mean episode reward",
            Metric::EvalPlanLength => "mean plan length (steps)",
            Metric::Size => "problem size (random sizes: the largest)",
            Metric::PolicyLoss => "policy loss",
            Metric::ValueLoss => "value loss",
            Metric::Kl => "KL",
            Metric::Entropy => "entropy (nats)",
            Metric::StepsPerSecond => "steps per second",
        }
    }

    /// Whether the metric exists only on iterations with an evaluation (drawn as points and
    /// lines).
    fn is_eval(self) -> bool {
        matches!(
            self,
            Metric::EvalSuccess
                | Metric::EvalLargerSuccess
                | Metric::EvalReward
                | Metric::EvalPlanLength
        )
    }

    /// The vertical range when it is fixed (success rates: 0 to 100%).
    fn fixed_range(self) -> Option<(f64, f64)> {
        matches!(
            self,
            Metric::TrainSuccess | Metric::EvalSuccess | Metric::EvalLargerSuccess
        )
        .then_some((0.0, 100.0))
    }

    /// The value drawn for an iteration, if it has one.
    fn value(self, it: &Iteration) -> Option<f64> {
        let percent = |f: f64| 100.0 * f;
        match self {
            Metric::TrainSuccess => Some(percent(it.train_success)),
            Metric::EvalSuccess => it.eval_success.map(percent),
            Metric::EvalLargerSuccess => it.eval_larger_success.map(percent),
            Metric::TrainReward => Some(it.train_mean_reward),
            Metric::EvalReward => it.eval_mean_reward,
            Metric::EvalPlanLength => it.eval_plan_length,
            Metric::Size => Some(it.size as f64),
            Metric::PolicyLoss => Some(it.policy_loss),
            Metric::ValueLoss => Some(it.value_loss),
            Metric::Kl => Some(it.kl),
            Metric::Entropy => Some(it.entropy),
            Metric::StepsPerSecond => Some(it.steps_per_s),
        }
    }
}

/// What `gasp plot` draws and where.
#[derive(Clone, Debug)]
pub struct PlotConfig {
    pub runs: Vec<PathBuf>,
    /// The directory of the figures; `None`: the runs' common parent directory.
    pub out: Option<PathBuf>,
    pub format: Format,
    pub x: XAxis,
}

/// The figures written, and what was skipped on the way.
#[derive(Clone, Debug)]
pub struct Plotted {
    pub written: Vec<PathBuf>,
    pub warnings: Vec<String>,
}

/// A run read: its legend label and its iterations.
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub iterations: Vec<Iteration>,
}

const CONFIG: &str = "config.toml";
const METRICS: &str = "metrics.jsonl";

/// Draws every figure of the runs of `config` and writes them all.
pub fn plot(config: &PlotConfig, budget: &Budget) -> Result<Plotted, Error> {
    let dirs = locate(&config.runs)?;
    let out = match &config.out {
        Some(out) => {
            check_out(out)?;
            out.clone()
        }
        None => common_parent(&dirs),
    };
    let outputs = Metric::ALL
        .iter()
        .map(|metric| {
            let path = out.join(format!(
                "plot-{}.{}",
                metric.field(),
                config.format.extension()
            ));
            OutputFile::prepare(&path).map(|file| (path, file))
        })
        .collect::<Result<Vec<_>, Error>>()?;
    let mut warnings = Vec::new();
    let mut runs = Vec::new();
    for (given, label) in config.runs.iter().zip(labels(&dirs)) {
        let config_path = given.join(CONFIG);
        let source = files::read_source(&config_path, budget)?;
        let sizes = match TrainConfig::parse(&source)?.curriculum.random_sizes {
            true => "random sizes",
            false => "curriculum",
        };
        let metrics_path = given.join(METRICS);
        let source = files::read_as(&metrics_path, files::Format::Metrics, budget)?;
        let name = metrics_path.display().to_string();
        let read = metrics::parse(&name, source.text())?;
        if let Some(line) = read.partial_line {
            warnings.push(format!(
                "{name}:{line}: skipped: the last line is cut short (is the run still writing it?)"
            ));
        }
        runs.push(Run {
            label: format!("{label} ({sizes})"),
            iterations: read.iterations,
        });
    }
    let mut figures = Vec::with_capacity(Metric::ALL.len());
    for metric in Metric::ALL {
        budget.check()?;
        figures.push(draw::figure(metric, &runs, config.x, config.format)?);
    }
    let writes: Vec<(&OutputFile, &[u8])> = outputs
        .iter()
        .zip(&figures)
        .map(|((_, file), bytes)| (file, &bytes[..]))
        .collect();
    in_phase(Phase::Writing, || files::write_all(&writes))?;
    Ok(Plotted {
        written: outputs.into_iter().map(|(path, _)| path).collect(),
        warnings,
    })
}

/// The canonical directory of each run, checked to hold a run, no run given twice.
fn locate(runs: &[PathBuf]) -> Result<Vec<PathBuf>, PlotError> {
    let not_a_run = |path: &Path, why: String| PlotError::NotARun {
        path: path.into(),
        why,
    };
    let mut dirs: Vec<PathBuf> = Vec::with_capacity(runs.len());
    for given in runs {
        let dir = std::fs::canonicalize(given).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => not_a_run(given, "no such run directory".into()),
            _ => not_a_run(given, e.to_string()),
        })?;
        if !dir.is_dir() {
            return Err(not_a_run(given, "not a directory".into()));
        }
        for file in [METRICS, CONFIG] {
            let why = match std::fs::metadata(dir.join(file)) {
                Ok(meta) if meta.is_file() => continue,
                Ok(meta) if meta.is_dir() => format!("its {file} is a directory, not a file"),
                Ok(_) => format!(
                    "its {file} is not a regular file (a FIFO, a device or a socket): gasp \
                     plot reads the files gasp train writes"
                ),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    format!("not a training run: it has no {file}")
                }
                Err(e) => format!("its {file} cannot be read: {e}"),
            };
            return Err(not_a_run(given, why));
        }
        if let Some(i) = dirs.iter().position(|d| *d == dir) {
            return Err(PlotError::SameRun {
                first: runs[i].clone(),
                second: given.clone(),
            });
        }
        dirs.push(dir);
    }
    Ok(dirs)
}

/// Refuses an output directory that is missing or not a directory (each figure's path is
/// checked after).
fn check_out(out: &Path) -> Result<(), PlotError> {
    let why = match std::fs::metadata(out) {
        Ok(meta) if meta.is_dir() => return Ok(()),
        Ok(_) => "not a directory".to_string(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such directory".into(),
        Err(e) => e.to_string(),
    };
    Err(PlotError::OutDir {
        path: out.into(),
        why,
    })
}

/// The deepest directory holding every one of `dirs`' parents.
fn common_parent(dirs: &[PathBuf]) -> PathBuf {
    let parent = |d: &PathBuf| d.parent().unwrap_or(d).to_path_buf();
    let mut common = dirs.first().map(parent).unwrap_or_default();
    for dir in dirs {
        while !dir.starts_with(&common) {
            match common.parent() {
                Some(up) => common = up.to_path_buf(),
                None => break,
            }
        }
    }
    common
}

/// Each directory's label: its name, or as many of its last components as make it differ
/// from every other's, with control characters shown as `?`.
fn labels(dirs: &[PathBuf]) -> Vec<String> {
    let components: Vec<Vec<Component>> = dirs.iter().map(|d| d.components().collect()).collect();
    let tail = |parts: &[Component], k: usize| -> PathBuf {
        parts[parts.len().saturating_sub(k)..].iter().collect()
    };
    components
        .iter()
        .enumerate()
        .map(|(i, parts)| {
            let distinct = |k: &usize| {
                components
                    .iter()
                    .enumerate()
                    .all(|(j, other)| j == i || tail(other, *k) != tail(parts, *k))
            };
            let k = (1..=parts.len()).find(distinct).unwrap_or(parts.len());
            tail(parts, k)
                .display()
                .to_string()
                .chars()
                .map(|c| if c.is_control() { '?' } else { c })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_differ_by_as_few_parents_as_needed() {
        let cases: [(&[&str], &[&str]); 4] = [
            (&["/r/a", "/r/b"], &["a", "b"]),
            (
                &["/x/run", "/y/run", "/y/other"],
                &["x/run", "y/run", "other"],
            ),
            (&["/x/run", "/y/x/run"], &["/x/run", "y/x/run"]),
            (&["/r/a\nb"], &["a?b"]),
        ];
        for (dirs, expected) in cases {
            let dirs: Vec<PathBuf> = dirs.iter().map(PathBuf::from).collect();
            assert_eq!(labels(&dirs), expected, "{dirs:?}");
        }
    }

    #[test]
    fn the_common_parent_holds_every_run() {
        let cases: [(&[&str], &str); 4] = [
            (&["/r/a", "/r/b"], "/r"),
            (&["/r/a"], "/r"),
            (&["/r/x/a", "/r/y/b"], "/r"),
            (&["/a", "/b/c"], "/"),
        ];
        for (dirs, expected) in cases {
            let dirs: Vec<PathBuf> = dirs.iter().map(PathBuf::from).collect();
            assert_eq!(common_parent(&dirs), PathBuf::from(expected), "{dirs:?}");
        }
    }
}
