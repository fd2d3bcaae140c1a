//! The whole network: embedding blocks, the constants' readout, action scores and values.

use std::sync::Arc;

use super::block::{Block, Identities, Latents};
use super::{
    Builder, Dense, Heads, InputWidths, ModelConfig, Sink, Split, POLICY_GAIN, VALUE_GAIN,
};
use crate::graph::{ActionBatch, ActionLayout, Batch, FeatureLayout};
use crate::nn::infer::{Out, Pass, Value};
use crate::nn::{NnError, ParamStore, Tape, Var, Workspace};

pub struct Policy {
    pub config: ModelConfig,
    pub params: ParamStore,
    pub(super) blocks: Vec<Block>,
    action: (Split, Dense),
    value: (Split, Dense),
    pub(super) widths: InputWidths,
}

/// What one forward pass gives: per action (of the [`ActionBatch`]) its log-probability
/// under its state's softmax, `(1, actions)`; per state its value, `(1, graphs)`.
pub struct Forward {
    pub log_probs: Var,
    pub values: Var,
}

/// What one inference pass gives ([`Policy::infer`]), in its workspace: per action (of the
/// [`ActionBatch`]) its log-probability under its state's softmax, per state its value.
pub struct Inferred<'w> {
    pub log_probs: &'w [f32],
    pub values: &'w [f32],
}

/// The embedding blocks, the action head and the value head (each a first layer over its
/// input parts and further layers) of a policy for inputs of `widths`, their parameters made
/// by `b`.
pub(super) fn layers(
    config: &ModelConfig,
    widths: InputWidths,
    b: &mut Builder,
) -> (Vec<Block>, (Split, Dense), (Split, Dense)) {
    let h = config.hidden;
    let mut latent = (widths.node, widths.edge, widths.global);
    let mut blocks = Vec::new();
    for i in 0..config.blocks {
        blocks.push(Block::new(b, &format!("block{i}"), config, latent, i == 0));
        latent = (h, h, h);
    }
    let constants = (widths.constants > 0).then_some(("constants".to_string(), latent.0));
    let mut parts: Vec<(String, usize)> = vec![("features".into(), widths.action)];
    parts.extend((0..widths.arity).map(|k| (format!("arg{k}"), latent.0)));
    let global = (config.heads == Heads::Global).then(|| ("global".to_string(), latent.2));
    parts.extend(global.clone());
    parts.extend(constants.clone());
    let mut value_parts: Vec<(String, usize)> = global.into_iter().collect();
    value_parts.push(("actions".into(), h));
    value_parts.extend(constants);
    let mut head = vec![h; config.mlp_layers];
    head.push(1);
    let action = (
        b.split("action", &named(&parts), h),
        b.dense("action", &head, POLICY_GAIN),
    );
    let value = (
        b.split("value", &named(&value_parts), h),
        b.dense("value", &head, VALUE_GAIN),
    );
    (blocks, action, value)
}

fn named(parts: &[(String, usize)]) -> Vec<(&str, usize)> {
    parts.iter().map(|(n, w)| (n.as_str(), *w)).collect()
}

impl Policy {
    pub fn new(
        config: ModelConfig,
        layout: &FeatureLayout,
        actions: &ActionLayout,
    ) -> Result<Policy, NnError> {
        config.validate()?;
        let widths = InputWidths::of(layout, actions);
        let mut params = ParamStore::new();
        let (blocks, action, value) = layers(
            &config,
            widths,
            &mut Builder {
                sink: Sink::Store(&mut params),
                seed: config.seed,
                stream: 0,
            },
        );
        Ok(Policy {
            config,
            params,
            blocks,
            action,
            value,
            widths,
        })
    }

    /// Records the network's forward pass over `batch` and its applicable `actions` on `tape`
    /// (which must borrow this policy's parameters).
    pub fn forward(
        &self,
        tape: &mut Tape,
        batch: &Batch,
        actions: &ActionBatch,
    ) -> Result<Forward, NnError> {
        self.check_widths(batch, actions)?;
        let mut x = Latents {
            v: tape.constant(batch.node_x.clone()),
            e: tape.constant(batch.edge_x.clone()),
            u: tape.constant(batch.global_x.clone()),
        };
        let ids = Identities::of(batch);
        for block in &self.blocks {
            x = block.forward(tape, batch, &ids, x, &self.config)?;
        }
        let constants = self.constants(tape, batch, x.v)?;
        let act = self.config.activation;
        let features = tape.constant(actions.x.clone());
        let per_action = super::identity(actions.actions);
        let mut parts = vec![(features, per_action.clone())];
        for (which, nodes) in &actions.args {
            let gathered = tape.gather_cols(x.v, nodes.clone())?;
            let placed = tape.segment_sum(gathered, which.clone(), actions.actions)?;
            parts.push((placed, per_action.clone()));
        }
        let global = self.config.heads == Heads::Global;
        if global {
            parts.push((x.u, actions.state.clone()));
        }
        parts.extend(constants.map(|k| (k, actions.state.clone())));
        let hidden = self.action.0.forward(tape, &parts, act)?;
        let scores = self.action.1.forward(tape, hidden, act, true)?;
        let log_probs = tape.segment_log_softmax(scores, actions.state.clone(), batch.graphs)?;
        let per_state = tape.segment_mean(hidden, actions.state.clone(), batch.graphs)?;
        let mut parts = Vec::new();
        if global {
            parts.push((x.u, ids.graphs.clone()));
        }
        parts.push((per_state, ids.graphs.clone()));
        parts.extend(constants.map(|k| (k, ids.graphs.clone())));
        let hidden = self.value.0.forward(tape, &parts, act)?;
        let values = self.value.1.forward(tape, hidden, act, true)?;
        Ok(Forward { log_probs, values })
    }

    /// What [`Policy::forward`] computes, without a tape: the log-probabilities and values,
    /// in `workspace`'s buffers (they stay there until its next pass). The batch's shapes and
    /// indices are checked first, as the tape's ops check theirs.
    pub fn infer<'w>(
        &self,
        workspace: &'w mut Workspace,
        batch: &Batch,
        actions: &ActionBatch,
    ) -> Result<Inferred<'w>, NnError> {
        self.check_widths(batch, actions)?;
        check_batch(batch, actions, self.widths.constants)?;
        let mut pass = workspace.pass();
        let x = self.infer_blocks(&mut pass, batch, |_| ());
        let starts = &batch.node_offsets[..batch.graphs];
        let (log_probs, values) = self.infer_heads(&mut pass, x.v, x.u, starts, actions);
        let workspace = pass.finish();
        Ok(Inferred {
            log_probs: workspace.read(log_probs),
            values: workspace.read(values),
        })
    }

    /// The blocks of [`Policy::infer`] in `pass`: the last block's latents, each block's
    /// given to `each` in turn.
    pub(super) fn infer_blocks<'a>(
        &self,
        pass: &mut Pass<'_>,
        batch: &'a Batch,
        mut each: impl FnMut(Latents<Out>),
    ) -> Latents<Value<'a>> {
        let mut x = Latents {
            v: Value::Input(&batch.node_x),
            e: Value::Input(&batch.edge_x),
            u: Value::Input(&batch.global_x),
        };
        for block in &self.blocks {
            let y = block.infer(pass, &self.params, batch, x, &self.config);
            each(y);
            x = Latents {
                v: y.v.into(),
                e: y.e.into(),
                u: y.u.into(),
            };
        }
        x
    }

    /// The heads of [`Policy::infer`] in `pass`: the log-probabilities and the values of the
    /// graphs whose first nodes are `starts`, from their last block's node latents `v` and
    /// globals `u`.
    pub(super) fn infer_heads<'a>(
        &self,
        pass: &mut Pass<'_>,
        v: Value<'a>,
        u: Value<'a>,
        starts: &[u32],
        actions: &'a ActionBatch,
    ) -> (Out, Out) {
        let (params, act) = (&self.params, self.config.activation);
        let graphs = starts.len();
        let k = self.widths.constants;
        let constants = (k > 0).then(|| Value::from(pass.run_means(v, starts, k)));
        let (split, dense) = &self.action;
        let mut acc = split.project(pass, params, 0, Value::Input(&actions.x), None);
        for (k, (which, nodes)) in actions.args.iter().enumerate() {
            let placed = pass.segment_sum(v, Some(nodes), which, actions.actions);
            acc = split.project(pass, params, 1 + k, placed.into(), Some(acc));
        }
        let state = &actions.state[..];
        let u = (self.config.heads == Heads::Global).then_some(u);
        let gathered = [u.map(|u| (u, state)), constants.map(|k| (k, state))];
        let first = 1 + actions.args.len();
        let hidden = split.gather(pass, params, acc, first, gathered, act);
        let scores = dense.infer(pass, params, hidden, act, true);
        let log_probs = pass.segment_log_softmax(scores, state, graphs);
        let per_state = pass.segment_mean(hidden.into(), state, graphs);
        let (split, dense) = &self.value;
        let parts = [u, Some(per_state.into()), constants];
        let hidden = split.infer(pass, params, &parts, [], act);
        let values = dense.infer(pass, params, hidden, act, true);
        (log_probs, values)
    }

    /// The batch's and the actions' feature widths are the ones this policy reads.
    fn check_widths(&self, batch: &Batch, actions: &ActionBatch) -> Result<(), NnError> {
        let inputs = (
            batch.node_x.nrows(),
            batch.edge_x.nrows(),
            batch.global_x.nrows(),
        );
        self.check_input_widths(inputs, actions)
    }

    /// The node, edge and global feature widths of `inputs` and the actions' are the ones
    /// this policy reads.
    pub(super) fn check_input_widths(
        &self,
        (node, edge, global): (usize, usize, usize),
        actions: &ActionBatch,
    ) -> Result<(), NnError> {
        let w = self.widths;
        let found = (node, edge, global, actions.x.nrows(), actions.args.len());
        let expected = (w.node, w.edge, w.global, w.action, w.arity);
        if found != expected {
            return Err(NnError::Shape {
                op: "policy input",
                expected: format!("feature widths {expected:?}"),
                found: format!("{found:?}"),
            });
        }
        Ok(())
    }

    /// The mean embedding of each graph's constants (its first nodes), `(hidden, graphs)`;
    /// `None` when the domain has no constants.
    fn constants(&self, tape: &mut Tape, batch: &Batch, v: Var) -> Result<Option<Var>, NnError> {
        let k = self.widths.constants;
        if k == 0 {
            return Ok(None);
        }
        let mut nodes = Vec::with_capacity(k * batch.graphs);
        for (g, range) in batch.node_offsets.windows(2).enumerate() {
            let n = range[1].saturating_sub(range[0]) as usize;
            if n < k {
                return Err(missing_constants(g, n, k));
            }
            nodes.extend(range[0]..range[0] + k as u32);
        }
        let segment: Arc<[u32]> = (0..batch.graphs as u32)
            .flat_map(|g| std::iter::repeat(g).take(k))
            .collect();
        let gathered = tape.gather_cols(v, nodes.into())?;
        Ok(Some(tape.segment_mean(gathered, segment, batch.graphs)?))
    }
}

pub(super) fn missing_constants(graph: usize, nodes: usize, constants: usize) -> NnError {
    NnError::Argument {
        op: "policy input",
        detail: format!(
            "graph {graph} has {nodes} nodes, fewer than the domain's {constants} constants"
        ),
    }
}

/// The batch's item counts, index lists and node offsets agree, and every graph begins with
/// the domain's `constants`: what the inference pass assumes (the tape's ops check each
/// operand as they meet it).
fn check_batch(batch: &Batch, actions: &ActionBatch, constants: usize) -> Result<(), NnError> {
    let (graphs, nodes, edges) = (batch.graphs, batch.nodes, batch.edges);
    count("node feature columns", batch.node_x.ncols(), nodes)?;
    count("edge feature columns", batch.edge_x.ncols(), edges)?;
    count("global feature columns", batch.global_x.ncols(), graphs)?;
    count("edge sources", batch.src.len(), edges)?;
    count("edge targets", batch.dst.len(), edges)?;
    count("node graphs", batch.node_graph.len(), nodes)?;
    count("edge graphs", batch.edge_graph.len(), edges)?;
    count("node offsets", batch.node_offsets.len(), graphs + 1)?;
    index(&batch.src, nodes)?;
    index(&batch.dst, nodes)?;
    index(&batch.node_graph, graphs)?;
    index(&batch.edge_graph, graphs)?;
    check_actions(actions, nodes, graphs)?;
    if constants > 0 {
        for (g, range) in batch.node_offsets.windows(2).enumerate() {
            let n = range[1].saturating_sub(range[0]) as usize;
            if n < constants {
                return Err(missing_constants(g, n, constants));
            }
            let end = range[0] as usize + constants;
            if end > nodes {
                return Err(NnError::Index {
                    op: OP,
                    index: end - 1,
                    bound: nodes,
                });
            }
        }
    }
    Ok(())
}

/// The actions' counts agree and their states and arguments lie within `graphs` and `nodes`.
pub(super) fn check_actions(
    actions: &ActionBatch,
    nodes: usize,
    graphs: usize,
) -> Result<(), NnError> {
    count("action feature columns", actions.x.ncols(), actions.actions)?;
    count("action states", actions.state.len(), actions.actions)?;
    index(&actions.state, graphs)?;
    for (which, args) in &actions.args {
        count("argument nodes", args.len(), which.len())?;
        index(which, actions.actions)?;
        index(args, nodes)?;
    }
    Ok(())
}

const OP: &str = "policy input";

/// `found` is the `expected` count of `what`.
pub(super) fn count(what: &str, found: usize, expected: usize) -> Result<(), NnError> {
    if found == expected {
        Ok(())
    } else {
        Err(NnError::Shape {
            op: OP,
            expected: format!("{expected} {what}"),
            found: found.to_string(),
        })
    }
}

/// Every entry of `list` is below `bound`.
pub(super) fn index(list: &[u32], bound: usize) -> Result<(), NnError> {
    match list.iter().find(|&&i| i as usize >= bound) {
        Some(&i) => Err(NnError::Index {
            op: OP,
            index: i as usize,
            bound,
        }),
        None => Ok(()),
    }
}
