//! Policy checkpoints: the weights as safetensors, and beside them a JSON description of the
//! model and of the feature layout it reads.
//!
//! Tensor names are the parameter names: `block{i}.{edge,node,global}.w_{part}` (one
//! first-layer weight per input part, e.g. `block0.edge.w_src`), `.b_0` its bias, `.w_{k}` and
//! `.b_{k}` the later layers; the heads likewise: `action.w_features`, `action.w_arg{k}`,
//! `action.w_global`, `action.w_constants` (for a domain with constants), `action.b_0`,
//! `action.w_1`, ...; `value.w_global`, `value.w_actions`, `value.w_constants`, `value.b_0`,
//! `value.w_1`, .... Only `block0` has `edge.w_global` and `node.w_global`. Weights are
//! `float32` of shape `(out, in)`, biases `(out, 1)`, row-major as safetensors (and numpy)
//! expect.
//!
//! Rationale: this module turns a policy into bytes and back; writing them (atomically) is
//! the caller's job, so the library touches no files.
//!
//! Rationale: the description records the domain's structure and what its grid sidecar said
//! ([`TrainedOn`]), not the domain's name or path. A policy reads its features by predicate
//! names and its cells' coordinates from the sidecar's direction predicates, so it reads any
//! domain file of that structure, named anything, with no sidecar beside it; a domain of
//! another structure, or a sidecar that says otherwise, is refused naming the difference.

use std::collections::BTreeMap;

use gasp_compiler::analysis::fingerprint::{Structure, StructureDifference};
use gasp_compiler::Domain;
use safetensors::tensor::{Dtype, SafeTensorError, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use super::{checksum, InputWidths, ModelConfig, ParamShape, Policy};
use crate::graph::{
    ActionLayout, FeatureLayout, GraphConfig, SpatialConfig, SpatialDifference, SpatialSpec,
    SpecError, CONSTANT_PREFIX,
};
use crate::nn::Matrix;
use crate::rl::RewardConfig;

pub const FORMAT: &str = "gasp-policy/2";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    pub format: String,
    pub domain: String,
    pub model: ModelConfig,
    pub graph: GraphConfig,
    /// Feature names per scope: `node`, `edge`, `global`, `action`.
    pub features: BTreeMap<String, Vec<String>>,
    /// The rewards of the training the value head predicts the return of (absent for an
    /// untrained policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rewards: Option<RewardConfig>,
    /// The domain it was trained on; absent in checkpoints written before it was recorded,
    /// which read a domain only with its sidecar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trained_on: Option<TrainedOn>,
    /// The CRC-32 of the weights file and of this description without it
    /// ([`super::checksum`]); absent in checkpoints written before it was recorded (the
    /// shipped ones), which are read unchecked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checksum: Option<String>,
}

/// What a checkpoint records of the domain it was trained on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainedOn {
    pub structure: Structure,
    /// What the domain's grid sidecar said (`null`: trained without one).
    pub spatial: Option<SpatialSpec>,
}

impl TrainedOn {
    /// `domain` with the spatial configuration `spatial` parsed against it.
    pub fn new(domain: &Domain, spatial: Option<&SpatialConfig>) -> TrainedOn {
        TrainedOn {
            structure: Structure::of(domain),
            spatial: spatial.map(|s| SpatialSpec::of(s, domain)),
        }
    }

    /// The spatial configuration a policy trained on this domain reads `domain` with:
    /// `sidecar`, which must say what was recorded, or without one the recorded
    /// specification resolved against `domain`. A domain of another structure is refused.
    pub fn spatial_for(
        &self,
        domain: &Domain,
        sidecar: Option<SpatialConfig>,
    ) -> Result<Option<SpatialConfig>, CheckpointError> {
        if let Some(difference) = Structure::of(domain).difference(&self.structure) {
            return Err(CheckpointError::Structure(difference));
        }
        match sidecar {
            Some(config) => {
                match SpatialSpec::of(&config, domain).disagreement(self.spatial.as_ref()) {
                    Some(difference) => Err(CheckpointError::Sidecar(difference)),
                    None => Ok(Some(config)),
                }
            }
            None => Ok(self
                .spatial
                .as_ref()
                .map(|s| s.resolve(domain))
                .transpose()?),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("invalid checkpoint description: {0}")]
    Json(#[from] serde_json::Error),
    #[error("unknown checkpoint format `{found}` (this build reads `{FORMAT}`)")]
    Format { found: String },
    #[error("invalid weights file: {}", weights_problem(.0))]
    Weights(#[from] SafeTensorError),
    #[error(
        "the checkpoint was trained on a domain of another structure: {}",
        .0.describe("the checkpoint's domain")
    )]
    Structure(StructureDifference),
    #[error(transparent)]
    Sidecar(SpatialDifference),
    #[error("the checkpoint's {0}")]
    Spec(#[from] SpecError),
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
    #[error(
        "the checksum it records ({recorded}) is not that of it and its weights file \
         ({computed}): one of the two is damaged, or was changed after it was written"
    )]
    Checksum { recorded: String, computed: String },
}

/// The two files of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckpointPart {
    /// The safetensors file of the weights.
    Weights,
    /// The JSON description.
    Description,
}

impl CheckpointError {
    /// The file the error is about: a tensor's fault is the weights', the rest the
    /// description's.
    pub fn part(&self) -> CheckpointPart {
        match self {
            CheckpointError::Weights(_) | CheckpointError::Tensor { .. } => CheckpointPart::Weights,
            CheckpointError::Json(_)
            | CheckpointError::Format { .. }
            | CheckpointError::Structure(_)
            | CheckpointError::Sidecar(_)
            | CheckpointError::Spec(_)
            | CheckpointError::Graph { .. }
            | CheckpointError::Layout { .. }
            | CheckpointError::Model(_)
            | CheckpointError::Checksum { .. } => CheckpointPart::Description,
        }
    }
}

/// What is wrong with a safetensors file, in words.
pub(crate) fn weights_problem(e: &SafeTensorError) -> String {
    use SafeTensorError as E;
    match e {
        E::HeaderTooSmall => "it is shorter than the 8 bytes that give its header's length".into(),
        E::HeaderTooLarge => "its first 8 bytes give a header length beyond the 100 MB \
                              safetensors allows (not a safetensors file?)"
            .into(),
        E::InvalidHeaderLength => "its header runs past the end of the file (truncated?)".into(),
        E::InvalidHeader | E::InvalidHeaderStart | E::InvalidHeaderDeserialization => {
            "its header is not the JSON table of tensors safetensors expects".into()
        }
        E::MetadataIncompleteBuffer => "its length does not match the tensors its header lists \
                                        (truncated, or bytes added at the end)"
            .into(),
        E::TensorInvalidInfo | E::ValidationOverflow => {
            "a tensor's byte range does not match its dtype and shape".into()
        }
        E::InvalidOffset(name) => {
            format!("the data of tensor `{name}` does not start where the previous one ends")
        }
        E::TensorNotFound(name) => format!("it has no tensor `{name}`"),
        E::InvalidTensorView(dtype, shape, len) => {
            format!("{len} bytes do not make a {dtype:?} tensor of shape {shape:?}")
        }
        E::IoError(e) => e.to_string(),
        E::JsonError(e) => e.to_string(),
    }
}

/// The description in `json`, of a format this build reads.
fn description(json: &str) -> Result<CheckpointMeta, CheckpointError> {
    let meta: CheckpointMeta = serde_json::from_str(json)?;
    if meta.format != FORMAT {
        return Err(CheckpointError::Format { found: meta.format });
    }
    Ok(meta)
}

/// Refuses `weights` and the description `json` of `meta` unless they are what the
/// checksum `meta` records was computed over; a description without one passes.
fn verify(weights: &[u8], json: &str, meta: &CheckpointMeta) -> Result<(), CheckpointError> {
    let Some(recorded) = &meta.checksum else {
        return Ok(());
    };
    let unsealed = checksum::unsealed(json, recorded).unwrap_or_else(|| json.to_string());
    let computed = checksum::crc32([weights, unsealed.as_bytes()]);
    if &computed != recorded {
        return Err(CheckpointError::Checksum {
            recorded: recorded.clone(),
            computed,
        });
    }
    Ok(())
}

/// Every tensor of `shapes` is in `tensors` as `F32` of its shape, and no other tensor is.
fn check_shapes(tensors: &SafeTensors, shapes: &[ParamShape]) -> Result<(), CheckpointError> {
    for s in shapes {
        let bad = |detail: String| CheckpointError::Tensor {
            name: s.name.clone(),
            detail,
        };
        let view = tensors
            .tensor(&s.name)
            .map_err(|_| bad("missing from the weights file".into()))?;
        if view.dtype() != Dtype::F32 || view.shape() != [s.rows, s.cols] {
            return Err(bad(format!(
                "expected F32 {:?}, found {:?} {:?}",
                [s.rows, s.cols],
                view.dtype(),
                view.shape()
            )));
        }
    }
    if let Some(extra) = tensors
        .names()
        .into_iter()
        .find(|n| shapes.iter().all(|s| &s.name != *n))
    {
        return Err(CheckpointError::Tensor {
            name: extra.clone(),
            detail: "is not a parameter of this model".into(),
        });
    }
    Ok(())
}

/// The values of the tensor of `shape` (checked by [`check_shapes`]), all finite.
fn values(tensors: &SafeTensors, shape: &ParamShape) -> Result<Matrix, CheckpointError> {
    let view = tensors.tensor(&shape.name)?;
    let values: Vec<f32> = view
        .data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    if values.iter().any(|v| !v.is_finite()) {
        return Err(CheckpointError::Tensor {
            name: shape.name.clone(),
            detail: "holds a NaN or an infinity".into(),
        });
    }
    Ok(Matrix::from_row_slice(shape.rows, shape.cols, &values))
}

/// A checkpoint read without a domain: its description, and its tensors' names and shapes.
#[derive(Clone, Debug)]
pub struct CheckpointSummary {
    pub meta: CheckpointMeta,
    pub tensors: Vec<ParamShape>,
}

impl CheckpointSummary {
    /// Scalars over all tensors.
    pub fn parameters(&self) -> u64 {
        self.tensors
            .iter()
            .map(|s| s.rows as u64 * s.cols as u64)
            .sum()
    }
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

/// What a checkpoint's description says of a policy besides its architecture.
pub struct Description<'a> {
    pub layout: &'a FeatureLayout,
    pub actions: &'a ActionLayout,
    /// The domain `layout` is of, with the spatial configuration it was built with.
    pub trained_on: &'a TrainedOn,
    /// The rewards of its training (`None`: untrained).
    pub rewards: Option<RewardConfig>,
}

pub struct Checkpoint;

impl Checkpoint {
    /// The weights (safetensors) and the description (JSON) of `policy` as `described`.
    pub fn to_bytes(
        policy: &Policy,
        described: &Description<'_>,
    ) -> Result<(Vec<u8>, String), CheckpointError> {
        let Description {
            layout,
            actions,
            trained_on,
            rewards,
        } = *described;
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
        let mut meta = CheckpointMeta {
            format: FORMAT.to_string(),
            domain: layout.domain.clone(),
            model: policy.config,
            graph: layout.config,
            features: features(layout, actions),
            rewards,
            trained_on: Some(trained_on.clone()),
            checksum: None,
        };
        let unsealed = serde_json::to_string_pretty(&meta)?;
        meta.checksum = Some(checksum::crc32([&weights[..], unsealed.as_bytes()]));
        Ok((weights, serde_json::to_string_pretty(&meta)?))
    }

    /// A checkpoint checked without a domain: the description must be of this format and
    /// describe a valid model, the weights must hold exactly that model's tensors for the
    /// feature widths the description lists, each `F32` of its shape and finite, and the
    /// checksum the description records must be that of both files. The action
    /// arity is not in the description: it is the number of `action.w_arg{k}` tensors; the
    /// constants are the node features named [`CONSTANT_PREFIX`]`NAME`.
    pub fn inspect(weights: &[u8], json: &str) -> Result<CheckpointSummary, CheckpointError> {
        let meta = description(json)?;
        let tensors = SafeTensors::deserialize(weights)?;
        let width = |scope: &str| meta.features.get(scope).map_or(0, Vec::len);
        let constants = meta.features.get("node").map_or(0, |names| {
            names
                .iter()
                .filter(|n| n.starts_with(CONSTANT_PREFIX))
                .count()
        });
        let widths = InputWidths {
            node: width("node"),
            edge: width("edge"),
            global: width("global"),
            action: width("action"),
            arity: (0..)
                .take_while(|k| tensors.tensor(&format!("action.w_arg{k}")).is_ok())
                .count(),
            constants,
        };
        let shapes = meta
            .model
            .parameter_shapes(widths)
            .map_err(CheckpointError::Model)?;
        check_shapes(&tensors, &shapes)?;
        for s in &shapes {
            values(&tensors, s)?;
        }
        verify(weights, json, &meta)?;
        Ok(CheckpointSummary {
            meta,
            tensors: shapes,
        })
    }

    /// The policy of a checkpoint, checked against the layout it is to read (built with
    /// [`TrainedOn::spatial_for`] where the checkpoint records its domain): the graph mode and
    /// every feature name must agree, and every parameter must be present with its shape (and
    /// no other tensor) before the policy is allocated, and the checksum the description
    /// records must be that of both files.
    pub fn from_bytes(
        weights: &[u8],
        json: &str,
        layout: &FeatureLayout,
        actions: &ActionLayout,
    ) -> Result<Policy, CheckpointError> {
        let meta = description(json)?;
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
        let shapes = meta
            .model
            .parameter_shapes(InputWidths::of(layout, actions))
            .map_err(CheckpointError::Model)?;
        let tensors = SafeTensors::deserialize(weights)?;
        check_shapes(&tensors, &shapes)?;
        let mut policy =
            Policy::new(meta.model, layout, actions).map_err(CheckpointError::Model)?;
        let ids: Vec<_> = policy.params.ids().collect();
        for (id, shape) in ids.into_iter().zip(&shapes) {
            let value = values(&tensors, shape)?;
            policy
                .params
                .set(id, value)
                .map_err(|e| CheckpointError::Tensor {
                    name: shape.name.clone(),
                    detail: e.to_string(),
                })?;
        }
        verify(weights, json, &meta)?;
        Ok(policy)
    }
}
