//! The sizes of graphs and batches before they are built, and the bytes they will take: what
//! a memory budget is checked against before anything large is allocated.

use super::batch::ActionLayout;
use super::encode::{full_edges, GraphError};
use super::layout::FeatureLayout;

/// Counts of a batch of graphs (or of one graph) and of their applicable actions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BatchSize {
    pub graphs: usize,
    pub nodes: usize,
    pub edges: usize,
    pub actions: usize,
}

/// Bytes of one `f32` or `u32`.
const WORD: u128 = 4;

/// `words` 4-byte words in bytes, `u64::MAX` if that is more.
fn bytes(words: u128) -> u64 {
    u64::try_from(words * WORD).unwrap_or(u64::MAX)
}

impl BatchSize {
    /// One graph of `objects` objects in full mode (an edge for every ordered pair) with
    /// `actions` applicable actions; refused beyond 32-bit edge ids, as
    /// [`super::ProblemGraph::new`] refuses it.
    pub fn full(objects: usize, actions: usize) -> Result<BatchSize, GraphError> {
        Ok(BatchSize {
            graphs: 1,
            nodes: objects,
            edges: full_edges(objects)?,
            actions,
        })
    }

    /// `n` graphs of this size in one batch (counts saturate).
    pub fn times(self, n: usize) -> BatchSize {
        BatchSize {
            graphs: self.graphs.saturating_mul(n),
            nodes: self.nodes.saturating_mul(n),
            edges: self.edges.saturating_mul(n),
            actions: self.actions.saturating_mul(n),
        }
    }

    /// Bytes of the [`super::Graph`]s of this size: node and edge features, edge endpoints
    /// and global features.
    pub fn graph_bytes(&self, layout: &FeatureLayout) -> u64 {
        let (wn, we, wg) = layout.widths();
        bytes(
            self.nodes as u128 * wn as u128
                + self.edges as u128 * (we as u128 + 2)
                + self.graphs as u128 * wg as u128,
        )
    }

    /// Bytes of a [`super::Batch`] of this size and of its [`super::ActionBatch`], every
    /// action taken to have `actions.max_arity` arguments.
    pub fn batch_bytes(&self, layout: &FeatureLayout, actions: &ActionLayout) -> u64 {
        let (wn, we, wg) = layout.widths();
        let (n, e, g, a) = (
            self.nodes as u128,
            self.edges as u128,
            self.graphs as u128,
            self.actions as u128,
        );
        let batch = n * (wn as u128 + 1) + e * (we as u128 + 3) + g * (wg as u128 + 1) + 1;
        let action_batch = a * (1 + actions.width as u128 + 2 * actions.max_arity as u128);
        bytes(batch + action_batch)
    }
}
