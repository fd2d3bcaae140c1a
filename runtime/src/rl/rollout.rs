//! Episodes played by a policy, many at once in lock-step: each step encodes the state of
//! every episode in flight as its goal-aware graph, reads the network's action distributions
//! and values off one inference pass over all of them as one batch ([`Policy::infer`]), and
//! applies in each [`Environment`] an action sampled from its distribution (or the most
//! probable one, for greedy evaluation). An episode the step limit cut off is evaluated once
//! more, in the next step's batch, for the value that bootstraps its advantages.
//!
//! Invariant: an episode is a function of the policy, the task and `seed` alone: step `t`
//! draws from the stream `(seed, t)`, and a state's outputs do not depend on the other states
//! of its batch ([`crate::nn::Workspace`]), so an episode played among others is the episode
//! played alone, whatever the thread count. The batches are a function of the episodes too:
//! [`rollouts`] cuts its episodes into chunks by their count and their problems' sizes
//! ([`LOCKSTEP_EPISODES`], [`LOCKSTEP_NODES`]; a chunk is the unit of parallel work, with a
//! workspace of its own), and an episode leaves its chunk's batch when it ends.
//!
//! Rationale: one pass over many states instead of one pass per state spreads a pass's fixed
//! costs (its thirty-odd ops, the kernels' packing of the weights, the products over a few
//! globals) over all of them, and the inference pass allocates and clears nothing once its
//! workspace is warm, where the tape then allocated and cleared every op's output. Measured
//! (`gasp bench rollout --episodes 64 --hidden 64 --threads 2`; before: a tape forward pass
//! per step, an episode per parallel task): the two cores were shared with other training
//! runs, so the comparison is the environment steps per CPU-second of the whole command, the
//! best of 8 runs of each binary, interleaved:
//!
//! | domain            | grid  | before | after  |
//! |-------------------|-------|--------|--------|
//! | droneworld_simple | 5x5   | 8,556  | 15,211 |
//! | droneworld_simple | 15x15 | 1,592  | 1,889  |
//! | droneworld_simple | 30x30 | 370    | 442    | (best of 2)
//! | droneworld_scan   | 5x5   | 7,709  | 11,747 |
//! | droneworld_scan   | 15x15 | 1,347  | 1,586  |
//!
//! In the quietest of those runs, steps per second of wall time: droneworld_simple 5x5 15.0k
//! before and 26.6k after, droneworld_scan 5x5 15.3k and 24.3k, droneworld_scan 15x15 2.48k
//! and 3.34k.
//!
//! Where the time goes now (`perf`, one thread): at 15x15 the inference pass is 94% of it and
//! its products 70% (matrixmultiply's kernel 52%, its packing of the operands 17%), the
//! gathers and segment sums most of the rest; encoding the states and building the batches is
//! under 4% even at 5x5. What is left is the network's arithmetic.

use std::collections::HashSet;
use std::ops::Range;

use rayon::prelude::*;

use crate::budget::{Budget, Exhausted};
use crate::graph::{
    ActionBatch, ActionLayout, ActionRef, Batch, FeatureLayout, Graph, ProblemGraph,
};
use crate::model::Policy;
use crate::nn::{NnError, SplitMix64, Workspace};
use crate::task::{ActionId, Task};

use super::env::{Ending, EnvError, Environment, Episode};
use super::ppo::chunk_ranges;

/// How an action is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Drawn from the policy's distribution, step `t` from the stream `(seed, t)`.
    Sample { seed: u64 },
    /// The most probable (the first of equals).
    Greedy,
    /// The most probable action whose successor the episode has not visited (the first of
    /// equals); where every successor was visited, the most probable.
    ///
    /// Rationale: a greedy policy that is close to indifferent between two actions that undo
    /// each other (droneworld_scan's left and right turns) can prefer each in the state the
    /// other leads to, and its episode then runs to the step limit between two states; a
    /// sampled policy leaves such a cycle, an argmax never does. Refusing to return to a
    /// state breaks every cycle without a search: the episode is still one path, each step
    /// the policy's first choice among the states it has not been in.
    Fresh,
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
    /// Per action of `actions`: whether it starts an optimal plan from `state`; empty where
    /// that is not known ([`super::imitation`]).
    pub optimal: Vec<bool>,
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
    #[error("episodes stopped after {steps} steps: {exhausted}")]
    Budget { steps: usize, exhausted: Exhausted },
}

/// What a policy reads of a task: its layouts and the problem's static graph.
pub struct Inputs<'a> {
    pub task: &'a Task,
    pub layout: &'a FeatureLayout,
    pub actions: &'a ActionLayout,
    pub graph: &'a ProblemGraph,
}

/// An episode to play: its problem as the policy reads it, its environment, and how its
/// actions are chosen.
///
/// Invariant: the games played together read one feature layout and one action layout (a
/// batch is built with the first game's).
#[derive(Clone, Copy)]
pub struct Game<'a> {
    pub inputs: &'a Inputs<'a>,
    pub env: &'a Environment<'a>,
    pub choice: Choice,
}

/// Most episodes a chunk of [`rollouts`] plays in lock-step, as one batch.
///
/// Rationale: larger batches spread a pass's fixed costs further but outgrow the caches on
/// larger grids, and fewer chunks balance worse over the threads. Measured (as in the module
/// doc, steps per second of chunks of 1, 4, 8 and 16 episodes): droneworld_simple 5x5 10.2k,
/// 13.3k, 14.9k, 15.5k; 15x15 1.91k, 2.00k, 1.89k, 1.63k; droneworld_scan 5x5 8.7k, 11.8k,
/// 10.9k, 12.1k; 15x15 1.59k, 1.62k, 1.57k, 1.33k. A training iteration of 16 episodes is
/// still two chunks, one per core.
pub const LOCKSTEP_EPISODES: usize = 8;

/// Most nodes (objects) the problems of a chunk of [`rollouts`] have together, unless the
/// chunk is a single episode.
///
/// Rationale: a pass's workspace grows with its batch (61 MB for one 100x100 state at hidden
/// 64), and batching large states gains nothing: at 15x15 (226 nodes) a state a pass ran as
/// fast as eight. Eight 15x15 problems make a chunk, five 20x20 ones, and from 32x32 on an
/// episode is a chunk of its own, its workspace no larger than the tape the one-at-a-time
/// rollouts recorded.
pub const LOCKSTEP_NODES: usize = 2048;

/// Plays one episode of `env` with `policy`, checking `budget` before every step.
pub fn rollout(
    policy: &Policy,
    inputs: &Inputs<'_>,
    env: &Environment<'_>,
    choice: Choice,
    budget: &Budget,
) -> Result<Trajectory, RolloutError> {
    let game = Game {
        inputs,
        env,
        choice,
    };
    let mut played = lockstep(policy, &[game], &mut Workspace::new(), budget)?;
    Ok(played.pop().expect("one trajectory per game"))
}

/// Plays the episodes of `games` with `policy`, in lock-step chunks of consecutive games (at
/// most [`LOCKSTEP_EPISODES`] and [`LOCKSTEP_NODES`]) run in parallel, checking `budget`
/// before every step of a chunk; the trajectories in the order of `games`.
pub fn rollouts(
    policy: &Policy,
    games: &[Game<'_>],
    budget: &Budget,
) -> Result<Vec<Trajectory>, RolloutError> {
    let nodes: Vec<usize> = games.iter().map(|g| g.inputs.graph.nodes()).collect();
    let played: Vec<Vec<Trajectory>> = chunks(&nodes)
        .into_par_iter()
        .map_init(Workspace::new, |workspace, range| {
            lockstep(policy, &games[range], workspace, budget)
        })
        .collect::<Result<_, _>>()?;
    Ok(played.into_iter().flatten().collect())
}

/// Cuts episodes whose problems have `nodes` nodes each into consecutive chunks of at most
/// [`LOCKSTEP_EPISODES`] episodes and [`LOCKSTEP_NODES`] nodes (an episode with more is a
/// chunk of its own).
fn chunks(nodes: &[usize]) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    for range in chunk_ranges(nodes, LOCKSTEP_NODES) {
        let mut start = range.start;
        while start < range.end {
            let end = range.end.min(start + LOCKSTEP_EPISODES);
            out.push(start..end);
            start = end;
        }
    }
    out
}

/// The episodes of `games` played in lock-step: every step evaluates the states of the
/// episodes in flight, and the last states of those the step limit has just cut off, as one
/// batch.
fn lockstep(
    policy: &Policy,
    games: &[Game<'_>],
    workspace: &mut Workspace,
    budget: &Budget,
) -> Result<Vec<Trajectory>, RolloutError> {
    let Some(first) = games.first() else {
        return Ok(Vec::new());
    };
    let (layout, action_layout) = (first.inputs.layout, first.inputs.actions);
    let mut episodes: Vec<Episode> = games.iter().map(|g| g.env.reset()).collect();
    let mut steps: Vec<Vec<Step>> = games.iter().map(|_| Vec::new()).collect();
    let mut bootstrap: Vec<Option<f32>> = vec![None; games.len()];
    let mut visited: Vec<HashSet<Vec<u64>>> = episodes
        .iter()
        .zip(games)
        .map(|(e, g)| match g.choice {
            Choice::Fresh => HashSet::from([e.state.clone()]),
            _ => HashSet::new(),
        })
        .collect();
    let mut successor = Vec::new();
    for t in 0.. {
        let evaluated: Vec<usize> = (0..games.len())
            .filter(|&k| match episodes[k].ending {
                None => true,
                Some(Ending::StepLimit) => bootstrap[k].is_none(),
                Some(Ending::Goal | Ending::DeadEnd) => false,
            })
            .collect();
        if evaluated.is_empty() {
            break;
        }
        budget.check().map_err(|exhausted| RolloutError::Budget {
            steps: t,
            exhausted,
        })?;
        let graphs: Vec<Graph> = evaluated
            .iter()
            .map(|&k| {
                let i = games[k].inputs;
                i.graph
                    .encode(i.layout, i.task.true_atoms(&episodes[k].state))
            })
            .collect();
        let refs: Vec<&Graph> = graphs.iter().collect();
        let batch = Batch::new(&refs, layout.widths());
        let lists: Vec<Vec<ActionRef>> = evaluated
            .iter()
            .map(|&k| {
                let task = games[k].inputs.task;
                let actions = &episodes[k].actions;
                actions
                    .iter()
                    .map(|&a| ActionRef::of_task(task, a))
                    .collect()
            })
            .collect();
        let slices: Vec<&[ActionRef]> = lists.iter().map(Vec::as_slice).collect();
        let actions = ActionBatch::new(action_layout, &batch, &slices);
        let out = policy.infer(workspace, &batch, &actions)?;
        let mut first_action = 0;
        for (g, &k) in evaluated.iter().enumerate() {
            let episode = &mut episodes[k];
            let log_probs = &out.log_probs[first_action..first_action + episode.actions.len()];
            first_action += episode.actions.len();
            let value = out.values[g];
            if episode.ending.is_some() {
                bootstrap[k] = Some(value);
                continue;
            }
            let task = games[k].inputs.task;
            let taken = match games[k].choice {
                Choice::Fresh => {
                    let mut fresh = |a: ActionId| {
                        successor.resize(episode.state.len(), 0);
                        task.apply(&episode.state, a, &mut successor);
                        !visited[k].contains(&successor)
                    };
                    most_probable_of(log_probs, |i| fresh(episode.actions[i]))
                        .unwrap_or_else(|| most_probable(log_probs))
                }
                choice => choose(choice, steps[k].len(), log_probs),
            };
            let state = episode.state.clone();
            let actions = episode.actions.clone();
            let transition = games[k].env.step(episode, actions[taken])?;
            if games[k].choice == Choice::Fresh {
                visited[k].insert(episode.state.clone());
            }
            steps[k].push(Step {
                state,
                actions,
                taken,
                log_prob: log_probs[taken],
                value,
                reward: transition.reward,
                optimal: Vec::new(),
            });
        }
    }
    Ok(episodes
        .into_iter()
        .zip(steps)
        .zip(bootstrap)
        .map(|((episode, steps), bootstrap)| Trajectory {
            steps,
            ending: episode.ending.unwrap_or(Ending::StepLimit),
            total: episode.total,
            bootstrap,
        })
        .collect())
}

/// The index of the action taken at step `step` of an episode whose actions have the
/// log-probabilities `log_probs`.
fn choose(choice: Choice, step: usize, log_probs: &[f32]) -> usize {
    match choice {
        Choice::Greedy | Choice::Fresh => most_probable(log_probs),
        Choice::Sample { seed } => {
            let mut rng = SplitMix64::with_stream(seed, step as u64);
            draw(log_probs, rng.next_f32())
        }
    }
}

fn most_probable(log_probs: &[f32]) -> usize {
    most_probable_of(log_probs, |_| true).unwrap_or(0)
}

/// The most probable of the actions `keep` accepts (the first of equals), if it accepts any.
pub(crate) fn most_probable_of(
    log_probs: &[f32],
    mut keep: impl FnMut(usize) -> bool,
) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &p) in log_probs.iter().enumerate() {
        if best.map_or(true, |b| p > log_probs[b]) && keep(i) {
            best = Some(i);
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
