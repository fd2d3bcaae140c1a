//! Random PDDL problem generators for the project's benchmark domains.

pub mod blocksworld;
pub mod droneworld;
