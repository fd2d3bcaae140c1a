//! Reinforcement learning: the PPO objective and its batched, deterministic gradient.

pub mod ppo;

pub use ppo::{chunk_ranges, gradient, gradient_with, Chunk, PpoConfig, PpoTargets, StepReport};
