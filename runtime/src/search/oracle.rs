//! Test fixtures of the guided searches: a droneworld_scan task and a guide that knows every
//! state's goal distance.

use gasp_compiler::{load_domain, load_problem, Source};

use super::Guide;
use crate::graph::fixtures::{scan_grid, SCAN};
use crate::rl::imitation::GoalDistances;
use crate::state::bitset;
use crate::task::{ActionId, FluentId, Task};

pub(crate) fn scan_task(width: usize) -> (gasp_compiler::Domain, gasp_compiler::Problem, Task) {
    let domain = load_domain(&Source::new("d.pddl", SCAN)).unwrap();
    let problem = load_problem(&domain, &Source::new("p.pddl", scan_grid(width))).unwrap();
    let task = Task::ground(&domain, &problem);
    (domain, problem, task)
}

/// A guide that knows the goal distances: `pi(a|s)` proportional to `exp(-d(s'))` and
/// `V(s) = -1 - d(s)`, negative everywhere, plus `bonus` while `pending` does not hold (a
/// reward still to come, as droneworld_scan's value counts a target not yet scanned).
pub(crate) struct Oracle<'a> {
    pub(crate) task: &'a Task,
    pub(crate) distances: GoalDistances,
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
            distances: GoalDistances::new(task, usize::MAX).expect("no state limit"),
            evaluated: Vec::new(),
            bonus: 0.0,
            pending: None,
            temperature: 1.0,
            misleading: false,
        }
    }
}

impl Oracle<'_> {
    /// The goal distance of `state`, `u32::MAX` where no goal is reachable.
    pub(crate) fn distance(&self, state: &[u64]) -> u32 {
        self.distances.of(state).unwrap_or(u32::MAX)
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
                -(self.distance(&next) as f32) / self.temperature
            })
            .collect();
        log_softmax(&scores, log_probs);
        let to_come = match self.pending {
            Some(f) if !bitset::get(state, f) => self.bonus,
            _ => 0.0,
        };
        if self.misleading {
            return Ok(self.distance(state) as f32);
        }
        Ok(-1.0 - self.distance(state) as f32 + to_come)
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
