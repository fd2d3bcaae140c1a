//! Delete-relaxation heuristics: h_max, h_add and h_FF (with preferred operators).
//!
//! All three run one generalized Dijkstra over the relaxed task from the evaluated state:
//! an action becomes reachable once all its positive preconditions are, at a cost of 1 plus
//! the max (h_max) or sum (h_add, h_FF) of their costs. h_FF then extracts a relaxed plan by
//! following each goal's cheapest achiever back (Hoffmann & Nebel 2001) and counts its actions.
//! Negative preconditions and goals are ignored, which only relaxes further.
//!
//! Rationale: the precondition counters and fact costs live in buffers reused across
//! evaluations, and the priority queue is a bucket queue (costs are small integers and are
//! popped in non-decreasing order), so one evaluation is linear in the size of the relaxed
//! task.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::Heuristic;
use crate::state::bitset;
use crate::task::{ActionId, Csr, FluentId, Task};

const INF: u32 = u32::MAX;

/// A monotone priority queue over `u32` costs: one bucket per cost below `BUCKETS`, a binary
/// heap above it.
///
/// Invariant: nothing is pushed with a cost below the last popped cost (Dijkstra order).
#[derive(Default)]
struct BucketQueue {
    buckets: Vec<Vec<FluentId>>,
    current: usize,
    /// Read position in the current bucket (buckets are first-in-first-out).
    read: usize,
    len: usize,
    overflow: BinaryHeap<Reverse<(u32, FluentId)>>,
}

impl BucketQueue {
    const BUCKETS: u32 = 1 << 16;

    fn clear(&mut self) {
        for b in self.buckets.iter_mut().skip(self.current) {
            b.clear();
        }
        self.current = 0;
        self.read = 0;
        self.len = 0;
        self.overflow.clear();
    }

    fn push(&mut self, cost: u32, f: FluentId) {
        if cost >= Self::BUCKETS {
            self.overflow.push(Reverse((cost, f)));
            return;
        }
        let c = cost as usize;
        if self.buckets.len() <= c {
            self.buckets.resize_with(c + 1, Vec::new);
        }
        self.buckets[c].push(f);
        self.len += 1;
    }

    fn pop(&mut self) -> Option<(u32, FluentId)> {
        while self.len > 0 {
            let bucket = &mut self.buckets[self.current];
            if let Some(&f) = bucket.get(self.read) {
                self.read += 1;
                self.len -= 1;
                return Some((self.current as u32, f));
            }
            bucket.clear();
            self.read = 0;
            self.current += 1;
        }
        self.overflow.pop().map(|Reverse(e)| e)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Relaxation {
    Max,
    Add,
    FF,
}

pub struct RelaxedHeuristic<'t> {
    task: &'t Task,
    kind: Relaxation,
    precondition_of: Csr,
    pre_count: Vec<u32>,
    no_precondition: Vec<ActionId>,
    unsatisfied: Vec<u32>,
    action_cost: Vec<u32>,
    fact_cost: Vec<u32>,
    supporter: Vec<ActionId>,
    queue: BucketQueue,
    marked: Vec<bool>,
    stack: Vec<FluentId>,
}

impl<'t> RelaxedHeuristic<'t> {
    pub fn new(task: &'t Task, kind: Relaxation) -> RelaxedHeuristic<'t> {
        let n = task.actions.len();
        let mut pairs = Vec::new();
        let mut pre_count = vec![0u32; n];
        for (a, count) in pre_count.iter_mut().enumerate() {
            let pre = task.actions.pre_pos.row(a);
            *count = pre.len() as u32;
            pairs.extend(pre.iter().map(|&f| (f, a as u32)));
        }
        RelaxedHeuristic {
            task,
            kind,
            precondition_of: Csr::from_pairs(task.num_fluents(), &pairs),
            unsatisfied: pre_count.clone(),
            no_precondition: (0..n as u32)
                .filter(|&a| pre_count[a as usize] == 0)
                .collect(),
            pre_count,
            action_cost: vec![0; n],
            fact_cost: vec![INF; task.num_fluents()],
            supporter: vec![ActionId::MAX; task.num_fluents()],
            queue: BucketQueue::default(),
            marked: vec![false; n],
            stack: Vec::new(),
        }
    }

    /// Fact costs from `state`, stopping once every goal fact is settled.
    fn explore(&mut self, state: &[u64]) {
        let RelaxedHeuristic {
            task,
            kind,
            precondition_of,
            pre_count,
            no_precondition,
            unsatisfied,
            action_cost,
            fact_cost,
            supporter,
            queue,
            ..
        } = self;
        let add = &task.actions.add;
        let max = *kind == Relaxation::Max;
        fact_cost.fill(INF);
        unsatisfied.copy_from_slice(pre_count);
        action_cost.fill(0);
        queue.clear();
        let mut reach = |a: usize, cost: u32, fact_cost: &mut [u32], queue: &mut BucketQueue| {
            for &e in add.row(a) {
                if cost < fact_cost[e as usize] {
                    fact_cost[e as usize] = cost;
                    supporter[e as usize] = a as ActionId;
                    queue.push(cost, e);
                }
            }
        };
        for f in bitset::ones(state) {
            fact_cost[f as usize] = 0;
            queue.push(0, f);
        }
        for &a in no_precondition.iter() {
            reach(a as usize, 1, fact_cost, queue);
        }
        let mut goals_left = task
            .goal_pos
            .iter()
            .filter(|&&g| !bitset::get(state, g))
            .count();
        while let Some((cost, f)) = queue.pop() {
            if cost > fact_cost[f as usize] {
                continue;
            }
            if goals_left == 0 {
                break;
            }
            if cost > 0 && task.goal_pos.binary_search(&f).is_ok() {
                goals_left -= 1;
            }
            for &a in precondition_of.row(f as usize) {
                let a = a as usize;
                let acc = if max {
                    action_cost[a].max(cost)
                } else {
                    action_cost[a].saturating_add(cost)
                };
                action_cost[a] = acc;
                unsatisfied[a] -= 1;
                if unsatisfied[a] == 0 {
                    reach(a, acc.saturating_add(1), fact_cost, queue);
                }
            }
        }
    }

    fn relaxed_plan(&mut self, state: &[u64], mut preferred: Option<&mut Vec<ActionId>>) -> u32 {
        self.marked.fill(false);
        self.stack.clear();
        self.stack.extend(self.task.goal_pos.iter().copied());
        let mut length = 0;
        while let Some(f) = self.stack.pop() {
            if self.fact_cost[f as usize] == 0 {
                continue;
            }
            let a = self.supporter[f as usize] as usize;
            if self.marked[a] {
                continue;
            }
            self.marked[a] = true;
            length += 1;
            let pre = self.task.actions.pre_pos.row(a);
            if let Some(out) = preferred.as_deref_mut() {
                if pre.iter().all(|&p| self.fact_cost[p as usize] == 0)
                    && self.task.is_applicable(state, a as ActionId)
                {
                    out.push(a as ActionId);
                }
            }
            self.stack.extend_from_slice(pre);
        }
        length
    }
}

impl Heuristic for RelaxedHeuristic<'_> {
    fn name(&self) -> &'static str {
        match self.kind {
            Relaxation::Max => "h_max",
            Relaxation::Add => "h_add",
            Relaxation::FF => "h_FF",
        }
    }

    fn evaluate(&mut self, state: &[u64], preferred: Option<&mut Vec<ActionId>>) -> Option<u32> {
        if self.task.goal_unreachable {
            return None;
        }
        self.explore(state);
        let mut h = 0u32;
        for &g in &self.task.goal_pos {
            let c = self.fact_cost[g as usize];
            if c == INF {
                return None;
            }
            h = if self.kind == Relaxation::Max {
                h.max(c)
            } else {
                h.saturating_add(c)
            };
        }
        Some(match self.kind {
            Relaxation::FF => self.relaxed_plan(state, preferred),
            Relaxation::Max | Relaxation::Add => h,
        })
    }
}
