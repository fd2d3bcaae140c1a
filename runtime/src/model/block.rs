//! One GN block: edge, node and global updates in that order (Battaglia et al. 2018, Alg. 1).

use std::sync::Arc;

use super::{identity, Aggregation, Builder, Dense, ModelConfig, NodeMessages, Split};
use crate::graph::Batch;
use crate::nn::{NnError, Tape, Var};

pub(super) struct Block {
    edge: (Split, Dense),
    node: (Split, Dense),
    global: (Split, Dense),
}

/// A batch's latents: nodes, edges and globals, one column per item.
#[derive(Clone, Copy)]
pub(super) struct Latents {
    pub v: Var,
    pub e: Var,
    pub u: Var,
}

impl Block {
    /// A block reading node, edge and global inputs of the given widths.
    pub fn new(
        b: &mut Builder,
        name: &str,
        config: &ModelConfig,
        (wv, we, wu): (usize, usize, usize),
    ) -> Block {
        let h = config.hidden;
        let rest = vec![h; config.mlp_layers];
        let mlp = |b: &mut Builder, part: &str, parts: &[(&str, usize)]| {
            let name = format!("{name}.{part}");
            (b.split(&name, parts, h), b.dense(&name, &rest))
        };
        Block {
            edge: mlp(
                b,
                "edge",
                &[("edge", we), ("src", wv), ("dst", wv), ("global", wu)],
            ),
            node: match config.node_messages {
                NodeMessages::Incoming => {
                    mlp(b, "node", &[("node", wv), ("incoming", h), ("global", wu)])
                }
                NodeMessages::Both => mlp(
                    b,
                    "node",
                    &[
                        ("node", wv),
                        ("incoming", h),
                        ("outgoing", h),
                        ("global", wu),
                    ],
                ),
            },
            global: mlp(b, "global", &[("global", wu), ("edges", h), ("nodes", h)]),
        }
    }

    pub fn forward(
        &self,
        tape: &mut Tape,
        batch: &Batch,
        x: Latents,
        config: &ModelConfig,
    ) -> Result<Latents, NnError> {
        let act = config.activation;
        let ids = (
            identity(batch.edges),
            identity(batch.nodes),
            identity(batch.graphs),
        );
        let e = self.edge.0.forward(
            tape,
            &[
                (x.e, ids.0),
                (x.v, batch.src.clone()),
                (x.v, batch.dst.clone()),
                (x.u, batch.edge_graph.clone()),
            ],
            act,
        )?;
        let e = self.edge.1.forward(tape, e, act, false)?;
        let incoming = tape.segment_sum(e, batch.dst.clone(), batch.nodes)?;
        let mut parts = vec![(x.v, ids.1.clone()), (incoming, ids.1.clone())];
        if config.node_messages == NodeMessages::Both {
            let outgoing = tape.segment_sum(e, batch.src.clone(), batch.nodes)?;
            parts.push((outgoing, ids.1));
        }
        parts.push((x.u, batch.node_graph.clone()));
        let v = self.node.0.forward(tape, &parts, act)?;
        let v = self.node.1.forward(tape, v, act, false)?;
        let aggregate =
            |tape: &mut Tape, x: Var, segment: &Arc<[u32]>| match config.global_aggregation {
                Aggregation::Sum => tape.segment_sum(x, segment.clone(), batch.graphs),
                Aggregation::Mean => tape.segment_mean(x, segment.clone(), batch.graphs),
            };
        let edges = aggregate(tape, e, &batch.edge_graph)?;
        let nodes = aggregate(tape, v, &batch.node_graph)?;
        let u = self.global.0.forward(
            tape,
            &[(x.u, ids.2.clone()), (edges, ids.2.clone()), (nodes, ids.2)],
            act,
        )?;
        let u = self.global.1.forward(tape, u, act, false)?;
        Ok(Latents { v, e, u })
    }
}
