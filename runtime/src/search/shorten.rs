//! Plan shortening by bounded local search: from each state on the plan, a breadth-first
//! search of depth at most `depth` looks for a later state of the plan; the segment between
//! them is replaced by the shorter path found. Repeats until a pass changes nothing.
//!
//! Rationale: greedy search on grid domains returns valid plans with detours (a plateau
//! walked the long way round); shortcuts of a few steps straighten them at a cost linear in
//! the plan length. Every step of the result is a real transition of the task, so the result
//! is as valid as the input.
//!
//! Invariant: the work is bounded. A local search explores `b^depth` states for branching
//! factor `b`, so it stops after [`ShortenConfig::max_states_per_step`] states, at the depth
//! of the rest of the plan, or at the deadline (keeping the best shortcut found so far), and
//! once the budget runs out the rest of the plan is kept as it is: the result is always a
//! valid plan no longer than the input.

use rustc_hash::FxHashMap;

use super::SearchTask;
use crate::budget::Budget;

#[derive(Clone, Copy, Debug)]
pub struct ShortenConfig {
    /// Steps a shortcut may have (0: no shortening).
    pub depth: usize,
    /// States one local search may generate.
    pub max_states_per_step: usize,
    pub budget: Budget,
}

impl Default for ShortenConfig {
    fn default() -> ShortenConfig {
        ShortenConfig {
            depth: 3,
            max_states_per_step: 4096,
            budget: Budget::UNLIMITED,
        }
    }
}

pub fn shorten<T: SearchTask>(
    task: &T,
    plan: &[T::Action],
    config: &ShortenConfig,
) -> Vec<T::Action> {
    let mut plan = plan.to_vec();
    if config.depth == 0 {
        return plan;
    }
    loop {
        let (shorter, complete) = shorten_once(task, &plan, config);
        if shorter.len() >= plan.len() {
            return plan;
        }
        plan = shorter;
        if !complete {
            return plan;
        }
    }
}

/// One pass; `false` if the budget ran out before its end (the rest of the plan is kept).
fn shorten_once<T: SearchTask>(
    task: &T,
    plan: &[T::Action],
    config: &ShortenConfig,
) -> (Vec<T::Action>, bool) {
    let mut states = vec![task.initial_state()];
    let mut next = vec![0u64; task.state_len()];
    for &a in plan {
        task.apply(states.last().expect("non-empty"), a, &mut next);
        states.push(next.clone());
    }
    let mut last_index: FxHashMap<&[u64], usize> = FxHashMap::default();
    for (i, s) in states.iter().enumerate() {
        last_index.insert(s.as_slice(), i);
    }
    let mut out = Vec::with_capacity(plan.len());
    let mut applicable = Vec::new();
    let mut i = 0;
    while i < plan.len() {
        if config.budget.check().is_err() {
            out.extend_from_slice(&plan[i..]);
            return (out, false);
        }
        let mut layer: Vec<(Vec<u64>, Vec<T::Action>)> = vec![(states[i].clone(), Vec::new())];
        let mut seen: FxHashMap<Vec<u64>, ()> = FxHashMap::default();
        seen.insert(states[i].clone(), ());
        let mut best: Option<(usize, Vec<T::Action>)> = None;
        let depth = config.depth.min(plan.len() - i);
        'local: for d in 1..=depth {
            if layer.is_empty() || config.budget.time_is_up() {
                break;
            }
            let mut next_layer = Vec::new();
            for (state, path) in &layer {
                applicable.clear();
                task.applicable(state, &mut applicable);
                for &a in &applicable {
                    task.apply(state, a, &mut next);
                    if seen.contains_key(next.as_slice()) {
                        continue;
                    }
                    seen.insert(next.clone(), ());
                    let mut p = path.clone();
                    p.push(a);
                    if let Some(&j) = last_index.get(next.as_slice()) {
                        if j > i + d && best.as_ref().is_none_or(|(bj, _)| j > *bj) {
                            best = Some((j, p.clone()));
                        }
                    }
                    if seen.len() > config.max_states_per_step {
                        break 'local;
                    }
                    next_layer.push((next.clone(), p));
                }
            }
            layer = next_layer;
        }
        match best {
            Some((j, path)) => {
                out.extend(path);
                i = j;
            }
            None => {
                out.push(plan[i]);
                i += 1;
            }
        }
    }
    (out, true)
}

#[cfg(test)]
mod tests {
    use super::{shorten, ShortenConfig};
    use crate::budget::Budget;
    use crate::search::SearchTask;

    /// A line of cells 0..n with moves left and right: state = one-hot position.
    struct Line(u32);

    impl SearchTask for Line {
        type Action = u32;

        fn state_len(&self) -> usize {
            1
        }
        fn initial_state(&self) -> Vec<u64> {
            vec![1]
        }
        fn is_goal(&self, s: &[u64]) -> bool {
            s[0] == 1 << (self.0 - 1)
        }
        fn applicable(&self, s: &[u64], out: &mut Vec<u32>) {
            let p = s[0].trailing_zeros();
            if p + 1 < self.0 {
                out.push(1);
            }
            if p > 0 {
                out.push(0);
            }
        }
        fn apply(&self, s: &[u64], a: u32, out: &mut [u64]) {
            out[0] = if a == 1 { s[0] << 1 } else { s[0] >> 1 };
        }
    }

    fn depth(depth: usize) -> ShortenConfig {
        ShortenConfig {
            depth,
            ..ShortenConfig::default()
        }
    }

    fn replay(task: &Line, plan: &[u32]) -> Vec<u64> {
        let mut s = task.initial_state();
        let mut next = vec![0];
        for &a in plan {
            let mut ok = Vec::new();
            task.applicable(&s, &mut ok);
            assert!(ok.contains(&a));
            task.apply(&s, a, &mut next);
            s.clone_from(&next);
        }
        s
    }

    #[test]
    fn detours_are_cut_and_the_result_still_reaches_the_goal() {
        let task = Line(6);
        let detour = [1, 1, 0, 1, 1, 0, 1, 1, 1];
        assert!(task.is_goal(&replay(&task, &detour)));
        let short = shorten(&task, &detour, &depth(3));
        assert_eq!(short, vec![1, 1, 1, 1, 1]);
        assert!(task.is_goal(&replay(&task, &short)));
    }

    #[test]
    fn depth_zero_and_optimal_plans_are_unchanged() {
        let task = Line(4);
        assert_eq!(
            shorten(&task, &[1, 0, 1, 1, 1], &depth(0)),
            vec![1, 0, 1, 1, 1]
        );
        assert_eq!(shorten(&task, &[1, 1, 1], &depth(3)), vec![1, 1, 1]);
    }

    /// A tree of branching 30: state `n` has children `30 n + 1 ..= 30 n + 30`, so no local
    /// search finds a shortcut and an unbounded one of depth 3 generates 27,930 states.
    struct Tree(std::cell::Cell<usize>);

    impl SearchTask for Tree {
        type Action = u64;

        fn state_len(&self) -> usize {
            1
        }
        fn initial_state(&self) -> Vec<u64> {
            vec![0]
        }
        fn is_goal(&self, _: &[u64]) -> bool {
            false
        }
        fn applicable(&self, _: &[u64], out: &mut Vec<u64>) {
            out.extend(1..=30);
        }
        fn apply(&self, s: &[u64], a: u64, out: &mut [u64]) {
            self.0.set(self.0.get() + 1);
            out[0] = s[0] * 30 + a;
        }
    }

    #[test]
    fn a_spent_budget_keeps_the_plan_and_the_states_per_step_are_bounded() {
        let task = Line(6);
        let detour = [1, 1, 0, 1, 1, 0, 1, 1, 1];
        let spent = ShortenConfig {
            budget: Budget::starting_now(Some(std::time::Duration::ZERO), None),
            ..depth(3)
        };
        assert_eq!(shorten(&task, &detour, &spent), detour.to_vec());

        let applies = |max_states_per_step| {
            let tree = Tree(std::cell::Cell::new(0));
            let plan = [1, 2, 3, 4];
            let config = ShortenConfig {
                max_states_per_step,
                ..depth(3)
            };
            assert_eq!(shorten(&tree, &plan, &config), plan.to_vec());
            tree.0.get()
        };
        assert!(applies(usize::MAX) > 2 * 27_000);
        assert!(applies(100) <= 4 + 4 * 101, "{}", applies(100));

        let line = Line(6);
        let huge = depth(usize::MAX);
        assert_eq!(shorten(&line, &detour, &huge), vec![1, 1, 1, 1, 1]);
    }
}
