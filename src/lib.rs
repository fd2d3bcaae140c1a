//! The `gasp` library: what the command line, the trainer and the evaluation harness share.
//! Choosing and running an engine on a problem under a validated configuration
//! ([`engine`]), the drone domains built in ([`builtin`]) and their problem generators
//! ([`generators`]) and the problem sources of training built on them ([`sources`]), training
//! runs in their directories ([`training`]), planning with a trained policy
//! ([`learned`]) and its trace ([`trace`]), reading
//! inputs and writing checked, atomic outputs ([`files`]), the
//! phase a piece of work is in ([`phase`]), the figures of training runs ([`plots`]), and one
//! error enum for all of it ([`Error`]).
//!
//! Invariant: nothing here prints or parses arguments; the binary (`src/main.rs`) does, and
//! renders the errors.

pub mod builtin;
pub mod corpus;
pub mod engine;
pub mod error;
pub mod eval;
pub mod files;
pub mod generators;
pub mod learned;
pub mod phase;
pub mod plots;
pub mod sources;
pub mod trace;
pub mod training;

pub use error::Error;
