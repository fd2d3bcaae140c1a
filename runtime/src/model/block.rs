//! One GN block: edge, node and global updates in that order (Battaglia et al. 2018, Alg. 1).
//! Only the first block's edge and node updates read the global (see the model's module doc).

use std::sync::Arc;

use super::{identity, Aggregation, Builder, Dense, ModelConfig, NodeMessages, Split};
use crate::graph::Batch;
use crate::nn::infer::{Out, Pass, Value};
use crate::nn::{NnError, ParamStore, Tape, Var};

pub(super) struct Block {
    edge: (Split, Dense),
    node: (Split, Dense),
    global: (Split, Dense),
    /// The edge and node updates read the block's input global.
    reads_global: bool,
}

/// The identity index lists of a batch's edges, nodes and graphs (a per-item term of a
/// [`Split`] layer gathers through them), built once per forward pass.
pub(super) struct Identities {
    edges: Arc<[u32]>,
    nodes: Arc<[u32]>,
    pub graphs: Arc<[u32]>,
}

impl Identities {
    pub fn of(batch: &Batch) -> Identities {
        Identities {
            edges: identity(batch.edges),
            nodes: identity(batch.nodes),
            graphs: identity(batch.graphs),
        }
    }
}

/// A batch's latents: nodes, edges and globals, one column per item (tape variables, or
/// values of an inference pass).
#[derive(Clone, Copy)]
pub(super) struct Latents<T> {
    pub v: T,
    pub e: T,
    pub u: T,
}

impl Block {
    /// A block reading node, edge and global inputs of the given widths; its edge and node
    /// updates read the global when `reads_global`.
    pub fn new(
        b: &mut Builder,
        name: &str,
        config: &ModelConfig,
        (wv, we, wu): (usize, usize, usize),
        reads_global: bool,
    ) -> Block {
        let h = config.hidden;
        let rest = vec![h; config.mlp_layers];
        let mlp = |b: &mut Builder, part: &str, parts: &[(&str, usize)]| {
            let name = format!("{name}.{part}");
            (b.split(&name, parts, h), b.dense(&name, &rest, 1.0))
        };
        let global = reads_global.then_some(("global", wu));
        let mut edge = vec![("edge", we), ("src", wv), ("dst", wv)];
        edge.extend(global);
        let mut node = vec![("node", wv), ("incoming", h)];
        if config.node_messages == NodeMessages::Both {
            node.push(("outgoing", h));
        }
        node.extend(global);
        Block {
            edge: mlp(b, "edge", &edge),
            node: mlp(b, "node", &node),
            global: mlp(b, "global", &[("global", wu), ("edges", h), ("nodes", h)]),
            reads_global,
        }
    }

    pub fn forward(
        &self,
        tape: &mut Tape,
        batch: &Batch,
        ids: &Identities,
        x: Latents<Var>,
        config: &ModelConfig,
    ) -> Result<Latents<Var>, NnError> {
        let act = config.activation;
        let mut parts = vec![
            (x.e, ids.edges.clone()),
            (x.v, batch.src.clone()),
            (x.v, batch.dst.clone()),
        ];
        if self.reads_global {
            parts.push((x.u, batch.edge_graph.clone()));
        }
        let e = self.edge.0.forward(tape, &parts, act)?;
        let e = self.edge.1.forward(tape, e, act, false)?;
        let incoming = tape.segment_sum(e, batch.dst.clone(), batch.nodes)?;
        let mut parts = vec![(x.v, ids.nodes.clone()), (incoming, ids.nodes.clone())];
        if config.node_messages == NodeMessages::Both {
            let outgoing = tape.segment_sum(e, batch.src.clone(), batch.nodes)?;
            parts.push((outgoing, ids.nodes.clone()));
        }
        if self.reads_global {
            parts.push((x.u, batch.node_graph.clone()));
        }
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
            &[
                (x.u, ids.graphs.clone()),
                (edges, ids.graphs.clone()),
                (nodes, ids.graphs.clone()),
            ],
            act,
        )?;
        let u = self.global.1.forward(tape, u, act, false)?;
        Ok(Latents { v, e, u })
    }

    /// What [`Block::forward`] computes, in `pass`.
    pub fn infer<'a>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        batch: &'a Batch,
        x: Latents<Value<'a>>,
        config: &ModelConfig,
    ) -> Latents<Out> {
        let e = self.infer_edges(
            pass,
            params,
            (x.e, x.v),
            (&batch.src, &batch.dst),
            (x.u, &batch.edge_graph),
            config,
        );
        let incoming = pass.segment_sum(e.into(), None, &batch.dst, batch.nodes);
        let outgoing = (config.node_messages == NodeMessages::Both)
            .then(|| pass.segment_sum(e.into(), None, &batch.src, batch.nodes));
        let messages = (incoming.into(), outgoing.map(Value::from));
        let v = self.infer_nodes(
            pass,
            params,
            x.v,
            messages,
            (x.u, &batch.node_graph),
            config,
        );
        let mut aggregate = |x: Out, segment: &[u32]| match config.global_aggregation {
            Aggregation::Sum => pass.segment_sum(x.into(), None, segment, batch.graphs),
            Aggregation::Mean => pass.segment_mean(x.into(), segment, batch.graphs),
        };
        let edges = aggregate(e, &batch.edge_graph);
        let nodes = aggregate(v, &batch.node_graph);
        let u = self.infer_global(pass, params, x.u, (edges.into(), nodes.into()), config);
        Latents { v, e, u }
    }

    /// The edge update of the edges of input latents `e` (one column each) whose endpoints in
    /// `v` are `ends` (sources, targets); `u` the globals and each edge's graph, read when the
    /// block reads the global.
    pub fn infer_edges<'a>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        (e, v): (Value<'a>, Value<'a>),
        (src, dst): (&'a [u32], &'a [u32]),
        (u, graph): (Value<'a>, &'a [u32]),
        config: &ModelConfig,
    ) -> Out {
        let act = config.activation;
        let global = self.reads_global.then_some((u, graph));
        let e = self.edge.0.infer(
            pass,
            params,
            &[Some(e)],
            [Some((v, src)), Some((v, dst)), global],
            act,
        );
        self.edge.1.infer(pass, params, e, act, false)
    }

    /// The node update of nodes of input latents `v` and summed `(incoming, outgoing)` edge
    /// messages (the outgoing ones when the config reads them), one column each; `u` as in
    /// [`Block::infer_edges`].
    pub fn infer_nodes<'a>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        v: Value<'a>,
        (incoming, outgoing): (Value<'a>, Option<Value<'a>>),
        (u, graph): (Value<'a>, &'a [u32]),
        config: &ModelConfig,
    ) -> Out {
        let act = config.activation;
        let global = self.reads_global.then_some((u, graph));
        let v = self.node.0.infer(
            pass,
            params,
            &[Some(v), Some(incoming), outgoing],
            [global],
            act,
        );
        self.node.1.infer(pass, params, v, act, false)
    }

    /// The global update of globals `u` from the aggregates of their graphs' updated
    /// `(edges, nodes)`.
    pub fn infer_global<'a>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        u: Value<'a>,
        (edges, nodes): (Value<'a>, Value<'a>),
        config: &ModelConfig,
    ) -> Out {
        let act = config.activation;
        let u = self
            .global
            .0
            .infer(pass, params, &[Some(u), Some(edges), Some(nodes)], [], act);
        self.global.1.infer(pass, params, u, act, false)
    }
}
