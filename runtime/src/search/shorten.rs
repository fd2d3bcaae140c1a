//! Plan shortening by bounded local search: from each state on the plan, a breadth-first
//! search of depth at most `depth` looks for a later state of the plan; the segment between
//! them is replaced by the shorter path found. Repeats until a pass changes nothing.
//!
//! Rationale: greedy search on grid domains returns valid plans with detours (a plateau
//! walked the long way round); shortcuts of a few steps straighten them at a cost linear in
//! the plan length. Every step of the result is a real transition of the task, so the result
//! is as valid as the input.

use rustc_hash::FxHashMap;

use super::SearchTask;

pub fn shorten<T: SearchTask>(task: &T, plan: &[T::Action], depth: usize) -> Vec<T::Action> {
    let mut plan = plan.to_vec();
    if depth == 0 {
        return plan;
    }
    loop {
        let shorter = shorten_once(task, &plan, depth);
        if shorter.len() >= plan.len() {
            return plan;
        }
        plan = shorter;
    }
}

fn shorten_once<T: SearchTask>(task: &T, plan: &[T::Action], depth: usize) -> Vec<T::Action> {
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
        let mut layer: Vec<(Vec<u64>, Vec<T::Action>)> = vec![(states[i].clone(), Vec::new())];
        let mut seen: FxHashMap<Vec<u64>, ()> = FxHashMap::default();
        seen.insert(states[i].clone(), ());
        let mut best: Option<(usize, Vec<T::Action>)> = None;
        for d in 1..=depth {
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
    out
}

#[cfg(test)]
mod tests {
    use super::shorten;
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
        let short = shorten(&task, &detour, 3);
        assert_eq!(short, vec![1, 1, 1, 1, 1]);
        assert!(task.is_goal(&replay(&task, &short)));
    }

    #[test]
    fn depth_zero_and_optimal_plans_are_unchanged() {
        let task = Line(4);
        assert_eq!(shorten(&task, &[1, 0, 1, 1, 1], 0), vec![1, 0, 1, 1, 1]);
        assert_eq!(shorten(&task, &[1, 1, 1], 3), vec![1, 1, 1]);
    }
}
