//! Where an environment's problems come from: a generator, or a folder of problems ordered
//! by size. Implementations live with what knows the domain (the `gasp` library's generators);
//! training and evaluation only ask for a problem of a size.
//!
//! Invariant: a source is deterministic: the same `(size, seed)` always gives the same
//! problem, so episodes seeded from `(run seed, iteration, episode)` replay exactly.

use gasp_compiler::Problem;

pub trait ProblemSource: Sync {
    type Error: std::error::Error + Send + Sync + 'static;

    /// The problem of `size` drawn by `seed`. Seeds from
    /// [`super::train::EVALUATION_SEEDS`] on are the evaluations' draws, for which a source
    /// may hold problems out of training.
    fn problem(&self, size: usize, seed: u64) -> Result<Problem, Self::Error>;

    /// The largest size it can make (`None`: no bound but memory).
    fn max_size(&self) -> Option<usize>;
}
