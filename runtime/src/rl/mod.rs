//! Reinforcement learning: the PPO objective, its batched, deterministic gradient, and the
//! clipped update step.

pub mod ppo;

pub use ppo::{
    chunk_ranges, gradient, gradient_with, step, Chunk, PpoConfig, PpoTargets, StepReport,
};
