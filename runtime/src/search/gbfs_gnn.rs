//! GBFS-GNN (Rivlin et al. 2020; the paper's evaluation): greedy best-first search guided by
//! a learned policy and value. Expanding a state `s` asks the guide once for `pi(.|s)` and
//! `V(s)`; the successor reached by action `a` enters the open list with priority
//!
//! `g(s, a) = pi(a|s) * softplus(V(s) + C(s)) / (1 + H(pi(.|s)))`, highest first,
//!
//! `H` the entropy of `pi(.|s)` in nats and `C(s)` the bonuses collected on the way to `s`
//! ([`Collected`]). With greedy descent (the default) the most probable new successor of
//! the state just expanded is expanded next, whatever its priority; the priorities choose
//! where the search resumes when an expanded state has no new successor. Successors are
//! goal-tested when generated, so a goal state is never evaluated, and registered when
//! generated, so every state enters the open list at most once (duplicate detection); among
//! equal priorities the newest comes first, as in the classical greedy searches. The plan returned is a shortest path from the
//! initial state to the goal over every transition the search generated (duplicates
//! included), not only the path it reached the goal by.
//!
//! Rationale: a greedy search's path carries the detours of its order of expansion, and the
//! transitions it generated on the way usually hold shortcuts past them; a breadth-first
//! search over them costs one pass over what the search already holds. Measured with the
//! checkpoints shipped then (`gasp eval --n 20`, mean plan length over optimal, both after the
//! local shortening): droneworld_simple 100x100 1.489 before, 1.440 after; droneworld_scan
//! with 1-3 targets, 25x25 1.197 and 1.183, 50x50 1.445 and 1.375.
//!
//! Rationale: the paper's `pi * V / (1 + H)` assumes `V > 0`. A learned `V` is often
//! negative (droneworld's movement penalties before the goal reward is in sight), and a
//! negative factor would turn the order around: the most probable successor would come last.
//! `softplus(V) = ln(1 + e^V)` is positive and increasing, so among the successors of one
//! state the most probable always comes first, and a state of higher value still ranks its
//! successors higher; where `V` is large it is `V` itself (within `e^-V`), the paper's
//! formula.
//!
//! Rationale: `V(s)` is the return still to come, so it drops by a bonus the moment the bonus
//! is paid: in droneworld_scan the state after a scan is worth a scan bonus less than the
//! state before it, and a search ranking by `V` alone prefers every open state short of the
//! scan to the states past it, which grows with the number of targets. `V(s) + C(s)`, the
//! episode's estimated return through `s` without its movement penalties, does not drop
//! when a target is scanned. Measured with the shipped droneworld_scan checkpoint (`gasp
//! eval --targets 6 --widths 50 --n 4`, before greedy descent): 0 of 4 solved in 20 s with
//! `V`, 4 of 4 with `V + C`; with 1-3 targets at 50x50 (`--n 10`) the median expansions fell
//! from 4,372 to 814.
//!
//! Rationale: the priorities of successors of different states compare the policy's
//! confidence in different places, not progress: where a policy trained on small grids is
//! unsure of its way (on 100x100 grids its most probable move is mostly the right one at
//! under 40%: a descent only through moves of at least 40% left the median expansions at
//! 264), every open state where it is surer ranks first, and the search floods the grid
//! although the greedy policy walks to the goal (one problem: 8,126 expansions for a plan of
//! 37, which the greedy policy walked in 43 steps). Greedy descent follows the policy while it
//! reaches new states and falls back on the priorities where it cannot. Measured with the
//! shipped checkpoints (`gasp eval --n 20`, median and mean expansions): droneworld_simple
//! 100x100 264 and 1,143 without descent (two problems over 7,800), 98 and 120 with it;
//! droneworld_scan 50x50 with 1-3 targets 778 and 1,148 without, 902 and 1,056 with; every
//! plan of both optimal after the improvement ([`super::neighbourhood`]).
//!
//! Rationale: actions that leave the state unchanged are not offered to the guide, as the
//! training environment never offered them ([`Task::changes`]): the policy's distribution is
//! over the actions it was trained to choose among.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::Instant;

use serde::Serialize;

use super::neighbourhood::shortest_path;
use super::{finish, Clock, Limits, Outcome, Parents, Status};
use crate::graph::{ActionBatch, ActionRef};
use crate::model::{Incremental, Policy};
use crate::nn::NnError;
use crate::rl::rollout::Inputs;
use crate::state::{bitset, StateId, StateRegistry};
use crate::task::{ActionId, FluentId, Task};

/// What guides the search: a policy and value over the changing applicable actions of a
/// state.
pub trait Guide {
    type Error;

    /// `log pi(a|s)` for each of `actions` into `log_probs` (cleared first), and `V(s)`.
    fn guide(
        &mut self,
        state: &[u64],
        actions: &[ActionId],
        log_probs: &mut Vec<f32>,
    ) -> Result<f32, Self::Error>;

    /// Bytes the guide holds (counted in the search's `search_bytes`).
    fn bytes(&self) -> usize;
}

#[derive(Clone, Debug)]
pub struct GbfsGnnConfig {
    pub limits: Limits,
    pub collected: Collected,
    /// Expand the most probable new successor of the state just expanded next (greedy
    /// descent); the priorities order the rest. Off: the paper's GBFS-GNN.
    pub descent: bool,
}

impl Default for GbfsGnnConfig {
    fn default() -> GbfsGnnConfig {
        GbfsGnnConfig {
            limits: Limits::default(),
            collected: Collected::default(),
            descent: true,
        }
    }
}

/// Rewards the training environment paid on the way to a state, which the value of that
/// state no longer counts: `bonus` for each of `fluents` that holds there and did not in the
/// initial state (droneworld_scan's scanned targets, [`crate::rl::Environment::targets`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Collected {
    pub bonus: f32,
    pub fluents: Vec<FluentId>,
}

impl Collected {
    /// `self` without the fluents that hold in `init`: no path collects their bonus.
    fn unpaid_in(&self, init: &[u64]) -> Collected {
        Collected {
            bonus: self.bonus,
            fluents: self
                .fluents
                .iter()
                .copied()
                .filter(|&f| !bitset::get(init, f))
                .collect(),
        }
    }

    fn at(&self, state: &[u64]) -> f32 {
        let held = self.fluents.iter().filter(|&&f| bitset::get(state, f));
        self.bonus * held.count() as f32
    }
}

/// What the guide cost, beside the search's [`super::Stats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GuideStats {
    pub gnn_evaluations: u64,
    /// Seconds spent in the guide.
    pub gnn_s: f64,
}

/// The priority of a successor reached by an action of probability `exp(log_prob)` from a
/// state of value `value` whose policy has entropy `entropy`.
pub fn priority(log_prob: f32, value: f32, entropy: f64) -> f64 {
    let v = f64::from(value);
    let softplus = if v > 30.0 { v } else { v.exp().ln_1p() };
    f64::from(log_prob).exp() * softplus / (1.0 + entropy)
}

/// The entropy in nats of the distribution with log-probabilities `log_probs`.
pub fn entropy(log_probs: &[f32]) -> f64 {
    -log_probs
        .iter()
        .map(|&l| {
            let l = f64::from(l);
            if l == f64::NEG_INFINITY {
                0.0
            } else {
                l.exp() * l
            }
        })
        .sum::<f64>()
}

/// An open entry: a registered state not yet expanded, its priority and its arrival number.
struct Entry {
    priority: f64,
    order: u64,
    state: StateId,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Entry) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Entry) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    /// Higher priority first, then the newest.
    fn cmp(&self, other: &Entry) -> Ordering {
        self.priority
            .total_cmp(&other.priority)
            .then(self.order.cmp(&other.order))
    }
}

/// GBFS-GNN on `task` guided by `guide`; plans are not optimal. A guide's error ends the
/// search with it.
pub fn gbfs_gnn<G: Guide>(
    task: &Task,
    guide: &mut G,
    config: &GbfsGnnConfig,
) -> Result<(Outcome, GuideStats), G::Error> {
    let clock = Clock::new(config.limits);
    let collected = config.collected.unpaid_in(&task.init);
    let mut stats = super::Stats::default();
    let mut guided = GuideStats::default();
    let mut registry = StateRegistry::new(task.state_words(), task.fluents.len());
    let mut parents = Parents::new();
    let mut open: BinaryHeap<Entry> = BinaryHeap::new();
    let mut state = task.init.clone();
    let mut succ = vec![0u64; task.state_words()];
    let mut actions = Vec::new();
    let mut log_probs = Vec::new();
    let mut arrivals = 0u64;
    let mut explored: Vec<(StateId, ActionId, StateId)> = Vec::new();
    registry.insert(&state);
    let (status, goal) = if task.is_goal(&state) {
        (Status::Solved, Some(0))
    } else {
        open.push(Entry {
            priority: f64::INFINITY,
            order: 0,
            state: 0,
        });
        let mut descent: Option<StateId> = None;
        'search: loop {
            let Some(id) = descent.take().or_else(|| open.pop().map(|e| e.state)) else {
                break (Status::Unsolvable, None);
            };
            if let Some(limit) = clock.exceeded(stats.expanded) {
                break (limit, None);
            }
            state.copy_from_slice(registry.get(id));
            actions.clear();
            task.applicable(&state, &mut actions);
            actions.retain(|&a| task.changes(&state, a));
            stats.expanded += 1;
            if actions.is_empty() {
                continue;
            }
            let t = Instant::now();
            let value = guide.guide(&state, &actions, &mut log_probs)? + collected.at(&state);
            guided.gnn_s += t.elapsed().as_secs_f64();
            guided.gnn_evaluations += 1;
            stats.evaluated += 1;
            let h = entropy(&log_probs);
            let mut most_probable: Option<(f32, Entry)> = None;
            for (&a, &log_prob) in actions.iter().zip(&log_probs) {
                task.apply(&state, a, &mut succ);
                stats.generated += 1;
                let (sid, new) = registry.insert(&succ);
                explored.push((id, a, sid));
                if !new {
                    continue;
                }
                parents.set(sid, id, a);
                if task.is_goal(&succ) {
                    break 'search (Status::Solved, Some(sid));
                }
                arrivals += 1;
                let entry = Entry {
                    priority: priority(log_prob, value, h),
                    order: arrivals,
                    state: sid,
                };
                let most = most_probable
                    .as_ref()
                    .is_none_or(|(best, _)| log_prob > *best);
                if config.descent && most {
                    if let Some((_, kept)) = most_probable.replace((log_prob, entry)) {
                        open.push(kept);
                    }
                } else {
                    open.push(entry);
                }
            }
            descent = most_probable.map(|(_, entry)| entry.state);
        }
    };
    let plan = goal.map(|id| {
        shortest_path(&explored, registry.count(), |s| s == id)
            .unwrap_or_else(|| parents.plan_to(id))
    });
    let extra = parents.bytes() + open.capacity() * 24 + explored.capacity() * 12 + guide.bytes();
    Ok((
        finish(status, plan, stats, &clock, &registry, extra),
        guided,
    ))
}

/// The guide of a trained [`Policy`]: each state evaluated from the one evaluated before it
/// by recomputing only what differs ([`Incremental`]; in GBFS-GNN the state before is the
/// last one expanded, a few atoms away in the drone domains).
pub struct PolicyGuide<'a> {
    pub inputs: &'a Inputs<'a>,
    pub evaluator: Incremental<'a>,
}

impl<'a> PolicyGuide<'a> {
    pub fn new(policy: &'a Policy, inputs: &'a Inputs<'a>) -> PolicyGuide<'a> {
        PolicyGuide {
            inputs,
            evaluator: Incremental::new(policy, inputs.graph),
        }
    }
}

impl Guide for PolicyGuide<'_> {
    type Error = NnError;

    fn guide(
        &mut self,
        state: &[u64],
        actions: &[ActionId],
        log_probs: &mut Vec<f32>,
    ) -> Result<f32, NnError> {
        let i = self.inputs;
        let graph = i.graph.encode(i.layout, i.task.true_atoms(state));
        let refs: Vec<ActionRef> = actions
            .iter()
            .map(|&a| ActionRef::of_task(i.task, a))
            .collect();
        let out = self
            .evaluator
            .evaluate(graph, &ActionBatch::single(i.actions, &refs))?;
        log_probs.clear();
        log_probs.extend_from_slice(out.log_probs);
        Ok(out.values[0])
    }

    fn bytes(&self) -> usize {
        self.evaluator.bytes()
    }
}

#[cfg(test)]
mod tests;
