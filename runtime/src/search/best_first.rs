//! Best-first search: A* with eager evaluation (f = g + h, reopening on cheaper paths; ties
//! on f broken by the lower h, then first-in-first-out) and greedy best-first search (h
//! only, optionally with a second open list for states reached by preferred operators, as in
//! Fast Downward's `eager_greedy`/`lazy_greedy` with `boost=1000`).
//!
//! Greedy search evaluates lazily by default (a state when it is selected, see
//! [`Evaluation`]) and breaks ties among equal values newest first ([`TieBreak::Lifo`]); both
//! are configurable. Every order is a deterministic function of the task, so the plan is too.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::{finish, Clock, Limits, Outcome, Parents, SearchTask, Stats, Status};
use crate::heuristics::Heuristic;
use crate::state::{StateId, StateRegistry};

const UNKNOWN: u32 = u32::MAX;

/// A lazy open-list entry: (parent's value, tie-breaking key, parent, action).
type LazyEntry<A> = (u32, u64, StateId, A);

/// A* with an admissible heuristic returns optimal plans.
pub fn astar<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    h: &mut H,
    limits: Limits,
) -> Outcome<T::Action> {
    let clock = Clock::new(limits);
    let mut stats = Stats::default();
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut parents = Parents::new();
    let mut g: Vec<u32> = Vec::new();
    let mut hv: Vec<u32> = Vec::new();
    let mut closed: Vec<bool> = Vec::new();
    let mut open: BinaryHeap<Reverse<(u32, u32, u64, StateId)>> = BinaryHeap::new();
    let mut counter = 0u64;
    let init = task.initial_state();
    registry.insert(&init);
    stats.evaluated += 1;
    let Some(h0) = h.evaluate(&init, None) else {
        return finish(Status::Unsolvable, None, stats, &clock, &registry, 0);
    };
    g.push(0);
    hv.push(h0);
    closed.push(false);
    open.push(Reverse((h0, h0, counter, 0)));
    let mut state = vec![0u64; task.state_len()];
    let mut succ = vec![0u64; task.state_len()];
    let mut applicable = Vec::new();
    let (status, goal) = loop {
        let Some(Reverse((f, _, _, id))) = open.pop() else {
            break (Status::Unsolvable, None);
        };
        let i = id as usize;
        if closed[i] || f != g[i] + hv[i] {
            continue;
        }
        if let Some(limit) = clock.exceeded(stats.expanded) {
            break (limit, None);
        }
        state.copy_from_slice(registry.get(id));
        if task.is_goal(&state) {
            break (Status::Solved, Some(id));
        }
        closed[i] = true;
        stats.expanded += 1;
        applicable.clear();
        task.applicable(&state, &mut applicable);
        let parent_hash = registry.hash(&state);
        for &a in &applicable {
            task.apply(&state, a, &mut succ);
            stats.generated += 1;
            let (sid, new) =
                registry.insert_hashed(&succ, registry.successor_hash(parent_hash, &state, &succ));
            let s = sid as usize;
            let cost = g[i] + 1;
            if new {
                g.push(UNKNOWN);
                closed.push(false);
                stats.evaluated += 1;
                hv.push(h.evaluate(&succ, None).unwrap_or(UNKNOWN));
            }
            if hv[s] == UNKNOWN || cost >= g[s] {
                continue;
            }
            g[s] = cost;
            closed[s] = false;
            parents.set(sid, id, a);
            counter += 1;
            open.push(Reverse((cost + hv[s], hv[s], counter, sid)));
        }
    };
    let plan = goal.map(|id| parents.plan_to(id));
    let extra = parents.bytes()
        + (g.capacity() + hv.capacity()) * 4
        + closed.capacity()
        + open.capacity() * 24;
    finish(status, plan, stats, &clock, &registry, extra)
}

/// When greedy search evaluates a state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Evaluation {
    /// When it is generated (Fast Downward's `eager_greedy`).
    Eager,
    /// When it is selected: successors enter the open lists with their parent's value
    /// (Fast Downward's `lazy_greedy`), so states never selected are never evaluated.
    #[default]
    Lazy,
}

/// Order among open entries of equal value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TieBreak {
    /// Oldest first: plateaus are explored breadth-first.
    Fifo,
    /// Newest first: plateaus are walked depth-first.
    #[default]
    Lifo,
}

/// Rationale for the defaults (lazy, newest first): on generated droneworld_scan 50x50
/// problems with 3 targets, h_FF has wide plateaus (moving toward one target moves away from
/// another). Over seeds 1-10 (`gasp plan --search gbfs-ff`, 2026-12-13), evaluated states /
/// summed plan length as found: lazy newest-first 13,411 / 3,495; lazy oldest-first
/// 22,654 / 1,949; eager newest-first 19,411 / 2,077; eager oldest-first 24,231 / 1,927. The
/// detours of newest-first plans are what [`shorten`](super::shorten) removes: after it the sums
/// are 1,911 (lazy newest-first) and 1,901 (eager oldest-first).
#[derive(Clone, Copy, Debug, Default)]
pub struct GbfsConfig {
    pub limits: Limits,
    /// Keep a second open list for states reached by preferred operators.
    pub preferred_operators: bool,
    pub evaluation: Evaluation,
    pub ties: TieBreak,
}

impl GbfsConfig {
    /// The tie-breaking key of the `n`-th open entry.
    fn order(&self, n: u64) -> u64 {
        match self.ties {
            TieBreak::Fifo => n,
            TieBreak::Lifo => u64::MAX - n,
        }
    }
}

type OpenList = BinaryHeap<Reverse<(u32, u64, StateId)>>;

/// Greedy best-first search; plans are not optimal.
pub fn gbfs<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    h: &mut H,
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    match config.evaluation {
        Evaluation::Lazy => lazy_gbfs(task, h, config),
        Evaluation::Eager => eager_gbfs(task, h, config),
    }
}

/// Two open lists (all, preferred) chosen in turn, the preferred one boosted on progress.
struct Alternation {
    priority: [i64; 2],
}

impl Alternation {
    const BOOST: i64 = 1000;

    fn pick(&mut self, empty: [bool; 2]) -> Option<usize> {
        let which = match empty {
            [true, true] => return None,
            [false, true] => 0,
            [true, false] => 1,
            [false, false] => usize::from(self.priority[1] < self.priority[0]),
        };
        self.priority[which] += 1;
        Some(which)
    }

    fn boost(&mut self) {
        self.priority[1] -= Alternation::BOOST;
    }
}

fn lazy_gbfs<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    h: &mut H,
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    let clock = Clock::new(config.limits);
    let mut stats = Stats::default();
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut parents = Parents::new();
    let mut preferred: Vec<T::Action> = Vec::new();
    let mut open: [BinaryHeap<Reverse<LazyEntry<T::Action>>>; 2] =
        [BinaryHeap::new(), BinaryHeap::new()];
    let mut alternation = Alternation { priority: [0; 2] };
    let mut counter = 0u64;
    let want_preferred = config.preferred_operators;
    let mut state = task.initial_state();
    let mut succ = vec![0u64; task.state_len()];
    let mut applicable = Vec::new();
    let mut best_h = u32::MAX;
    let mut current: (StateId, Option<(StateId, T::Action)>) = (0, None);
    registry.insert(&state);
    let (status, goal) = loop {
        let (id, via) = current;
        if let Some((parent, a)) = via {
            parents.set(id, parent, a);
        }
        if task.is_goal(&state) {
            break (Status::Solved, Some(id));
        }
        stats.evaluated += 1;
        preferred.clear();
        if let Some(value) = h.evaluate(&state, want_preferred.then_some(&mut preferred)) {
            if value < best_h {
                if best_h != u32::MAX && want_preferred {
                    alternation.boost();
                }
                best_h = value;
            }
            if let Some(limit) = clock.exceeded(stats.expanded) {
                break (limit, None);
            }
            stats.expanded += 1;
            applicable.clear();
            task.applicable(&state, &mut applicable);
            applicable.sort_by_key(|a| preferred.contains(a) == (config.ties == TieBreak::Fifo));
            for &a in &applicable {
                counter += 1;
                stats.generated += 1;
                let key = config.order(counter);
                open[0].push(Reverse((value, key, id, a)));
                if want_preferred && preferred.contains(&a) {
                    open[1].push(Reverse((value, key, id, a)));
                }
            }
        }
        let next = loop {
            let Some(which) = alternation.pick([open[0].is_empty(), open[1].is_empty()]) else {
                break None;
            };
            let Reverse((_, _, parent, a)) = open[which].pop().expect("chosen list is non-empty");
            task.apply(registry.get(parent), a, &mut succ);
            let (sid, new) = registry.insert(&succ);
            if new {
                break Some((sid, parent, a));
            }
        };
        let Some((sid, parent, a)) = next else {
            break (Status::Unsolvable, None);
        };
        std::mem::swap(&mut state, &mut succ);
        current = (sid, Some((parent, a)));
    };
    let plan = goal.map(|id| parents.plan_to(id));
    let extra = parents.bytes() + (open[0].capacity() + open[1].capacity()) * 24;
    finish(status, plan, stats, &clock, &registry, extra)
}

fn eager_gbfs<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    h: &mut H,
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    let clock = Clock::new(config.limits);
    let mut stats = Stats::default();
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut parents = Parents::new();
    let mut preferred: Vec<T::Action> = Vec::new();
    let mut preferred_of: Vec<Vec<T::Action>> = Vec::new();
    let mut open: [OpenList; 2] = [BinaryHeap::new(), BinaryHeap::new()];
    let mut alternation = Alternation { priority: [0; 2] };
    let mut counter = 0u64;
    let init = task.initial_state();
    registry.insert(&init);
    stats.evaluated += 1;
    let want_preferred = config.preferred_operators;
    let Some(h0) = h.evaluate(&init, want_preferred.then_some(&mut preferred)) else {
        return finish(Status::Unsolvable, None, stats, &clock, &registry, 0);
    };
    if task.is_goal(&init) {
        return finish(
            Status::Solved,
            Some(Vec::new()),
            stats,
            &clock,
            &registry,
            0,
        );
    }
    preferred_of.push(std::mem::take(&mut preferred));
    open[0].push(Reverse((h0, counter, 0)));
    let mut best_h = h0;
    let mut expanded_flag: Vec<bool> = vec![false];
    let mut state = vec![0u64; task.state_len()];
    let mut succ = vec![0u64; task.state_len()];
    let mut applicable = Vec::new();
    let (status, goal) = 'search: loop {
        let Some(which) = alternation.pick([open[0].is_empty(), open[1].is_empty()]) else {
            break (Status::Unsolvable, None);
        };
        let Reverse((_, _, id)) = open[which].pop().expect("chosen list is non-empty");
        if expanded_flag[id as usize] {
            continue;
        }
        if let Some(limit) = clock.exceeded(stats.expanded) {
            break (limit, None);
        }
        expanded_flag[id as usize] = true;
        stats.expanded += 1;
        state.copy_from_slice(registry.get(id));
        let helpful = std::mem::take(&mut preferred_of[id as usize]);
        applicable.clear();
        task.applicable(&state, &mut applicable);
        let parent_hash = registry.hash(&state);
        for &a in &applicable {
            task.apply(&state, a, &mut succ);
            stats.generated += 1;
            let (sid, new) =
                registry.insert_hashed(&succ, registry.successor_hash(parent_hash, &state, &succ));
            if !new {
                continue;
            }
            parents.set(sid, id, a);
            expanded_flag.push(false);
            if task.is_goal(&succ) {
                break 'search (Status::Solved, Some(sid));
            }
            stats.evaluated += 1;
            preferred.clear();
            let value = h.evaluate(&succ, want_preferred.then_some(&mut preferred));
            preferred_of.push(if want_preferred {
                preferred.clone()
            } else {
                Vec::new()
            });
            let Some(value) = value else { continue };
            counter += 1;
            let key = config.order(counter);
            open[0].push(Reverse((value, key, sid)));
            if want_preferred && helpful.contains(&a) {
                open[1].push(Reverse((value, key, sid)));
            }
            if value < best_h {
                best_h = value;
                if want_preferred {
                    alternation.boost();
                }
            }
        }
    };
    let plan = goal.map(|id| parents.plan_to(id));
    let extra = parents.bytes()
        + expanded_flag.capacity()
        + preferred_of
            .iter()
            .map(|p| p.capacity() * 4 + 24)
            .sum::<usize>()
        + (open[0].capacity() + open[1].capacity()) * 16;
    finish(status, plan, stats, &clock, &registry, extra)
}
