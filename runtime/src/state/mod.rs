//! States as fixed-size bitsets over a task's fluent atoms, and the registry that stores
//! them for search.

pub mod bitset;
pub mod registry;

pub use registry::{StateId, StateRegistry};
