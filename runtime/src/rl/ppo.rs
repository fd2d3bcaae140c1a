//! The PPO objective (Schulman et al. 2017) over a batch of states, and its gradient computed
//! over chunks of the batch in parallel.
//!
//! Per state `s` with taken action `a`: ratio `r = exp(log pi(a|s) - log pi_old(a|s))`,
//! policy loss `-min(r A, clip(r, 1-eps, 1+eps) A)`, value loss `(V(s) - R)^2` and entropy
//! bonus `H(pi(.|s))`; the loss is their mean over the batch, weighted
//! `policy + value_coef * value - entropy_coef * entropy`, plus `imitation` times the
//! imitation term where the states have labels ([`super::imitation`]).
//!
//! An update [`step`] clips the gradient to a global norm (`max_grad_norm`) and applies it
//! with Adam.
//!
//! Invariant: the batch is cut into chunks by a rule that reads only the data (consecutive
//! states up to an edge budget), each chunk is encoded and its forward and backward pass run
//! on one thread, and the chunk gradients are added to the total one by one in chunk order,
//! then scaled by the state count; so the gradient is bit-identical for a fixed batch whatever
//! the number of threads. Chunks run in windows of one per thread, so memory holds only the
//! chunks (and chunk gradients) in flight.

use std::sync::Arc;

use rayon::prelude::*;

use crate::graph::{ActionBatch, Batch};
use crate::model::Policy;
use crate::nn::{Adam, Gradients, Matrix, NnError, Tape, Var};

/// Bound on `|log r|` before the exponential: a ratio beyond `e^20` is clipped by the objective
/// anyway, and unbounded it overflows to infinity (and to NaN with a zero advantage).
const MAX_LOG_RATIO: f32 = 20.0;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpoConfig {
    /// The clipping ratio (paper: 0.2).
    pub clip: f32,
    pub value_coef: f32,
    /// Entropy regularization (paper: 0.01).
    pub entropy_coef: f32,
    /// The largest global norm a gradient keeps in a [`step`], a larger one being scaled down
    /// to it (0.5 by default, as in common PPO implementations); `None` leaves gradients as
    /// they are.
    pub max_grad_norm: Option<f32>,
    /// Weight of the imitation term ([`super::imitation`]): `-log` of the probability of the
    /// actions that start an optimal plan, summed over the states that have labels.
    #[serde(default)]
    pub imitation: f32,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            clip: 0.2,
            value_coef: 0.5,
            entropy_coef: 0.01,
            max_grad_norm: Some(0.5),
            imitation: 0.0,
        }
    }
}

/// What the rollouts say of each state of a chunk.
#[derive(Clone, Debug, Default)]
pub struct PpoTargets {
    /// Per state: the taken action, as an index into the chunk's [`ActionBatch`].
    pub taken: Vec<u32>,
    pub old_log_prob: Vec<f32>,
    pub advantage: Vec<f32>,
    pub returns: Vec<f32>,
    /// Per action of the chunk's [`ActionBatch`]: 1 where it starts an optimal plan from its
    /// state, else 0; empty when no state of the chunk has labels.
    pub optimal: Vec<f32>,
}

/// A chunk of a batch: its graphs, their actions and their targets.
#[derive(Clone, Debug)]
pub struct Chunk {
    pub batch: Batch,
    pub actions: ActionBatch,
    pub targets: PpoTargets,
}

/// Sums of the per-state loss terms over a batch (divide by the batch's states for means).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    pub loss: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// The imitation term, unweighted.
    pub imitation: f64,
    /// States whose ratio left the clip range.
    pub clipped: u64,
    /// Sum of `log pi_old - log pi` (an estimate of the KL divergence, times the states).
    pub approx_kl: f64,
    /// The most bytes one chunk's tape held after its forward pass (the backward pass's
    /// gradients come on top, in part in the buffers of the values it has passed).
    pub peak_tape_bytes: usize,
}

/// The gradient of the PPO loss (the batch mean) of all `chunks`, with the loss terms.
pub fn gradient(
    policy: &Policy,
    chunks: &[Chunk],
    config: &PpoConfig,
) -> Result<(Gradients, StepReport), NnError> {
    gradient_with(
        policy,
        chunks,
        |c| Ok(std::borrow::Cow::Borrowed(c)),
        config,
    )
}

/// [`gradient`] over chunks that `encode` builds from `items` on the thread that runs them,
/// so only the chunks in flight are ever in memory.
pub fn gradient_with<'c, I, E>(
    policy: &Policy,
    items: &'c [I],
    encode: E,
    config: &PpoConfig,
) -> Result<(Gradients, StepReport), NnError>
where
    I: Sync,
    E: Fn(&'c I) -> Result<std::borrow::Cow<'c, Chunk>, NnError> + Sync,
{
    let mut total = Gradients::zeros(&policy.params);
    let mut report = StepReport::default();
    let mut states = 0;
    for window in items.chunks(rayon::current_num_threads().max(1)) {
        let parts: Vec<Result<(Gradients, StepReport, usize), NnError>> = window
            .par_iter()
            .map(|item| {
                let chunk = encode(item)?;
                let (g, r) = chunk_gradient(policy, &chunk, config)?;
                Ok((g, r, chunk.batch.graphs))
            })
            .collect();
        for part in parts {
            let (g, r, n) = part?;
            total.add_assign(&g);
            states += n;
            report.loss += r.loss;
            report.policy_loss += r.policy_loss;
            report.value_loss += r.value_loss;
            report.entropy += r.entropy;
            report.imitation += r.imitation;
            report.clipped += r.clipped;
            report.approx_kl += r.approx_kl;
            report.peak_tape_bytes = report.peak_tape_bytes.max(r.peak_tape_bytes);
        }
    }
    total.scale(1.0 / states.max(1) as f32);
    Ok((total, report))
}

/// One update of `policy` by `adam` from `grads` (a [`gradient`]), first scaled down to the
/// global norm `config.max_grad_norm` if beyond it; returns the norm before clipping. A
/// `max_grad_norm` that is not a positive number, or gradients that are not finite, are
/// refused before anything changes.
pub fn step(
    policy: &mut Policy,
    adam: &mut Adam,
    mut grads: Gradients,
    config: &PpoConfig,
) -> Result<f32, NnError> {
    let norm = match config.max_grad_norm {
        None => grads.global_norm(),
        Some(max) if max > 0.0 && max.is_finite() => grads.clip_global_norm(max),
        Some(max) => {
            return Err(NnError::Argument {
                op: "ppo step",
                detail: format!("max_grad_norm must be a positive number, found {max}"),
            })
        }
    };
    adam.step(&mut policy.params, &grads)?;
    Ok(norm)
}

fn row(values: &[f32]) -> Matrix {
    Matrix::from_row_slice(1, values.len(), values)
}

/// The gradient of the chunk's summed (not averaged) per-state loss terms.
fn chunk_gradient(
    policy: &Policy,
    chunk: &Chunk,
    config: &PpoConfig,
) -> Result<(Gradients, StepReport), NnError> {
    let t = &chunk.targets;
    let n = chunk.batch.graphs;
    for (what, len) in [
        ("taken", t.taken.len()),
        ("old_log_prob", t.old_log_prob.len()),
        ("advantage", t.advantage.len()),
        ("returns", t.returns.len()),
    ] {
        if len != n {
            return Err(NnError::Argument {
                op: "ppo targets",
                detail: format!("{what} has {len} entries for {n} states"),
            });
        }
    }
    if let Some((i, &a)) = t
        .taken
        .iter()
        .enumerate()
        .find(|&(i, &a)| chunk.actions.state.get(a as usize) != Some(&(i as u32)))
    {
        return Err(NnError::Argument {
            op: "ppo targets",
            detail: format!("state {i}'s taken action {a} is not one of its applicable actions"),
        });
    }
    let mut tape = Tape::new(&policy.params);
    let out = policy.forward(&mut tape, &chunk.batch, &chunk.actions)?;
    let taken: Arc<[u32]> = t.taken.iter().copied().collect();
    let log_prob = tape.gather_cols(out.log_probs, taken)?;
    let old = tape.constant(row(&t.old_log_prob));
    let advantage = tape.constant(row(&t.advantage));
    let returns = tape.constant(row(&t.returns));
    let diff = tape.sub(log_prob, old)?;
    let bounded = tape.clamp(diff, -MAX_LOG_RATIO, MAX_LOG_RATIO)?;
    let ratio = tape.exp(bounded)?;
    let unclipped = tape.mul(ratio, advantage)?;
    let clipped_ratio = tape.clamp(ratio, 1.0 - config.clip, 1.0 + config.clip)?;
    let clipped = tape.mul(clipped_ratio, advantage)?;
    let surrogate = tape.minimum(unclipped, clipped)?;
    let policy_sum = tape.sum(surrogate)?;
    let policy_loss = tape.neg(policy_sum)?;
    let error = tape.sub(out.values, returns)?;
    let squared = tape.square(error)?;
    let value_loss = tape.sum(squared)?;
    let probs = tape.exp(out.log_probs)?;
    let plogp = tape.mul(probs, out.log_probs)?;
    let neg_entropy = tape.sum(plogp)?;
    let weighted_value = tape.scale(value_loss, config.value_coef)?;
    let weighted_entropy = tape.scale(neg_entropy, config.entropy_coef)?;
    let with_value = tape.add(policy_loss, weighted_value)?;
    let mut loss = tape.add(with_value, weighted_entropy)?;
    let mut imitation = None;
    if config.imitation != 0.0 && !t.optimal.is_empty() {
        let term = imitation_term(&mut tape, chunk, probs)?;
        let weighted = tape.scale(term, config.imitation)?;
        loss = tape.add(loss, weighted)?;
        imitation = Some(term);
    }
    let scalar = |v| f64::from(tape.value(v)[(0, 0)]);
    let ratios = tape.value(ratio);
    let report = StepReport {
        loss: scalar(loss),
        policy_loss: scalar(policy_loss),
        value_loss: scalar(value_loss),
        entropy: -scalar(neg_entropy),
        imitation: imitation.map_or(0.0, scalar),
        clipped: ratios
            .iter()
            .filter(|&&r| (r - 1.0).abs() > config.clip)
            .count() as u64,
        approx_kl: t
            .old_log_prob
            .iter()
            .zip(tape.value(log_prob).iter())
            .map(|(&o, &l)| f64::from(o - l))
            .sum(),
        peak_tape_bytes: tape.bytes(),
    };
    let grads = tape.backward(loss)?;
    Ok((grads, report))
}

/// The imitation term of `chunk` from its actions' probabilities `probs`: the sum over its
/// states with labels of `-log` of the probability of their optimal actions together.
fn imitation_term(tape: &mut Tape, chunk: &Chunk, probs: Var) -> Result<Var, NnError> {
    let optimal = &chunk.targets.optimal;
    let (n, actions) = (chunk.batch.graphs, chunk.actions.actions);
    if optimal.len() != actions {
        return Err(NnError::Argument {
            op: "ppo targets",
            detail: format!(
                "optimal has {} entries for {actions} actions",
                optimal.len()
            ),
        });
    }
    let mut labelled = vec![0.0; n];
    for (&o, &s) in optimal.iter().zip(chunk.actions.state.iter()) {
        if o > 0.0 {
            labelled[s as usize] = 1.0;
        }
    }
    let mask = tape.constant(row(optimal));
    let chosen = tape.mul(probs, mask)?;
    let per_state = tape.segment_sum(chosen, chunk.actions.state.clone(), n)?;
    let floored = tape.clamp(per_state, MIN_OPTIMAL_PROBABILITY, 1.0)?;
    let log = tape.log(floored)?;
    let weights = tape.constant(row(&labelled));
    let weighted = tape.mul(log, weights)?;
    let sum = tape.sum(weighted)?;
    tape.neg(sum)
}

/// Floor of the optimal actions' probability before its logarithm: the unlabelled states'
/// zero, and no labelled state's in float32 practice.
const MIN_OPTIMAL_PROBABILITY: f32 = 1e-30;

/// Cuts `edges` (per state, in batch order) into consecutive chunks of at most `max_edges`
/// edges and `max_states` states each (a state with more edges is a chunk of its own),
/// each as long as both allow: the chunks of a gradient, a function of the states alone,
/// whatever the thread count. Without a binding edge budget they are runs of `max_states`.
pub fn gradient_chunks(
    edges: &[usize],
    max_edges: usize,
    max_states: usize,
) -> Vec<std::ops::Range<usize>> {
    let max_states = max_states.max(1);
    let mut out = Vec::new();
    let (mut start, mut sum) = (0, 0usize);
    for (i, &e) in edges.iter().enumerate() {
        if i > start && (i - start == max_states || sum.saturating_add(e) > max_edges) {
            out.push(start..i);
            start = i;
            sum = 0;
        }
        sum = sum.saturating_add(e);
    }
    if start < edges.len() {
        out.push(start..edges.len());
    }
    out
}

/// Cuts `edges` (per state, in batch order) into consecutive chunks of at most `max_edges`
/// edges each (a state with more is a chunk of its own).
pub fn chunk_ranges(edges: &[usize], max_edges: usize) -> Vec<std::ops::Range<usize>> {
    gradient_chunks(edges, max_edges, usize::MAX)
}
