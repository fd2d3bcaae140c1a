//! Reinforcement learning: the PPO objective and its batched, deterministic gradient.

pub mod ppo;

pub use ppo::{chunk_ranges, gradient, Chunk, PpoConfig, PpoTargets, StepReport};
