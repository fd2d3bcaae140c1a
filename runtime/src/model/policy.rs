//! The whole network: embedding blocks, the constants' readout, action scores and values.

use std::sync::Arc;

use super::block::{Block, Identities, Latents};
use super::{Builder, Dense, InputWidths, ModelConfig, Sink, Split, POLICY_GAIN, VALUE_GAIN};
use crate::graph::{ActionBatch, ActionLayout, Batch, FeatureLayout};
use crate::nn::{NnError, ParamStore, Tape, Var};

pub struct Policy {
    pub config: ModelConfig,
    pub params: ParamStore,
    blocks: Vec<Block>,
    action: (Split, Dense),
    value: (Split, Dense),
    widths: InputWidths,
}

/// What one forward pass gives: per action (of the [`ActionBatch`]) its log-probability
/// under its state's softmax, `(1, actions)`; per state its value, `(1, graphs)`.
pub struct Forward {
    pub log_probs: Var,
    pub values: Var,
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
    parts.push(("global".into(), latent.2));
    parts.extend(constants.clone());
    let mut value_parts: Vec<(String, usize)> =
        vec![("global".into(), latent.2), ("actions".into(), h)];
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
        let w = self.widths;
        let found = (
            batch.node_x.nrows(),
            batch.edge_x.nrows(),
            batch.global_x.nrows(),
            actions.x.nrows(),
            actions.args.len(),
        );
        let expected = (w.node, w.edge, w.global, w.action, w.arity);
        if found != expected {
            return Err(NnError::Shape {
                op: "policy input",
                expected: format!("feature widths {expected:?}"),
                found: format!("{found:?}"),
            });
        }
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
        parts.push((x.u, actions.state.clone()));
        parts.extend(constants.map(|k| (k, actions.state.clone())));
        let hidden = self.action.0.forward(tape, &parts, act)?;
        let scores = self.action.1.forward(tape, hidden, act, true)?;
        let log_probs = tape.segment_log_softmax(scores, actions.state.clone(), batch.graphs)?;
        let per_state = tape.segment_mean(hidden, actions.state.clone(), batch.graphs)?;
        let mut parts = vec![(x.u, ids.graphs.clone()), (per_state, ids.graphs.clone())];
        parts.extend(constants.map(|k| (k, ids.graphs.clone())));
        let hidden = self.value.0.forward(tape, &parts, act)?;
        let values = self.value.1.forward(tape, hidden, act, true)?;
        Ok(Forward { log_probs, values })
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
                return Err(NnError::Argument {
                    op: "policy input",
                    detail: format!(
                        "graph {g} has {n} nodes, fewer than the domain's {k} constants"
                    ),
                });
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
