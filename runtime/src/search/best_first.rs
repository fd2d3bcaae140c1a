//! Best-first search: A* with eager evaluation (f = g + h, reopening on cheaper paths; ties
//! on f broken by the lower h, then first-in-first-out) and greedy best-first search (h
//! only, optionally with a second open list for states reached by preferred operators, as in
//! Fast Downward's `eager_greedy`/`lazy_greedy` with `boost=1000`), lazy greedy search also
//! alternating between several heuristics as LAMA does ([`lazy_alternating`]).
//!
//! Greedy search evaluates lazily by default (a state when it is selected, see
//! [`Evaluation`]) and breaks ties among equal values oldest first ([`TieBreak::Fifo`]); both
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
    #[default]
    Fifo,
    /// Newest first: plateaus are walked depth-first.
    Lifo,
}

/// Rationale for the defaults (lazy, oldest first): chosen on the 94 problems of the IPC
/// corpus (`gasp bench corpus`, 30 s a run, 2026-12-19, 2 cores at load 4-5, h_FF with
/// preferred operators, no landmarks), lazy oldest-first solved 85 and lazy newest-first 84,
/// with plans 0.50x-1.54x and 0.59x-5.60x lama-first's on the problems both solved; on the
/// first 24 problems (8 families) eager newest-first solved 19 and eager oldest-first 20 of
/// 23, lazy 21 (eager drowns in childsnack's 1,000 successors a state). On droneworld_scan
/// 50x50 with 3 targets newest-first had been the better (seeds 1-10, evaluated states /
/// summed plan length as found: lazy newest-first 13,411 / 3,495, lazy oldest-first
/// 22,654 / 1,949), but shortening evened the plans (after it 1,911 lazy newest-first, 1,901
/// eager oldest-first). With LAMA's landmark graph beside h_FF (2026-12-20, load 2.6-3.7)
/// oldest-first stayed the better: 90/94 against newest-first's 87/94 (which lost
/// childsnack pfile08, hiking ptesting-2-2-8, depots-typed instance-12 and storage p23 and
/// gained tidybot p11), plans 0.98x (0.39x-1.58x) against 1.00x (0.43x-12.60x)
/// lama-first's.
#[derive(Clone, Copy, Debug, Default)]
pub struct GbfsConfig {
    pub limits: Limits,
    /// Keep a second open list for states reached by preferred operators.
    pub preferred_operators: bool,
    pub evaluation: Evaluation,
    pub ties: TieBreak,
    /// [`lazy_alternating`]: after this many expansions without a plan, start over with the
    /// other tie-breaking for the expansions left.
    pub restart_after: Option<u64>,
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

/// Open lists chosen in turn, the one picked least often so far first (the first on ties);
/// the preferred ones (odd indices: each heuristic has an open list of all entries and one
/// of those reached by preferred operators) boosted on progress.
struct Alternation {
    priority: Vec<i64>,
}

impl Alternation {
    const BOOST: i64 = 1000;

    fn new(lists: usize) -> Alternation {
        Alternation {
            priority: vec![0; lists],
        }
    }

    fn pick(&mut self, empty: &[bool]) -> Option<usize> {
        let which = (0..self.priority.len())
            .filter(|&i| !empty[i])
            .min_by_key(|&i| self.priority[i])?;
        self.priority[which] += 1;
        Some(which)
    }

    fn boost(&mut self) {
        for p in self.priority.iter_mut().skip(1).step_by(2) {
            *p -= Alternation::BOOST;
        }
    }
}

fn lazy_gbfs<T: SearchTask, H: Heuristic<T::Action>>(
    task: &T,
    h: &mut H,
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    lazy_alternating(task, &mut [h as &mut dyn Heuristic<T::Action>], config)
}

/// Lazy greedy best-first search alternating between heuristics, as LAMA's first iteration
/// does (Fast Downward's `lazy_greedy([h1, h2], preferred=[h1])`): each heuristic has an open
/// list of every successor and (with preferred operators) one of those reached by the first
/// heuristic's preferred operators, the lists taken in turn, the preferred ones boosted
/// whenever some heuristic reaches a value below its best so far. A state any heuristic
/// calls a dead end is not expanded. With one heuristic and no restart this is [`gbfs`]
/// with lazy evaluation.
///
/// With [`GbfsConfig::restart_after`], a search that has not found a plan after that many
/// expansions starts over with the other tie-breaking (the heuristics kept: a path-dependent
/// one is told the new search's states), and the statistics are the two searches' sums.
pub fn lazy_alternating<T: SearchTask>(
    task: &T,
    heuristics: &mut [&mut dyn Heuristic<T::Action>],
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    let Some(switch) = config.restart_after else {
        return lazy_once(task, heuristics, config);
    };
    let start = std::time::Instant::now();
    let wanted = config.limits.max_expansions;
    let first = lazy_once(
        task,
        heuristics,
        &GbfsConfig {
            limits: Limits {
                max_expansions: Some(wanted.map_or(switch, |m| m.min(switch))),
                ..config.limits
            },
            ..*config
        },
    );
    if first.status != Status::NodeLimit || wanted.is_some_and(|m| m <= switch) {
        return first;
    }
    let mut second = lazy_once(
        task,
        heuristics,
        &GbfsConfig {
            limits: Limits {
                max_expansions: wanted.map(|m| m - first.stats.expanded),
                ..config.limits
            },
            ties: match config.ties {
                TieBreak::Fifo => TieBreak::Lifo,
                TieBreak::Lifo => TieBreak::Fifo,
            },
            ..*config
        },
    );
    let (a, b) = (&first.stats, &mut second.stats);
    b.expanded += a.expanded;
    b.generated += a.generated;
    b.evaluated += a.evaluated;
    b.states += a.states;
    b.search_bytes = b.search_bytes.max(a.search_bytes);
    b.wall_s = start.elapsed().as_secs_f64();
    second
}

fn lazy_once<T: SearchTask>(
    task: &T,
    heuristics: &mut [&mut dyn Heuristic<T::Action>],
    config: &GbfsConfig,
) -> Outcome<T::Action> {
    let clock = Clock::new(config.limits);
    let mut stats = Stats::default();
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut parents = Parents::new();
    let mut preferred: Vec<T::Action> = Vec::new();
    let k = heuristics.len();
    let mut open: Vec<BinaryHeap<Reverse<LazyEntry<T::Action>>>> =
        (0..2 * k).map(|_| BinaryHeap::new()).collect();
    let mut alternation = Alternation::new(2 * k);
    let mut counter = 0u64;
    let want_preferred = config.preferred_operators;
    let mut state = task.initial_state();
    let mut succ = vec![0u64; task.state_len()];
    let mut applicable = Vec::new();
    let mut best_h = vec![u32::MAX; k];
    let mut values = vec![0u32; k];
    let mut current: (StateId, Option<(StateId, T::Action)>) = (0, None);
    let mut empty = vec![true; 2 * k];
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
        let mut dead = false;
        for (i, h) in heuristics.iter_mut().enumerate() {
            h.reached(id, via.map(|(parent, _)| parent));
            let wants = want_preferred && i == 0;
            match h.evaluate(&state, wants.then_some(&mut preferred)) {
                Some(v) => values[i] = v,
                None => {
                    dead = true;
                    break;
                }
            }
        }
        if !dead {
            let mut progress = false;
            for (best, &v) in best_h.iter_mut().zip(&values) {
                if v < *best {
                    progress |= *best != u32::MAX;
                    *best = v;
                }
            }
            if progress && want_preferred {
                alternation.boost();
            }
            if let Some(limit) = clock.exceeded(stats.expanded) {
                break (limit, None);
            }
            stats.expanded += 1;
            applicable.clear();
            task.applicable(&state, &mut applicable);
            // Rationale: among siblings of equal value the preferred ones are popped last,
            // whichever the ties. Popping them first lost depot p12 on the corpus (gbfs-ff
            // 89/94 against 90/94, 30 s each, 2026-12-20).
            applicable.sort_by_key(|a| preferred.contains(a) == (config.ties == TieBreak::Fifo));
            for &a in &applicable {
                counter += 1;
                stats.generated += 1;
                let key = config.order(counter);
                let is_preferred = want_preferred && preferred.contains(&a);
                for (i, &value) in values.iter().enumerate() {
                    open[2 * i].push(Reverse((value, key, id, a)));
                    if is_preferred {
                        open[2 * i + 1].push(Reverse((value, key, id, a)));
                    }
                }
            }
        }
        let next = loop {
            for (e, list) in empty.iter_mut().zip(&open) {
                *e = list.is_empty();
            }
            let Some(which) = alternation.pick(&empty) else {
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
    let extra = parents.bytes() + open.iter().map(|l| l.capacity() * 24).sum::<usize>();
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
    let mut alternation = Alternation::new(2);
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
        let Some(which) = alternation.pick(&[open[0].is_empty(), open[1].is_empty()]) else {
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
