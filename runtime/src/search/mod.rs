//! Classical search over any [`SearchTask`]: breadth-first search, A* and greedy best-first
//! search, with duplicate detection on states in a [`StateRegistry`](crate::state::StateRegistry),
//! node and time limits, and one [`Stats`] record for all of them.
//!
//! Rationale: the algorithms are generic over the task so that the domain compiler's
//! specialized successor generators run the same search code, monomorphized.

mod best_first;
mod bfs;
pub mod gbfs_gnn;
pub mod neighbourhood;
#[cfg(test)]
mod oracle;
mod policy;
mod shorten;

use std::time::Instant;

use serde::Serialize;

pub use best_first::{astar, gbfs, lazy_alternating, Evaluation, GbfsConfig, TieBreak};
pub use bfs::{bfs, BfsConfig};
pub use gbfs_gnn::{gbfs_gnn, Collected, GbfsGnnConfig, Guide, GuideStats, PolicyGuide};
pub use neighbourhood::{improve, NeighbourhoodConfig};
pub use policy::{follow_policy, PolicyStep};
pub use shorten::{shorten, ShortenConfig};

use crate::budget::{Budget, Exhausted};
use crate::state::{StateId, StateRegistry};
use crate::task::{ActionId, Task};

/// What a search needs of a task: fixed-length states, a goal test and successors.
pub trait SearchTask {
    /// A ground action, as the task names it.
    type Action: Copy + Ord + std::fmt::Debug;

    fn state_len(&self) -> usize;
    /// How many low bits of a state can be set (the registry indexes small states directly).
    fn state_bits(&self) -> usize {
        self.state_len() * 64
    }
    fn initial_state(&self) -> Vec<u64>;
    fn is_goal(&self, state: &[u64]) -> bool;
    /// Appends the actions applicable in `state`, in a deterministic order.
    fn applicable(&self, state: &[u64], out: &mut Vec<Self::Action>);
    /// The successor of `state` under applicable action `a`.
    fn apply(&self, state: &[u64], a: Self::Action, out: &mut [u64]);

    /// Calls `f(action, successor)` for every applicable action, in the order of
    /// [`applicable`](SearchTask::applicable); `scratch` has `state_len` words.
    fn for_each_successor<F: FnMut(Self::Action, &[u64])>(
        &self,
        state: &[u64],
        scratch: &mut [u64],
        mut f: F,
    ) {
        let mut actions = Vec::new();
        self.applicable(state, &mut actions);
        for a in actions {
            self.apply(state, a, scratch);
            f(a, scratch);
        }
    }
}

impl SearchTask for Task {
    type Action = ActionId;

    fn state_len(&self) -> usize {
        self.state_words()
    }

    fn state_bits(&self) -> usize {
        self.fluents.len()
    }

    fn initial_state(&self) -> Vec<u64> {
        self.init.clone()
    }

    fn is_goal(&self, state: &[u64]) -> bool {
        Task::is_goal(self, state)
    }

    fn applicable(&self, state: &[u64], out: &mut Vec<ActionId>) {
        Task::applicable(self, state, out)
    }

    fn apply(&self, state: &[u64], a: ActionId, out: &mut [u64]) {
        Task::apply(self, state, a, out)
    }
}

/// A grounded task whose successor generator tests every ground action in every state: the
/// baseline that [`Task::applicable`]'s per-fluent index of actions is measured against
/// (`gasp bench search --engine unindexed`). Actions come in the task's order.
pub struct EveryAction<'a>(pub &'a Task);

impl SearchTask for EveryAction<'_> {
    type Action = ActionId;

    fn state_len(&self) -> usize {
        self.0.state_len()
    }

    fn state_bits(&self) -> usize {
        self.0.state_bits()
    }

    fn initial_state(&self) -> Vec<u64> {
        self.0.initial_state()
    }

    fn is_goal(&self, state: &[u64]) -> bool {
        self.0.is_goal(state)
    }

    fn applicable(&self, state: &[u64], out: &mut Vec<ActionId>) {
        out.extend(
            (0..self.0.actions.len() as ActionId).filter(|&a| self.0.is_applicable(state, a)),
        );
    }

    fn apply(&self, state: &[u64], a: ActionId, out: &mut [u64]) {
        self.0.apply(state, a, out)
    }
}

/// When a search stops without a result: its share of the command's [`Budget`] and an
/// expansion limit of its own.
#[derive(Clone, Copy, Debug, Default)]
pub struct Limits {
    pub budget: Budget,
    pub max_expansions: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// A plan was found.
    Solved,
    /// The reachable space (pruned by the heuristic's dead ends) holds no goal state.
    Unsolvable,
    /// A path-following planner (the greedy policy) reached a state with no action left to
    /// take: that path failed, which says nothing of the problem.
    DeadEnd,
    TimeLimit,
    NodeLimit,
    /// The memory in use reached the budget's limit.
    MemoryLimit,
}

impl From<Exhausted> for Status {
    /// The status of a search whose budget ran out.
    fn from(e: Exhausted) -> Status {
        match e {
            Exhausted::Time => Status::TimeLimit,
            Exhausted::Memory { .. } => Status::MemoryLimit,
        }
    }
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Stats {
    pub expanded: u64,
    pub generated: u64,
    pub evaluated: u64,
    /// Distinct states registered.
    pub states: u64,
    pub plan_length: Option<usize>,
    pub wall_s: f64,
    /// Bytes held by the search's own tables (registry, parents, open lists) at the end.
    pub search_bytes: usize,
}

#[derive(Clone, Debug)]
pub struct Outcome<A = ActionId> {
    pub status: Status,
    pub plan: Option<Vec<A>>,
    pub stats: Stats,
}

/// Limit checks. Reading the clock costs ~25 ns, so it is read every `stride` expansions,
/// the stride adapting to keep checks about a millisecond apart: 256 when expansions are
/// cheap, down to every expansion when one takes long (large tasks, slow heuristics).
///
/// Rationale: the search stops for memory while half as much again as it holds would still
/// fit ([`Budget::check_with_growth`]): its tables grow by doubling, and a growth that does
/// not fit would meet the allocator's ceiling (see [`crate::budget`]) and end the process
/// instead of the search.
struct Clock {
    start: Instant,
    limits: Limits,
    stride: std::cell::Cell<u64>,
    next_check: std::cell::Cell<u64>,
    last_check: std::cell::Cell<Instant>,
}

const MAX_STRIDE: u64 = 256;

impl Clock {
    fn new(limits: Limits) -> Clock {
        let start = Instant::now();
        Clock {
            start,
            limits,
            stride: std::cell::Cell::new(1),
            next_check: std::cell::Cell::new(0),
            last_check: std::cell::Cell::new(start),
        }
    }

    fn exceeded(&self, expanded: u64) -> Option<Status> {
        if self.limits.max_expansions.is_some_and(|m| expanded >= m) {
            return Some(Status::NodeLimit);
        }
        if expanded < self.next_check.get() {
            return None;
        }
        let now = Instant::now();
        let since = now.duration_since(self.last_check.get());
        let stride = self.stride.get();
        let stride = if since.as_micros() > 2000 {
            (stride / 2).max(1)
        } else if since.as_micros() < 500 {
            (stride * 2).min(MAX_STRIDE)
        } else {
            stride
        };
        self.stride.set(stride);
        self.next_check.set(expanded + stride);
        self.last_check.set(now);
        self.limits
            .budget
            .check_with_growth()
            .err()
            .map(Status::from)
    }
}

/// Parent pointers by state id, for plan extraction; the initial state (id 0) has none.
struct Parents<A> {
    of: Vec<Option<(StateId, A)>>,
}

impl<A: Copy> Parents<A> {
    fn new() -> Parents<A> {
        Parents { of: vec![None] }
    }

    fn set(&mut self, state: StateId, parent: StateId, action: A) {
        let i = state as usize;
        if i == self.of.len() {
            self.of.push(Some((parent, action)));
            return;
        }
        if self.of.len() < i {
            self.of.resize(i + 1, None);
        }
        self.of[i] = Some((parent, action));
    }

    fn plan_to(&self, mut state: StateId) -> Vec<A> {
        let mut plan = Vec::new();
        while let Some((parent, action)) = self.of[state as usize] {
            plan.push(action);
            state = parent;
        }
        plan.reverse();
        plan
    }

    fn bytes(&self) -> usize {
        self.of.capacity() * std::mem::size_of::<Option<(StateId, A)>>()
    }
}

fn finish<A>(
    status: Status,
    plan: Option<Vec<A>>,
    mut stats: Stats,
    clock: &Clock,
    registry: &StateRegistry,
    extra_bytes: usize,
) -> Outcome<A> {
    stats.plan_length = plan.as_ref().map(Vec::len);
    stats.wall_s = clock.start.elapsed().as_secs_f64();
    stats.states = registry.count() as u64;
    stats.search_bytes = registry.heap_bytes() + extra_bytes;
    Outcome {
        status,
        plan,
        stats,
    }
}

#[cfg(test)]
mod tests {
    use gasp_compiler::{load_domain, load_problem, Source};

    use super::*;
    use crate::graph::fixtures::{scan_grid, BLOCKS, BLOCKS_4, SCAN};

    /// Along a walk that takes the `k`-th applicable action in step `k`, testing every action
    /// finds the actions the index finds, in every state.
    #[test]
    fn every_action_agrees_with_the_index() {
        for (domain, problem) in [(SCAN, scan_grid(4)), (BLOCKS, BLOCKS_4.to_string())] {
            let d = load_domain(&Source::new("d.pddl", domain)).unwrap();
            let p = load_problem(&d, &Source::new("p.pddl", problem)).unwrap();
            let task = Task::ground(&d, &p);
            let every = EveryAction(&task);
            let mut state = task.init.clone();
            let mut next = vec![0; state.len()];
            for k in 0..40 {
                let (mut indexed, mut all) = (Vec::new(), Vec::new());
                task.applicable(&state, &mut indexed);
                every.applicable(&state, &mut all);
                indexed.sort_unstable();
                assert_eq!(indexed, all, "{} step {k}", d.name);
                if all.is_empty() {
                    break;
                }
                task.apply(&state, all[k % all.len()], &mut next);
                state.clone_from(&next);
            }
        }
    }

    /// A second heuristic that records the path it is told of and calls every state but
    /// those it allows a dead end.
    struct Recorder {
        evaluated: Vec<(StateId, Option<StateId>)>,
        next: Option<(StateId, Option<StateId>)>,
        alive: fn(StateId) -> bool,
    }

    impl crate::heuristics::Heuristic for Recorder {
        fn name(&self) -> &'static str {
            "recorder"
        }
        fn reached(&mut self, id: StateId, parent: Option<StateId>) {
            self.next = Some((id, parent));
        }
        fn evaluate(&mut self, _: &[u64], _: Option<&mut Vec<ActionId>>) -> Option<u32> {
            let (id, parent) = self.next.take().expect("reached before every evaluation");
            self.evaluated.push((id, parent));
            (self.alive)(id).then_some(0)
        }
    }

    fn blocks() -> Task {
        let d = load_domain(&Source::new("d.pddl", BLOCKS)).unwrap();
        let p = load_problem(&d, &Source::new("p.pddl", BLOCKS_4.to_string())).unwrap();
        Task::ground(&d, &p)
    }

    /// Alternating h_FF with a second heuristic: each state is evaluated once, after its
    /// parent, and the plan reaches the goal.
    #[test]
    fn alternation_tells_each_heuristic_the_path() {
        use crate::heuristics::{Heuristic, LandmarkCount, Relaxation, RelaxedHeuristic};
        let task = blocks();
        let mut ff = RelaxedHeuristic::new(&task, Relaxation::FF);
        let mut recorder = Recorder {
            evaluated: Vec::new(),
            next: None,
            alive: |_| true,
        };
        let config = GbfsConfig {
            preferred_operators: true,
            ..GbfsConfig::default()
        };
        let both: [&mut dyn Heuristic<ActionId>; 2] = [&mut ff, &mut recorder];
        let outcome = lazy_alternating(&task, &mut { both }, &config);
        assert_eq!(outcome.status, Status::Solved);
        let mut state = task.init.clone();
        let mut next = state.clone();
        for &a in outcome.plan.as_ref().unwrap() {
            task.apply(&state, a, &mut next);
            state.clone_from(&next);
        }
        assert!(task.is_goal(&state));
        let seen = &recorder.evaluated;
        assert_eq!(seen[0], (0, None));
        assert_eq!(seen.len() as u64, outcome.stats.evaluated);
        for (i, &(id, parent)) in seen.iter().enumerate().skip(1) {
            let p = parent.expect("only the initial state has no parent");
            assert!(seen[..i].iter().any(|&(e, _)| e == p), "{id}'s parent {p}");
            assert!(seen[..i].iter().all(|&(e, _)| e != id), "{id} twice");
        }
        let mut lm = LandmarkCount::new(&task, &Budget::default());
        let mut ff = RelaxedHeuristic::new(&task, Relaxation::FF);
        let with_landmarks: [&mut dyn Heuristic<ActionId>; 2] = [&mut ff, &mut lm];
        let lama = lazy_alternating(&task, &mut { with_landmarks }, &config);
        assert_eq!(lama.status, Status::Solved);
    }

    /// A search that finds nothing in `restart_after` expansions starts over with the other
    /// ties: its plan is the other ties' plan, its statistics the sums; a limit on expansions
    /// holds across both.
    #[test]
    fn a_restart_switches_the_ties_and_sums_the_work() {
        use crate::heuristics::{Heuristic, Relaxation, RelaxedHeuristic};
        let task = blocks();
        let run = |ties, restart_after, max_expansions| {
            let mut ff = RelaxedHeuristic::new(&task, Relaxation::FF);
            let one: [&mut dyn Heuristic<ActionId>; 1] = [&mut ff];
            let config = GbfsConfig {
                limits: Limits {
                    max_expansions,
                    ..Limits::default()
                },
                preferred_operators: true,
                ties,
                restart_after,
                ..GbfsConfig::default()
            };
            lazy_alternating(&task, &mut { one }, &config)
        };
        let lifo = run(TieBreak::Lifo, None, None);
        assert_eq!(lifo.status, Status::Solved);
        assert!(lifo.stats.expanded > 2, "{:?}", lifo.stats);
        let restarted = run(TieBreak::Fifo, Some(2), None);
        assert_eq!(restarted.status, Status::Solved);
        assert_eq!(restarted.plan, lifo.plan);
        assert_eq!(restarted.stats.expanded, lifo.stats.expanded + 2);
        let capped = run(TieBreak::Fifo, Some(2), Some(lifo.stats.expanded + 1));
        assert_eq!(capped.status, Status::NodeLimit);
        assert_eq!(capped.stats.expanded, lifo.stats.expanded + 1);
        let within = run(TieBreak::Fifo, Some(2), Some(2));
        assert_eq!(
            (within.status, within.stats.expanded),
            (Status::NodeLimit, 2)
        );
    }

    /// A state the second heuristic calls a dead end is not expanded, whatever h_FF says.
    #[test]
    fn a_dead_end_to_any_heuristic_is_not_expanded() {
        use crate::heuristics::{Heuristic, Relaxation, RelaxedHeuristic};
        let task = blocks();
        let mut ff = RelaxedHeuristic::new(&task, Relaxation::FF);
        let mut recorder = Recorder {
            evaluated: Vec::new(),
            next: None,
            alive: |id| id == 0,
        };
        let both: [&mut dyn Heuristic<ActionId>; 2] = [&mut ff, &mut recorder];
        let outcome = lazy_alternating(&task, &mut { both }, &GbfsConfig::default());
        assert_eq!(outcome.status, Status::Unsolvable);
        assert_eq!(outcome.stats.expanded, 1);
    }
}
