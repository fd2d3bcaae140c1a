//! Analyses of a checked domain that hold for every problem of it.

pub mod invariants;
