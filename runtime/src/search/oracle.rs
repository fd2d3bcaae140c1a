//! Test fixtures of the guided searches: a droneworld_scan task and a guide that knows every
//! state's goal distance.

use std::collections::{HashMap, VecDeque};

use gasp_compiler::{load_domain, load_problem, Source};

use super::Guide;
use crate::graph::fixtures::{scan_grid, SCAN};
use crate::state::bitset;
use crate::task::{ActionId, FluentId, Task};

pub(crate) fn scan_task(width: usize) -> (gasp_compiler::Domain, gasp_compiler::Problem, Task) {
    let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", scan_grid(width))).unwrap();
    let task = Task::ground(&domain, &problem);
    (domain, problem, task)
}

/// Every reachable state's distance to the nearest goal state, by breadth-first search
/// backwards over the reachable space.
pub(crate) fn goal_distances(task: &Task) -> HashMap<Vec<u64>, u32> {
    let mut seen = vec![task.init.clone()];
    let mut index = HashMap::from([(task.init.clone(), 0usize)]);
    let mut back: Vec<Vec<usize>> = vec![Vec::new()];
    let (mut actions, mut next) = (Vec::new(), vec![0; task.state_words()]);
    let mut i = 0;
    while i < seen.len() {
        actions.clear();
        task.applicable(&seen[i], &mut actions);
        for &a in &actions {
            task.apply(&seen[i], a, &mut next);
            let j = *index.entry(next.clone()).or_insert_with(|| {
                seen.push(next.clone());
                back.push(Vec::new());
                seen.len() - 1
            });
            back[j].push(i);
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
            if distance[p] == u32::MAX {
                distance[p] = distance[j] + 1;
                queue.push_back(p);
            }
        }
    }
    seen.into_iter().zip(distance).collect()
}

/// A guide that knows the goal distances: `pi(a|s)` proportional to `exp(-d(s'))` and
/// `V(s) = -1 - d(s)`, negative everywhere, plus `bonus` while `pending` does not hold (a
/// reward still to come, as droneworld_scan's value counts a target not yet scanned).
pub(crate) struct Oracle<'a> {
    pub(crate) task: &'a Task,
    pub(crate) distance: HashMap<Vec<u64>, u32>,
    pub(crate) evaluated: Vec<Vec<u64>>,
    pub(crate) bonus: f32,
    pub(crate) pending: Option<FluentId>,
    /// `pi(a|s)` proportional to `exp(-d(s') / temperature)`.
    pub(crate) temperature: f32,
    /// `V(s) = d(s)` instead: higher the further from the goal.
    pub(crate) misleading: bool,
}

impl<'a> Oracle<'a> {
    pub(crate) fn new(task: &'a Task) -> Oracle<'a> {
        Oracle {
            task,
            distance: goal_distances(task),
            evaluated: Vec::new(),
            bonus: 0.0,
            pending: None,
            temperature: 1.0,
            misleading: false,
        }
    }
}

impl Guide for Oracle<'_> {
    type Error = std::convert::Infallible;

    fn guide(
        &mut self,
        state: &[u64],
        actions: &[ActionId],
        log_probs: &mut Vec<f32>,
    ) -> Result<f32, Self::Error> {
        self.evaluated.push(state.to_vec());
        let mut next = vec![0; state.len()];
        let scores: Vec<f32> = actions
            .iter()
            .map(|&a| {
                self.task.apply(state, a, &mut next);
                -(self.distance[&next] as f32) / self.temperature
            })
            .collect();
        log_softmax(&scores, log_probs);
        let to_come = match self.pending {
            Some(f) if !bitset::get(state, f) => self.bonus,
            _ => 0.0,
        };
        if self.misleading {
            return Ok(self.distance[state] as f32);
        }
        Ok(-1.0 - self.distance[state] as f32 + to_come)
    }

    fn bytes(&self) -> usize {
        0
    }
}

/// `log_probs` (cleared first): the log-softmax of `scores`.
pub(crate) fn log_softmax(scores: &[f32], log_probs: &mut Vec<f32>) {
    let max = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let log_sum = scores.iter().map(|s| (s - max).exp()).sum::<f32>().ln() + max;
    log_probs.clear();
    log_probs.extend(scores.iter().map(|s| s - log_sum));
}

pub(crate) fn valid(task: &Task, plan: &[ActionId]) -> bool {
    let mut state = task.init.clone();
    let mut next = vec![0; state.len()];
    for &a in plan {
        if !task.is_applicable(&state, a) {
            return false;
        }
        task.apply(&state, a, &mut next);
        state.clone_from(&next);
    }
    task.is_goal(&state)
}
