//! State evaluators for best-first search.

mod landmarks;
mod relaxation;

pub use landmarks::LandmarkCount;
pub use relaxation::{Relaxation, RelaxedHeuristic};

use crate::state::StateId;
use crate::task::ActionId;

/// Estimates the distance from a state to the goal; `A` is how the search names actions.
pub trait Heuristic<A = ActionId> {
    fn name(&self) -> &'static str;
    /// `None` for a recognised dead end. When `preferred` is given, pushes the helpful
    /// (preferred) actions applicable in `state`, if the heuristic has a notion of them.
    fn evaluate(&mut self, state: &[u64], preferred: Option<&mut Vec<A>>) -> Option<u32>;
    /// Announces that the next evaluation is of the state `id`, reached from `parent`
    /// (`None`: the initial state), for heuristics whose value depends on the path.
    fn reached(&mut self, _id: StateId, _parent: Option<StateId>) {}
}
