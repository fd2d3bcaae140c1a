//! The whole network: embedding blocks, action scores and values.

use super::block::{Block, Identities, Latents};
use super::{Builder, Dense, InputWidths, ModelConfig, Sink, Split};
use crate::graph::{ActionBatch, ActionLayout, Batch, FeatureLayout};
use crate::nn::{NnError, ParamStore, Tape, Var};

pub struct Policy {
    pub config: ModelConfig,
    pub params: ParamStore,
    blocks: Vec<Block>,
    action: (Split, Dense),
    value: Dense,
    widths: InputWidths,
}

/// What one forward pass gives: per action (of the [`ActionBatch`]) its log-probability
/// under its state's softmax, `(1, actions)`; per state its value, `(1, graphs)`.
pub struct Forward {
    pub log_probs: Var,
    pub values: Var,
}

/// The embedding blocks, the action head (first layer, further layers) and the value head of
/// a policy for inputs of `widths`, their parameters made by `b`.
pub(super) fn layers(
    config: &ModelConfig,
    widths: InputWidths,
    b: &mut Builder,
) -> (Vec<Block>, (Split, Dense), Dense) {
    let h = config.hidden;
    let mut latent = (widths.node, widths.edge, widths.global);
    let mut blocks = Vec::new();
    for i in 0..config.blocks {
        blocks.push(Block::new(b, &format!("block{i}"), config, latent, i == 0));
        latent = (h, h, h);
    }
    let mut parts: Vec<(String, usize)> = vec![("features".into(), widths.action)];
    parts.extend((0..widths.arity).map(|k| (format!("arg{k}"), latent.0)));
    parts.push(("global".into(), latent.2));
    let parts: Vec<(&str, usize)> = parts.iter().map(|(n, w)| (n.as_str(), *w)).collect();
    let mut head = vec![h; config.mlp_layers];
    head.push(1);
    let action = (b.split("action", &parts, h), b.dense("action", &head));
    let mut value_widths = vec![latent.2];
    value_widths.extend(std::iter::repeat(h).take(config.mlp_layers));
    value_widths.push(1);
    let value = b.dense("value", &value_widths);
    (blocks, action, value)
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
        let hidden = self.action.0.forward(tape, &parts, act)?;
        let scores = self.action.1.forward(tape, hidden, act, true)?;
        let log_probs = tape.segment_log_softmax(scores, actions.state.clone(), batch.graphs)?;
        let values = self.value.forward(tape, x.u, act, true)?;
        Ok(Forward { log_probs, values })
    }
}
