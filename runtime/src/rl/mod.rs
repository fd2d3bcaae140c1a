//! Reinforcement learning: episodes with the paper's rewards, the size curriculum, the
//! training configuration and its presets, problem sources, episodes played by a policy, generalized advantage
//! estimation, the PPO objective and its imitation term, its batched, deterministic gradient, the clipped update
//! step, an iteration's update from its episodes, the training iterations themselves, and
//! their checkpoints.

pub mod config;
pub mod curriculum;
pub mod env;
pub mod gae;
pub mod imitation;
pub mod ppo;
pub mod rollout;
pub mod snapshot;
pub mod source;
pub mod train;
pub mod update;

pub use config::{
    HeadsChoice, LrSchedule, Preset, ProblemsSection, Scale, TrainConfig, DEFAULT_HORIZON,
};
pub use curriculum::{CurriculumError, Replay, Schedule, SizeRange};
pub use env::{
    Ending, EnvConfig, EnvError, Environment, Episode, RewardConfig, StepLimit, Transition,
};
pub use snapshot::{Snapshot, SnapshotError};
pub use source::ProblemSource;

pub use ppo::{
    chunk_ranges, gradient, gradient_chunks, gradient_with, step, Chunk, PpoConfig, PpoTargets,
    StepReport,
};
