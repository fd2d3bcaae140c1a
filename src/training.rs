//! Training runs on disk: what a run trains on ([`Subject`]), its directory ([`Run`]) and the
//! loop that plays its iterations, evaluates, logs and checkpoints.
//!
//! A run directory holds `config.toml` (the whole resolved configuration), `metrics.jsonl`
//! (one [`Metrics`] line an iteration), `checkpoint.safetensors` (weights, Adam's moments,
//! curriculum state and iteration: [`gasp_runtime::rl::snapshot`]) and, once the last
//! iteration is done, the policy as `model.safetensors` and `model.json`; `.lock` is the file
//! a training holds an advisory lock on while it runs, so two never write one run.
//!
//! Invariant: every file is replaced atomically, and the checkpoint is written after the
//! metrics of the iterations it covers, so a run killed at any point leaves a checkpoint and at
//! least its iterations' metrics. A resume keeps the metrics lines of the checkpoint's
//! iterations byte for byte, drops the rest and plays them again: a resumed run ends with the
//! same metrics (wall-clock fields aside) and the same bytes of model as an uninterrupted one.
//!
//! Rationale: the checkpoint of iteration 0 is written when the run starts, so a run is
//! resumable from its first moment, and a directory without a checkpoint is not a run.
//!
//! Rationale: a run on a domain file goes on with the file moved, renamed or without its
//! sidecar (`--resume RUN --domain NEW`): the checkpoint records the domain's structure and
//! grid layout ([`TrainedOn`]), which the new file must have and which stands in for a missing
//! sidecar, so the configurations of the run and of the resume may differ in the domain's and
//! the sidecar's paths alone, and `config.toml` then names the new ones.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gasp_compiler::{Domain, Problem};
use gasp_runtime::budget::Budget;
use gasp_runtime::graph::{ActionLayout, FeatureLayout, SpatialConfig};
use gasp_runtime::model::{Checkpoint, Description, TrainedOn};
use gasp_runtime::rl::train::{Setting, Trainer, TrainerState, EVALUATION_SEEDS};
use gasp_runtime::rl::{ProblemSource, ProblemsSection, Snapshot, TrainConfig};
use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::files::{DirLock, OutputFile, Sidecar};
use crate::generators::droneworld::DroneDomain;
use crate::sources::{Folder, Generated};

/// The domains `problems.domain` may name instead of a file.
pub const BUILT_IN: [&str; 3] = ["droneworld_simple", "droneworld_scan", "blocksworld"];

const CONFIG: &str = "config.toml";
const METRICS: &str = "metrics.jsonl";
const CHECKPOINT: &str = "checkpoint.safetensors";
const MODEL: &str = "model.safetensors";
const MODEL_JSON: &str = "model.json";
/// The file a training holds an advisory lock on while it runs ([`DirLock`]).
const LOCK: &str = ".lock";
/// The files a run writes, atomically.
const FILES: [&str; 5] = [CONFIG, METRICS, CHECKPOINT, MODEL, MODEL_JSON];

/// Where a run's problems come from.
pub enum Problems {
    Generated(Generated),
    Folder(Folder),
}

impl ProblemSource for Problems {
    type Error = Error;

    fn problem(&self, size: usize, seed: u64) -> Result<Problem, Error> {
        match self {
            Problems::Generated(g) => g.problem(size, seed),
            Problems::Folder(f) => f.problem(size, seed),
        }
    }

    fn max_size(&self) -> Option<usize> {
        match self {
            Problems::Generated(g) => g.max_size(),
            Problems::Folder(f) => f.max_size(),
        }
    }
}

/// What a run trains on: the domain, its grid layout, the layouts the policy reads and the
/// problem source, as the configuration's `[problems]` section names them.
pub struct Subject {
    pub domain: Domain,
    pub spatial: Option<SpatialConfig>,
    /// What the run's checkpoints record of the domain.
    pub trained_on: TrainedOn,
    pub layout: FeatureLayout,
    pub actions: ActionLayout,
    pub problems: Problems,
}

/// What the checkpoint of a run records of its domain, and the checkpoint's path.
pub struct Recorded {
    pub checkpoint: PathBuf,
    pub trained_on: TrainedOn,
}

/// Whether `problems.domain` names a domain file rather than a built-in domain.
fn names_file(domain: &str) -> bool {
    domain.ends_with(".pddl")
}

/// What the checkpoint in `dir` records of its domain, when `dir` holds a run that `config`
/// continues; `None` for a new run, a checkpoint that records nothing (written before it was
/// recorded) or a folder of another run (which [`Run::open`] refuses, naming the difference).
pub fn recorded(dir: &Path, config: &TrainConfig) -> Result<Option<Recorded>, Error> {
    let checkpoint = dir.join(CHECKPOINT);
    if !dir.is_dir() || !checkpoint.is_file() {
        return Ok(None);
    }
    let Some(saved) = Run::saved_config(dir)? else {
        return Ok(None);
    };
    let ours = config.to_toml().map_err(Error::Usage)?;
    if relocated(saved, config).to_toml().map_err(Error::Usage)? != ours {
        return Ok(None);
    }
    let bytes = std::fs::read(&checkpoint).map_err(|source| Error::Io {
        path: checkpoint.clone(),
        source,
    })?;
    let trained_on = Snapshot::trained_on_of(&bytes)
        .map_err(|e| Error::Usage(format!("{}: {e}", checkpoint.display())))?;
    Ok(trained_on.map(|trained_on| Recorded {
        checkpoint,
        trained_on,
    }))
}

/// `saved` with the iteration count of `ours`, and its domain and sidecar files when both
/// train on a domain file: what a run may go on with changed (its iteration count only with
/// `--resume`, [`inspect`]).
fn relocated(mut saved: TrainConfig, ours: &TrainConfig) -> TrainConfig {
    if names_file(&saved.problems.domain) && names_file(&ours.problems.domain) {
        saved.problems.domain.clone_from(&ours.problems.domain);
        saved.problems.sidecar.clone_from(&ours.problems.sidecar);
    }
    saved.iterations = ours.iterations;
    saved
}

impl Subject {
    /// The subject of `config`: a built-in domain with its generator, or a domain file with
    /// the folder of problems it names. A run that goes on (`recorded`, its checkpoint's
    /// record) must be of a domain of the recorded structure, whose sidecar, if it has one,
    /// says what the record says; without a sidecar the record's grid layout is taken.
    pub fn new(
        config: &TrainConfig,
        budget: &Budget,
        recorded: Option<&Recorded>,
    ) -> Result<Subject, Error> {
        let p = &config.problems;
        let drone = match p.domain.as_str() {
            "droneworld_simple" => Some(DroneDomain::Simple),
            "droneworld_scan" => Some(DroneDomain::Scan),
            _ => None,
        };
        let targets = (p.min_targets, p.max_targets);
        if drone != Some(DroneDomain::Scan) && targets != (1, 1) {
            return Err(Error::Usage(format!(
                "a number of targets is for droneworld_scan, not {}",
                p.domain
            )));
        }
        if !p.sidecar.is_empty() && !names_file(&p.domain) {
            return Err(Error::Usage(format!(
                "a sidecar (--sidecar, problems.sidecar) is for a domain file, not the \
                 built-in {}",
                p.domain
            )));
        }
        let (domain, sidecar): (Domain, Option<Sidecar>) = match drone {
            Some(which) => {
                let domain = crate::builtin::domain(which)?;
                let sidecar = crate::builtin::sidecar(which, &domain)?;
                (domain, Some(sidecar))
            }
            None if p.domain == "blocksworld" => (crate::builtin::blocksworld()?, None),
            None if names_file(&p.domain) => {
                let path = Path::new(&p.domain);
                let domain = crate::files::load_domain(path, budget)?;
                let given = (!p.sidecar.is_empty()).then(|| Path::new(&p.sidecar));
                let sidecar = crate::files::load_sidecar(path, given, &domain, budget)?;
                (domain, sidecar)
            }
            None => {
                return Err(Error::Usage(format!(
                    "unknown domain `{}`: expected one of {} or a PDDL domain file",
                    p.domain,
                    BUILT_IN.join(", ")
                )))
            }
        };
        let spatial = match recorded {
            Some(r) => {
                crate::learned::spatial_for(&r.checkpoint, Some(&r.trained_on), &domain, sidecar)?
            }
            None => sidecar.map(|s| s.config),
        };
        let problems = if !p.folder.is_empty() {
            Problems::Folder(Folder::read(Path::new(&p.folder), &domain, budget)?)
        } else {
            match drone {
                Some(which) => {
                    let targets = match which {
                        DroneDomain::Simple => (0, 0),
                        DroneDomain::Scan => targets,
                    };
                    Problems::Generated(Generated::drones(
                        domain.clone(),
                        which,
                        p.obstacles,
                        targets,
                    )?)
                }
                None if p.domain == "blocksworld" => {
                    Problems::Generated(Generated::blocks(domain.clone()))
                }
                None => {
                    return Err(Error::Usage(format!(
                        "{} has no problem generator: give a folder of problems (--problems DIR)",
                        p.domain
                    )))
                }
            }
        };
        if let Some(max) = problems.max_size() {
            let largest = config.curriculum.max.max(config.eval.larger_size);
            if largest > max {
                return Err(Error::Usage(format!(
                    "size {largest} is beyond the largest problem the source has ({max})"
                )));
            }
        }
        let layout = crate::engine::feature_layout(&domain, spatial.clone(), config.model.graph());
        let actions = ActionLayout::new(&domain);
        let trained_on = TrainedOn::new(&domain, spatial.as_ref());
        Ok(Subject {
            domain,
            spatial,
            trained_on,
            layout,
            actions,
            problems,
        })
    }

    fn setting(&self, budget: Budget) -> Setting<'_, Problems> {
        Setting {
            source: &self.problems,
            domain: &self.domain,
            spatial: self.spatial.as_ref(),
            layout: &self.layout,
            actions: &self.actions,
            budget,
        }
    }
}

/// One line of `metrics.jsonl`: an iteration, and the evaluation that followed it when one
/// did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub iteration: u64,
    /// The curriculum's size (for random sizes the largest drawn).
    pub size: usize,
    pub size_min: usize,
    pub episodes: usize,
    pub train_success: f64,
    pub train_mean_reward: f64,
    pub eval_size: Option<usize>,
    pub eval_success: Option<f64>,
    pub eval_mean_reward: Option<f64>,
    pub eval_plan_length: Option<f64>,
    pub eval_larger_size: Option<usize>,
    pub eval_larger_success: Option<f64>,
    pub eval_larger_mean_reward: Option<f64>,
    pub eval_larger_plan_length: Option<f64>,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub kl: f64,
    pub entropy: f64,
    /// The imitation term (absent in runs before it).
    #[serde(default)]
    pub imitation_loss: f64,
    pub grad_norm: f64,
    pub gradient_steps: usize,
    pub env_steps: usize,
    pub steps_per_s: f64,
    pub wall_s: f64,
    /// Seconds of training since the run started, over all its sessions.
    pub elapsed_s: f64,
}

impl Metrics {
    /// How good the policy of an evaluated iteration is, comparable across iterations: the
    /// share of the larger evaluation's problems it solved (the larger size is fixed for the
    /// run), then the shorter their plans; `None` for an iteration without an evaluation.
    pub fn score(&self) -> Option<(f64, f64)> {
        let success = self.eval_larger_success?;
        Some((
            success,
            -self.eval_larger_plan_length.unwrap_or(f64::INFINITY),
        ))
    }

    /// The line without its wall-clock fields, which alone may differ between a resumed run
    /// and an uninterrupted one.
    pub fn without_times(&self) -> Metrics {
        Metrics {
            steps_per_s: 0.0,
            wall_s: 0.0,
            elapsed_s: 0.0,
            ..self.clone()
        }
    }
}

/// A greedy evaluation: `problems` unseen problems of one size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    pub size: usize,
    pub problems: usize,
    pub success: f64,
    pub mean_reward: f64,
    /// Mean steps of the solved problems (none when none was solved).
    pub plan_length: Option<f64>,
}

/// How a run directory is opened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Open {
    /// `--out`: a new run, or the continuation of a run of the same configuration.
    Out,
    /// `--resume`: a run that must have a checkpoint.
    Resume,
}

/// A training run in its directory.
pub struct Run<'a> {
    subject: &'a Subject,
    budget: Budget,
    dir: PathBuf,
    config_text: String,
    trainer: Trainer<'a, Problems>,
    metrics: Vec<Metrics>,
    /// `metrics.jsonl`: the lines read back on a resume as they were, then one an iteration.
    metrics_text: String,
    /// Training seconds of the sessions before this one.
    elapsed_before: f64,
    started: Instant,
    checkpointed: u64,
    /// The `[problems]` the run was trained with until this session, when it goes on with
    /// other files of its domain.
    moved_from: Option<ProblemsSection>,
    _lock: DirLock,
}

/// Refuses `dir` as a run to resume unless it is a directory, saying what it is instead.
pub fn check_run_folder(dir: &Path) -> Result<(), Error> {
    let why = match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return Ok(()),
        Ok(m) if m.is_file() => "is a file, not a run folder",
        Ok(_) => "is not a run folder",
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => "does not exist",
        Err(source) => {
            return Err(Error::Io {
                path: dir.into(),
                source,
            })
        }
    };
    Err(Error::Usage(format!(
        "{}: {why}: --resume continues a run folder of `gasp train --out`",
        dir.display()
    )))
}

impl<'a> Run<'a> {
    /// The configuration of the run in `dir`, if `dir` holds one; an empty `config.toml` is
    /// refused, as it holds no run's configuration.
    pub fn saved_config(dir: &Path) -> Result<Option<TrainConfig>, Error> {
        let path = dir.join(CONFIG);
        if !path.exists() {
            return Ok(None);
        }
        let source = crate::files::read_source(&path, &Budget::default())?;
        if source.text().trim().is_empty() {
            return Err(Error::Usage(format!(
                "{}: is empty: a run's {CONFIG} holds its whole configuration",
                path.display()
            )));
        }
        Ok(Some(TrainConfig::parse(&source)?))
    }

    /// Opens the run of `config` in `dir`: creates it, or continues the run there from its
    /// checkpoint. A directory holding anything but a run of this very configuration is
    /// refused, and so is `--resume` of a directory without a checkpoint, and a directory
    /// another training holds ([`LOCK`]). A continued run's stale temporary files (of a
    /// process killed while writing) are removed.
    pub fn open(
        dir: &Path,
        config: TrainConfig,
        subject: &'a Subject,
        budget: Budget,
        how: Open,
    ) -> Result<Run<'a>, Error> {
        config.validate().map_err(Error::Usage)?;
        let config_text = config.to_toml().map_err(Error::Usage)?;
        let trainer = Trainer::new(config, subject.setting(budget))?;
        inspect(dir, &trainer.config, &config_text, how)?;
        let lock = lock(dir)?;
        let has_checkpoint = inspect(dir, &trainer.config, &config_text, how)?;
        crate::files::remove_stale_temporaries(dir, &FILES)?;
        let mut run = Run {
            subject,
            budget,
            dir: dir.to_path_buf(),
            config_text,
            trainer,
            metrics: Vec::new(),
            metrics_text: String::new(),
            elapsed_before: 0.0,
            started: Instant::now(),
            checkpointed: 0,
            moved_from: None,
            _lock: lock,
        };
        if has_checkpoint {
            run.restore(&dir.join(CHECKPOINT))?;
            if let Some(saved) = Run::saved_config(dir)? {
                let ours = &run.trainer.config;
                let rewrite =
                    saved.problems != ours.problems || saved.iterations != ours.iterations;
                if saved.problems != ours.problems {
                    run.moved_from = Some(saved.problems);
                }
                if rewrite {
                    run.write(CONFIG, run.config_text.as_bytes())?;
                }
            }
        } else {
            run.write(CONFIG, run.config_text.as_bytes())?;
            run.write_metrics()?;
            run.checkpoint()?;
        }
        Ok(run)
    }

    fn restore(&mut self, path: &Path) -> Result<(), Error> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.into(),
            source,
        })?;
        let damaged = |e| Error::Usage(format!("{}: {e}", path.display()));
        let text = Snapshot::config_of(&bytes).map_err(damaged)?;
        let saved = TrainConfig::parse(&gasp_compiler::Source::new(
            path.display().to_string(),
            &text,
        ))?;
        let trained_with = saved.problems.domain.clone();
        let moved = trained_with != self.trainer.config.problems.domain;
        let saved = relocated(saved, &self.trainer.config)
            .to_toml()
            .map_err(Error::Usage)?;
        if let Some(difference) = first_difference(&saved, &self.config_text) {
            return Err(Error::Usage(format!(
                "{}: the checkpoint is of another configuration than {CONFIG} ({difference})",
                path.display()
            )));
        }
        if moved && Snapshot::trained_on_of(&bytes).map_err(damaged)?.is_none() {
            return Err(Error::Usage(format!(
                "{}: the checkpoint predates recording its domain's structure, so the run goes \
                 on only with the domain file it was trained on ({})",
                path.display(),
                trained_with
            )));
        }
        let config = self.trainer.config.clone();
        let snapshot = Snapshot::from_bytes(&bytes, &self.trainer.policy.params, config.adam())
            .map_err(damaged)?;
        let iteration = snapshot.state.iteration;
        let setting = self.subject.setting(self.budget);
        self.trainer = Trainer::resume(config, setting, snapshot.state)?;
        (self.metrics, self.metrics_text) = self.read_metrics(iteration)?;
        self.elapsed_before = self.metrics.last().map_or(0.0, |m| m.elapsed_s);
        self.checkpointed = iteration;
        Ok(())
    }

    /// The metrics of the first `iterations` iterations, from the file, and their lines as
    /// they are there (a line read and written again could differ in a float's last digit).
    fn read_metrics(&self, iterations: u64) -> Result<(Vec<Metrics>, String), Error> {
        let path = self.dir.join(METRICS);
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        let mut metrics = Vec::new();
        let mut kept = String::new();
        for (n, line) in text
            .split_inclusive('\n')
            .enumerate()
            .take(usize::try_from(iterations).unwrap_or(usize::MAX))
        {
            let m: Metrics = serde_json::from_str(line)
                .map_err(|e| Error::Usage(format!("{}:{}: {e}", path.display(), n + 1)))?;
            metrics.push(m);
            kept.push_str(line.strip_suffix('\n').unwrap_or(line));
            kept.push('\n');
        }
        if metrics.len() as u64 != iterations
            || metrics.iter().zip(0..).any(|(m, i)| m.iteration != i)
        {
            return Err(Error::Usage(format!(
                "{}: the checkpoint is of iteration {iterations} but the metrics do not list \
                 iterations 0 to {} in order",
                path.display(),
                iterations.saturating_sub(1)
            )));
        }
        Ok((metrics, kept))
    }

    pub fn config(&self) -> &TrainConfig {
        &self.trainer.config
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Iterations done.
    pub fn iteration(&self) -> u64 {
        self.trainer.iteration
    }

    pub fn metrics(&self) -> &[Metrics] {
        &self.metrics
    }

    /// Iterations the checkpoint holds.
    pub fn checkpointed(&self) -> u64 {
        self.checkpointed
    }

    /// The `[problems]` the run was trained with before this session, if it now goes on
    /// with another domain file or sidecar of its domain (`config.toml` names the new ones).
    pub fn moved_from(&self) -> Option<&ProblemsSection> {
        self.moved_from.as_ref()
    }

    /// Whether every iteration of the configuration is done.
    pub fn done(&self) -> bool {
        self.trainer.iteration >= self.trainer.config.iterations as u64
    }

    /// The size the curriculum has reached: the next iteration's largest.
    pub fn size(&self) -> usize {
        self.trainer.schedule.current()
    }

    /// Plays the next iteration, evaluates when one is due (every `eval.every` iterations and
    /// after the last), logs its metrics and checkpoints when one is due (every
    /// `checkpoint_every` iterations and after the last), and writes the policy as the run's
    /// model when its evaluation is the best so far ([`best`]). A limit reached in the
    /// evaluation leaves the checkpoint of the iterations before this one, whose metrics are
    /// all logged.
    pub fn step(&mut self) -> Result<&Metrics, Error> {
        let c = &self.trainer.config;
        let done = self.trainer.iteration + 1;
        let last = done >= c.iterations as u64;
        let evaluates = done % c.eval.every as u64 == 0 || last;
        let before = (evaluates && self.checkpointed != self.trainer.iteration)
            .then(|| self.trainer.state());
        let report = self.trainer.iteration()?;
        let evaluation = if evaluates {
            let (size, larger) = (report.sizes.1, self.trainer.config.eval.larger_size);
            match self
                .evaluate(size)
                .and_then(|e| Ok((e, self.evaluate(larger)?)))
            {
                Ok(both) => Some(both),
                Err(e) => {
                    if let Some(state) = before {
                        self.write_checkpoint(&state)?;
                    }
                    return Err(e);
                }
            }
        } else {
            None
        };
        let c = &self.trainer.config;
        let episodes = report.episodes.max(1) as f64;
        let u = &report.update;
        let elapsed_s = self.elapsed_before + self.started.elapsed().as_secs_f64();
        let (now, larger) = (evaluation.map(|e| e.0), evaluation.map(|e| e.1));
        self.metrics.push(Metrics {
            iteration: report.iteration,
            size: report.sizes.1,
            size_min: report.sizes.0,
            episodes: report.episodes,
            train_success: report.successes as f64 / episodes,
            train_mean_reward: report.mean_return,
            eval_size: now.map(|e| e.size),
            eval_success: now.map(|e| e.success),
            eval_mean_reward: now.map(|e| e.mean_reward),
            eval_plan_length: now.and_then(|e| e.plan_length),
            eval_larger_size: larger.map(|e| e.size),
            eval_larger_success: larger.map(|e| e.success),
            eval_larger_mean_reward: larger.map(|e| e.mean_reward),
            eval_larger_plan_length: larger.and_then(|e| e.plan_length),
            policy_loss: u.policy_loss,
            value_loss: u.value_loss,
            kl: u.approx_kl,
            entropy: u.entropy,
            imitation_loss: u.imitation,
            grad_norm: f64::from(u.grad_norm),
            gradient_steps: u.gradient_steps,
            env_steps: report.env_steps,
            steps_per_s: report.env_steps as f64 / report.wall_s.max(1e-9),
            wall_s: report.wall_s,
            elapsed_s,
        });
        let line = serde_json::to_string(self.metrics.last().expect("just pushed"))
            .map_err(|e| Error::Usage(format!("cannot write the metrics: {e}")))?;
        self.metrics_text.push_str(&line);
        self.metrics_text.push('\n');
        self.write_metrics()?;
        if done % c.checkpoint_every as u64 == 0 || last {
            self.checkpoint()?;
        }
        if best(&self.metrics) == Some(self.metrics.len() - 1) {
            self.write_model()?;
        }
        Ok(self.metrics.last().expect("just pushed"))
    }

    /// Greedy episodes of the current policy on the run's unseen problems of `size`.
    pub fn evaluate(&self, size: usize) -> Result<Evaluation, Error> {
        let problems = self.trainer.config.eval.problems;
        let (solved, mean_reward, plan_length) =
            self.trainer.evaluate(size, problems, EVALUATION_SEEDS)?;
        Ok(Evaluation {
            size,
            problems,
            success: solved as f64 / problems.max(1) as f64,
            mean_reward,
            plan_length: (solved > 0).then_some(plan_length),
        })
    }

    /// Writes the checkpoint of the iterations done, unless it is already written or the last
    /// iteration's metrics are not (a limit reached in its evaluation): a checkpoint never
    /// covers an iteration the metrics do not list.
    pub fn checkpoint(&mut self) -> Result<(), Error> {
        if self.metrics.len() as u64 != self.trainer.iteration {
            return Ok(());
        }
        if self.checkpointed == self.trainer.iteration && self.dir.join(CHECKPOINT).is_file() {
            return Ok(());
        }
        self.write_checkpoint(&self.trainer.state())
    }

    fn write_checkpoint(&mut self, state: &TrainerState) -> Result<(), Error> {
        let bytes = state
            .to_bytes(&self.config_text, &self.subject.trained_on)
            .map_err(|e| Error::Usage(format!("cannot write the checkpoint: {e}")))?;
        self.write(CHECKPOINT, &bytes)?;
        self.checkpointed = state.iteration;
        Ok(())
    }

    /// The iteration whose policy `model.safetensors` holds: the best evaluated one
    /// ([`best`]), else none.
    pub fn model_iteration(&self) -> Option<u64> {
        best(&self.metrics).map(|k| self.metrics[k].iteration)
    }

    /// Writes the current policy as `model.safetensors` and `model.json`; returns the
    /// weights' path.
    pub fn write_model(&self) -> Result<PathBuf, Error> {
        let weights = self.dir.join(MODEL);
        let json = self.dir.join(MODEL_JSON);
        let described = Description {
            layout: &self.subject.layout,
            actions: &self.subject.actions,
            trained_on: &self.subject.trained_on,
            rewards: Some(self.trainer.config.rewards),
        };
        let (bytes, description) =
            Checkpoint::to_bytes(&self.trainer.policy, &described).map_err(|source| {
                Error::Checkpoint {
                    path: weights.clone(),
                    source,
                }
            })?;
        let (w, j) = (OutputFile::prepare(&weights)?, OutputFile::prepare(&json)?);
        crate::files::write_all(&[(&w, &bytes), (&j, description.as_bytes())])?;
        Ok(weights)
    }

    fn write_metrics(&self) -> Result<(), Error> {
        self.write(METRICS, self.metrics_text.as_bytes())
    }

    fn write(&self, name: &str, bytes: &[u8]) -> Result<(), Error> {
        OutputFile::prepare(&self.dir.join(name))?.write(bytes)
    }
}

/// The line of the best evaluated iteration of `metrics` ([`Metrics::score`]), the later of
/// equals: the model a run keeps.
///
/// Rationale: the last iteration's policy is not the best one's when training collapses late
/// (on a folder of problems trained on its largest alone, for instance), and a later policy
/// of the same score has trained on larger sizes. The score is computed from the metrics,
/// so a resumed run keeps the same model as an uninterrupted one.
pub fn best(metrics: &[Metrics]) -> Option<usize> {
    let mut best: Option<(usize, (f64, f64))> = None;
    for (k, m) in metrics.iter().enumerate() {
        if let Some(score) = m.score() {
            if best.is_none_or(|(_, b)| score >= b) {
                best = Some((k, score));
            }
        }
    }
    best.map(|(k, _)| k)
}

/// Refuses to open `dir` as `how` with the configuration `ours` (as TOML, `config_text`)
/// unless it is missing (for `--out`), empty but for the lock file, or holds a run of this very
/// configuration but for the domain file's paths ([`relocated`]) (with a checkpoint, for
/// `--resume`); returns whether it holds a checkpoint.
fn inspect(dir: &Path, ours: &TrainConfig, config_text: &str, how: Open) -> Result<bool, Error> {
    let usage = |why: String| Error::Usage(format!("{}: {why}", dir.display()));
    if how == Open::Resume {
        check_run_folder(dir)?;
    }
    if !dir.exists() {
        return Ok(false);
    }
    if !dir.is_dir() {
        return Err(usage("exists and is not a directory".into()));
    }
    match Run::saved_config(dir)? {
        Some(saved) => {
            let iterations = saved.iterations;
            let saved = relocated(saved, ours).to_toml().map_err(Error::Usage)?;
            if let Some(difference) = first_difference(&saved, config_text) {
                return Err(usage(format!(
                    "holds a run of another configuration ({difference}); \
                     a run is never overwritten: choose another directory"
                )));
            }
            if how == Open::Out && iterations != ours.iterations {
                return Err(usage(format!(
                    "holds a run of {iterations} iterations, not {}: go on with another count \
                     with `gasp train --resume {} --iterations N`",
                    ours.iterations,
                    dir.display()
                )));
            }
        }
        None => {
            let io = |source| Error::Io {
                path: dir.into(),
                source,
            };
            for entry in std::fs::read_dir(dir).map_err(io)? {
                if entry.map_err(io)?.file_name() != LOCK {
                    if dir.join(LOCK).is_file() && DirLock::try_lock(dir, LOCK)?.is_none() {
                        return Err(busy(dir));
                    }
                    return Err(usage(format!(
                        "is not empty and holds no run ({CONFIG}): a directory is never \
                         overwritten"
                    )));
                }
            }
        }
    }
    let has_checkpoint = dir.join(CHECKPOINT).is_file();
    if how == Open::Resume && !has_checkpoint {
        return Err(usage(format!(
            "holds no checkpoint ({CHECKPOINT}) to resume"
        )));
    }
    Ok(has_checkpoint)
}

/// Creates `dir` if it is missing (another training may create it first) and locks it: a
/// directory another training holds is refused.
fn lock(dir: &Path) -> Result<DirLock, Error> {
    match std::fs::create_dir(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => {
            return Err(Error::Io {
                path: dir.into(),
                source: e,
            })
        }
        _ => {}
    }
    DirLock::try_lock(dir, LOCK)?.ok_or_else(|| busy(dir))
}

fn busy(dir: &Path) -> Error {
    Error::Usage(format!(
        "{}: another training is running in this run folder (it holds {}): wait for it to \
         end, or choose another folder",
        dir.display(),
        dir.join(LOCK).display()
    ))
}

/// The first line where two configurations' TOML texts differ, with its section:
/// ``[ppo] `clip = 0.2` there, `clip = 0.3` here``.
fn first_difference(saved: &str, ours: &str) -> Option<String> {
    let (a, b): (Vec<&str>, Vec<&str>) = (saved.lines().collect(), ours.lines().collect());
    let mut section = "";
    for k in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(k).copied(), b.get(k).copied());
        if x != y {
            let section = if section.is_empty() {
                String::new()
            } else {
                format!("{section} ")
            };
            return Some(format!(
                "{section}`{}` there, `{}` here",
                x.unwrap_or("(nothing)"),
                y.unwrap_or("(nothing)")
            ));
        }
        if let Some(s) = x.filter(|s| s.starts_with('[')) {
            section = s;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use gasp_runtime::rl::rollout::Choice;
    use gasp_runtime::rl::{Ending, Preset};

    /// Greedy episodes ([`Choice::Fresh`]) after a short training on 5x5 to 6x6 grids against
    /// a random walk (the untrained policy, near uniform, sampled) on the same unseen 10x10
    /// problems. Measured: 5 of 20 for the random walk, 20 of 20 greedily.
    #[test]
    fn a_short_training_beats_a_random_walk_greedily_on_larger_unseen_grids() {
        let mut config = TrainConfig::preset(Preset::Fast);
        config.iterations = 60;
        config.episodes = 16;
        config.model.hidden = 16;
        config.curriculum.base = 5;
        config.curriculum.max = 6;
        let budget = Budget::default();
        let subject = Subject::new(&config, &budget, None).unwrap();
        let setting = subject.setting(budget);
        let mut trainer = Trainer::new(config.clone(), subject.setting(budget)).unwrap();
        let problems = 20;
        let played: Vec<_> = (0..problems)
            .map(|k| setting.play(10, EVALUATION_SEEDS + k).unwrap())
            .collect();
        let games: Vec<_> = played
            .iter()
            .zip(0..)
            .map(|(p, seed)| (p, Choice::Sample { seed }))
            .collect();
        let random = setting
            .episodes(&trainer.policy, &games, config.env())
            .unwrap()
            .iter()
            .filter(|t| t.ending == Ending::Goal)
            .count();
        for _ in 0..config.iterations {
            trainer.iteration().unwrap();
        }
        let (greedy, _, _) = trainer
            .evaluate(10, problems as usize, EVALUATION_SEEDS)
            .unwrap();
        assert!(
            greedy >= random + 6,
            "greedy {greedy} of {problems}, random walk {random}"
        );
    }
}

#[cfg(test)]
mod best_tests {
    use super::*;

    fn line(iteration: u64, larger: Option<(f64, Option<f64>)>) -> Metrics {
        let text = format!(
            r#"{{"iteration":{iteration},"size":3,"size_min":1,"episodes":4,"train_success":1.0,
            "train_mean_reward":1.0,"eval_size":null,"eval_success":null,"eval_mean_reward":null,
            "eval_plan_length":null,"eval_larger_size":{size},"eval_larger_success":{success},
            "eval_larger_mean_reward":null,"eval_larger_plan_length":{length},"policy_loss":0.0,
            "value_loss":0.0,"kl":0.0,"entropy":0.0,"grad_norm":0.0,"gradient_steps":1,
            "env_steps":1,"steps_per_s":1.0,"wall_s":1.0,"elapsed_s":1.0}}"#,
            size = if larger.is_some() { "9" } else { "null" },
            success = larger.map_or("null".into(), |l| l.0.to_string()),
            length = larger
                .and_then(|l| l.1)
                .map_or("null".into(), |l| l.to_string()),
        );
        serde_json::from_str(&text).unwrap()
    }

    /// The model a run keeps is the evaluated iteration that solved the most of the larger
    /// evaluation, then with the shorter plans, the later of equals; none without an
    /// evaluation.
    #[test]
    fn the_best_evaluated_iteration_is_kept() {
        let check = |evaluations: &[Option<(f64, Option<f64>)>], expected: Option<usize>| {
            let metrics: Vec<Metrics> = evaluations
                .iter()
                .enumerate()
                .map(|(i, &e)| line(i as u64, e))
                .collect();
            assert_eq!(best(&metrics), expected, "{evaluations:?}");
        };
        check(&[None, None], None);
        check(&[None, Some((0.0, None))], Some(1));
        check(
            &[
                Some((0.5, Some(9.0))),
                None,
                Some((1.0, Some(30.0))),
                Some((0.0, None)),
            ],
            Some(2),
        );
        check(
            &[
                Some((1.0, Some(12.0))),
                Some((1.0, Some(10.0))),
                Some((1.0, Some(11.0))),
            ],
            Some(1),
        );
        check(
            &[Some((1.0, Some(10.0))), Some((1.0, Some(10.0))), None],
            Some(1),
        );
        check(&[Some((0.0, None)), Some((0.05, Some(99.0)))], Some(1));
    }
}
