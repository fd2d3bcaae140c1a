//! The whole network: embedding blocks, action scores and values.

use super::block::{Block, Identities, Latents};
use super::{Builder, Dense, ModelConfig, Split};
use crate::graph::{ActionBatch, ActionLayout, Batch, FeatureLayout};
use crate::nn::{NnError, ParamStore, Tape, Var};

pub struct Policy {
    pub config: ModelConfig,
    pub params: ParamStore,
    blocks: Vec<Block>,
    action: (Split, Dense),
    value: Dense,
    /// Widths the network reads: node, edge, global, action features; max action arity.
    widths: (usize, usize, usize, usize, usize),
}

/// What one forward pass gives: per action (of the [`ActionBatch`]) its log-probability
/// under its state's softmax, `(1, actions)`; per state its value, `(1, graphs)`.
pub struct Forward {
    pub log_probs: Var,
    pub values: Var,
}

impl Policy {
    pub fn new(
        config: ModelConfig,
        layout: &FeatureLayout,
        actions: &ActionLayout,
    ) -> Result<Policy, NnError> {
        config.validate()?;
        let mut params = ParamStore::new();
        let mut b = Builder {
            store: &mut params,
            seed: config.seed,
            stream: 0,
        };
        let h = config.hidden;
        let mut widths = layout.widths();
        let mut blocks = Vec::new();
        for i in 0..config.blocks {
            blocks.push(Block::new(&mut b, &format!("block{i}"), &config, widths));
            widths = (h, h, h);
        }
        let mut parts: Vec<(String, usize)> = vec![("features".into(), actions.width)];
        parts.extend((0..actions.max_arity).map(|k| (format!("arg{k}"), widths.0)));
        parts.push(("global".into(), widths.2));
        let parts: Vec<(&str, usize)> = parts.iter().map(|(n, w)| (n.as_str(), *w)).collect();
        let mut head = vec![h; config.mlp_layers];
        head.push(1);
        let action = (b.split("action", &parts, h), b.dense("action", &head));
        let mut value_widths = vec![widths.2];
        value_widths.extend(std::iter::repeat(h).take(config.mlp_layers));
        value_widths.push(1);
        let value = b.dense("value", &value_widths);
        Ok(Policy {
            config,
            params,
            blocks,
            action,
            value,
            widths: (
                layout.node_width,
                layout.edge_width,
                layout.global_width,
                actions.width,
                actions.max_arity,
            ),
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
        let (wn, we, wg, wa, arity) = self.widths;
        let found = (
            batch.node_x.nrows(),
            batch.edge_x.nrows(),
            batch.global_x.nrows(),
            actions.x.nrows(),
            actions.args.len(),
        );
        if found != self.widths {
            return Err(NnError::Shape {
                op: "policy input",
                expected: format!("feature widths {:?}", (wn, we, wg, wa, arity)),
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
