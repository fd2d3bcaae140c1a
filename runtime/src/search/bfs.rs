//! Breadth-first search: optimal for unit costs.
//!
//! Invariant: states enter the registry in breadth-first order, so the registry itself is the
//! queue: expanding ids `0, 1, 2, ...` in turn is expanding layer by layer.

use super::{finish, Clock, Limits, Outcome, Parents, SearchTask, Stats, Status};
use crate::state::StateRegistry;

#[derive(Clone, Copy, Debug, Default)]
pub struct BfsConfig {
    pub limits: Limits,
    /// Expand the whole reachable space instead of stopping at the first goal state
    /// (for throughput measurements); the plan returned is still a shortest one.
    pub exhaust: bool,
}

pub fn bfs<T: SearchTask>(task: &T, config: &BfsConfig) -> Outcome<T::Action> {
    let clock = Clock::new(config.limits);
    let mut stats = Stats::default();
    let mut registry = StateRegistry::new(task.state_len(), task.state_bits());
    let mut parents = Parents::new();
    let init = task.initial_state();
    registry.insert(&init);
    let mut goal = task.is_goal(&init).then_some(0);
    let mut state = vec![0u64; task.state_len()];
    let mut scratch = vec![0u64; task.state_len()];
    let mut next = 0u32;
    let status = loop {
        if goal.is_some() && !config.exhaust {
            break Status::Solved;
        }
        if next as usize == registry.count() {
            break if goal.is_some() {
                Status::Solved
            } else {
                Status::Unsolvable
            };
        }
        if let Some(limit) = clock.exceeded(stats.expanded) {
            break limit;
        }
        state.copy_from_slice(registry.get(next));
        let h = registry.hash(&state);
        stats.expanded += 1;
        let parent = next;
        task.for_each_successor(&state, &mut scratch, |a, succ| {
            stats.generated += 1;
            let (id, new) = registry.insert_hashed(succ, registry.successor_hash(h, &state, succ));
            if new {
                parents.set(id, parent, a);
                if goal.is_none() && task.is_goal(succ) {
                    goal = Some(id);
                }
            }
        });
        next += 1;
    };
    let plan = match status {
        Status::Solved => goal.map(|g| parents.plan_to(g)),
        _ => None,
    };
    finish(status, plan, stats, &clock, &registry, parents.bytes())
}
