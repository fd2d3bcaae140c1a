//! State evaluators for best-first search.

mod relaxation;

pub use relaxation::{Relaxation, RelaxedHeuristic};

use crate::task::ActionId;

/// Estimates the distance from a state (a bitset over the task's fluents) to the goal.
pub trait Heuristic {
    fn name(&self) -> &'static str;
    /// `None` for a recognised dead end. When `preferred` is given, pushes the helpful
    /// (preferred) actions applicable in `state`, if the heuristic has a notion of them.
    fn evaluate(&mut self, state: &[u64], preferred: Option<&mut Vec<ActionId>>) -> Option<u32>;
}
