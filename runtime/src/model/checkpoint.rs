//! Policy checkpoints: the weights as safetensors, and beside them a JSON description of the
//! model and of the feature layout it reads.
//!
//! Tensor names are the parameter names: `block{i}.{edge,node,global}.w_{part}` (one
//! first-layer weight per input part, e.g. `block0.edge.w_src`), `.b_0` its bias, `.w_{k}` and
//! `.b_{k}` the later layers; `action.w_features`, `action.w_arg{k}`, `action.w_global`, ...;
//! `value.w_{k}`. Weights are `float32` of shape `(out, in)`, biases `(out, 1)`, row-major as
//! safetensors (and numpy) expect.
//!
//! Rationale: this module turns a policy into bytes and back; writing them (atomically) is
//! the caller's job, so the library touches no files.

use std::collections::BTreeMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use super::{ModelConfig, Policy};
use crate::graph::{ActionLayout, FeatureLayout, GraphConfig};
use crate::nn::Matrix;

pub const FORMAT: &str = "gasp-policy/1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    pub format: String,
    pub domain: String,
    pub model: ModelConfig,
    pub graph: GraphConfig,
    /// Feature names per scope: `node`, `edge`, `global`, `action`.
    pub features: BTreeMap<String, Vec<String>>,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("invalid checkpoint description: {0}")]
    Json(#[from] serde_json::Error),
    #[error("unknown checkpoint format `{found}` (this build reads `{FORMAT}`)")]
    Format { found: String },
    #[error("invalid weights file: {0}")]
    Weights(#[from] safetensors::SafeTensorError),
    #[error("the checkpoint was trained on domain `{found}`, not `{expected}`")]
    Domain { expected: String, found: String },
    #[error("the checkpoint was trained on {found:?} graphs, not {expected:?}")]
    Graph {
        expected: GraphConfig,
        found: GraphConfig,
    },
    #[error("the checkpoint's {scope} features differ from this domain's: {detail}")]
    Layout { scope: String, detail: String },
    #[error("invalid model in the checkpoint description: {0}")]
    Model(crate::nn::NnError),
    #[error("tensor `{name}`: {detail}")]
    Tensor { name: String, detail: String },
}

/// The layout's feature names per scope, as a checkpoint records them.
fn features(layout: &FeatureLayout, actions: &ActionLayout) -> BTreeMap<String, Vec<String>> {
    let [node, edge, global] = layout.feature_names().clone();
    BTreeMap::from([
        ("node".to_string(), node),
        ("edge".to_string(), edge),
        ("global".to_string(), global),
        ("action".to_string(), actions.feature_names().to_vec()),
    ])
}

pub struct Checkpoint;

impl Checkpoint {
    /// The weights (safetensors) and the description (JSON) of `policy`, which reads `layout`
    /// and `actions`.
    pub fn to_bytes(
        policy: &Policy,
        layout: &FeatureLayout,
        actions: &ActionLayout,
    ) -> Result<(Vec<u8>, String), CheckpointError> {
        let store = &policy.params;
        let data: Vec<(String, Vec<usize>, Vec<u8>)> = store
            .ids()
            .map(|id| {
                let m = store.value(id);
                let bytes = m.transpose().iter().flat_map(|x| x.to_le_bytes()).collect();
                (
                    store.name(id).to_string(),
                    vec![m.nrows(), m.ncols()],
                    bytes,
                )
            })
            .collect();
        let views = data
            .iter()
            .map(|(name, shape, bytes)| {
                TensorView::new(Dtype::F32, shape.clone(), bytes).map(|v| (name.clone(), v))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let weights = safetensors::serialize(views, &None)?;
        let meta = CheckpointMeta {
            format: FORMAT.to_string(),
            domain: layout.domain.clone(),
            model: policy.config,
            graph: layout.config,
            features: features(layout, actions),
        };
        Ok((weights, serde_json::to_string_pretty(&meta)?))
    }

    /// The policy of a checkpoint, checked against the layout it is to read: the domain, the
    /// graph mode and every feature name must agree, and every parameter must be present
    /// with its shape (and no other tensor).
    pub fn from_bytes(
        weights: &[u8],
        json: &str,
        layout: &FeatureLayout,
        actions: &ActionLayout,
    ) -> Result<Policy, CheckpointError> {
        let meta: CheckpointMeta = serde_json::from_str(json)?;
        if meta.format != FORMAT {
            return Err(CheckpointError::Format { found: meta.format });
        }
        if meta.domain != layout.domain {
            return Err(CheckpointError::Domain {
                expected: layout.domain.clone(),
                found: meta.domain,
            });
        }
        if meta.graph != layout.config {
            return Err(CheckpointError::Graph {
                expected: layout.config,
                found: meta.graph,
            });
        }
        let expected = features(layout, actions);
        for (scope, names) in &expected {
            let found = meta.features.get(scope).map_or(&[][..], |v| v.as_slice());
            if found != names.as_slice() {
                let at = names
                    .iter()
                    .zip(found)
                    .position(|(a, b)| a != b)
                    .unwrap_or(names.len().min(found.len()));
                let detail = format!(
                    "{} here, {} in the checkpoint; the first difference is at column {at}: `{}` here, `{}` there",
                    names.len(),
                    found.len(),
                    names.get(at).map_or("(none)", |s| s.as_str()),
                    found.get(at).map_or("(none)", |s| s.as_str())
                );
                return Err(CheckpointError::Layout {
                    scope: scope.clone(),
                    detail,
                });
            }
        }
        let mut policy =
            Policy::new(meta.model, layout, actions).map_err(CheckpointError::Model)?;
        let tensors = SafeTensors::deserialize(weights)?;
        let ids: Vec<_> = policy.params.ids().collect();
        for id in ids {
            let name = policy.params.name(id).to_string();
            let bad = |detail: String| CheckpointError::Tensor {
                name: name.clone(),
                detail,
            };
            let view = tensors
                .tensor(&name)
                .map_err(|_| bad("missing from the weights file".into()))?;
            let (rows, cols) = policy.params.value(id).shape();
            if view.dtype() != Dtype::F32 || view.shape() != [rows, cols] {
                return Err(bad(format!(
                    "expected F32 {:?}, found {:?} {:?}",
                    [rows, cols],
                    view.dtype(),
                    view.shape()
                )));
            }
            let values: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            if values.iter().any(|v| !v.is_finite()) {
                return Err(bad("holds a NaN or an infinity".into()));
            }
            policy
                .params
                .set(id, Matrix::from_row_slice(rows, cols, &values))
                .map_err(|e| bad(e.to_string()))?;
        }
        if let Some(extra) = tensors
            .names()
            .into_iter()
            .find(|n| policy.params.get(n).is_none())
        {
            return Err(CheckpointError::Tensor {
                name: extra.clone(),
                detail: "is not a parameter of this model".into(),
            });
        }
        Ok(policy)
    }
}
