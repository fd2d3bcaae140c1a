//! Graph encodings of planning states (paper, Method): objects are nodes, unary predicates
//! node features, binary facts edges with a one-hot edge type, nullary predicates global
//! features, and goal atoms separate goal channels. A grid domain's sidecar adds the paper's
//! goal-aware spatial node features. Two modes: `sparse` (an edge where a fact holds) and
//! `full` (every ordered pair of objects), the dense baseline the paper compares against.

pub mod batch;
pub mod encode;
pub mod layout;
pub mod size;
pub mod spatial;
pub mod spatial_spec;

pub use batch::{ActionBatch, ActionLayout, ActionRef, Batch};
pub use encode::{Graph, GraphError, ProblemGraph};
pub use layout::{FeatureLayout, GraphConfig, GraphMode, SpatialScale, CONSTANT_PREFIX};
pub use size::BatchSize;
pub use spatial::{Entry, Grid, GridError, SpatialConfig};
pub use spatial_spec::{SpatialDifference, SpatialSpec, SpecError};

#[cfg(test)]
pub(crate) mod fixtures;
#[cfg(test)]
mod tests;
