//! GASP's runtime: everything a compiled or interpreted domain runs on, generic over domains
//! (nothing here names one).
//!
//! - [`task`]: grounding by relaxed reachability into a STRIPS [`Task`]; [`state`]: bitset
//!   states and the state registry; [`compiled`]: what the domain compiler's generated code
//!   links to (packed instances, the [`compiled::Visitor`] over compiled domains);
//! - [`search`] (breadth-first, A*, greedy best-first, plan shortening) and [`heuristics`]
//!   (h_max, h_add, h_FF with preferred operators); [`plan`]: reading and validating plans;
//! - [`budget`]: one deadline and memory limit for a whole piece of work, and the counting
//!   allocator that enforces it;
//! - learning: [`nn`] (reverse-mode autodiff on nalgebra, parameters, Adam), [`graph`]
//!   (sparse and full goal-aware graph encodings, feature layouts, batches), [`model`] (the
//!   GN-block policy/value network and its checkpoints), [`rl`] (the PPO loss).

pub mod budget;
pub mod compiled;
pub mod graph;
pub mod heuristics;
pub mod model;
pub mod nn;
pub mod plan;
pub mod rl;
pub mod search;
pub mod state;
pub mod task;

pub use task::{ActionId, FluentId, Task};
