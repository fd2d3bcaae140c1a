//! One PPO update from an iteration's episodes: advantages by GAE and normalized over the
//! iteration, then up to `max_gradient_steps` steps of the clipped objective, each over a
//! minibatch of `batch` states, stopping early once the approximate KL divergence from the
//! policy that played the episodes exceeds `target_kl` on the minibatch about to be stepped
//! on (the paper: 20 steps, 0.01). The minibatches are the iteration's states shuffled, cut
//! in turn, and shuffled again once they run out (epochs, as in Schulman et al.'s PPO).
//!
//! Rationale: minibatches, because a gradient step over every state of an iteration costs a
//! pass over all of them: with a thousand states an iteration and twenty steps, most of
//! training's time went into twenty full passes for twenty Adam steps.
//!
//! Invariant: the update is a function of the episodes, the policy and `seed`, whatever the
//! thread count: the shuffles are drawn from `(seed, epoch)`, a minibatch is cut into chunks
//! of at most `chunk_states` states and `chunk_edges` edges in its order and the chunks'
//! gradients summed in that order ([`super::ppo::gradient_with`]).
//!
//! Rationale: the edge budget bounds a chunk's tape whatever the problems' size. With 32
//! states a chunk and no budget, a minibatch of 200 droneworld_simple 20x20 states at hidden
//! 512 (`gasp bench memory` without `--chunk-edges`) peaked at 1.76 GB resident on 2
//! threads; with 16,384 edges a chunk, at 0.85 GB (2026-12-24).
//!
//! Rationale: a chunk's tape draws its buffers from those the worker's previous tape left
//! (see [`crate::nn::Tape`]), so after the first chunks an update's gradient steps allocate
//! almost nothing; the update frees its workers' buffers when it ends, so the rollouts that
//! follow do not run beside a tape's worth of idle memory per worker.

use std::borrow::Cow;

use crate::graph::{ActionBatch, ActionRef, Batch};
use crate::model::Policy;
use crate::nn::{Adam, NnError, SplitMix64, Tape};

use super::gae::advantages;
use super::ppo::{gradient_chunks, gradient_with, step, Chunk, PpoConfig, PpoTargets};
use super::rollout::{Inputs, Trajectory};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateConfig {
    pub ppo: PpoConfig,
    pub gamma: f32,
    pub gae_lambda: f32,
    pub max_gradient_steps: usize,
    pub target_kl: f32,
    /// States a gradient step's minibatch holds (all of the iteration's when fewer).
    pub batch: usize,
    /// States a chunk holds at most (the unit of parallel work).
    pub chunk_states: usize,
    /// Edges a chunk's states have at most, counted by their problems' state-independent
    /// graphs (a state with more is a chunk of its own).
    pub chunk_edges: usize,
    /// Seed of the minibatches' shuffles.
    pub seed: u64,
}

impl Default for UpdateConfig {
    fn default() -> UpdateConfig {
        UpdateConfig {
            ppo: PpoConfig::default(),
            gamma: 0.99,
            gae_lambda: 0.95,
            max_gradient_steps: 20,
            target_kl: 0.01,
            batch: 200,
            chunk_states: 32,
            chunk_edges: 16384,
            seed: 0,
        }
    }
}

/// What an update did, as means over its states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateReport {
    pub states: usize,
    pub gradient_steps: usize,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// The imitation term ([`super::imitation`]), unweighted.
    pub imitation: f64,
    /// The approximate KL divergence at the last gradient pass.
    pub approx_kl: f64,
    /// The gradient's global norm at the first step, before clipping.
    pub grad_norm: f32,
}

/// One state of the update: the problem it is of and its step's targets.
#[derive(Clone, Copy)]
struct Sample<'a> {
    inputs: &'a Inputs<'a>,
    episode: usize,
    step: usize,
    advantage: f32,
    returns: f32,
}

/// Updates `policy` from `episodes`, each played on the problem of its `Inputs`.
pub fn update(
    policy: &mut Policy,
    adam: &mut Adam,
    episodes: &[(&Inputs<'_>, &Trajectory)],
    config: &UpdateConfig,
) -> Result<UpdateReport, NnError> {
    let mut samples = Vec::new();
    for (e, (inputs, t)) in episodes.iter().enumerate() {
        let steps: Vec<(f32, f32)> = t.steps.iter().map(|s| (s.reward, s.value)).collect();
        let (adv, ret) = advantages(&steps, t.bootstrap, config.gamma, config.gae_lambda);
        for (i, (advantage, returns)) in adv.into_iter().zip(ret).enumerate() {
            samples.push(Sample {
                inputs,
                episode: e,
                step: i,
                advantage,
                returns,
            });
        }
    }
    let n = samples.len();
    let mut report = UpdateReport {
        states: n,
        ..UpdateReport::default()
    };
    if n == 0 {
        return Ok(report);
    }
    let mean = samples.iter().map(|s| f64::from(s.advantage)).sum::<f64>() / n as f64;
    let var = samples
        .iter()
        .map(|s| (f64::from(s.advantage) - mean).powi(2))
        .sum::<f64>()
        / n as f64;
    let scale = 1.0 / (var.sqrt() + 1e-8);
    for s in &mut samples {
        s.advantage = ((f64::from(s.advantage) - mean) * scale) as f32;
    }
    let mut batches = Minibatches::new(n, config.batch, config.seed);
    for k in 0..config.max_gradient_steps {
        let minibatch: Vec<Sample<'_>> = batches.next_batch().iter().map(|&i| samples[i]).collect();
        let edges: Vec<usize> = minibatch
            .iter()
            .map(|s| s.inputs.graph.base().edges())
            .collect();
        let groups: Vec<&[Sample<'_>]> =
            gradient_chunks(&edges, config.chunk_edges, config.chunk_states)
                .into_iter()
                .map(|range| &minibatch[range])
                .collect();
        let encode = |group: &&[Sample<'_>]| -> Result<Cow<'_, Chunk>, NnError> {
            Ok(Cow::Owned(chunk(group, episodes)))
        };
        let (grads, r) = gradient_with(policy, &groups, encode, &config.ppo)?;
        let states = minibatch.len() as f64;
        report.policy_loss = r.policy_loss / states;
        report.value_loss = r.value_loss / states;
        report.entropy = r.entropy / states;
        report.imitation = r.imitation / states;
        report.approx_kl = r.approx_kl / states;
        if k > 0 && report.approx_kl > f64::from(config.target_kl) {
            break;
        }
        let norm = step(policy, adam, grads, &config.ppo)?;
        if k == 0 {
            report.grad_norm = norm;
        }
        report.gradient_steps += 1;
    }
    rayon::broadcast(|_| Tape::release_buffers());
    Ok(report)
}

/// The indices of an update's minibatches: `0..n` shuffled by `(seed, epoch)`, cut into
/// runs of `batch` (the last of an epoch shorter), a new shuffle once an epoch is used up.
struct Minibatches {
    n: usize,
    batch: usize,
    seed: u64,
    epoch: u64,
    order: Vec<usize>,
    at: usize,
}

impl Minibatches {
    fn new(n: usize, batch: usize, seed: u64) -> Minibatches {
        Minibatches {
            n,
            batch: batch.clamp(1, n.max(1)),
            seed,
            epoch: 0,
            order: Vec::new(),
            at: n,
        }
    }

    fn next_batch(&mut self) -> &[usize] {
        if self.at >= self.n {
            self.order = (0..self.n).collect();
            let mut rng = SplitMix64::with_stream(self.seed, self.epoch);
            for i in (1..self.n).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                self.order.swap(i, j);
            }
            self.epoch += 1;
            self.at = 0;
        }
        let start = self.at;
        self.at = (start + self.batch).min(self.n);
        &self.order[start..self.at]
    }
}

/// The chunk of `group`'s states: their graphs, applicable actions and targets.
fn chunk(group: &[Sample<'_>], episodes: &[(&Inputs<'_>, &Trajectory)]) -> Chunk {
    let steps: Vec<_> = group
        .iter()
        .map(|s| &episodes[s.episode].1.steps[s.step])
        .collect();
    let graphs: Vec<_> = group
        .iter()
        .zip(&steps)
        .map(|(s, step)| {
            let i = s.inputs;
            i.graph.encode(i.layout, i.task.true_atoms(&step.state))
        })
        .collect();
    let refs: Vec<&_> = graphs.iter().collect();
    let layout = group[0].inputs.layout;
    let batch = Batch::new(&refs, layout.widths());
    let lists: Vec<Vec<ActionRef>> = group
        .iter()
        .zip(&steps)
        .map(|(s, step)| {
            step.actions
                .iter()
                .map(|&a| ActionRef::of_task(s.inputs.task, a))
                .collect()
        })
        .collect();
    let slices: Vec<&[ActionRef]> = lists.iter().map(Vec::as_slice).collect();
    let actions = ActionBatch::new(group[0].inputs.actions, &batch, &slices);
    let mut targets = PpoTargets::default();
    let mut first = 0u32;
    let labelled = steps.iter().any(|s| !s.optimal.is_empty());
    for (s, step) in group.iter().zip(&steps) {
        targets.taken.push(first + step.taken as u32);
        targets.old_log_prob.push(step.log_prob);
        targets.advantage.push(s.advantage);
        targets.returns.push(s.returns);
        if labelled {
            let optimal = |i: usize| step.optimal.get(i).is_some_and(|&o| o);
            targets
                .optimal
                .extend((0..step.actions.len()).map(|i| f32::from(u8::from(optimal(i)))));
        }
        first += step.actions.len() as u32;
    }
    Chunk {
        batch,
        actions,
        targets,
    }
}

#[cfg(test)]
mod tests;
