//! Neural-network core: reverse-mode autodiff over whole nalgebra matrices.
//!
//! A forward pass records ops on a [`Tape`] that borrows the model's [`ParamStore`];
//! [`Tape::backward`] returns [`Gradients`] for every parameter, which an [`Adam`] step
//! applies after optional global-norm clipping. Values are `f32` matrices with features as
//! rows and items (nodes, edges, graphs, actions) as columns; weights are `(out, in)` and
//! biases `(out, 1)`. The index-based ops (`gather_cols`, `gather_add`, `segment_*`) are
//! what a graph network's message passing and a per-state action softmax are built from.
//! [`Workspace`] holds the buffers of a forward pass that records nothing (the same ops,
//! for evaluations without a gradient); both kinds of pass compute their products with the
//! same kernels (matrixmultiply called on the storage, `kernels`).
//!
//! Every failure a caller can cause is an [`NnError`]; methods that take a `Var` or a
//! `ParamId` from another tape or store panic only where they return a reference
//! (`value`, `shape`, `param`), as indexing does.

mod error;
pub(crate) mod infer;
mod kernels;
mod optim;
mod param;
mod tape;

pub use error::NnError;
pub use infer::Workspace;
pub use optim::{Adam, AdamConfig};
pub use param::{Gradients, Init, ParamId, ParamStore, SplitMix64};
pub use tape::{Tape, Var};

/// The one tensor type: features as rows, items as columns.
pub type Matrix = nalgebra::DMatrix<f32>;
