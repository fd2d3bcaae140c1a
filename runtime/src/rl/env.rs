//! Episodes for reinforcement learning on a grounded task, with the paper's rewards.
//!
//! An episode starts in the task's initial state and applies one applicable action a step
//! until the goal holds, no action is applicable, or the step limit is reached. An action
//! that would leave the state as it is (droneworld_scan's scan of a target already scanned)
//! is not offered. The rewards
//! (the paper's "Reward Design"):
//! - the goal: a sparse reward when it is reached ([`RewardConfig::goal`]);
//! - moving: `-alpha * d / W` for a step that moves the agent, `d` the Euclidean distance of
//!   the move in cells and `W` the grid's side (`alpha` = [`RewardConfig::move_penalty`]);
//! - scanning: [`RewardConfig::scan_bonus`] for each target newly done (its goal atom added).
//!
//! Where the cells and the agent come from: the domain's grid sidecar. The agent is the object
//! of the goal atom that names the goal cell (`(at drone CELL)`): its cell is the argument the
//! sidecar names in the fluent of that atom's pattern which holds. Without a sidecar (or a
//! goal cell) only the goal reward applies, and the step limit scales with the objects.
//!
//! Rationale: an action that changes nothing is in no shortest plan, and offering it to a
//! greedy policy is offering it a loop: a policy that prefers it in a state prefers it again
//! in the same state, so its episode ends at the step limit.
//!
//! Invariant: the environment names no domain; everything it knows of the agent, the cells
//! and the targets comes from the [`SpatialConfig`] and the problem's goal.

use gasp_compiler::{ObjectId, Problem};

use crate::graph::{Grid, GridError, SpatialConfig};
use crate::state::bitset;
use crate::task::{ActionId, FluentId, Task};

/// The paper's rewards.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Reward for reaching the goal.
    pub goal: f32,
    /// `alpha` of the distance-normalized movement penalty (the paper: 0.1).
    pub move_penalty: f32,
    /// Reward for each newly scanned target (the paper: 10).
    pub scan_bonus: f32,
}

impl Default for RewardConfig {
    fn default() -> RewardConfig {
        RewardConfig {
            goal: 10.0,
            move_penalty: 0.1,
            scan_bonus: 10.0,
        }
    }
}

/// The most steps of an episode: `per_size` times the problem's size (the grid's side where
/// there is a grid, else the number of objects), and at least `min`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepLimit {
    pub per_size: f32,
    pub min: usize,
}

impl Default for StepLimit {
    fn default() -> StepLimit {
        StepLimit {
            per_size: 8.0,
            min: 16,
        }
    }
}

impl StepLimit {
    pub fn steps(&self, size: usize) -> usize {
        ((self.per_size * size as f32).ceil() as usize).max(self.min)
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnvConfig {
    pub rewards: RewardConfig,
    pub step_limit: StepLimit,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error(transparent)]
    Grid(#[from] GridError),
    #[error("action {action} is not applicable in the episode's state")]
    NotApplicable { action: ActionId },
    #[error("the episode has ended ({0:?})")]
    Ended(Ending),
}

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    Goal,
    /// No action is applicable.
    DeadEnd,
    StepLimit,
}

/// A task as an environment: its rewards, its step limit and where its agent is.
pub struct Environment<'a> {
    task: &'a Task,
    config: EnvConfig,
    limit: usize,
    /// Per fluent: the agent's cell when the fluent holds.
    agent_cell: Vec<Option<ObjectId>>,
    /// Per fluent: it is a target's goal atom (the target is done when it holds).
    target: Vec<bool>,
    /// Per object: its cell coordinates, scaled by the grid's side.
    coords: Vec<Option<(f32, f32)>>,
}

/// One episode's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    pub state: Vec<u64>,
    pub steps: usize,
    /// The sum of the rewards so far.
    pub total: f32,
    pub ending: Option<Ending>,
    /// The actions applicable in `state`, in the task's order (not computed, so empty, once
    /// the goal holds).
    pub actions: Vec<ActionId>,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    pub reward: f32,
    pub ending: Option<Ending>,
}

/// The fluents of the targets' goal atoms (a target is done when its fluent holds): none
/// without a sidecar that names targets.
pub fn target_fluents(
    task: &Task,
    problem: &Problem,
    spatial: Option<&SpatialConfig>,
) -> Vec<FluentId> {
    let Some(targets) = spatial.and_then(|s| s.targets.as_ref()) else {
        return Vec::new();
    };
    problem
        .goal
        .iter()
        .filter(|l| l.positive && l.atom.predicate == targets.predicate)
        .filter_map(|l| task.fluents.iter().position(|a| *a == l.atom))
        .map(|f| f as FluentId)
        .collect()
}

impl<'a> Environment<'a> {
    /// `task` grounded from `problem`; `spatial` is the domain's grid sidecar, if it has one.
    pub fn new(
        task: &'a Task,
        problem: &Problem,
        spatial: Option<&SpatialConfig>,
        config: EnvConfig,
    ) -> Result<Environment<'a>, EnvError> {
        let fluents = task.fluents.len();
        let mut agent_cell = vec![None; fluents];
        let mut target = vec![false; fluents];
        let mut coords = Vec::new();
        let mut size = problem.objects.len();
        if let Some(spatial) = spatial {
            let grid = Grid::new(spatial, problem)?;
            if grid.agent.is_some() {
                size = grid.side;
                for (f, atom) in task.fluents.iter().enumerate() {
                    agent_cell[f] = grid.agent_cell(atom.into());
                }
            }
            coords = grid.coords;
        }
        for f in target_fluents(task, problem, spatial) {
            target[f as usize] = true;
        }
        Ok(Environment {
            task,
            config,
            limit: config.step_limit.steps(size),
            agent_cell,
            target,
            coords,
        })
    }

    /// The most steps of an episode.
    pub fn step_limit(&self) -> usize {
        self.limit
    }

    /// `self` with episodes of at most `steps` steps.
    pub fn with_step_limit(self, steps: usize) -> Environment<'a> {
        Environment {
            limit: steps,
            ..self
        }
    }

    pub fn reset(&self) -> Episode {
        let mut episode = Episode {
            state: self.task.init.clone(),
            steps: 0,
            total: 0.0,
            ending: None,
            actions: Vec::new(),
        };
        episode.ending = self.ending(&mut episode);
        episode
    }

    /// Applies `action` and returns its reward and, if the episode ended, why.
    pub fn step(&self, episode: &mut Episode, action: ActionId) -> Result<Transition, EnvError> {
        if let Some(ending) = episode.ending {
            return Err(EnvError::Ended(ending));
        }
        if !self.task.is_applicable(&episode.state, action) {
            return Err(EnvError::NotApplicable { action });
        }
        let before = self.agent(&episode.state);
        let mut next = vec![0u64; episode.state.len()];
        self.task.apply(&episode.state, action, &mut next);
        let r = &self.config.rewards;
        let mut reward = 0.0;
        let scanned = self
            .task
            .actions
            .add
            .row(action as usize)
            .iter()
            .filter(|&&f| self.target[f as usize] && !bitset::get(&episode.state, f))
            .count();
        reward += r.scan_bonus * scanned as f32;
        if let (Some(from), Some(to)) = (before, self.agent(&next)) {
            if from != to {
                reward -= r.move_penalty * self.distance(from, to);
            }
        }
        episode.state = next;
        episode.steps += 1;
        let ending = self.ending(episode);
        if ending == Some(Ending::Goal) {
            reward += r.goal;
        }
        episode.total += reward;
        episode.ending = ending;
        Ok(Transition { reward, ending })
    }

    /// Why the episode ends in its state, if it does; fills in its applicable actions unless
    /// the goal holds.
    fn ending(&self, episode: &mut Episode) -> Option<Ending> {
        episode.actions.clear();
        if self.task.is_goal(&episode.state) {
            return Some(Ending::Goal);
        }
        self.task.applicable(&episode.state, &mut episode.actions);
        episode
            .actions
            .retain(|&a| self.task.changes(&episode.state, a));
        if episode.actions.is_empty() {
            Some(Ending::DeadEnd)
        } else if episode.steps >= self.limit {
            Some(Ending::StepLimit)
        } else {
            None
        }
    }

    /// The agent's cell in `state`, if the task has an agent.
    fn agent(&self, state: &[u64]) -> Option<ObjectId> {
        bitset::ones(state).find_map(|f| self.agent_cell[f as usize])
    }

    /// The distance between two cells, in units of the grid's side (`d / W`).
    fn distance(&self, a: ObjectId, b: ObjectId) -> f32 {
        match (
            self.coords.get(a).copied().flatten(),
            self.coords.get(b).copied().flatten(),
        ) {
            (Some((ax, ay)), Some((bx, by))) => ((ax - bx).powi(2) + (ay - by).powi(2)).sqrt(),
            _ => 0.0,
        }
    }

    /// The fluent ids of the targets' goal atoms.
    pub fn targets(&self) -> impl Iterator<Item = FluentId> + '_ {
        (0..self.target.len())
            .filter(|&f| self.target[f])
            .map(|f| f as FluentId)
    }
}

#[cfg(test)]
mod tests;
