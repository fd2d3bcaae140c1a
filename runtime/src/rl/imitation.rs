//! The imitation term of training: on a problem small enough to explore whole, every state's
//! distance to the goal says which of its actions start an optimal plan, and PPO's loss gains
//! `-log` of the probability the policy gives those actions together, over the states its
//! episodes visited (the DAgger way: labels for the states the learner reaches, not only for
//! an expert's path).
//!
//! Rationale: PPO alone learned droneworld_scan's moves but not its turns. A wrong turn costs
//! two steps, 0.02 of an episode's return of about 3, well inside the noise of the
//! advantages, and the policy trained 600 iterations turned right or left with nearly the
//! same probability whatever its heading (0.54 against 0.46 at 50x50, where its plans were
//! 1.70x optimal). The distances of a 15x15 problem with three targets are 7,200 states, a
//! few milliseconds, and they say exactly which turn is the right one.
//!
//! Invariant: a state without a label (its problem exceeded the state limit, or no goal is
//! reachable from it) adds nothing to the term; the labels are a function of the task alone.

use std::collections::{HashMap, VecDeque};

use crate::task::{ActionId, Task};

/// Every reachable state's distance to the nearest goal state (unit costs), of a task whose
/// reachable states are at most `max_states`; `None` beyond.
#[derive(Clone, Debug)]
pub struct GoalDistances {
    /// Per reachable state, its index into `distance`.
    index: HashMap<Vec<u64>, usize>,
    /// Per state, its distance; `u32::MAX` where no goal is reachable.
    distance: Vec<u32>,
}

impl GoalDistances {
    /// Explores `task`'s reachable states breadth-first, then searches backwards from its goal
    /// states; `None` as soon as more than `max_states` states are reached.
    pub fn new(task: &Task, max_states: usize) -> Option<GoalDistances> {
        let mut seen = vec![task.init.clone()];
        let mut index = HashMap::from([(task.init.clone(), 0usize)]);
        let mut back: Vec<Vec<u32>> = vec![Vec::new()];
        let (mut actions, mut next) = (Vec::new(), vec![0; task.state_words()]);
        let mut i = 0;
        while i < seen.len() {
            actions.clear();
            task.applicable(&seen[i], &mut actions);
            for &a in &actions {
                task.apply(&seen[i], a, &mut next);
                let j = match index.get(&next) {
                    Some(&j) => j,
                    None => {
                        if seen.len() == max_states {
                            return None;
                        }
                        index.insert(next.clone(), seen.len());
                        seen.push(next.clone());
                        back.push(Vec::new());
                        seen.len() - 1
                    }
                };
                back[j].push(i as u32);
            }
            i += 1;
        }
        let mut distance = vec![u32::MAX; seen.len()];
        let mut queue: VecDeque<usize> = (0..seen.len())
            .filter(|&j| task.is_goal(&seen[j]))
            .collect();
        for &j in &queue {
            distance[j] = 0;
        }
        while let Some(j) = queue.pop_front() {
            for &p in &back[j] {
                let p = p as usize;
                if distance[p] == u32::MAX {
                    distance[p] = distance[j] + 1;
                    queue.push_back(p);
                }
            }
        }
        Some(GoalDistances { index, distance })
    }

    /// The distance of `state` to the goal, `None` if no goal is reachable from it or it was
    /// not reached.
    pub fn of(&self, state: &[u64]) -> Option<u32> {
        let &i = self.index.get(state)?;
        Some(self.distance[i]).filter(|&d| d != u32::MAX)
    }

    /// Per action of `actions` (applicable in `state`): whether it starts an optimal plan
    /// from `state`; empty when `state` has no distance.
    pub fn optimal(&self, task: &Task, state: &[u64], actions: &[ActionId]) -> Vec<bool> {
        let Some(d) = self.of(state) else {
            return Vec::new();
        };
        let mut next = vec![0; state.len()];
        actions
            .iter()
            .map(|&a| {
                task.apply(state, a, &mut next);
                self.of(&next).is_some_and(|n| n + 1 == d)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
