//! The errors of what the command line, the trainer and the evaluation share, as values: the
//! front end's diagnostics (with their spans), grounding and limits, files, models. The
//! binary renders them.

use std::path::PathBuf;

use gasp_runtime::budget::Budget;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Front(#[from] Box<gasp_compiler::Error>),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Generate(#[from] crate::generators::droneworld::GenerateError),
    #[error(transparent)]
    Blocksworld(#[from] crate::generators::blocksworld::BlocksworldError),
    #[error(transparent)]
    Graph(#[from] gasp_runtime::graph::GraphError),
    #[error(transparent)]
    Nn(#[from] gasp_runtime::nn::NnError),
    #[error("{}: {source}", path.display())]
    Checkpoint {
        path: PathBuf,
        source: gasp_runtime::model::CheckpointError,
    },
    /// A sidecar that says otherwise than the checkpoint records of the layout it was
    /// trained with.
    #[error(
        "{} disagrees with the checkpoint {}: {difference}",
        sidecar.display(),
        checkpoint.display()
    )]
    Sidecar {
        sidecar: PathBuf,
        checkpoint: PathBuf,
        difference: gasp_runtime::graph::SpatialDifference,
    },
    #[error(
        "{what} needs about {} GiB, more than the memory limit of {} GiB allows (--max-memory)",
        gib(*needed),
        gib(*budget)
    )]
    Budget {
        what: String,
        needed: u64,
        budget: u64,
    },
    #[error(transparent)]
    Ground(#[from] gasp_runtime::task::GroundError),
    #[error(transparent)]
    Env(#[from] gasp_runtime::rl::EnvError),
    #[error(transparent)]
    Rollout(#[from] gasp_runtime::rl::rollout::RolloutError),
    #[error(transparent)]
    Train(#[from] gasp_runtime::rl::train::TrainError),
    #[error(transparent)]
    Plot(#[from] crate::plots::PlotError),
    /// A limit of the command was reached outside the search.
    #[error("{0}")]
    Limit(String),
    #[error("{0}")]
    Usage(String),
}

/// `bytes` in GiB, to three significant digits (or whole GiB when that is more).
fn gib(bytes: u64) -> String {
    let gib = bytes as f64 / (1u64 << 30) as f64;
    let digits = (2 - gib.log10().floor() as i32).clamp(0, 12) as usize;
    format!("{gib:.digits$}")
}

impl From<gasp_compiler::Error> for Error {
    fn from(e: gasp_compiler::Error) -> Error {
        Error::Front(Box::new(e))
    }
}

impl From<gasp_runtime::budget::Exhausted> for Error {
    fn from(e: gasp_runtime::budget::Exhausted) -> Error {
        Error::Limit(format!("{e} while {}", crate::phase::current().doing()))
    }
}

/// Refuses what `what` describes when its estimated peak of `needed` bytes, on top of the
/// memory in use, would exceed the budget's limit.
pub fn within_budget(
    needed: u64,
    budget: &Budget,
    what: impl FnOnce() -> String,
) -> Result<(), Error> {
    match (budget.check_memory(needed), budget.max_bytes) {
        (Err(_), Some(limit)) => Err(Error::Budget {
            what: what(),
            needed,
            budget: limit,
        }),
        _ => Ok(()),
    }
}
