//! A training run's checkpoint: a [`TrainerState`] as one safetensors file, so a resumed run
//! continues exactly where the checkpointed one was.
//!
//! Tensors: `param.NAME` for every parameter, `adam.m.NAME` and `adam.v.NAME` for Adam's
//! moments, `float32` of shape `(rows, cols)`, row-major. The header's metadata holds the
//! format, the iteration, Adam's step count, the curriculum's state, the run's configuration
//! (TOML), which a resume compares with its own, the domain trained on (its structure and
//! grid layout, [`TrainedOn`], with which a resume reads a domain file that moved), and last a
//! checksum: the CRC-32 of every
//! tensor's name and bytes in name order and of the header without it
//! ([`crate::model::checksum`]), verified before anything else is read (a checkpoint written
//! before the checksum was recorded is read without).
//!
//! Rationale: one file, so replacing it by a rename is atomic and a checkpoint is never
//! half old, half new. Randomness needs no saved state: every draw of a run comes from a
//! stream seeded by `(run seed, iteration, episode)` (see [`super::train`]), so the seed in
//! the configuration and the iteration are the whole of the generators' state.
//!
//! Invariant: a checkpoint is read against the run's own model, built from its
//! configuration: every parameter and both of its moments must be present with its shape,
//! finite, and nothing else may be there.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::curriculum::Schedule;
use super::train::TrainerState;
use crate::model::checksum;
use crate::model::weights_problem;
use crate::model::TrainedOn;
use crate::nn::{Adam, AdamConfig, Matrix, NnError, ParamStore};

pub const FORMAT: &str = "gasp-train/1";

/// The metadata key of the header.
const KEY: &str = "gasp";

/// The checkpoint's header, as one JSON value under [`KEY`].
///
/// Rationale: one key, because safetensors writes its metadata map in hash order: several
/// keys would make two writes of one state differ in bytes.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    format: String,
    iteration: u64,
    adam_steps: u64,
    schedule: Schedule,
    /// The run's configuration as TOML.
    config: String,
    /// Absent in checkpoints written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    trained_on: Option<TrainedOn>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    checksum: Option<String>,
}

/// The format alone, read first so another format's header is named as such.
#[derive(serde::Deserialize)]
struct Format {
    format: String,
}

#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    #[error("not a readable training checkpoint: {}", weights_problem(.0))]
    Weights(#[from] safetensors::SafeTensorError),
    #[error(
        "the checksum it records ({recorded}) is not that of its contents ({computed}): the \
         file is damaged"
    )]
    Checksum { recorded: String, computed: String },
    #[error("not a training checkpoint: its header has no `{0}` entry")]
    Missing(&'static str),
    #[error("unknown training checkpoint format `{found}` (this build reads `{FORMAT}`)")]
    Format { found: String },
    #[error("the checkpoint's `{key}` is invalid: {detail}")]
    Field { key: &'static str, detail: String },
    #[error("tensor `{name}`: {detail}")]
    Tensor { name: String, detail: String },
    #[error(transparent)]
    Nn(#[from] NnError),
}

/// A checkpoint read back: the state and the configuration it was written with.
pub struct Snapshot {
    pub state: TrainerState,
    /// The run's configuration as TOML.
    pub config: String,
}

impl TrainerState {
    /// The state as a checkpoint of a run of `config` (its TOML) on the domain `trained_on`.
    pub fn to_bytes(&self, config: &str, trained_on: &TrainedOn) -> Result<Vec<u8>, SnapshotError> {
        let (t, m, v) = self.adam.state();
        let store = &self.params;
        let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (id, (m, v)) in store.ids().zip(m.iter().zip(v)) {
            let name = store.name(id);
            for (prefix, matrix) in [("param", store.value(id)), ("adam.m", m), ("adam.v", v)] {
                tensors.push((
                    format!("{prefix}.{name}"),
                    vec![matrix.nrows(), matrix.ncols()],
                    row_major(matrix),
                ));
            }
        }
        let views = tensors
            .iter()
            .map(|(name, shape, bytes)| {
                TensorView::new(Dtype::F32, shape.clone(), bytes).map(|v| (name.clone(), v))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut header = Header {
            format: FORMAT.to_string(),
            iteration: self.iteration,
            adam_steps: t,
            schedule: self.schedule,
            config: config.to_string(),
            trained_on: Some(trained_on.clone()),
            checksum: None,
        };
        let json = |header: &Header| {
            serde_json::to_string(header).map_err(|e| SnapshotError::Field {
                key: KEY,
                detail: e.to_string(),
            })
        };
        let mut sorted: Vec<&(String, Vec<usize>, Vec<u8>)> = tensors.iter().collect();
        sorted.sort_by(|a, b| a.0.cmp(&b.0));
        let unsealed = json(&header)?;
        let covered = sorted
            .iter()
            .flat_map(|(name, _, bytes)| [name.as_bytes(), bytes]);
        header.checksum = Some(checksum::crc32(covered.chain([unsealed.as_bytes()])));
        let metadata = HashMap::from([(KEY.to_string(), json(&header)?)]);
        Ok(safetensors::serialize(views, &Some(metadata))?)
    }
}

/// The tensors and the header of the checkpoint in `bytes`, its checksum verified.
fn read(bytes: &[u8]) -> Result<(SafeTensors<'_>, Header), SnapshotError> {
    let (_, metadata) = SafeTensors::read_metadata(bytes)?;
    let tensors = SafeTensors::deserialize(bytes)?;
    let text = metadata
        .metadata()
        .as_ref()
        .and_then(|m| m.get(KEY))
        .ok_or(SnapshotError::Missing(KEY))?;
    let format: Format = serde_json::from_str(text).map_err(|e| SnapshotError::Field {
        key: KEY,
        detail: e.to_string(),
    })?;
    if format.format != FORMAT {
        return Err(SnapshotError::Format {
            found: format.format,
        });
    }
    let header: Header = serde_json::from_str(text).map_err(|e| SnapshotError::Field {
        key: KEY,
        detail: e.to_string(),
    })?;
    if let Some(recorded) = &header.checksum {
        let unsealed = checksum::unsealed(text, recorded).unwrap_or_else(|| text.clone());
        let mut sorted = tensors.tensors();
        sorted.sort_by(|a, b| a.0.cmp(&b.0));
        let covered = sorted
            .iter()
            .flat_map(|(name, view)| [name.as_bytes(), view.data()]);
        let computed = checksum::crc32(covered.chain([unsealed.as_bytes()]));
        if &computed != recorded {
            return Err(SnapshotError::Checksum {
                recorded: recorded.clone(),
                computed,
            });
        }
    }
    Ok((tensors, header))
}

impl Snapshot {
    /// The configuration (TOML) of the run the checkpoint in `bytes` is of.
    pub fn config_of(bytes: &[u8]) -> Result<String, SnapshotError> {
        Ok(read(bytes)?.1.config)
    }

    /// The domain the run whose checkpoint is in `bytes` trains on, if the checkpoint records
    /// it.
    pub fn trained_on_of(bytes: &[u8]) -> Result<Option<TrainedOn>, SnapshotError> {
        Ok(read(bytes)?.1.trained_on)
    }

    /// The checkpoint in `bytes`, read against `params` (the run's freshly built model,
    /// whose values it replaces) with Adam configured by `adam`.
    pub fn from_bytes(
        bytes: &[u8],
        params: &ParamStore,
        adam: AdamConfig,
    ) -> Result<Snapshot, SnapshotError> {
        let (tensors, header) = read(bytes)?;
        let mut restored = params.clone();
        let (mut m, mut v) = (Vec::new(), Vec::new());
        let mut expected = Vec::new();
        for id in params.ids() {
            let name = params.name(id);
            let shape = params.value(id).shape();
            restored.set(id, tensor(&tensors, &format!("param.{name}"), shape)?)?;
            m.push(tensor(&tensors, &format!("adam.m.{name}"), shape)?);
            v.push(tensor(&tensors, &format!("adam.v.{name}"), shape)?);
            expected.extend(["param", "adam.m", "adam.v"].map(|p| format!("{p}.{name}")));
        }
        if let Some(extra) = tensors.names().into_iter().find(|n| !expected.contains(n)) {
            return Err(SnapshotError::Tensor {
                name: extra.clone(),
                detail: "is not a parameter of this run's model".into(),
            });
        }
        Ok(Snapshot {
            state: TrainerState {
                params: restored,
                adam: Adam::from_state(adam, header.adam_steps, m, v)?,
                schedule: header.schedule,
                iteration: header.iteration,
            },
            config: header.config,
        })
    }
}

fn row_major(m: &Matrix) -> Vec<u8> {
    m.transpose().iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn tensor(
    tensors: &SafeTensors,
    name: &str,
    (rows, cols): (usize, usize),
) -> Result<Matrix, SnapshotError> {
    let bad = |detail: String| SnapshotError::Tensor {
        name: name.to_string(),
        detail,
    };
    let view = tensors
        .tensor(name)
        .map_err(|_| bad("missing from the checkpoint".into()))?;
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
    if values.iter().any(|x| !x.is_finite()) {
        return Err(bad("holds a NaN or an infinity".into()));
    }
    Ok(Matrix::from_row_slice(rows, cols, &values))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Gradients, Init};
    use crate::rl::curriculum::{Replay, SizeRange};

    fn domain() -> TrainedOn {
        let text = "(define (domain d) (:predicates (p ?x)))";
        let domain = gasp_compiler::load_domain(&gasp_compiler::Source::new("d.pddl", text));
        TrainedOn::new(&domain.unwrap(), None)
    }

    fn state() -> TrainerState {
        let mut params = ParamStore::new();
        params.add("a.w_1", Init::linear(3, 2, 1, 1)).unwrap();
        params.add("b.b_0", Init::linear(4, 1, 1, 2)).unwrap();
        let mut adam = Adam::new(AdamConfig::default(), &params);
        let mut grads = Gradients::zeros(&params);
        for id in params.ids().collect::<Vec<_>>() {
            grads.get_mut(id).fill(0.25);
        }
        adam.step(&mut params, &grads).unwrap();
        let replay = Replay {
            share: 0.5,
            seed: 11,
        };
        let mut schedule = Schedule::curriculum(SizeRange::new(3, 9).unwrap(), 2, replay).unwrap();
        schedule.record([true, true, true]);
        TrainerState {
            params,
            adam,
            schedule,
            iteration: 7,
        }
    }

    #[test]
    fn a_state_reads_back_bit_for_bit() {
        let s = state();
        let bytes = s.to_bytes("seed = 3\n", &domain()).unwrap();
        let fresh = state().params;
        let back = Snapshot::from_bytes(&bytes, &fresh, AdamConfig::default()).unwrap();
        assert_eq!(back.config, "seed = 3\n");
        assert_eq!(Snapshot::trained_on_of(&bytes).unwrap(), Some(domain()));
        assert_eq!(back.state.iteration, 7);
        assert_eq!(back.state.schedule, s.schedule);
        let (t, m, v) = s.adam.state();
        let (t2, m2, v2) = back.state.adam.state();
        assert_eq!((t, m, v), (t2, m2, v2));
        for id in s.params.ids() {
            assert_eq!(s.params.value(id), back.state.params.value(id));
        }
        assert_eq!(back.state.to_bytes("seed = 3\n", &domain()).unwrap(), bytes);
    }

    #[test]
    fn a_checkpoint_of_another_model_or_a_damaged_one_is_refused() {
        let bytes = state().to_bytes("", &domain()).unwrap();
        let check = |bytes: &[u8], params: &ParamStore, expected: &str| {
            let e = Snapshot::from_bytes(bytes, params, AdamConfig::default())
                .err()
                .expect("refused");
            assert!(e.to_string().contains(expected), "{e}");
        };
        let mut other = ParamStore::new();
        other.add("a.w_1", Init::linear(5, 2, 1, 1)).unwrap();
        check(&bytes, &other, "tensor `param.a.w_1`: expected F32 [5, 2]");
        let mut fewer = ParamStore::new();
        fewer.add("a.w_1", Init::linear(3, 2, 1, 1)).unwrap();
        check(&bytes, &fewer, "is not a parameter of this run's model");
        let fresh = state().params;
        check(
            &bytes[..bytes.len() - 4],
            &fresh,
            "not a readable training checkpoint: its length does not match the tensors its \
             header lists (truncated, or bytes added at the end)",
        );
        check(
            b"{}",
            &fresh,
            "not a readable training checkpoint: it is shorter than the 8 bytes",
        );
        let policy_file = {
            let views = vec![(
                "w".to_string(),
                TensorView::new(Dtype::F32, vec![1], &[0u8; 4]).unwrap(),
            )];
            safetensors::serialize(views, &None).unwrap()
        };
        check(&policy_file, &fresh, "its header has no `gasp` entry");
    }

    /// A bit flipped anywhere in a checkpoint is refused, in its tensors' bytes (which still
    /// read as numbers) by its checksum; a checkpoint without a checksum (written before it was
    /// recorded) reads.
    #[test]
    fn a_flipped_bit_anywhere_is_refused() {
        let s = state();
        let bytes = s.to_bytes("seed = 3\n", &domain()).unwrap();
        let fresh = state().params;
        let (n, metadata) = SafeTensors::read_metadata(&bytes).unwrap();
        for at in 0..bytes.len() * 8 {
            let mut damaged = bytes.clone();
            damaged[at / 8] ^= 1 << (at % 8);
            match Snapshot::from_bytes(&damaged, &fresh, AdamConfig::default()) {
                Ok(_) => panic!("bit {at} flipped reads"),
                Err(SnapshotError::Checksum { .. }) => {}
                Err(e) => assert!(at / 8 < 8 + n, "bit {at} of the tensors: {e}"),
            }
        }

        let text = &metadata.metadata().as_ref().unwrap()[KEY];
        let mut header: Header = serde_json::from_str(text).unwrap();
        header.checksum = None;
        header.trained_on = None;
        let tensors = SafeTensors::deserialize(&bytes).unwrap();
        let views: Vec<(String, TensorView)> = tensors.tensors();
        let meta = HashMap::from([(KEY.to_string(), serde_json::to_string(&header).unwrap())]);
        let old = safetensors::serialize(views, &Some(meta)).unwrap();
        assert!(old.len() < bytes.len());
        let back = Snapshot::from_bytes(&old, &fresh, AdamConfig::default()).unwrap();
        assert_eq!(back.state.iteration, 7);
        assert_eq!(Snapshot::config_of(&old).unwrap(), "seed = 3\n");
        assert_eq!(Snapshot::trained_on_of(&old).unwrap(), None);
    }
}
