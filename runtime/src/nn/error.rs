//! The errors of the autodiff core. Every failure a caller can provoke (a shape that does
//! not fit, an index past the end, a loss that is not a scalar or not finite, a gradient
//! through a non-differentiable op) is a value of [`NnError`], never a panic.

/// Why a tape op, a backward pass or an optimizer step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NnError {
    /// An operand's shape does not fit the op.
    #[error("{op}: expected {expected}, found {found}")]
    Shape {
        op: &'static str,
        expected: String,
        found: String,
    },
    /// A column or segment index is not below its bound.
    #[error("{op}: index {index} out of range 0..{bound}")]
    Index {
        op: &'static str,
        index: usize,
        bound: usize,
    },
    /// An argument other than a shape or an index is invalid (e.g. `clamp` with `lo > hi`).
    #[error("{op}: {detail}")]
    Argument { op: &'static str, detail: String },
    /// A `Var` that was not created by this tape.
    #[error("{op}: variable {var} does not belong to this tape ({len} nodes)")]
    UnknownVar {
        op: &'static str,
        var: u32,
        len: usize,
    },
    /// `backward` was called on something other than a 1x1 matrix.
    #[error("backward: the loss must be 1x1, found {rows}x{cols}")]
    NotScalar { rows: usize, cols: usize },
    /// A gradient reaches an op that has no derivative; detach its input or output.
    #[error("backward: a gradient reaches `{op}`, which is not differentiable; detach it")]
    NotDifferentiable { op: &'static str },
    /// A loss or gradient holds NaN or an infinity.
    #[error("{context}: non-finite value {value}")]
    NonFinite { context: &'static str, value: f32 },
    /// A parameter name registered twice.
    #[error("parameter `{name}` is already in the store")]
    DuplicateParam { name: String },
}
