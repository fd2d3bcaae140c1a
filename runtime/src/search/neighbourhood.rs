//! Plan neighbourhood graph search (Nakhost and Müller 2010, "Action Elimination and Plan
//! Neighborhood Graph Search: Two Algorithms for Plan Improvement"): the states within `r`
//! steps of a plan's states, with the transitions between them, form a graph that holds the
//! plan, and a shortest path in it from the initial state to a goal state is a plan no longer
//! than the one given, and shorter wherever a better route passes within `r` steps of it. The
//! radius doubles (1, 2, 4, ...) around the best plan so far until the neighbourhood would
//! hold more than [`NeighbourhoodConfig::max_states`] states, it is the whole reachable space
//! (the plan is then optimal), or the budget runs out.
//!
//! Rationale: a plan found by a guided greedy search walks round obstacles the way its guide
//! pointed, and the shorter way round is usually a few cells to the side of it: further than
//! [`super::shorten`]'s local shortcuts reach, within a small multiple of the plan's length of
//! states. Measured on GBFS-GNN's plans with the shipped checkpoints (`gasp eval --n 20`, mean
//! plan length over optimal, at most 100,000 states): droneworld_simple 100x100 1.193 before
//! and 1.000 after (every plan optimal), droneworld_scan 50x50 with 1-3 targets 1.375 and
//! 1.000, with 6 targets (`--n 10`) 1.785 and 1.108; whole-process time of a simple 100x100
//! problem 0.27 s, 0.04 s of it shortening and improving.
//!
//! Invariant: the result is a valid plan no longer than the input. Each round expands at most
//! `max_states` states once (states at the radius are not expanded, so only transitions
//! out of states nearer the plan are in the graph; the plan's own are among them).

use super::SearchTask;
use crate::budget::Budget;
use crate::state::{StateId, StateRegistry};

#[derive(Clone, Copy, Debug)]
pub struct NeighbourhoodConfig {
    /// States a neighbourhood may hold (0: no improvement).
    pub max_states: usize,
    pub budget: Budget,
}

impl Default for NeighbourhoodConfig {
    fn default() -> NeighbourhoodConfig {
        NeighbourhoodConfig {
            max_states: 100_000,
            budget: Budget::UNLIMITED,
        }
    }
}

/// `plan` (valid for `task`), improved by plan neighbourhood graph search.
pub fn improve<T: SearchTask>(
    task: &T,
    plan: &[T::Action],
    config: &NeighbourhoodConfig,
) -> Vec<T::Action> {
    let mut best = plan.to_vec();
    if config.max_states == 0 {
        return best;
    }
    let mut radius = 1;
    while let Some(round) = neighbourhood(task, &best, radius, config) {
        if round.plan.len() < best.len() {
            best = round.plan;
        }
        if round.whole {
            break;
        }
        radius *= 2;
    }
    best
}

struct Round<A> {
    plan: Vec<A>,
    /// The neighbourhood was the whole space reachable from the initial state.
    whole: bool,
}

/// The shortest plan within `radius` steps of `plan`'s states; `None` if the neighbourhood
/// would exceed its states or the budget ran out.
fn neighbourhood<T: SearchTask>(
    task: &T,
    plan: &[T::Action],
    radius: usize,
    config: &NeighbourhoodConfig,
) -> Option<Round<T::Action>> {
    if config.budget.check().is_err() {
        return None;
    }
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut state = task.initial_state();
    let mut next = vec![0u64; task.state_len()];
    let mut layer = vec![registry.insert(&state).0];
    for &a in plan {
        task.apply(&state, a, &mut next);
        std::mem::swap(&mut state, &mut next);
        let (id, new) = registry.insert(&state);
        if new {
            layer.push(id);
        }
    }
    let mut edges: Vec<(StateId, T::Action, StateId)> = Vec::new();
    let mut goals: Vec<StateId> = layer
        .iter()
        .copied()
        .filter(|&id| task.is_goal(registry.get(id)))
        .collect();
    let mut whole = false;
    let mut expanded = 0usize;
    let mut scratch = vec![0u64; task.state_len()];
    for _ in 0..radius {
        let mut next_layer = Vec::new();
        for &id in &layer {
            expanded += 1;
            if expanded % 1024 == 0 && config.budget.check().is_err() {
                return None;
            }
            state.copy_from_slice(registry.get(id));
            let mut over = false;
            task.for_each_successor(&state, &mut scratch, |a, succ| {
                let (to, new) = registry.insert(succ);
                edges.push((id, a, to));
                if new {
                    if task.is_goal(succ) {
                        goals.push(to);
                    }
                    next_layer.push(to);
                }
                over |= registry.count() > config.max_states;
            });
            if over {
                return None;
            }
        }
        if next_layer.is_empty() {
            whole = true;
            break;
        }
        layer = next_layer;
    }
    goals.sort_unstable();
    let plan = shortest_path(&edges, registry.count(), |s| {
        goals.binary_search(&s).is_ok()
    })?;
    Some(Round { plan, whole })
}

/// A shortest path from state 0 to a state `is_goal` accepts over `edges` (transitions
/// `(from, action, to)` among `states` states, in the order they were found: among equally
/// short paths the one whose steps came first); `None` if no goal is reached.
pub fn shortest_path<A: Copy>(
    edges: &[(StateId, A, StateId)],
    states: usize,
    is_goal: impl Fn(StateId) -> bool,
) -> Option<Vec<A>> {
    let mut first = vec![0u32; states + 1];
    for e in edges {
        first[e.0 as usize + 1] += 1;
    }
    for i in 0..states {
        first[i + 1] += first[i];
    }
    let mut at = first.clone();
    let mut out: Vec<Option<(A, StateId)>> = vec![None; edges.len()];
    for &(from, a, to) in edges {
        out[at[from as usize] as usize] = Some((a, to));
        at[from as usize] += 1;
    }
    let mut via: Vec<Option<(StateId, A)>> = vec![None; states];
    let mut seen = vec![false; states];
    let mut queue = std::collections::VecDeque::from([0 as StateId]);
    seen[0] = true;
    while let Some(s) = queue.pop_front() {
        if is_goal(s) {
            let mut plan = Vec::new();
            let mut at = s;
            while let Some((p, a)) = via[at as usize] {
                plan.push(a);
                at = p;
            }
            plan.reverse();
            return Some(plan);
        }
        let range = first[s as usize] as usize..first[s as usize + 1] as usize;
        for &(a, t) in out[range].iter().flatten() {
            if !seen[t as usize] {
                seen[t as usize] = true;
                via[t as usize] = Some((s, a));
                queue.push_back(t);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests;
