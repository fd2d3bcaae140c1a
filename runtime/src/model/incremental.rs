//! Evaluating a state from the latents of the state evaluated before it: an [`Incremental`]
//! holds one state's graph and every block's node, edge and global latents, and evaluates the
//! next state it is given by recomputing only the items within reach of what differs between
//! the two graphs.
//!
//! The difference is read off the graphs themselves: the nodes whose features differ, the
//! problem's edges whose features differ, and the state's own edges (those after the
//! problem's, sorted by endpoints) matched by their endpoints into kept, added and removed
//! ones. Block `b` recomputes the edges whose input latent changed, the added ones and those
//! with an endpoint whose input latent changed; then the nodes whose input latent changed and
//! the endpoints of its changed, added and removed edges, their messages summed over their
//! edges in the graph's order. A recomputed item whose latent comes out bit for bit as before
//! spreads no further. Each block's global is recomputed from the means of its node and edge
//! latents, kept as sums updated by the differences, and the heads are recomputed whole (they
//! read the few argument nodes of the applicable actions, the constants and the global).
//!
//! Invariant: a recomputed item's latent is the full pass's bit for bit (a product computes
//! each column by the same arithmetic whatever the number of columns, a node's messages are
//! summed from zeros in its edges' order, see [`crate::nn::Workspace`]); only the globals
//! differ, by the rounding of the full pass's float32 sums, so the outputs are
//! [`Policy::infer`]'s within float32 rounding.
//!
//! Invariant: the sums behind the means are kept in `f64` and updated by differences, so
//! along a chain of incremental evaluations of any length they stay within `f64` rounding of
//! the sums of the latents held (in float32 the roundings of the updates would pile up).
//!
//! A full pass replaces the incremental one (and is counted, see [`Fallbacks`]) for the first
//! state, when the input global differs (the first block's every edge and node reads it), and
//! when a block would recompute more than half of a graph's nodes or edges: in droneworld_scan
//! when the target slots are re-chosen or a target is scanned (every node's target features
//! change), and in full mode after almost any change (every node is an edge away from every
//! other).
//!
//! Rationale: one moving cache instead of one per state. A cache holds every block's latents
//! of every item (at 100x100 and hidden 64 about 21 MB), too much to keep for each state a
//! search generates, and a child evaluated from a copy of its parent's cache would pay the
//! copy (milliseconds) on top of the difference. Evaluating a state moves the one cache to
//! it, at the cost of the difference between the state it held and the new one, whatever
//! their relation in the search: for a greedy best-first search the sibling evaluated before
//! it, or the state it expanded, a few atoms away in the drone domains. A search holds one
//! evaluator (per thread), and only the graphs it evaluates pass through it.
//!
//! Measured (`gasp bench forward --width 100 --hidden 64 --repeats 5 --walk 50`, release
//! build, one thread, two cores shared with other work at a load average of 6.5): every
//! successor of the states of a 50-step random walk, 200 in droneworld_simple, took 32.9 ms by
//! an inference pass and 0.30 ms incrementally (medians; a mean of 0.65 ms with the first
//! state's full pass), its encoding 0.22 ms; with `--domain droneworld_scan --targets 4`, 149
//! successors, 39.7 ms and 0.56 ms (a mean of 3.7 ms: six re-chosen target slots fell back to
//! full passes), the encoding 2.4 ms. The evaluator held 22.5 MB and 27.7 MB; the outputs
//! differed from the inference pass's by at most 9.2e-7 of their size.
//!
//! Measured at 300x300 (`gasp bench forward --width 300 --hidden 32 --repeats 5 --walk 20`,
//! quiet, 2026-12-24): an incremental evaluation 0.40 ms (median; 0.87 ms before the states
//! were compared a block of items at a time, [`differing`]), the encoding 0.65 ms, a full
//! pass 94.5 ms; the greedy policy walked a 300x300 droneworld_simple problem in 230 steps
//! with 0.43 s of network time, its first full pass included.

use crate::graph::{ActionBatch, Batch, Graph, ProblemGraph};
use crate::nn::infer::Value;
use crate::nn::{Matrix, NnError, Workspace};

use super::policy::{check_actions, count, index, missing_constants, Inferred, Policy};
use super::{Aggregation, NodeMessages};

/// Evaluates states of one problem under one policy, each from the latents of the state
/// evaluated before it. A search makes one per problem, `Incremental::new(&policy,
/// &problem_graph)`, and evaluates each state it generates with
/// `evaluate(problem_graph.encode(&layout, atoms), &ActionBatch::single(&actions, &refs))`,
/// in any order; the evaluator keeps the latest state's latents only.
pub struct Incremental<'p> {
    policy: &'p Policy,
    /// The problem's edges: the first of every state's graph.
    base_src: Vec<u32>,
    base_dst: Vec<u32>,
    /// The problem's edges of each node, by target and by source, in edge order.
    base_in: Incidence,
    base_out: Incidence,
    nodes: usize,
    held: Option<Held>,
    /// The passes' buffers; a full pass's are freed after it (they are the size of the
    /// latents of every op of the network, several times the held latents).
    workspace: Workspace,
    /// The outputs of the latest full pass.
    outputs: Vec<f32>,
    sets: Sets,
    stats: IncrementalStats,
}

/// The state an [`Incremental`] holds: its graph and each block's outputs.
struct Held {
    graph: Graph,
    blocks: Vec<Latents>,
}

/// One block's outputs, one column per item, and the sums of their columns.
struct Latents {
    v: Matrix,
    e: Matrix,
    u: Matrix,
    node_sum: Vec<f64>,
    edge_sum: Vec<f64>,
}

/// Why a full pass replaced an incremental one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fallbacks {
    /// No state was held.
    pub first: usize,
    /// The input global differs.
    pub global: usize,
    /// More than half of the nodes or edges to recompute in some block, or the state's own
    /// edges not sorted by endpoints as [`ProblemGraph::encode`] sorts them.
    pub wide: usize,
}

impl Fallbacks {
    pub fn total(&self) -> usize {
        self.first + self.global + self.wide
    }
}

/// What an [`Incremental`] has done since it was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IncrementalStats {
    pub evaluations: usize,
    pub fallbacks: Fallbacks,
    /// Nodes and edges recomputed by incremental evaluations, summed over the blocks
    /// (a full pass computes every item of every block).
    pub nodes: usize,
    pub edges: usize,
}

/// The edges of each node at one end, in edge order.
struct Incidence {
    offsets: Vec<u32>,
    edges: Vec<u32>,
}

impl Incidence {
    /// Of edges whose end at this side is `ends[e]`, over `nodes` nodes.
    fn of(ends: &[u32], nodes: usize) -> Incidence {
        let mut offsets = vec![0u32; nodes + 1];
        for &n in ends {
            offsets[n as usize + 1] += 1;
        }
        for i in 0..nodes {
            offsets[i + 1] += offsets[i];
        }
        let mut next = offsets.clone();
        let mut edges = vec![0u32; ends.len()];
        for (e, &n) in ends.iter().enumerate() {
            edges[next[n as usize] as usize] = e as u32;
            next[n as usize] += 1;
        }
        Incidence { offsets, edges }
    }

    fn of_node(&self, n: u32) -> &[u32] {
        let n = n as usize;
        &self.edges[self.offsets[n] as usize..self.offsets[n + 1] as usize]
    }
}

/// Items without repeats, each with its position in the list.
#[derive(Default)]
struct Set {
    items: Vec<u32>,
    position: Vec<u32>,
    stamp: Vec<u32>,
    now: u32,
}

impl Set {
    /// Empties the set, for items below `len`.
    fn clear(&mut self, len: usize) {
        self.items.clear();
        if self.stamp.len() < len {
            self.stamp.resize(len, 0);
            self.position.resize(len, 0);
        }
        self.now = self.now.wrapping_add(1);
        if self.now == 0 {
            self.stamp.fill(0);
            self.now = 1;
        }
    }

    /// The item's position, `item` added if absent.
    fn insert(&mut self, item: u32) -> u32 {
        let i = item as usize;
        if self.stamp[i] != self.now {
            self.stamp[i] = self.now;
            self.position[i] = self.items.len() as u32;
            self.items.push(item);
        }
        self.position[i]
    }
}

/// The reused sets of one evaluation: the edges and nodes a block recomputes, and the nodes
/// its edge update reads.
#[derive(Default)]
struct Sets {
    edges: Set,
    nodes: Set,
    ends: Set,
}

/// What differs between the held graph and the next.
struct Difference {
    /// Nodes and edges (of the next graph) whose input features differ, added edges included.
    nodes: Vec<u32>,
    edges: Vec<u32>,
    /// Added edges, ascending.
    added: Vec<u32>,
    /// Removed edges, as numbered in the held graph, and their endpoints.
    removed: Vec<u32>,
    removed_ends: Vec<u32>,
    /// Per own edge of the next graph, its number in the held graph, `None` when added.
    kept: Vec<Option<u32>>,
}

impl<'p> Incremental<'p> {
    /// An evaluator of the states of `problem` under `policy`, holding no state yet.
    pub fn new(policy: &'p Policy, problem: &ProblemGraph) -> Incremental<'p> {
        let base = problem.base();
        Incremental {
            policy,
            base_in: Incidence::of(&base.dst, base.nodes),
            base_out: Incidence::of(&base.src, base.nodes),
            base_src: base.src.clone(),
            base_dst: base.dst.clone(),
            nodes: base.nodes,
            held: None,
            workspace: Workspace::new(),
            outputs: Vec::new(),
            sets: Sets::default(),
            stats: IncrementalStats::default(),
        }
    }

    pub fn stats(&self) -> IncrementalStats {
        self.stats
    }

    /// Bytes held: the state's graph, its latents, and the workspace of the passes.
    pub fn bytes(&self) -> usize {
        let f = std::mem::size_of::<f32>();
        let u = std::mem::size_of::<u32>();
        let held = self.held.as_ref().map_or(0, |h| {
            let g = &h.graph;
            let graph = (g.node_x.capacity() + g.edge_x.capacity() + g.global_x.capacity()) * f
                + (g.src.capacity() + g.dst.capacity()) * u;
            let latents: usize = h
                .blocks
                .iter()
                .map(|b| {
                    (b.v.len() + b.e.len() + b.u.len()) * f
                        + (b.node_sum.capacity() + b.edge_sum.capacity())
                            * std::mem::size_of::<f64>()
                })
                .sum();
            graph + latents
        });
        let base = (self.base_src.capacity()
            + self.base_dst.capacity()
            + self.base_in.offsets.capacity()
            + self.base_in.edges.capacity()
            + self.base_out.offsets.capacity()
            + self.base_out.edges.capacity())
            * u;
        held + base + self.workspace.bytes()
    }

    /// The log-probabilities of `actions` (the applicable actions of the state of `graph`,
    /// a graph of this evaluator's problem) and the state's value, as [`Policy::infer`] gives
    /// them for a batch of this one state; the evaluator then holds this state.
    pub fn evaluate(
        &mut self,
        graph: Graph,
        actions: &ActionBatch,
    ) -> Result<Inferred<'_>, NnError> {
        self.check(&graph, actions)?;
        self.stats.evaluations += 1;
        let Some(held) = self.held.take() else {
            self.stats.fallbacks.first += 1;
            return Ok(self.full(graph, actions));
        };
        if held.graph.global_x != graph.global_x {
            self.stats.fallbacks.global += 1;
            return Ok(self.full(graph, actions));
        }
        let moved = match self.difference(&held.graph, &graph) {
            Some(d) => self.update(held, graph, &d),
            None => Err(Box::new(graph)),
        };
        match moved {
            Ok(held) => Ok(self.heads(held, actions)),
            Err(graph) => {
                self.stats.fallbacks.wide += 1;
                Ok(self.full(*graph, actions))
            }
        }
    }

    /// The graph's and the actions' shapes and indices fit this evaluator's policy and
    /// problem.
    fn check(&self, graph: &Graph, actions: &ActionBatch) -> Result<(), NnError> {
        let w = self.policy.widths;
        self.policy
            .check_input_widths((w.node, w.edge, w.global), actions)?;
        let (nodes, edges) = (graph.nodes, graph.edges());
        count("nodes of the problem's graph", nodes, self.nodes)?;
        count("node features", graph.node_x.len(), nodes * w.node)?;
        count("edge features", graph.edge_x.len(), edges * w.edge)?;
        count("global features", graph.global_x.len(), w.global)?;
        count("edge targets", graph.dst.len(), edges)?;
        let b = self.base_src.len();
        if edges < b || graph.src[..b] != self.base_src[..] || graph.dst[..b] != self.base_dst[..] {
            return Err(NnError::Argument {
                op: "incremental evaluation",
                detail: "the graph does not begin with its problem's edges".into(),
            });
        }
        index(&graph.src[b..], nodes)?;
        index(&graph.dst[b..], nodes)?;
        if nodes < w.constants {
            return Err(missing_constants(0, nodes, w.constants));
        }
        check_actions(actions, nodes, 1)
    }

    /// What differs from `old` to `new`; `None` when more than half of the nodes or edges
    /// differ or the own edges of either are not sorted by endpoints.
    fn difference(&self, old: &Graph, new: &Graph) -> Option<Difference> {
        let w = self.policy.widths;
        let differ =
            |a: &[f32], b: &[f32]| a.iter().zip(b).any(|(x, y)| x.to_bits() != y.to_bits());
        let nodes = differing(&old.node_x, &new.node_x, w.node, new.nodes);
        if 2 * nodes.len() > new.nodes {
            return None;
        }
        let b = self.base_src.len();
        let mut edges = differing(&old.edge_x, &new.edge_x, w.edge, b);
        let pair = |g: &Graph, e: usize| (g.src[e], g.dst[e]);
        let sorted = |g: &Graph| (b + 1..g.edges()).all(|e| pair(g, e - 1) < pair(g, e));
        if !sorted(old) || !sorted(new) {
            return None;
        }
        let (mut i, mut j) = (b, b);
        let (mut added, mut removed, mut removed_ends) = (Vec::new(), Vec::new(), Vec::new());
        let mut kept = Vec::with_capacity(new.edges() - b);
        while i < old.edges() || j < new.edges() {
            let order = match (i < old.edges(), j < new.edges()) {
                (true, true) => pair(old, i).cmp(&pair(new, j)),
                (true, false) => std::cmp::Ordering::Less,
                _ => std::cmp::Ordering::Greater,
            };
            match order {
                std::cmp::Ordering::Less => {
                    removed.push(i as u32);
                    removed_ends.extend([old.src[i], old.dst[i]]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    added.push(j as u32);
                    edges.push(j as u32);
                    kept.push(None);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    if differ(
                        column(&old.edge_x, w.edge, i),
                        column(&new.edge_x, w.edge, j),
                    ) {
                        edges.push(j as u32);
                    }
                    kept.push(Some(i as u32));
                    i += 1;
                    j += 1;
                }
            }
        }
        if 2 * (edges.len() + removed.len()) > new.edges().max(1) {
            return None;
        }
        Some(Difference {
            nodes,
            edges,
            added,
            removed,
            removed_ends,
            kept,
        })
    }

    /// A full pass over `graph`, whose latents the evaluator then holds.
    fn full(&mut self, graph: Graph, actions: &ActionBatch) -> Inferred<'_> {
        let w = self.policy.widths;
        let batch = Batch::new(&[&graph], (w.node, w.edge, w.global));
        let mut outs = Vec::with_capacity(self.policy.blocks.len());
        let mut pass = self.workspace.pass();
        let x = self
            .policy
            .infer_blocks(&mut pass, &batch, |x| outs.push(x));
        let (log_probs, values) = self.policy.infer_heads(&mut pass, x.v, x.u, &[0], actions);
        let workspace = pass.finish();
        let h = self.policy.config.hidden;
        let blocks = outs
            .iter()
            .map(|x| {
                let [v, e, u] = [x.v, x.e, x.u].map(|o| workspace.read(o));
                Latents {
                    v: Matrix::from_column_slice(h, graph.nodes, v),
                    e: Matrix::from_column_slice(h, graph.edges(), e),
                    u: Matrix::from_column_slice(h, 1, u),
                    node_sum: column_sums(v, h),
                    edge_sum: column_sums(e, h),
                }
            })
            .collect();
        self.held = Some(Held { graph, blocks });
        self.outputs.clear();
        self.outputs.extend_from_slice(workspace.read(log_probs));
        let actions = self.outputs.len();
        self.outputs.extend_from_slice(workspace.read(values));
        self.workspace = Workspace::new();
        let (log_probs, values) = self.outputs.split_at(actions);
        Inferred { log_probs, values }
    }

    /// `held` moved to `graph` by recomputing what `d` reaches; `graph` back when a block
    /// would recompute more than half of its items.
    fn update(&mut self, mut held: Held, graph: Graph, d: &Difference) -> Result<Held, Box<Graph>> {
        let policy = self.policy;
        let (h, config) = (policy.config.hidden, &policy.config);
        let b = self.base_src.len();
        if !d.added.is_empty() || !d.removed.is_empty() {
            for x in &mut held.blocks {
                relayout(x, h, b, d);
            }
        }
        let (own_in, own_out) = (own_by_end(&graph.dst, b), own_by_end(&graph.src, b));
        let (nodes, edges) = (graph.nodes, graph.edges());
        let global_x = Matrix::from_column_slice(policy.widths.global, 1, &graph.global_x);
        let mut changed_nodes = d.nodes.clone();
        let mut changed_edges = d.edges.clone();
        let sets = &mut self.sets;
        let mut pass = self.workspace.pass();
        for (k, block) in policy.blocks.iter().enumerate() {
            let (before, rest) = held.blocks.split_at_mut(k);
            let x = &mut rest[0];
            let (v_in, e_in, u_in): (Items, Items, &Matrix) = match before.last() {
                None => (
                    (&graph.node_x, policy.widths.node),
                    (&graph.edge_x, policy.widths.edge),
                    &global_x,
                ),
                Some(p) => ((p.v.as_slice(), h), (p.e.as_slice(), h), &p.u),
            };
            sets.edges.clear(edges);
            for &e in changed_edges.iter().chain(&d.added) {
                sets.edges.insert(e);
            }
            for &n in &changed_nodes {
                let incoming = edges_at(&self.base_in, &own_in, n);
                for e in incoming.chain(edges_at(&self.base_out, &own_out, n)) {
                    sets.edges.insert(e);
                }
            }
            if 2 * sets.edges.items.len() > edges {
                return Err(Box::new(graph));
            }
            self.stats.edges += sets.edges.items.len();
            changed_edges.clear();
            if !sets.edges.items.is_empty() {
                sets.ends.clear(nodes);
                let (mut src, mut dst) = (Vec::new(), Vec::new());
                for &e in &sets.edges.items {
                    src.push(sets.ends.insert(graph.src[e as usize]));
                    dst.push(sets.ends.insert(graph.dst[e as usize]));
                }
                let e_part = gather(e_in, &sets.edges.items);
                let v_part = gather(v_in, &sets.ends.items);
                let graph_of = vec![0u32; src.len()];
                let out = block.infer_edges(
                    &mut pass,
                    &policy.params,
                    (Value::Input(&e_part), Value::Input(&v_part)),
                    (&src, &dst),
                    (Value::Input(u_in), &graph_of),
                    config,
                );
                let new = pass.read(out);
                for (r, &e) in sets.edges.items.iter().enumerate() {
                    let added = d.added.binary_search(&e).is_ok();
                    if store(
                        &mut x.e,
                        &mut x.edge_sum,
                        e,
                        &new[r * h..(r + 1) * h],
                        added,
                    ) {
                        changed_edges.push(e);
                    }
                }
            }
            sets.nodes.clear(nodes);
            for &n in &changed_nodes {
                sets.nodes.insert(n);
            }
            for &e in &changed_edges {
                sets.nodes.insert(graph.src[e as usize]);
                sets.nodes.insert(graph.dst[e as usize]);
            }
            for &n in &d.removed_ends {
                sets.nodes.insert(n);
            }
            if 2 * sets.nodes.items.len() > nodes {
                return Err(Box::new(graph));
            }
            self.stats.nodes += sets.nodes.items.len();
            changed_nodes.clear();
            if !sets.nodes.items.is_empty() {
                let mut messages = |incidence: &Incidence, own: &[(u32, u32)]| {
                    let (mut which, mut to) = (Vec::new(), Vec::new());
                    for (r, &n) in sets.nodes.items.iter().enumerate() {
                        for e in edges_at(incidence, own, n) {
                            which.push(e);
                            to.push(r as u32);
                        }
                    }
                    let count = sets.nodes.items.len();
                    pass.segment_sum(Value::Input(&x.e), Some(&which), &to, count)
                };
                let incoming = messages(&self.base_in, &own_in);
                let outgoing = (config.node_messages == NodeMessages::Both)
                    .then(|| messages(&self.base_out, &own_out));
                let v_part = gather(v_in, &sets.nodes.items);
                let graph_of = vec![0u32; sets.nodes.items.len()];
                let out = block.infer_nodes(
                    &mut pass,
                    &policy.params,
                    Value::Input(&v_part),
                    (incoming.into(), outgoing.map(Value::from)),
                    (Value::Input(u_in), &graph_of),
                    config,
                );
                let new = pass.read(out);
                for (r, &n) in sets.nodes.items.iter().enumerate() {
                    if store(
                        &mut x.v,
                        &mut x.node_sum,
                        n,
                        &new[r * h..(r + 1) * h],
                        false,
                    ) {
                        changed_nodes.push(n);
                    }
                }
            }
            let aggregate = |sum: &[f64], count: usize| {
                let scale = match config.global_aggregation {
                    Aggregation::Sum => 1.0,
                    Aggregation::Mean if count == 0 => 0.0,
                    Aggregation::Mean => 1.0 / count as f64,
                };
                Matrix::from_iterator(h, 1, sum.iter().map(|s| (s * scale) as f32))
            };
            let (e_mean, v_mean) = (aggregate(&x.edge_sum, edges), aggregate(&x.node_sum, nodes));
            let out = block.infer_global(
                &mut pass,
                &policy.params,
                Value::Input(u_in),
                (Value::Input(&e_mean), Value::Input(&v_mean)),
                config,
            );
            x.u.copy_from_slice(pass.read(out));
        }
        held.graph = graph;
        Ok(held)
    }

    /// The heads over the last block's latents of `held`, which the evaluator then holds.
    fn heads(&mut self, held: Held, actions: &ActionBatch) -> Inferred<'_> {
        let held = self.held.insert(held);
        let last = held.blocks.last().expect("a policy has at least one block");
        let mut pass = self.workspace.pass();
        let (log_probs, values) = self.policy.infer_heads(
            &mut pass,
            Value::Input(&last.v),
            Value::Input(&last.u),
            &[0],
            actions,
        );
        let workspace = pass.finish();
        Inferred {
            log_probs: workspace.read(log_probs),
            values: workspace.read(values),
        }
    }
}

/// The items `0..items` (columns of `rows` values) whose values differ bit for bit between
/// `a` and `b`, compared a block of items at a time.
///
/// Rationale: nearly every item of a state is its predecessor's, so a block compared as bytes
/// in one go (at 300x300, 90,000 nodes and 290,000 edges a state) is what the comparison
/// costs; only a block that differs is looked into item by item.
fn differing(a: &[f32], b: &[f32], rows: usize, items: usize) -> Vec<u32> {
    const BLOCK: usize = 64;
    let (a, b): (&[u8], &[u8]) = (bytemuck::cast_slice(a), bytemuck::cast_slice(b));
    let w = rows * 4;
    let mut out = Vec::new();
    for start in (0..items).step_by(BLOCK) {
        let end = (start + BLOCK).min(items);
        if a[start * w..end * w] == b[start * w..end * w] {
            continue;
        }
        out.extend(
            (start..end)
                .filter(|&i| a[i * w..(i + 1) * w] != b[i * w..(i + 1) * w])
                .map(|i| i as u32),
        );
    }
    out
}

/// Column `i` of the item-major `values` of `rows` rows.
fn column(values: &[f32], rows: usize, i: usize) -> &[f32] {
    &values[i * rows..(i + 1) * rows]
}

/// The edges of node `n` at one end, in edge order: the problem's (`base`), then the state's
/// own (`own`, as `(end, edge)` sorted).
fn edges_at<'a>(
    base: &'a Incidence,
    own: &'a [(u32, u32)],
    n: u32,
) -> impl Iterator<Item = u32> + 'a {
    let start = own.partition_point(|&(m, _)| m < n);
    let end = own.partition_point(|&(m, _)| m <= n);
    let own = own[start..end].iter().map(|&(_, e)| e);
    base.of_node(n).iter().copied().chain(own)
}

/// The own edges (from the `b`-th on) by their end in `ends`, as `(end, edge)` sorted.
fn own_by_end(ends: &[u32], b: usize) -> Vec<(u32, u32)> {
    let mut by_end: Vec<(u32, u32)> = ends[b..]
        .iter()
        .enumerate()
        .map(|(k, &n)| (n, (b + k) as u32))
        .collect();
    by_end.sort_unstable();
    by_end
}

/// Item-major values, one column per item, and their row count.
type Items<'a> = (&'a [f32], usize);

/// The columns `items` of the item-major `(values, rows)`, as a matrix.
fn gather((values, rows): Items, items: &[u32]) -> Matrix {
    let mut out = Vec::with_capacity(rows * items.len());
    for &i in items {
        let i = i as usize;
        out.extend_from_slice(&values[i * rows..(i + 1) * rows]);
    }
    Matrix::from_vec(rows, items.len(), out)
}

/// Writes `new` into column `item` of `latents` and its difference into `sum`; whether it
/// changed (always, for an item `added` since the held state).
fn store(latents: &mut Matrix, sum: &mut [f64], item: u32, new: &[f32], added: bool) -> bool {
    let h = new.len();
    let column = &mut latents.as_mut_slice()[item as usize * h..][..h];
    let changed = added
        || column
            .iter()
            .zip(new)
            .any(|(a, b)| a.to_bits() != b.to_bits());
    if changed {
        for ((s, old), &x) in sum.iter_mut().zip(column.iter_mut()).zip(new) {
            *s += f64::from(x) - f64::from(*old);
            *old = x;
        }
    }
    changed
}

/// The sums of the columns of the item-major `values` of `rows` rows.
fn column_sums(values: &[f32], rows: usize) -> Vec<f64> {
    let mut sum = vec![0.0; rows];
    for column in values.chunks_exact(rows.max(1)) {
        for (s, &x) in sum.iter_mut().zip(column) {
            *s += f64::from(x);
        }
    }
    sum
}

/// Renumbers the edge latents of `x` from the held graph's edges to the next one's (`d`):
/// the problem's `b` edges stay, removed own edges leave (and their sum), kept ones move to
/// their new number and added ones start at zeros.
fn relayout(x: &mut Latents, h: usize, b: usize, d: &Difference) {
    let mut data: Vec<f32> = std::mem::replace(&mut x.e, Matrix::zeros(h, 0)).data.into();
    for &r in &d.removed {
        let column = &data[r as usize * h..(r as usize + 1) * h];
        for (s, &v) in x.edge_sum.iter_mut().zip(column) {
            *s -= f64::from(v);
        }
    }
    let own = data.split_off(b * h);
    for k in &d.kept {
        match k {
            Some(i) => {
                let i = *i as usize - b;
                data.extend_from_slice(&own[i * h..(i + 1) * h]);
            }
            None => data.extend(std::iter::repeat_n(0.0, h)),
        }
    }
    let edges = b + d.kept.len();
    x.e = Matrix::from_vec(h, edges, data);
}

#[cfg(test)]
mod tests;
