//! The policy alone as a planner: from the initial state, take the policy's most probable
//! action into a state not visited yet (the most probable of all when every successor was
//! visited), until the goal holds, no action changes the state (a dead end of this path), or
//! a limit is reached. Each step asks the guide once, for the state it stands in.
//!
//! Rationale: one path, each step the policy's first choice among the states it has not been
//! in, is the training's greedy evaluation ([`crate::rl::rollout::Choice::Fresh`]): an argmax
//! alone can cycle between two states forever, and refusing to return breaks every cycle
//! without a search. It runs here on a [`Guide`] rather than on the rollouts' lock-step
//! batches so that, with [`super::PolicyGuide`], each state is evaluated incrementally from
//! the one before it, a move away: what a step costs then follows the few items within reach
//! of the move, not the grid.
//!
//! Rationale: actions that leave the state unchanged are not offered, as the training
//! environment never offered them ([`Task::changes`]).

use std::collections::HashSet;
use std::time::Instant;

use super::gbfs_gnn::{Guide, GuideStats};
use super::{Clock, Limits, Outcome, Stats, Status};
use crate::rl::rollout::most_probable_of;
use crate::task::{ActionId, Task};

/// What the policy said in one step: its state, the actions offered, their
/// log-probabilities, the state's value and the index of the action taken.
pub struct PolicyStep<'s> {
    pub state: &'s [u64],
    pub actions: &'s [ActionId],
    pub log_probs: &'s [f32],
    pub value: f32,
    pub taken: usize,
}

/// Follows the policy of `guide` from `task`'s initial state within `limits` (an expansion
/// is a step); `observe` sees every step before it is taken.
pub fn follow_policy<G: Guide>(
    task: &Task,
    guide: &mut G,
    limits: Limits,
    mut observe: impl FnMut(PolicyStep<'_>),
) -> Result<(Outcome, GuideStats), G::Error> {
    let clock = Clock::new(limits);
    let mut stats = Stats::default();
    let mut guided = GuideStats::default();
    let mut visited: HashSet<Vec<u64>> = HashSet::from([task.init.clone()]);
    let mut state = task.init.clone();
    let mut successor = vec![0u64; task.state_words()];
    let mut actions = Vec::new();
    let mut log_probs = Vec::new();
    let mut plan = Vec::new();
    let status = loop {
        if task.is_goal(&state) {
            break Status::Solved;
        }
        actions.clear();
        task.applicable(&state, &mut actions);
        actions.retain(|&a| task.changes(&state, a));
        if actions.is_empty() {
            break match plan.is_empty() {
                true => Status::Unsolvable,
                false => Status::DeadEnd,
            };
        }
        if let Some(limit) = clock.exceeded(stats.expanded) {
            break limit;
        }
        let t = Instant::now();
        let value = guide.guide(&state, &actions, &mut log_probs)?;
        guided.gnn_s += t.elapsed().as_secs_f64();
        guided.gnn_evaluations += 1;
        stats.evaluated += 1;
        stats.expanded += 1;
        stats.generated += actions.len() as u64;
        let mut fresh = |a: ActionId| {
            task.apply(&state, a, &mut successor);
            !visited.contains(successor.as_slice())
        };
        let taken = most_probable_of(&log_probs, |i| fresh(actions[i]))
            .or_else(|| most_probable_of(&log_probs, |_| true))
            .unwrap_or(0);
        observe(PolicyStep {
            state: &state,
            actions: &actions,
            log_probs: &log_probs,
            value,
            taken,
        });
        task.apply(&state, actions[taken], &mut successor);
        std::mem::swap(&mut state, &mut successor);
        visited.insert(state.clone());
        plan.push(actions[taken]);
    };
    stats.states = visited.len() as u64;
    stats.plan_length = (status == Status::Solved).then_some(plan.len());
    stats.wall_s = clock.start.elapsed().as_secs_f64();
    stats.search_bytes = visited.len() * (task.state_words() * 8 + 32) + guide.bytes();
    let plan = (status == Status::Solved).then_some(plan);
    Ok((
        Outcome {
            status,
            plan,
            stats,
        },
        guided,
    ))
}

#[cfg(test)]
mod tests;
