//! GASP's PDDL front end and domain compiler.
//!
//! - [`syntax`]: the pest grammar and the syntax tree, with spans;
//! - [`semantic`]: name resolution, type checks and the checked [`Domain`]/[`Problem`] model;
//! - [`diagnostics`]: the one error type, rendered by the binary with miette;
//! - [`analysis`]: invariants, the structural fingerprint and the feature layout;
//! - `codegen` (cargo feature `codegen`): the Rust module generated for a domain.

pub mod analysis;
#[cfg(feature = "codegen")]
pub mod codegen;
pub mod diagnostics;
pub mod semantic;
pub mod syntax;

pub use diagnostics::{excerpt, Error, ErrorKind, Location, Source, Span};
pub use semantic::*;
