//! GASP's runtime: grounded tasks on bitset states, classical search and its heuristics,
//! plans and their validation. Generic over domains: nothing here names one.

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
