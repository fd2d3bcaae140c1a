//! Training iterations: each draws its episodes' problems from a [`ProblemSource`] at the
//! sizes the [`Schedule`] gives, plays them with the current policy in parallel, updates the
//! policy by PPO from all of them, and records their outcomes in the schedule.
//!
//! Invariant: an iteration is a function of the trainer's state (policy, optimizer,
//! schedule, iteration number) and the configuration's seed: episode `e` of iteration `i`
//! plays the problem drawn by seed `(seed, i, e)` and samples its actions from the same
//! stream, the episodes run in parallel but are collected in order, and the update sums its
//! gradients in episode order. The thread count changes nothing but the time.

use std::time::Instant;

use gasp_compiler::{Domain, Problem};
use rayon::prelude::*;

use crate::budget::{bytes_text, Budget};
use crate::graph::{ActionLayout, FeatureLayout, GraphError, ProblemGraph, SpatialConfig};
use crate::model::{InputWidths, ModelConfig, Policy};
use crate::nn::{Adam, NnError, ParamStore, SplitMix64};
use crate::task::{GroundError, Task};

use super::config::TrainConfig;
use super::curriculum::Schedule;
use super::env::{Ending, EnvConfig, EnvError, Environment};
use super::imitation::GoalDistances;
use super::ppo::PpoConfig;
use super::rollout::{rollouts, Choice, Game, Inputs, RolloutError, Trajectory};
use super::source::ProblemSource;
use super::update::{update, UpdateConfig, UpdateReport};

#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    #[error("problem of size {size} (seed {seed}): {source}")]
    Source {
        size: usize,
        seed: u64,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error(transparent)]
    Ground(#[from] GroundError),
    #[error(transparent)]
    Graph(#[from] GraphError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error("{0}")]
    Config(String),
    #[error("training stopped: {0}")]
    Budget(crate::budget::Exhausted),
    #[error(
        "{what} need {}, more than the memory limit of {} leaves",
        needed.map_or("more bytes than 64 bits count".into(), |b| format!("at least {}", bytes_text(b))),
        bytes_text(*limit)
    )]
    Memory {
        what: String,
        /// `None` when the count overflows.
        needed: Option<u64>,
        limit: u64,
    },
}

impl From<RolloutError> for TrainError {
    fn from(e: RolloutError) -> TrainError {
        match e {
            RolloutError::Nn(e) => TrainError::Nn(e),
            RolloutError::Env(e) => TrainError::Env(e),
            RolloutError::Budget { exhausted, .. } => TrainError::Budget(exhausted),
        }
    }
}

/// The first seed of the problems evaluations draw: training draws only seeds below it, so no
/// evaluation problem is ever one trained on.
pub const EVALUATION_SEEDS: u64 = 1 << 63;

/// States a chunk of an update's minibatch holds: the unit of parallel work, fixed so that
/// the gradient's summation order never depends on the thread count.
const CHUNK_STATES: usize = 32;

/// Edges a chunk's states have at most: its tape's bound on large problems (see
/// [`super::update`]).
pub const CHUNK_EDGES: usize = 16384;

/// Keeps the minibatches' shuffles apart from the episodes' streams of the same seed.
const MINIBATCH_STREAM: u64 = 0x6d69_6e69_6261_7463;

/// Bytes an iteration holds for each of its episodes at the least, before the episode's
/// problem is generated: its draw, the played problem, its environment, inputs and game, the
/// trajectory and its place in the update.
const EPISODE_BYTES: u64 = (size_of::<(usize, u64)>()
    + size_of::<Played>()
    + size_of::<(&Played, Choice)>()
    + size_of::<Environment<'static>>()
    + 2 * size_of::<Inputs<'static>>()
    + size_of::<Game<'static>>()
    + size_of::<Trajectory>()
    + size_of::<(&Inputs<'static>, &Trajectory)>()
    + size_of::<bool>()) as u64;

/// Copies of the parameters and of Adam's two moments a run holds while it writes a
/// checkpoint: the live ones, the state cloned, its row-major bytes and the serialized file.
const CHECKPOINT_COPIES: u64 = 4;

/// Refuses a run whose model or episodes could not fit `budget`, naming the value, before
/// any of it is allocated.
fn check_memory(
    config: &TrainConfig,
    model: &ModelConfig,
    widths: InputWidths,
    budget: &Budget,
) -> Result<(), TrainError> {
    let Some(limit) = budget.max_bytes else {
        return Ok(());
    };
    let refuse = |what: String, needed: Option<u64>| match needed {
        Some(bytes) if budget.check_memory(bytes).is_ok() => Ok(()),
        _ => Err(TrainError::Memory {
            what,
            needed,
            limit,
        }),
    };
    let parameters = model.parameter_bytes(widths)?;
    let m = &config.model;
    refuse(
        format!(
            "model.hidden = {} ({} blocks of {} layers): its {} parameters, with Adam's two \
             moments, {CHECKPOINT_COPIES} times over while a checkpoint is written,",
            m.hidden,
            m.blocks,
            m.mlp_layers,
            parameters / 4
        ),
        parameters.checked_mul(3 * CHECKPOINT_COPIES),
    )?;
    let (key, whose, episodes) = if config.eval.problems > config.episodes {
        ("eval.problems", "an evaluation's", config.eval.problems)
    } else {
        ("episodes", "an iteration's", config.episodes)
    };
    refuse(
        format!(
            "{key} = {episodes}: {whose} episodes, {EPISODE_BYTES} bytes each before their \
             problems are generated,"
        ),
        (episodes as u64).checked_mul(EPISODE_BYTES),
    )
}

/// What one iteration did.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationReport {
    pub iteration: u64,
    /// The smallest and largest size its episodes had.
    pub sizes: (usize, usize),
    pub episodes: usize,
    pub successes: usize,
    pub mean_return: f64,
    /// Steps taken in all its episodes.
    pub env_steps: usize,
    pub update: UpdateReport,
    pub wall_s: f64,
}

/// A problem as an episode plays it: grounded, and its static graph built.
pub struct Played {
    pub problem: Problem,
    pub task: Task,
    pub graph: ProblemGraph,
}

/// What a run trains on: the domain, where its problems come from, and how the policy reads
/// them.
pub struct Setting<'a, S> {
    pub source: &'a S,
    pub domain: &'a Domain,
    /// The domain's grid sidecar, if it has one.
    pub spatial: Option<&'a SpatialConfig>,
    pub layout: &'a FeatureLayout,
    pub actions: &'a ActionLayout,
    /// Limits for grounding each episode's problem and playing it.
    pub budget: Budget,
}

/// Everything a run's next iterations depend on besides its configuration and setting: what a
/// checkpoint must hold for a resumed run to continue exactly as the uninterrupted one.
#[derive(Clone)]
pub struct TrainerState {
    pub params: ParamStore,
    pub adam: Adam,
    pub schedule: Schedule,
    pub iteration: u64,
}

impl<S: ProblemSource> Setting<'_, S> {
    /// The problem of `size` drawn by `seed`, ready to be played.
    pub fn play(&self, size: usize, seed: u64) -> Result<Played, TrainError> {
        let problem = self
            .source
            .problem(size, seed)
            .map_err(|e| TrainError::Source {
                size,
                seed,
                source: Box::new(e),
            })?;
        let task = Task::ground_within(self.domain, &problem, &self.budget)?;
        let graph = ProblemGraph::new(self.layout, self.domain, &problem)?;
        Ok(Played {
            problem,
            task,
            graph,
        })
    }

    /// What `policy` reads of `played`.
    pub fn inputs<'p>(&'p self, played: &'p Played) -> Inputs<'p> {
        Inputs {
            task: &played.task,
            layout: self.layout,
            actions: self.actions,
            graph: &played.graph,
        }
    }

    /// An episode of each played problem of `games` by `policy`, its actions chosen by its
    /// choice, played in lock-step batches ([`rollouts`]); the trajectories in order.
    pub fn episodes(
        &self,
        policy: &Policy,
        games: &[(&Played, Choice)],
        env: EnvConfig,
    ) -> Result<Vec<Trajectory>, TrainError> {
        let environments: Vec<Environment<'_>> = games
            .iter()
            .map(|(p, _)| Environment::new(&p.task, &p.problem, self.spatial, env))
            .collect::<Result<_, _>>()?;
        let inputs: Vec<Inputs<'_>> = games.iter().map(|(p, _)| self.inputs(p)).collect();
        let games: Vec<Game<'_>> = games
            .iter()
            .zip(&inputs)
            .zip(&environments)
            .map(|((&(_, choice), inputs), env)| Game {
                inputs,
                env,
                choice,
            })
            .collect();
        Ok(rollouts(policy, &games, &self.budget)?)
    }
}

/// The state of a training run.
pub struct Trainer<'a, S: ProblemSource> {
    pub config: TrainConfig,
    pub policy: Policy,
    pub adam: Adam,
    pub schedule: Schedule,
    /// Iterations done.
    pub iteration: u64,
    setting: Setting<'a, S>,
}

impl<'a, S: ProblemSource> Trainer<'a, S> {
    /// A run at its start: a new policy of the configuration's model, a new optimizer.
    pub fn new(config: TrainConfig, setting: Setting<'a, S>) -> Result<Trainer<'a, S>, TrainError> {
        config.validate().map_err(TrainError::Config)?;
        let widths = InputWidths::of(setting.layout, setting.actions);
        let model = config.model(setting.layout.is_spatial());
        check_memory(&config, &model, widths, &setting.budget)?;
        let schedule = config
            .schedule()
            .map_err(|e| TrainError::Config(e.to_string()))?;
        let policy = Policy::new(model, setting.layout, setting.actions)?;
        let adam = Adam::new(config.adam(), &policy.params);
        Ok(Trainer {
            config,
            policy,
            adam,
            schedule,
            iteration: 0,
            setting,
        })
    }

    /// The run's state now.
    pub fn state(&self) -> TrainerState {
        TrainerState {
            params: self.policy.params.clone(),
            adam: self.adam.clone(),
            schedule: self.schedule,
            iteration: self.iteration,
        }
    }

    /// A run continued from `state` (taken from a run of the same configuration).
    pub fn resume(
        config: TrainConfig,
        setting: Setting<'a, S>,
        state: TrainerState,
    ) -> Result<Trainer<'a, S>, TrainError> {
        let mut trainer = Trainer::new(config, setting)?;
        let shapes = |p: &ParamStore| -> Vec<(usize, usize)> {
            p.ids().map(|id| p.value(id).shape()).collect()
        };
        if shapes(&state.params) != shapes(&trainer.policy.params) {
            return Err(TrainError::Config(
                "the saved parameters do not fit the configuration's model".into(),
            ));
        }
        trainer.policy.params = state.params;
        trainer.adam = state.adam;
        trainer.schedule = state.schedule;
        trainer.iteration = state.iteration;
        Ok(trainer)
    }

    /// The seed of episode `episode` of iteration `iteration`: below [`EVALUATION_SEEDS`].
    pub fn episode_seed(&self, iteration: u64, episode: u64) -> u64 {
        let stream = iteration.wrapping_mul(0x1_0000_0000) ^ episode;
        SplitMix64::with_stream(self.config.seed, stream).next_u64() & (EVALUATION_SEEDS - 1)
    }

    fn update_config(&self) -> UpdateConfig {
        let p = &self.config.ppo;
        UpdateConfig {
            ppo: PpoConfig {
                clip: p.clip,
                value_coef: p.value_coef,
                entropy_coef: p.entropy_coef,
                max_grad_norm: (p.max_grad_norm > 0.0).then_some(p.max_grad_norm),
                imitation: p.imitation,
            },
            gamma: p.gamma,
            gae_lambda: p.gae_lambda,
            max_gradient_steps: p.max_gradient_steps,
            target_kl: p.target_kl,
            batch: p.batch,
            chunk_states: CHUNK_STATES,
            chunk_edges: CHUNK_EDGES,
            seed: SplitMix64::with_stream(self.config.seed ^ MINIBATCH_STREAM, self.iteration)
                .next_u64(),
        }
    }

    /// Runs the next iteration.
    pub fn iteration(&mut self) -> Result<IterationReport, TrainError> {
        let start = Instant::now();
        let i = self.iteration;
        self.adam.set_lr(self.config.learning_rate_at(i));
        let mut draws: Vec<(usize, u64)> = Vec::new();
        draws.try_reserve_exact(self.config.episodes).map_err(|e| {
            TrainError::Config(format!(
                "episodes = {}: an iteration's draws cannot be held: {e}",
                self.config.episodes
            ))
        })?;
        draws.extend(
            (0..self.config.episodes as u64)
                .map(|e| (self.schedule.size(i, e), self.episode_seed(i, e))),
        );
        let played: Vec<Played> = draws
            .par_iter()
            .map(|&(size, seed)| self.setting.play(size, seed))
            .collect::<Result<_, _>>()?;
        let games: Vec<(&Played, Choice)> = played
            .iter()
            .zip(&draws)
            .map(|(p, &(_, seed))| (p, Choice::Sample { seed }))
            .collect();
        let mut trajectories = self
            .setting
            .episodes(&self.policy, &games, self.config.env())?;
        if self.config.ppo.imitation != 0.0 {
            let limit = self.config.ppo.imitation_states;
            played
                .par_iter()
                .zip(&mut trajectories)
                .for_each(|(p, t)| label(&p.task, limit, t));
        }
        let inputs: Vec<Inputs<'_>> = played.iter().map(|p| self.setting.inputs(p)).collect();
        let pairs: Vec<(&Inputs<'_>, &Trajectory)> = inputs.iter().zip(&trajectories).collect();
        let config = self.update_config();
        let report = update(&mut self.policy, &mut self.adam, &pairs, &config)?;
        let successes: Vec<bool> = trajectories
            .iter()
            .map(|t| t.ending == Ending::Goal)
            .collect();
        let current = self.schedule.current();
        self.schedule.record(
            draws
                .iter()
                .zip(&successes)
                .filter(|&(&(size, _), _)| size == current)
                .map(|(_, &success)| success),
        );
        self.iteration += 1;
        let sizes = draws.iter().map(|d| d.0);
        Ok(IterationReport {
            iteration: i,
            sizes: (sizes.clone().min().unwrap_or(0), sizes.max().unwrap_or(0)),
            episodes: trajectories.len(),
            successes: successes.iter().filter(|&&s| s).count(),
            mean_return: trajectories.iter().map(|t| f64::from(t.total)).sum::<f64>()
                / trajectories.len().max(1) as f64,
            env_steps: trajectories.iter().map(|t| t.steps.len()).sum(),
            update: report,
            wall_s: start.elapsed().as_secs_f64(),
        })
    }

    /// Greedy episodes ([`Choice::Fresh`]) of the current policy on `problems` problems of
    /// `size`, drawn by seeds of their own (`evaluation_seed` and up): `(successes, mean
    /// return, mean plan length of the successes)`.
    pub fn evaluate(
        &self,
        size: usize,
        problems: usize,
        evaluation_seed: u64,
    ) -> Result<(usize, f64, f64), TrainError> {
        let played: Vec<Played> = (0..problems as u64)
            .into_par_iter()
            .map(|k| self.setting.play(size, evaluation_seed.wrapping_add(k)))
            .collect::<Result<_, _>>()?;
        let games: Vec<(&Played, Choice)> = played.iter().map(|p| (p, Choice::Fresh)).collect();
        let results = self
            .setting
            .episodes(&self.policy, &games, self.config.env())?;
        let solved: Vec<&Trajectory> = results
            .iter()
            .filter(|t| t.ending == Ending::Goal)
            .collect();
        let mean_return =
            results.iter().map(|t| f64::from(t.total)).sum::<f64>() / problems.max(1) as f64;
        let mean_length =
            solved.iter().map(|t| t.steps.len() as f64).sum::<f64>() / solved.len().max(1) as f64;
        Ok((solved.len(), mean_return, mean_length))
    }
}

/// Labels the steps of `trajectory` with the actions that start an optimal plan from their
/// states, if `task` has at most `max_states` reachable states.
fn label(task: &Task, max_states: usize, trajectory: &mut Trajectory) {
    if let Some(distances) = GoalDistances::new(task, max_states) {
        for step in &mut trajectory.steps {
            step.optimal = distances.optimal(task, &step.state, &step.actions);
        }
    }
}

#[cfg(test)]
mod tests;
