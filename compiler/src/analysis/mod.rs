//! Analyses of a checked domain that hold for every problem of it.

pub mod fingerprint;
pub mod invariants;
pub mod layout;
