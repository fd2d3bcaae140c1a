//! The policy/value network of the paper (Training and Optimization): stacked GN blocks
//! (Battaglia et al. 2018) over the state graph, a score for every applicable action, and a
//! value for every state.
//!
//! Per block: edge update from `[e, v_src, v_dst, u]`, node update from `[v, sum of incoming
//! edge messages, (sum of outgoing ones,) u]`, global update from `[u, aggregate of edges,
//! aggregate of nodes]`; blocks after the first leave `u` out of their edge and node updates.
//! After the blocks, `k_s` is the mean embedding of the domain's constants (the first nodes
//! of every graph; absent for a domain without constants). An action's first hidden layer
//! `h_a` reads its schema and effect features ([`crate::graph::ActionLayout`]), the
//! embeddings of its argument objects, its state's global and `k_s`;
//! `score(a, s) = MLP(h_a)`, `pi(a|s)` the softmax over the state's applicable actions, and
//! `V(s) = MLP([u; mean of h_a over the applicable actions; k_s])`. Weights start He
//! uniform, the heads' output layers scaled down (by 0.01 for the scores, 0.1 for the value),
//! so the untrained policy is near uniform and its PPO gradient moderate.
//!
//! Rationale: the heads read objects, not only the global. The global is a mean over every
//! node and edge, so what one move changes reaches it divided by the graph's size: on a
//! 100x100 grid a one-cell move of the drone changed a value read from the global alone by
//! float32 noise. The arguments of the applicable actions and the constants are few whatever
//! the grid (in droneworld_scan the drone's cell and its neighbours, the drone and the
//! headings), so a move or a turn reaches the heads undiluted.
//!
//! Rationale: only the first block's edge and node updates read the global. A later block's
//! output for an item then depends only on the items within reach of it, so a successor can
//! be evaluated by recomputing only the items within reach of what its action changed (what
//! a fast GBFS-GNN needs, [`Incremental`]); a global read by every item of block 2 would make every block-2
//! output change with every move, the global being an aggregate of all of block 1's. The
//! first block reads the input global (the nullary facts), which changes only when a nullary
//! fact does. What is given up is a graph-wide summary at every item of block 2, which on a
//! large grid is a mean diluted to almost nothing; the heads still read the last block's
//! global.
//!
//! [`Policy::forward`] records the network on a tape (for PPO's gradient);
//! [`Policy::infer`] computes the same function without one, into a reused
//! [`Workspace`](crate::nn::Workspace) (for the rollouts).
//!
//! Rationale: the first layer of every update is split by input part: each part is projected
//! once where it lives (nodes, globals) and gathered and added per item
//! ([`Tape::linear_gather_add`]), so no per-edge concatenation `[e; v_src; v_dst; u]` is ever
//! materialized, and the tape keeps none of the projections.

mod block;
mod checkpoint;
pub(crate) mod checksum;
mod incremental;
mod policy;

pub(crate) use checkpoint::weights_problem;
pub use checkpoint::{
    Checkpoint, CheckpointError, CheckpointMeta, CheckpointPart, CheckpointSummary, Description,
    TrainedOn,
};
pub use incremental::{Fallbacks, Incremental, IncrementalStats};
pub use policy::{Forward, Inferred, Policy};

use crate::graph::{ActionLayout, BatchSize, FeatureLayout};
use crate::nn::infer::{Nonlinearity, Out, Pass, Value};
use crate::nn::{Init, NnError, ParamId, ParamStore, SplitMix64, Tape, Var};
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    Relu,
    Tanh,
}

impl From<Activation> for Nonlinearity {
    fn from(a: Activation) -> Nonlinearity {
        match a {
            Activation::Relu => Nonlinearity::Relu,
            Activation::Tanh => Nonlinearity::Tanh,
        }
    }
}

/// How a global update aggregates a graph's edges and nodes.
///
/// Rationale: a mean keeps the global's input on one scale whatever the grid size, so a
/// policy trained on 5x5 grids reads a 100x100 grid's global in the range it was trained
/// on; a sum (Battaglia et al.'s default) grows with the number of cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregation {
    Sum,
    Mean,
}

/// Which edge messages a node update reads.
///
/// Rationale: facts run from their first argument to the others, so with incoming messages
/// only (Battaglia et al.'s node update) an object that is only ever a first argument (the
/// drone of `(at drone cell)`) never hears from its neighbours; reading the sum of outgoing
/// messages as well costs one node-sized sum and no per-edge memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeMessages {
    Incoming,
    Both,
}

/// What the action and value heads read besides the actions, their arguments and the
/// constants.
///
/// Rationale: the last block's global is a mean over every node and edge, so it moves with
/// the grid whenever the features do: the scale-free spatial features cap at a horizon
/// ([`crate::graph::SpatialScale::Cells`]), and on a 100x100 grid nearly every cell reads the
/// cap, a mean no training grid had. Without it the heads read only what lies within the
/// blocks' reach of the actions' arguments and the constants, which is the same on a small
/// grid and a large one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Heads {
    /// The last block's global too (the paper's).
    #[default]
    Global,
    /// Nothing else.
    Local,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ModelConfig {
    /// Width of every latent (paper: 512).
    pub hidden: usize,
    /// GN blocks stacked (paper: 2).
    pub blocks: usize,
    /// Layers of every MLP (each a linear map and the activation); the heads add an output
    /// layer.
    pub mlp_layers: usize,
    pub activation: Activation,
    pub global_aggregation: Aggregation,
    pub node_messages: NodeMessages,
    /// Absent in a checkpoint: the paper's.
    #[serde(default, skip_serializing_if = "Heads::is_global")]
    pub heads: Heads,
    /// Seed of the initial weights.
    pub seed: u64,
}

impl Heads {
    pub fn is_global(&self) -> bool {
        *self == Heads::Global
    }
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            hidden: 512,
            blocks: 2,
            mlp_layers: 2,
            activation: Activation::Relu,
            global_aggregation: Aggregation::Mean,
            node_messages: NodeMessages::Both,
            heads: Heads::Global,
            seed: 0,
        }
    }
}

/// What a policy reads: the node, edge, global and action feature widths, the most
/// arguments an action has, and the domain's constants (the first nodes of every graph).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InputWidths {
    pub node: usize,
    pub edge: usize,
    pub global: usize,
    pub action: usize,
    pub arity: usize,
    pub constants: usize,
}

impl InputWidths {
    pub fn of(layout: &FeatureLayout, actions: &ActionLayout) -> InputWidths {
        InputWidths {
            node: layout.node_width,
            edge: layout.edge_width,
            global: layout.global_width,
            action: actions.width,
            arity: actions.max_arity,
            constants: layout.constants(),
        }
    }
}

/// A parameter's name and shape `(rows, cols)`, known before it is allocated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamShape {
    pub name: String,
    pub rows: usize,
    pub cols: usize,
}

impl ModelConfig {
    /// Largest latent width a config may ask for.
    pub const MAX_HIDDEN: usize = 1 << 16;
    /// Most blocks, and most layers of an MLP, a config may ask for.
    pub const MAX_DEPTH: usize = 64;

    /// Every size at least 1 and within bounds (a checkpoint's JSON is input too).
    pub fn validate(&self) -> Result<(), NnError> {
        for (name, value, max) in [
            ("hidden", self.hidden, Self::MAX_HIDDEN),
            ("blocks", self.blocks, Self::MAX_DEPTH),
            ("mlp_layers", self.mlp_layers, Self::MAX_DEPTH),
        ] {
            if value == 0 || value > max {
                return Err(NnError::Argument {
                    op: "model config",
                    detail: format!("{name} must be between 1 and {max}, found {value}"),
                });
            }
        }
        Ok(())
    }

    /// The name and shape of every parameter of the policy this config makes for inputs of
    /// `widths`, in the order of its [`ParamStore`], without allocating any of them.
    pub fn parameter_shapes(&self, widths: InputWidths) -> Result<Vec<ParamShape>, NnError> {
        self.validate()?;
        let mut shapes = Vec::new();
        policy::layers(
            self,
            widths,
            &mut Builder {
                sink: Sink::Shapes(&mut shapes),
                seed: self.seed,
                stream: 0,
            },
        );
        Ok(shapes)
    }

    /// Bytes of the parameters of the policy this config makes for inputs of `widths`, as
    /// [`ParamStore::bytes`] will count them once they are allocated.
    pub fn parameter_bytes(&self, widths: InputWidths) -> Result<u64, NnError> {
        let scalars: u64 = self
            .parameter_shapes(widths)?
            .iter()
            .map(|s| s.rows as u64 * s.cols as u64)
            .sum();
        Ok(scalars * F32)
    }

    /// Bytes of the values a forward pass of the policy for inputs of `widths` records on its
    /// tape over a batch of `size`, as [`Tape::bytes`] counts them, every action taken to
    /// have `widths.arity` arguments. A backward pass adds gradients (fewer bytes than these:
    /// they reuse the buffers of the values the walk has passed) and the parameters'
    /// gradients.
    pub fn forward_bytes(&self, widths: InputWidths, size: BatchSize) -> u64 {
        self.pass_bytes(widths, size, false)
    }

    /// A bound on the bytes of the workspace of an inference pass ([`Policy::infer`]) over a
    /// batch of `size`: the values [`ModelConfig::forward_bytes`] counts and the projection of
    /// every part of every split layer, which the tape never keeps but a pass computes.
    pub fn infer_bytes(&self, widths: InputWidths, size: BatchSize) -> u64 {
        self.pass_bytes(widths, size, true)
    }

    /// The bytes of the values of a pass, with the split layers' projections or without.
    fn pass_bytes(&self, widths: InputWidths, size: BatchSize, projections: bool) -> u64 {
        let u = |x: usize| x as u128;
        let (h, l) = (u(self.hidden), u(self.mlp_layers));
        let t = match self.activation {
            Activation::Relu => 1,
            Activation::Tanh => 2,
        };
        let m = match self.node_messages {
            NodeMessages::Incoming => 1,
            NodeMessages::Both => 2,
        };
        let (n, e, g, a) = (
            u(size.nodes),
            u(size.edges),
            u(size.graphs),
            u(size.actions),
        );
        let p = u128::from(projections);
        let inputs = u(widths.node) * n + u(widths.edge) * e + u(widths.global) * g;
        let block = |global_reads: u128| {
            let projected = e + n * (3 + m) + g * (3 + global_reads);
            h * (e * l * t + n * (m + l * t) + g * (2 + l * t) + p * projected)
        };
        let blocks = block(2) + u(self.blocks - 1) * block(0);
        let (k, readout) = match widths.constants {
            0 => (0, 0),
            c => (1, h * g * (u(c) + 1)),
        };
        let action = u(widths.action) * a
            + h * a * (2 * u(widths.arity) + l * t + p * (u(widths.arity) + 1))
            + p * h * g * (1 + k)
            + 2 * a;
        let value = h * g * (1 + l * t + p * (2 + k)) + g;
        let words = inputs + blocks + readout + action + value;
        u64::try_from(words * u128::from(F32)).unwrap_or(u64::MAX)
    }
}

/// The gain of the action head's output layer (on He uniform): the untrained scores lie
/// within a few hundredths of each other, so the untrained policy is near uniform.
const POLICY_GAIN: f32 = 0.01;

/// The gain of the value head's output layer.
///
/// Rationale: the latents are not normalized and grow through the summed messages of every
/// block, so at gain 1 the untrained values reach several units and the value loss's
/// gradient dominates (a global norm of 60 to 100 at hidden 64); at 0.1 the values start within
/// about one unit and the gradient is an order of magnitude smaller.
const VALUE_GAIN: f32 = 0.1;

/// Bytes of one `f32`.
const F32: u64 = std::mem::size_of::<f32>() as u64;

/// Where a [`Builder`] puts the parameters it makes.
enum Sink<'a> {
    /// Initialized, into a policy's store.
    Store(&'a mut ParamStore),
    /// Only their names and shapes.
    Shapes(&'a mut Vec<ParamShape>),
}

/// The first layer of an update over inputs that live on different items: one weight per
/// input part, gathered onto the updated items and added, then the activation.
struct Split {
    weights: Vec<ParamId>,
    bias: ParamId,
}

/// Further dense layers of an MLP.
struct Dense {
    layers: Vec<(ParamId, ParamId)>,
}

/// Adds parameters with consecutive initialization streams.
struct Builder<'a> {
    sink: Sink<'a>,
    seed: u64,
    stream: u64,
}

impl Builder<'_> {
    fn param(
        &mut self,
        name: String,
        rows: usize,
        cols: usize,
        init: impl FnOnce() -> crate::nn::Matrix,
    ) -> ParamId {
        match &mut self.sink {
            Sink::Store(store) => store.add(name, init()).expect("parameter names are unique"),
            Sink::Shapes(shapes) => {
                shapes.push(ParamShape { name, rows, cols });
                ParamId::nth(shapes.len() - 1)
            }
        }
    }

    /// He uniform over `fan_in` inputs, times `gain`.
    fn weight(
        &mut self,
        name: String,
        (out, inp): (usize, usize),
        fan_in: usize,
        gain: f32,
    ) -> ParamId {
        self.stream += 1;
        let mut rng = SplitMix64::with_stream(self.seed, self.stream);
        self.param(name, out, inp, || {
            Init::he_uniform(out, inp, fan_in, &mut rng) * gain
        })
    }

    fn bias(&mut self, name: String, out: usize) -> ParamId {
        self.param(name, out, 1, || Init::bias(out))
    }

    fn split(&mut self, name: &str, parts: &[(&str, usize)], out: usize) -> Split {
        let fan_in: usize = parts.iter().map(|p| p.1).sum();
        Split {
            weights: parts
                .iter()
                .map(|&(part, width)| {
                    self.weight(format!("{name}.w_{part}"), (out, width), fan_in, 1.0)
                })
                .collect(),
            bias: self.bias(format!("{name}.b_0"), out),
        }
    }

    /// Layers from `widths[i]` to `widths[i + 1]`, the last one's weight times `last_gain`.
    fn dense(&mut self, name: &str, widths: &[usize], last_gain: f32) -> Dense {
        let layers = widths.len().saturating_sub(1);
        Dense {
            layers: widths
                .windows(2)
                .enumerate()
                .map(|(i, w)| {
                    let gain = if i + 1 == layers { last_gain } else { 1.0 };
                    (
                        self.weight(format!("{name}.w_{}", i + 1), (w[1], w[0]), w[0], gain),
                        self.bias(format!("{name}.b_{}", i + 1), w[1]),
                    )
                })
                .collect(),
        }
    }
}

impl Split {
    /// `act(sum_k W_k x_k[:, index_k] + b)`; `parts[k]` is `(x_k, index_k)`.
    fn forward(
        &self,
        tape: &mut Tape,
        parts: &[(Var, Arc<[u32]>)],
        activation: Activation,
    ) -> Result<Var, NnError> {
        let terms: Vec<_> = self
            .weights
            .iter()
            .zip(parts)
            .map(|(&w, (x, index))| (tape.param(w), *x, index.clone()))
            .collect();
        let b = tape.param(self.bias);
        match activation {
            Activation::Relu => tape.linear_gather_add_relu(&terms, Some(b)),
            Activation::Tanh => {
                let pre = tape.linear_gather_add(&terms, Some(b))?;
                tape.tanh(pre)
            }
        }
    }
}

impl Split {
    /// What [`Split::forward`] computes, in `pass`: the parts in `same` live on the updated
    /// items (an identity index), those in `gathered` are gathered onto them through their
    /// index. The weights are `same`'s then `gathered`'s, an absent (`None`) part having none.
    ///
    /// Invariant: a split layer's parts on the updated items come first and there is at least
    /// one (the item's own latent), so the sum runs in the tape's order.
    fn infer<'a, const G: usize>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        same: &[Option<Value<'a>>],
        gathered: [Option<(Value<'a>, &'a [u32])>; G],
        activation: Activation,
    ) -> Out {
        let mut acc = None;
        for (k, &x) in same.iter().flatten().enumerate() {
            acc = Some(self.project(pass, params, k, x, acc));
        }
        let acc = acc.expect("a split layer reads the updated items' own latents");
        let first = same.iter().flatten().count();
        self.gather(pass, params, acc, first, gathered, activation)
    }

    /// `acc + W_part x` (`W_part x` without `acc`), for a part on the updated items.
    fn project(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        part: usize,
        x: Value<'_>,
        acc: Option<Out>,
    ) -> Out {
        pass.matmul(params.value(self.weights[part]), x, acc)
    }

    /// `act(acc + sum_k W_k x_k[:, index_k] + b)` over the present parts of `gathered`, the
    /// weights from `first` on.
    fn gather<'a, const G: usize>(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        acc: Out,
        first: usize,
        gathered: [Option<(Value<'a>, &'a [u32])>; G],
        activation: Activation,
    ) -> Out {
        let mut k = first;
        let terms = gathered.map(|part| {
            part.map(|(x, index)| {
                let w = params.value(self.weights[k]);
                k += 1;
                (Value::from(pass.matmul(w, x, None)), index)
            })
        });
        pass.gather_add(acc, terms, params.value(self.bias), activation.into())
    }
}

impl Dense {
    /// What [`Dense::forward`] computes, in `pass`.
    fn infer(
        &self,
        pass: &mut Pass<'_>,
        params: &ParamStore,
        mut x: Out,
        activation: Activation,
        linear_out: bool,
    ) -> Out {
        for (i, &(w, b)) in self.layers.iter().enumerate() {
            let act = if linear_out && i + 1 == self.layers.len() {
                Nonlinearity::Identity
            } else {
                activation.into()
            };
            let y = pass.matmul(params.value(w), x.into(), None);
            x = pass.gather_add(y, [], params.value(b), act);
        }
        x
    }

    /// The layers in turn; the last one is linear when `linear_out`.
    fn forward(
        &self,
        tape: &mut Tape,
        mut x: Var,
        activation: Activation,
        linear_out: bool,
    ) -> Result<Var, NnError> {
        for (i, &(w, b)) in self.layers.iter().enumerate() {
            let (w, b) = (tape.param(w), tape.param(b));
            x = if linear_out && i + 1 == self.layers.len() {
                tape.linear(w, x, Some(b))?
            } else {
                match activation {
                    Activation::Relu => tape.linear_relu(w, x, Some(b))?,
                    Activation::Tanh => {
                        let pre = tape.linear(w, x, Some(b))?;
                        tape.tanh(pre)?
                    }
                }
            };
        }
        Ok(x)
    }
}

fn identity(n: usize) -> Arc<[u32]> {
    (0..n as u32).collect()
}

#[cfg(test)]
mod tests;
