//! Reinforcement learning: episodes with the paper's rewards, the PPO objective, its batched,
//! deterministic gradient, and the clipped update step.

pub mod env;
pub mod ppo;

pub use env::{
    Ending, EnvConfig, EnvError, Environment, Episode, RewardConfig, StepLimit, Transition,
};

pub use ppo::{
    chunk_ranges, gradient, gradient_with, step, Chunk, PpoConfig, PpoTargets, StepReport,
};
