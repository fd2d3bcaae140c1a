//! One episode played by a policy: each state encoded as its goal-aware graph, the network's
//! action distribution and value read off one forward pass, an action sampled from it (or the
//! most probable one, for greedy evaluation) and applied in the [`Environment`].
//!
//! Invariant: an episode is a function of the policy, the task and `seed` alone: step `t`
//! draws from the stream `(seed, t)`, so episodes run on any thread give the same
//! trajectory.

use crate::budget::{Budget, Exhausted};
use crate::graph::{ActionBatch, ActionLayout, ActionRef, Batch, FeatureLayout, ProblemGraph};
use crate::model::Policy;
use crate::nn::{NnError, SplitMix64, Tape};
use crate::task::{ActionId, Task};

use super::env::{Ending, EnvError, Environment};

/// How an action is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Drawn from the policy's distribution, step `t` from the stream `(seed, t)`.
    Sample { seed: u64 },
    /// The most probable (the first of equals).
    Greedy,
}

/// One step of an episode, as PPO needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub state: Vec<u64>,
    /// The applicable actions, in the task's order.
    pub actions: Vec<ActionId>,
    /// Index of the action taken in `actions`.
    pub taken: usize,
    /// `log pi(taken | state)` when it was taken.
    pub log_prob: f32,
    /// `V(state)`.
    pub value: f32,
    pub reward: f32,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub steps: Vec<Step>,
    pub ending: Ending,
    /// The undiscounted return.
    pub total: f32,
    /// `V` of the state after the last step when the step limit cut the episode off (the
    /// bootstrap of its advantages), `None` when it ended by itself.
    pub bootstrap: Option<f32>,
}

#[derive(Debug, thiserror::Error)]
pub enum RolloutError {
    #[error(transparent)]
    Nn(#[from] NnError),
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error("episode stopped after {steps} steps: {exhausted}")]
    Budget { steps: usize, exhausted: Exhausted },
}

/// What a policy reads of a task: its layouts and the problem's static graph.
pub struct Inputs<'a> {
    pub task: &'a Task,
    pub layout: &'a FeatureLayout,
    pub actions: &'a ActionLayout,
    pub graph: &'a ProblemGraph,
}

/// The policy's log-probabilities of `actions` in `state`, and the state's value.
pub fn evaluate(
    policy: &Policy,
    inputs: &Inputs<'_>,
    state: &[u64],
    actions: &[ActionId],
) -> Result<(Vec<f32>, f32), NnError> {
    let graph = inputs
        .graph
        .encode(inputs.layout, inputs.task.true_atoms(state));
    let batch = Batch::new(&[&graph], inputs.layout.widths());
    let refs: Vec<ActionRef> = actions
        .iter()
        .map(|&a| ActionRef::of_task(inputs.task, a))
        .collect();
    let action_batch = ActionBatch::new(inputs.actions, &batch, &[refs.as_slice()]);
    let mut tape = Tape::new(&policy.params);
    let out = policy.forward(&mut tape, &batch, &action_batch)?;
    let log_probs = tape.value(out.log_probs).iter().copied().collect();
    let value = tape.value(out.values).iter().copied().next().unwrap_or(0.0);
    Ok((log_probs, value))
}

/// Plays one episode of `env` with `policy`, checking `budget` before every step.
pub fn rollout(
    policy: &Policy,
    inputs: &Inputs<'_>,
    env: &Environment<'_>,
    choice: Choice,
    budget: &Budget,
) -> Result<Trajectory, RolloutError> {
    let mut episode = env.reset();
    let mut steps = Vec::new();
    while episode.ending.is_none() {
        budget.check().map_err(|exhausted| RolloutError::Budget {
            steps: steps.len(),
            exhausted,
        })?;
        let (log_probs, value) = evaluate(policy, inputs, &episode.state, &episode.actions)?;
        let taken = match choice {
            Choice::Greedy => most_probable(&log_probs),
            Choice::Sample { seed } => {
                let mut rng = SplitMix64::with_stream(seed, steps.len() as u64);
                draw(&log_probs, rng.next_f32())
            }
        };
        let state = episode.state.clone();
        let actions = episode.actions.clone();
        let transition = env.step(&mut episode, actions[taken])?;
        steps.push(Step {
            state,
            actions,
            taken,
            log_prob: log_probs[taken],
            value,
            reward: transition.reward,
        });
    }
    let ending = episode.ending.unwrap_or(Ending::StepLimit);
    let bootstrap = match ending {
        Ending::StepLimit => Some(evaluate(policy, inputs, &episode.state, &episode.actions)?.1),
        Ending::Goal | Ending::DeadEnd => None,
    };
    Ok(Trajectory {
        steps,
        ending,
        total: episode.total,
        bootstrap,
    })
}

fn most_probable(log_probs: &[f32]) -> usize {
    let mut best = 0;
    for (i, &p) in log_probs.iter().enumerate() {
        if p > log_probs[best] {
            best = i;
        }
    }
    best
}

/// The index whose cumulative probability first exceeds `u` in `[0, 1)` (the last one when
/// rounding leaves the sum below `u`).
fn draw(log_probs: &[f32], u: f32) -> usize {
    let mut cumulative = 0.0;
    for (i, &p) in log_probs.iter().enumerate() {
        cumulative += p.exp();
        if u < cumulative {
            return i;
        }
    }
    log_probs.len().saturating_sub(1)
}

#[cfg(test)]
mod tests;
