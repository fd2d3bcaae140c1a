//! Figures of training runs, like the paper's Figs. 3-6. A run directory, as `gasp train`
//! writes it, holds `config.toml` and `metrics.jsonl` (one line an iteration, read by
//! [`metrics`]).

pub mod metrics;

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}:{line}: {message}")]
    Line {
        path: String,
        line: usize,
        message: String,
    },
    #[error("{path}: no iterations")]
    Empty { path: String },
}
