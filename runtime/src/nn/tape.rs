//! The tape: a forward pass records one node per op, `backward` walks the nodes in reverse
//! and applies each op's backward rule, written next to its forward method.
//!
//! Layout: a value is a [`Matrix`] with features as rows and items (nodes, edges, graphs,
//! actions) as columns, so gathering or scattering items moves contiguous columns.
//!
//! Memory: parameter leaves borrow the [`ParamStore`]; `detach` aliases its input; each op
//! keeps only what its backward rule reads (inputs are on the tape anyway, activations such as
//! ReLU read their own output, gathers keep only their index lists), and the fused ops
//! ([`Tape::linear_relu`], [`Tape::gather_add_relu`]) never store their pre-activation.
//! During `backward` each node's gradient buffer is created on its first contribution (moved
//! in when possible), freed once the node is processed, and parameter gradients accumulate in
//! place into one preallocated [`Gradients`].
//!
//! Rationale: the tape is single-threaded and every reduction runs in a fixed order, so the
//! same inputs give bit-identical values and gradients; parallelism belongs above it (one tape
//! per micro-batch, gradients summed in a fixed order).

use std::sync::Arc;

use nalgebra::{DMatrixView, Dyn};

use super::{Gradients, Matrix, NnError, ParamId, ParamStore};

type Result<T> = std::result::Result<T, NnError>;

/// A value recorded on a [`Tape`]; only meaningful for the tape that made it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Var(u32);

impl Var {
    /// Position of the node on its tape.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

enum Value {
    Owned(Matrix),
    Param(ParamId),
    /// Invariant: the target is never itself an alias.
    Alias(Var),
}

/// What each op's backward rule needs besides the node's own output and gradient.
enum Op {
    Leaf,
    Linear {
        w: Var,
        x: Var,
        b: Option<Var>,
        relu: bool,
    },
    AddBias {
        x: Var,
        b: Var,
    },
    Add {
        a: Var,
        b: Var,
    },
    Sub {
        a: Var,
        b: Var,
    },
    Mul {
        a: Var,
        b: Var,
    },
    Div {
        a: Var,
        b: Var,
    },
    Scale {
        x: Var,
        c: f32,
    },
    Relu {
        x: Var,
    },
    Tanh {
        x: Var,
    },
    Exp {
        x: Var,
    },
    Log {
        x: Var,
    },
    Square {
        x: Var,
    },
    Minimum {
        a: Var,
        b: Var,
    },
    Maximum {
        a: Var,
        b: Var,
    },
    Clamp {
        x: Var,
        lo: f32,
        hi: f32,
    },
    ConcatRows {
        parts: Vec<Var>,
    },
    SliceRows {
        x: Var,
        start: usize,
    },
    GatherCols {
        x: Var,
        index: Arc<[u32]>,
    },
    GatherAdd {
        terms: Vec<(Var, Arc<[u32]>)>,
        bias: Option<Var>,
        relu: bool,
    },
    SegmentSum {
        x: Var,
        segment: Arc<[u32]>,
    },
    SegmentMean {
        x: Var,
        segment: Arc<[u32]>,
        inv_count: Vec<f32>,
    },
    SegmentLogSoftmax {
        x: Var,
        segment: Arc<[u32]>,
        segments: usize,
    },
    SegmentSoftmax {
        x: Var,
        segment: Arc<[u32]>,
        segments: usize,
    },
    Sum {
        x: Var,
    },
    Mean {
        x: Var,
    },
    RowSums {
        x: Var,
    },
    ColumnSums {
        x: Var,
    },
    NotDifferentiable {
        op: &'static str,
    },
}

struct Node {
    value: Value,
    op: Op,
    /// Whether a gradient must flow into this node (some parameter lies below it).
    grad: bool,
}

/// A recording of one forward pass over parameters borrowed from a [`ParamStore`].
pub struct Tape<'p> {
    params: &'p ParamStore,
    nodes: Vec<Node>,
    param_vars: Vec<Option<Var>>,
}

impl<'p> Tape<'p> {
    pub fn new(params: &'p ParamStore) -> Self {
        Self {
            params,
            nodes: Vec::new(),
            param_vars: vec![None; params.len()],
        }
    }

    pub fn params(&self) -> &'p ParamStore {
        self.params
    }

    /// Leaf for a parameter, borrowed from the store (not copied); its gradient goes to
    /// `Gradients::get(id)`. Calling it again for the same id returns the same `Var`.
    /// Panics if `id` is not a parameter of this tape's store.
    pub fn param(&mut self, id: ParamId) -> Var {
        if let Some(v) = self.param_vars[id.index()] {
            return v;
        }
        let v = self.push_value(Value::Param(id), Op::Leaf, true);
        self.param_vars[id.index()] = Some(v);
        v
    }

    /// Leaf without gradient (inputs, targets, masks).
    pub fn constant(&mut self, m: Matrix) -> Var {
        self.push(m, Op::Leaf, false)
    }

    /// The same value as `x` with no gradient through it (stop-gradient); shares `x`'s storage.
    /// Panics if `x` is not from this tape.
    pub fn detach(&mut self, x: Var) -> Var {
        let value = match self.nodes[x.index()].value {
            Value::Param(id) => Value::Param(id),
            Value::Alias(target) => Value::Alias(target),
            Value::Owned(_) => Value::Alias(x),
        };
        self.push_value(value, Op::Leaf, false)
    }

    /// The value of `v`. Panics if `v` is not from this tape.
    pub fn value(&self, v: Var) -> &Matrix {
        match &self.nodes[v.index()].value {
            Value::Owned(m) => m,
            Value::Param(id) => self.params.value(*id),
            Value::Alias(target) => self.value(*target),
        }
    }

    /// `(rows, cols)` of `v`. Panics if `v` is not from this tape.
    pub fn shape(&self, v: Var) -> (usize, usize) {
        self.value(v).shape()
    }

    /// Whether a gradient flows into `v`. Panics if `v` is not from this tape.
    pub fn requires_grad(&self, v: Var) -> bool {
        self.nodes[v.index()].grad
    }

    /// Number of recorded nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Bytes of the matrices the tape owns (parameter leaves and detached aliases hold none).
    pub fn bytes(&self) -> usize {
        self.nodes
            .iter()
            .map(|n| match &n.value {
                Value::Owned(m) => m.len() * std::mem::size_of::<f32>(),
                Value::Param(_) | Value::Alias(_) => 0,
            })
            .sum()
    }

    fn push(&mut self, m: Matrix, op: Op, grad: bool) -> Var {
        self.push_value(Value::Owned(m), op, grad)
    }

    fn push_value(&mut self, value: Value, op: Op, grad: bool) -> Var {
        let v = Var(self.nodes.len() as u32);
        self.nodes.push(Node { value, op, grad });
        v
    }

    fn check(&self, op: &'static str, v: Var) -> Result<&Matrix> {
        if v.index() < self.nodes.len() {
            Ok(self.value(v))
        } else {
            Err(NnError::UnknownVar {
                op,
                var: v.0,
                len: self.nodes.len(),
            })
        }
    }

    /// Gradients of the 1x1 `loss` with respect to every parameter of the store: a parameter
    /// the loss does not depend on gets zeros.
    ///
    /// Fails with `NotScalar` unless the loss is 1x1, `NonFinite` if it is NaN or infinite,
    /// and `NotDifferentiable` if a gradient reaches a non-differentiable op whose input
    /// depends on a parameter (structurally, whatever the gradient's values).
    pub fn backward(&self, loss: Var) -> Result<Gradients> {
        let value = self.check("backward", loss)?;
        let (rows, cols) = value.shape();
        if (rows, cols) != (1, 1) {
            return Err(NnError::NotScalar { rows, cols });
        }
        if !value[0].is_finite() {
            return Err(NnError::NonFinite {
                context: "backward loss",
                value: value[0],
            });
        }
        let mut grads = Grads {
            nodes: (0..=loss.index()).map(|_| None).collect(),
            params: Gradients::zeros(self.params),
        };
        grads.give(self, loss, Matrix::from_element(1, 1, 1.0));
        for i in (0..=loss.index()).rev() {
            if let Some(g) = grads.nodes[i].take() {
                self.backward_node(i, g, &mut grads)?;
            }
        }
        Ok(grads.params)
    }

    fn backward_node(&self, i: usize, g: Matrix, grads: &mut Grads) -> Result<()> {
        let node = &self.nodes[i];
        let out = self.value(Var(i as u32));
        match &node.op {
            Op::Leaf => {}
            Op::Linear { w, x, b, relu } => self.linear_backward(*w, *x, *b, *relu, out, g, grads),
            Op::AddBias { x, b } => self.add_bias_backward(*x, *b, g, grads),
            Op::Add { a, b } => self.add_backward(*a, *b, g, grads),
            Op::Sub { a, b } => self.sub_backward(*a, *b, g, grads),
            Op::Mul { a, b } => self.mul_backward(*a, *b, g, grads),
            Op::Div { a, b } => self.div_backward(*a, *b, out, g, grads),
            Op::Scale { x, c } => self.scale_backward(*x, *c, g, grads),
            Op::Relu { x } => self.relu_backward(*x, out, g, grads),
            Op::Tanh { x } => self.tanh_backward(*x, out, g, grads),
            Op::Exp { x } => self.exp_backward(*x, out, g, grads),
            Op::Log { x } => self.log_backward(*x, g, grads),
            Op::Square { x } => self.square_backward(*x, g, grads),
            Op::Minimum { a, b } => self.minimum_backward(*a, *b, g, grads),
            Op::Maximum { a, b } => self.maximum_backward(*a, *b, g, grads),
            Op::Clamp { x, lo, hi } => self.clamp_backward(*x, *lo, *hi, g, grads),
            Op::ConcatRows { parts } => self.concat_rows_backward(parts, g, grads),
            Op::SliceRows { x, start } => self.slice_rows_backward(*x, *start, g, grads),
            Op::GatherCols { x, index } => self.gather_cols_backward(*x, index, g, grads),
            Op::GatherAdd { terms, bias, relu } => {
                self.gather_add_backward(terms, *bias, *relu, out, g, grads)
            }
            Op::SegmentSum { x, segment } => self.segment_sum_backward(*x, segment, g, grads),
            Op::SegmentMean {
                x,
                segment,
                inv_count,
            } => self.segment_mean_backward(*x, segment, inv_count, g, grads),
            Op::SegmentLogSoftmax {
                x,
                segment,
                segments,
            } => self.segment_log_softmax_backward(*x, segment, *segments, out, g, grads),
            Op::SegmentSoftmax {
                x,
                segment,
                segments,
            } => self.segment_softmax_backward(*x, segment, *segments, out, g, grads),
            Op::Sum { x } => self.sum_backward(*x, g, grads),
            Op::Mean { x } => self.mean_backward(*x, g, grads),
            Op::RowSums { x } => self.row_sums_backward(*x, g, grads),
            Op::ColumnSums { x } => self.column_sums_backward(*x, g, grads),
            Op::NotDifferentiable { op } => return Err(NnError::NotDifferentiable { op }),
        }
        Ok(())
    }
}

/// Gradient buffers of one backward pass.
struct Grads {
    /// Invariant: only nodes with `grad` set and not parameter leaves ever get a buffer.
    nodes: Vec<Option<Matrix>>,
    params: Gradients,
}

impl Grads {
    /// The buffer to accumulate `v`'s gradient into (zeros on first use), or `None` if no
    /// gradient flows into `v`.
    fn slot(&mut self, tape: &Tape, v: Var) -> Option<&mut Matrix> {
        let node = &tape.nodes[v.index()];
        if !node.grad {
            return None;
        }
        match node.value {
            Value::Param(id) => Some(self.params.get_mut(id)),
            Value::Owned(_) | Value::Alias(_) => {
                let (r, c) = tape.shape(v);
                Some(self.nodes[v.index()].get_or_insert_with(|| Matrix::zeros(r, c)))
            }
        }
    }

    /// Adds `contribution` to `v`'s gradient, moving it in when `v` has none yet.
    fn give(&mut self, tape: &Tape, v: Var, contribution: Matrix) {
        let node = &tape.nodes[v.index()];
        if !node.grad {
            return;
        }
        match node.value {
            Value::Param(id) => *self.params.get_mut(id) += contribution,
            Value::Owned(_) | Value::Alias(_) => match &mut self.nodes[v.index()] {
                Some(acc) => *acc += contribution,
                empty => *empty = Some(contribution),
            },
        }
    }

    /// Adds `contribution` to `v`'s gradient, copying it when `v` has none yet.
    fn add(&mut self, tape: &Tape, v: Var, contribution: &Matrix) {
        let node = &tape.nodes[v.index()];
        if !node.grad {
            return;
        }
        match node.value {
            Value::Param(id) => *self.params.get_mut(id) += contribution,
            Value::Owned(_) | Value::Alias(_) => match &mut self.nodes[v.index()] {
                Some(acc) => *acc += contribution,
                empty => *empty = Some(contribution.clone()),
            },
        }
    }
}

fn shape_error(op: &'static str, expected: impl Into<String>, found: (usize, usize)) -> NnError {
    NnError::Shape {
        op,
        expected: expected.into(),
        found: format!("{}x{}", found.0, found.1),
    }
}

fn same_shape(op: &'static str, a: &Matrix, b: &Matrix) -> Result<()> {
    if a.shape() == b.shape() {
        Ok(())
    } else {
        Err(shape_error(
            op,
            format!("{}x{} like the first operand", a.nrows(), a.ncols()),
            b.shape(),
        ))
    }
}

fn check_index(op: &'static str, index: &[u32], bound: usize) -> Result<()> {
    match index.iter().find(|&&i| i as usize >= bound) {
        Some(&i) => Err(NnError::Index {
            op,
            index: i as usize,
            bound,
        }),
        None => Ok(()),
    }
}

fn col(m: &Matrix, j: usize) -> &[f32] {
    let r = m.nrows();
    &m.as_slice()[j * r..(j + 1) * r]
}

fn col_mut(m: &mut Matrix, j: usize) -> &mut [f32] {
    let r = m.nrows();
    &mut m.as_mut_slice()[j * r..(j + 1) * r]
}

pub(super) fn add_to(dst: &mut [f32], src: &[f32]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += s;
    }
}

/// `dst[:, 0] += sum_j m[:, j]`.
fn add_row_sums(dst: &mut Matrix, m: &Matrix) {
    let dst = dst.as_mut_slice();
    for j in 0..m.ncols() {
        add_to(dst, col(m, j));
    }
}

/// Zeroes `g` where the ReLU's output is not positive, over the storage slices (a select the
/// compiler vectorizes; nalgebra's element iterators are not).
fn relu_mask(g: &mut Matrix, out: &Matrix) {
    for (g, &o) in g.as_mut_slice().iter_mut().zip(out.as_slice()) {
        *g = if o > 0.0 { *g } else { 0.0 };
    }
}

// ---- dense products ----------------------------------------------------------------------

impl Tape<'_> {
    /// `w x` for `w` (m, k) and `x` (k, n).
    pub fn matmul(&mut self, w: Var, x: Var) -> Result<Var> {
        self.linear_op("matmul", w, x, None, false)
    }

    /// `w x + b` with `b` (m, 1) broadcast over columns, as one node.
    pub fn linear(&mut self, w: Var, x: Var, b: Option<Var>) -> Result<Var> {
        self.linear_op("linear", w, x, b, false)
    }

    /// `relu(w x + b)` as one node that stores only its output.
    pub fn linear_relu(&mut self, w: Var, x: Var, b: Option<Var>) -> Result<Var> {
        self.linear_op("linear_relu", w, x, b, true)
    }

    fn linear_op(
        &mut self,
        op: &'static str,
        w: Var,
        x: Var,
        b: Option<Var>,
        relu: bool,
    ) -> Result<Var> {
        let out = {
            let wv = self.check(op, w)?;
            let xv = self.check(op, x)?;
            if wv.ncols() != xv.nrows() {
                return Err(shape_error(
                    op,
                    format!("x with {} rows (the columns of w)", wv.ncols()),
                    xv.shape(),
                ));
            }
            let mut out = match b {
                Some(b) => {
                    let bv = self.check(op, b)?;
                    if bv.shape() != (wv.nrows(), 1) {
                        return Err(shape_error(
                            op,
                            format!("bias {}x1", wv.nrows()),
                            bv.shape(),
                        ));
                    }
                    Matrix::from_fn(wv.nrows(), xv.ncols(), |i, _| bv[i])
                }
                None => Matrix::zeros(wv.nrows(), xv.ncols()),
            };
            gemm_nn(&mut out, wv, xv);
            if relu {
                out.apply(|v| *v = v.max(0.0));
            }
            out
        };
        let grad = self.requires_grad(w)
            || self.requires_grad(x)
            || b.is_some_and(|b| self.requires_grad(b));
        Ok(self.push(out, Op::Linear { w, x, b, relu }, grad))
    }

    #[allow(clippy::too_many_arguments)]
    fn linear_backward(
        &self,
        w: Var,
        x: Var,
        b: Option<Var>,
        relu: bool,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        if relu {
            relu_mask(&mut g, out);
        }
        if let Some(db) = b.and_then(|b| grads.slot(self, b)) {
            add_row_sums(db, &g);
        }
        if let Some(dw) = grads.slot(self, w) {
            gemm_nt(dw, &g, self.value(x));
        }
        if let Some(dx) = grads.slot(self, x) {
            gemm_tn(dx, self.value(w), &g);
        }
    }
}

/// nalgebra hands a product to matrixmultiply's blocked SIMD sgemm only when every
/// dimension exceeds 5; smaller products use the loops below, each arranged so its inner loop
/// runs over a long contiguous column (an output or input of 1 to 5 rows, such as a value
/// head, would otherwise leave the inner loop a few entries long).
fn blocked(m: usize, k: usize, n: usize) -> bool {
    m > 5 && k > 5 && n > 5
}

/// Below this many rows a column is too short to be an inner loop.
pub(super) const SHORT: usize = 8;

/// `a` transposed, as a strided view of its storage (no copy).
fn transposed(a: &Matrix) -> DMatrixView<'_, f32, Dyn, Dyn> {
    let (r, c) = a.shape();
    DMatrixView::from_slice_with_strides_generic(a.as_slice(), Dyn(c), Dyn(r), Dyn(r), Dyn(1))
}

/// `c += a b` for `a` (m, k), `b` (k, n).
fn gemm_nn(c: &mut Matrix, a: &Matrix, b: &Matrix) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    if blocked(m, k, n) {
        c.gemm(1.0, a, b, 1.0);
    } else if m < SHORT {
        dots(c, &a.transpose(), b);
    } else {
        for j in 0..n {
            let bj = col(b, j);
            let cj = col_mut(c, j);
            for (p, &s) in bj.iter().enumerate() {
                axpy(cj, col(a, p), s);
            }
        }
    }
}

/// `c += a bᵀ` for `a` (m, n), `b` (k, n): the weight gradient `g xᵀ`.
fn gemm_nt(c: &mut Matrix, a: &Matrix, b: &Matrix) {
    let (m, n, k) = (a.nrows(), a.ncols(), b.nrows());
    if blocked(m, n, k) {
        c.gemm(1.0, a, &transposed(b), 1.0);
    } else if m < SHORT {
        let mut ct = Matrix::zeros(k, m);
        for p in 0..n {
            let (ap, bp) = (col(a, p), col(b, p));
            for (i, &s) in ap.iter().enumerate() {
                axpy(col_mut(&mut ct, i), bp, s);
            }
        }
        *c += ct.transpose();
    } else {
        for p in 0..n {
            let (ap, bp) = (col(a, p), col(b, p));
            for (q, &s) in bp.iter().enumerate() {
                axpy(col_mut(c, q), ap, s);
            }
        }
    }
}

/// `c += aᵀ b` for `a` (m, k), `b` (m, n): the input gradient `wᵀ g`.
fn gemm_tn(c: &mut Matrix, a: &Matrix, b: &Matrix) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    if blocked(k, m, n) {
        c.gemm(1.0, &transposed(a), b, 1.0);
    } else if k < SHORT {
        dots(c, a, b);
    } else {
        gemm_nn(c, &a.transpose(), b);
    }
}

/// `c[q, j] += a[:, q] · b[:, j]`, i.e. `c += aᵀ b` as dot products of contiguous columns.
fn dots(c: &mut Matrix, a: &Matrix, b: &Matrix) {
    for j in 0..b.ncols() {
        let bj = col(b, j);
        for q in 0..a.ncols() {
            c[(q, j)] += dot(col(a, q), bj);
        }
    }
}

pub(super) fn axpy(y: &mut [f32], x: &[f32], s: f32) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += x * s;
    }
}

/// Dot product over eight interleaved partial sums (a fixed order, so still deterministic),
/// which lets the compiler keep them in one SIMD register.
pub(super) fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let (a8, b8) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = a8
        .remainder()
        .iter()
        .zip(b8.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in a8.zip(b8) {
        for l in 0..8 {
            lanes[l] += x[l] * y[l];
        }
    }
    lanes.iter().sum::<f32>() + tail
}

// ---- broadcasting and elementwise --------------------------------------------------------

impl Tape<'_> {
    /// `x + b` with `b` (rows, 1) added to every column of `x`.
    pub fn add_bias(&mut self, x: Var, b: Var) -> Result<Var> {
        let out = {
            let xv = self.check("add_bias", x)?;
            let bv = self.check("add_bias", b)?;
            if bv.shape() != (xv.nrows(), 1) {
                return Err(shape_error(
                    "add_bias",
                    format!("bias {}x1", xv.nrows()),
                    bv.shape(),
                ));
            }
            let mut out = xv.clone();
            for j in 0..out.ncols() {
                add_to(col_mut(&mut out, j), bv.as_slice());
            }
            out
        };
        let grad = self.requires_grad(x) || self.requires_grad(b);
        Ok(self.push(out, Op::AddBias { x, b }, grad))
    }

    fn add_bias_backward(&self, x: Var, b: Var, g: Matrix, grads: &mut Grads) {
        if let Some(db) = grads.slot(self, b) {
            add_row_sums(db, &g);
        }
        grads.give(self, x, g);
    }

    fn unary(&mut self, name: &'static str, x: Var, f: impl Fn(f32) -> f32, op: Op) -> Result<Var> {
        let out = self.check(name, x)?.map(f);
        let grad = self.requires_grad(x);
        Ok(self.push(out, op, grad))
    }

    fn binary(
        &mut self,
        name: &'static str,
        a: Var,
        b: Var,
        f: impl Fn(f32, f32) -> f32,
        op: Op,
    ) -> Result<Var> {
        let out = {
            let av = self.check(name, a)?;
            let bv = self.check(name, b)?;
            same_shape(name, av, bv)?;
            av.zip_map(bv, f)
        };
        let grad = self.requires_grad(a) || self.requires_grad(b);
        Ok(self.push(out, op, grad))
    }

    pub fn add(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("add", a, b, |x, y| x + y, Op::Add { a, b })
    }

    fn add_backward(&self, a: Var, b: Var, g: Matrix, grads: &mut Grads) {
        if self.requires_grad(b) {
            grads.add(self, a, &g);
            grads.give(self, b, g);
        } else {
            grads.give(self, a, g);
        }
    }

    pub fn sub(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("sub", a, b, |x, y| x - y, Op::Sub { a, b })
    }

    fn sub_backward(&self, a: Var, b: Var, mut g: Matrix, grads: &mut Grads) {
        grads.add(self, a, &g);
        g.neg_mut();
        grads.give(self, b, g);
    }

    /// Elementwise product.
    pub fn mul(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("mul", a, b, |x, y| x * y, Op::Mul { a, b })
    }

    fn mul_backward(&self, a: Var, b: Var, mut g: Matrix, grads: &mut Grads) {
        if self.requires_grad(a) {
            grads.give(self, a, g.component_mul(self.value(b)));
        }
        if self.requires_grad(b) {
            g.component_mul_assign(self.value(a));
            grads.give(self, b, g);
        }
    }

    /// Elementwise quotient (division by zero follows IEEE: infinities or NaN).
    pub fn div(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("div", a, b, |x, y| x / y, Op::Div { a, b })
    }

    fn div_backward(&self, a: Var, b: Var, out: &Matrix, mut g: Matrix, grads: &mut Grads) {
        g.component_div_assign(self.value(b));
        if self.requires_grad(b) {
            grads.give(self, b, -g.component_mul(out));
        }
        grads.give(self, a, g);
    }

    /// `c x`.
    pub fn scale(&mut self, x: Var, c: f32) -> Result<Var> {
        self.unary("scale", x, |v| c * v, Op::Scale { x, c })
    }

    fn scale_backward(&self, x: Var, c: f32, mut g: Matrix, grads: &mut Grads) {
        g *= c;
        grads.give(self, x, g);
    }

    pub fn neg(&mut self, x: Var) -> Result<Var> {
        self.scale(x, -1.0)
    }

    /// `max(x, 0)`; the backward rule reads only the output (`out > 0`).
    pub fn relu(&mut self, x: Var) -> Result<Var> {
        self.unary("relu", x, |v| v.max(0.0), Op::Relu { x })
    }

    fn relu_backward(&self, x: Var, out: &Matrix, mut g: Matrix, grads: &mut Grads) {
        relu_mask(&mut g, out);
        grads.give(self, x, g);
    }

    pub fn tanh(&mut self, x: Var) -> Result<Var> {
        self.unary("tanh", x, f32::tanh, Op::Tanh { x })
    }

    fn tanh_backward(&self, x: Var, out: &Matrix, mut g: Matrix, grads: &mut Grads) {
        for (g, &o) in g.iter_mut().zip(out.iter()) {
            *g *= 1.0 - o * o;
        }
        grads.give(self, x, g);
    }

    pub fn exp(&mut self, x: Var) -> Result<Var> {
        self.unary("exp", x, f32::exp, Op::Exp { x })
    }

    fn exp_backward(&self, x: Var, out: &Matrix, mut g: Matrix, grads: &mut Grads) {
        g.component_mul_assign(out);
        grads.give(self, x, g);
    }

    /// Natural logarithm; a non-positive entry gives NaN or −∞ (which `backward` then refuses
    /// if it reaches the loss).
    pub fn log(&mut self, x: Var) -> Result<Var> {
        self.unary("log", x, f32::ln, Op::Log { x })
    }

    fn log_backward(&self, x: Var, mut g: Matrix, grads: &mut Grads) {
        g.component_div_assign(self.value(x));
        grads.give(self, x, g);
    }

    pub fn square(&mut self, x: Var) -> Result<Var> {
        self.unary("square", x, |v| v * v, Op::Square { x })
    }

    fn square_backward(&self, x: Var, mut g: Matrix, grads: &mut Grads) {
        for (g, &v) in g.iter_mut().zip(self.value(x).iter()) {
            *g *= 2.0 * v;
        }
        grads.give(self, x, g);
    }

    /// Elementwise minimum; the gradient goes to the smaller operand, to `a` on ties.
    pub fn minimum(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary(
            "minimum",
            a,
            b,
            |x, y| if x <= y { x } else { y },
            Op::Minimum { a, b },
        )
    }

    fn minimum_backward(&self, a: Var, b: Var, g: Matrix, grads: &mut Grads) {
        self.route(a, b, |x, y| x <= y, g, grads);
    }

    /// Elementwise maximum; the gradient goes to the larger operand, to `a` on ties.
    pub fn maximum(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary(
            "maximum",
            a,
            b,
            |x, y| if x >= y { x } else { y },
            Op::Maximum { a, b },
        )
    }

    fn maximum_backward(&self, a: Var, b: Var, g: Matrix, grads: &mut Grads) {
        self.route(a, b, |x, y| x >= y, g, grads);
    }

    /// Sends each entry of `g` to `a` where `to_a(a, b)`, else to `b`.
    fn route(&self, a: Var, b: Var, to_a: impl Fn(f32, f32) -> bool, g: Matrix, grads: &mut Grads) {
        let (av, bv) = (self.value(a), self.value(b));
        let keep = |mut g: Matrix, side_a: bool| {
            for ((g, &x), &y) in g.iter_mut().zip(av.iter()).zip(bv.iter()) {
                if to_a(x, y) != side_a {
                    *g = 0.0;
                }
            }
            g
        };
        match (self.requires_grad(a), self.requires_grad(b)) {
            (true, true) => {
                grads.give(self, a, keep(g.clone(), true));
                grads.give(self, b, keep(g, false));
            }
            (true, false) => grads.give(self, a, keep(g, true)),
            (false, _) => grads.give(self, b, keep(g, false)),
        }
    }

    /// `x` clamped to `[lo, hi]`; the gradient is zero where `x` lies outside.
    pub fn clamp(&mut self, x: Var, lo: f32, hi: f32) -> Result<Var> {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(NnError::Argument {
                op: "clamp",
                detail: format!("empty range [{lo}, {hi}]"),
            });
        }
        self.unary("clamp", x, |v| v.clamp(lo, hi), Op::Clamp { x, lo, hi })
    }

    fn clamp_backward(&self, x: Var, lo: f32, hi: f32, mut g: Matrix, grads: &mut Grads) {
        for (g, &v) in g.iter_mut().zip(self.value(x).iter()) {
            if !(lo..=hi).contains(&v) {
                *g = 0.0;
            }
        }
        grads.give(self, x, g);
    }
}

// ---- non-differentiable ------------------------------------------------------------------

impl Tape<'_> {
    /// 1 where `a > b`, else 0. Not differentiable: `backward` fails if a gradient reaches
    /// it from an input that depends on a parameter (detach such inputs).
    pub fn greater(&mut self, a: Var, b: Var) -> Result<Var> {
        let op = Op::NotDifferentiable { op: "greater" };
        self.binary("greater", a, b, |x, y| if x > y { 1.0 } else { 0.0 }, op)
    }

    /// −1, 0 or 1 by the sign of each entry (NaN stays NaN). Not differentiable, like
    /// [`Tape::greater`].
    pub fn sign(&mut self, x: Var) -> Result<Var> {
        let sign = |v: f32| {
            if v == 0.0 || v.is_nan() {
                v * 0.0
            } else {
                v.signum()
            }
        };
        self.unary("sign", x, sign, Op::NotDifferentiable { op: "sign" })
    }

    /// For each segment `s`, the column `j` with `segment[j] == s` of largest `x[0, j]` (the
    /// first on ties), or `None` for an empty segment. `x` is (1, n). Not recorded on the tape.
    pub fn argmax_segments(
        &self,
        x: Var,
        segment: &[u32],
        segments: usize,
    ) -> Result<Vec<Option<u32>>> {
        let xs = self.segment_row("argmax_segments", x, segment, segments)?;
        let mut best: Vec<Option<u32>> = vec![None; segments];
        for (j, (&s, &v)) in segment.iter().zip(xs).enumerate() {
            let slot = &mut best[s as usize];
            if slot.map_or(true, |b| v > xs[b as usize]) {
                *slot = Some(j as u32);
            }
        }
        Ok(best)
    }
}

// ---- rows and columns --------------------------------------------------------------------

impl Tape<'_> {
    /// Stacks the parts' rows (features); all parts need the same column count.
    pub fn concat_rows(&mut self, parts: &[Var]) -> Result<Var> {
        let out = {
            let Some(&first) = parts.first() else {
                return Err(NnError::Argument {
                    op: "concat_rows",
                    detail: "no parts".into(),
                });
            };
            let cols = self.check("concat_rows", first)?.ncols();
            let mut rows = 0;
            for &p in parts {
                let pv = self.check("concat_rows", p)?;
                if pv.ncols() != cols {
                    return Err(shape_error(
                        "concat_rows",
                        format!("{cols} columns"),
                        pv.shape(),
                    ));
                }
                rows += pv.nrows();
            }
            let mut out = Matrix::zeros(rows, cols);
            for j in 0..cols {
                let mut offset = 0;
                let oj = col_mut(&mut out, j);
                for &p in parts {
                    let pj = col(self.value(p), j);
                    oj[offset..offset + pj.len()].copy_from_slice(pj);
                    offset += pj.len();
                }
            }
            out
        };
        let grad = parts.iter().any(|&p| self.requires_grad(p));
        let parts = parts.to_vec();
        Ok(self.push(out, Op::ConcatRows { parts }, grad))
    }

    fn concat_rows_backward(&self, parts: &[Var], g: Matrix, grads: &mut Grads) {
        let mut offset = 0;
        for &p in parts {
            let rows = self.value(p).nrows();
            if self.requires_grad(p) {
                grads.give(self, p, g.rows(offset, rows).into_owned());
            }
            offset += rows;
        }
    }

    /// Rows `start..start + len` of `x`.
    pub fn slice_rows(&mut self, x: Var, start: usize, len: usize) -> Result<Var> {
        let out = {
            let xv = self.check("slice_rows", x)?;
            if start.checked_add(len).map_or(true, |end| end > xv.nrows()) {
                return Err(shape_error(
                    "slice_rows",
                    format!("at least {} rows", start.saturating_add(len)),
                    xv.shape(),
                ));
            }
            xv.rows(start, len).into_owned()
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::SliceRows { x, start }, grad))
    }

    fn slice_rows_backward(&self, x: Var, start: usize, g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            let mut rows = dx.rows_mut(start, g.nrows());
            rows += &g;
        }
    }

    /// `out[:, j] = x[:, index[j]]`.
    pub fn gather_cols(&mut self, x: Var, index: Arc<[u32]>) -> Result<Var> {
        let out = {
            let xv = self.check("gather_cols", x)?;
            check_index("gather_cols", &index, xv.ncols())?;
            let mut out = Matrix::zeros(xv.nrows(), index.len());
            for (j, &i) in index.iter().enumerate() {
                col_mut(&mut out, j).copy_from_slice(col(xv, i as usize));
            }
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::GatherCols { x, index }, grad))
    }

    fn gather_cols_backward(&self, x: Var, index: &[u32], g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            for (j, &i) in index.iter().enumerate() {
                add_to(col_mut(dx, i as usize), col(&g, j));
            }
        }
    }

    /// `out[:, j] = sum_t terms[t].0[:, terms[t].1[j]] (+ bias)`: the first layer of an edge
    /// MLP over projected sender, receiver and global features, without materializing their
    /// concatenation. All terms need the same row count and index lists of the same length;
    /// `bias` is (rows, 1).
    pub fn gather_add(&mut self, terms: &[(Var, Arc<[u32]>)], bias: Option<Var>) -> Result<Var> {
        self.gather_add_op("gather_add", terms, bias, false)
    }

    /// `relu(gather_add(terms, bias))` as one node that stores only its output.
    pub fn gather_add_relu(
        &mut self,
        terms: &[(Var, Arc<[u32]>)],
        bias: Option<Var>,
    ) -> Result<Var> {
        self.gather_add_op("gather_add_relu", terms, bias, true)
    }

    fn gather_add_op(
        &mut self,
        op: &'static str,
        terms: &[(Var, Arc<[u32]>)],
        bias: Option<Var>,
        relu: bool,
    ) -> Result<Var> {
        let out = {
            let Some((first, first_index)) = terms.first() else {
                return Err(NnError::Argument {
                    op,
                    detail: "no terms".into(),
                });
            };
            let rows = self.check(op, *first)?.nrows();
            let n = first_index.len();
            for (x, index) in terms {
                let xv = self.check(op, *x)?;
                if xv.nrows() != rows {
                    return Err(shape_error(op, format!("{rows} rows"), xv.shape()));
                }
                if index.len() != n {
                    return Err(shape_error(op, format!("{n} indices"), (index.len(), 1)));
                }
                check_index(op, index, xv.ncols())?;
            }
            let bias_value = match bias {
                Some(b) => {
                    let bv = self.check(op, b)?;
                    if bv.shape() != (rows, 1) {
                        return Err(shape_error(op, format!("bias {rows}x1"), bv.shape()));
                    }
                    Some(bv.as_slice())
                }
                None => None,
            };
            let mut out = Matrix::zeros(rows, n);
            for j in 0..n {
                let oj = col_mut(&mut out, j);
                for (x, index) in terms {
                    add_to(oj, col(self.value(*x), index[j] as usize));
                }
                if let Some(b) = bias_value {
                    add_to(oj, b);
                }
                if relu {
                    oj.iter_mut().for_each(|v| *v = v.max(0.0));
                }
            }
            out
        };
        let grad = terms.iter().any(|(x, _)| self.requires_grad(*x))
            || bias.is_some_and(|b| self.requires_grad(b));
        let terms = terms.to_vec();
        Ok(self.push(out, Op::GatherAdd { terms, bias, relu }, grad))
    }

    fn gather_add_backward(
        &self,
        terms: &[(Var, Arc<[u32]>)],
        bias: Option<Var>,
        relu: bool,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        if relu {
            relu_mask(&mut g, out);
        }
        if let Some(db) = bias.and_then(|b| grads.slot(self, b)) {
            add_row_sums(db, &g);
        }
        for (x, index) in terms {
            if let Some(dx) = grads.slot(self, *x) {
                for (j, &i) in index.iter().enumerate() {
                    add_to(col_mut(dx, i as usize), col(&g, j));
                }
            }
        }
    }
}

// ---- segments ----------------------------------------------------------------------------

impl Tape<'_> {
    fn check_segment(
        &self,
        op: &'static str,
        x: Var,
        segment: &[u32],
        segments: usize,
    ) -> Result<&Matrix> {
        let xv = self.check(op, x)?;
        if segment.len() != xv.ncols() {
            return Err(shape_error(
                op,
                format!("{} columns (one per segment entry)", segment.len()),
                xv.shape(),
            ));
        }
        check_index(op, segment, segments)?;
        Ok(xv)
    }

    /// The single row of `x`, checked against `segment`.
    fn segment_row(
        &self,
        op: &'static str,
        x: Var,
        segment: &[u32],
        segments: usize,
    ) -> Result<&[f32]> {
        let xv = self.check_segment(op, x, segment, segments)?;
        if xv.nrows() != 1 {
            return Err(shape_error(op, format!("1x{}", segment.len()), xv.shape()));
        }
        Ok(xv.as_slice())
    }

    /// `out[:, s] = sum of x[:, j] over segment[j] == s` (scatter-add), `out` (rows, segments).
    pub fn segment_sum(&mut self, x: Var, segment: Arc<[u32]>, segments: usize) -> Result<Var> {
        let out = {
            let xv = self.check_segment("segment_sum", x, &segment, segments)?;
            let mut out = Matrix::zeros(xv.nrows(), segments);
            for (j, &s) in segment.iter().enumerate() {
                add_to(col_mut(&mut out, s as usize), col(xv, j));
            }
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::SegmentSum { x, segment }, grad))
    }

    fn segment_sum_backward(&self, x: Var, segment: &[u32], g: Matrix, grads: &mut Grads) {
        if self.requires_grad(x) {
            let mut dx = Matrix::zeros(g.nrows(), segment.len());
            for (j, &s) in segment.iter().enumerate() {
                col_mut(&mut dx, j).copy_from_slice(col(&g, s as usize));
            }
            grads.give(self, x, dx);
        }
    }

    /// Like [`Tape::segment_sum`] divided by each segment's size; an empty segment gives zeros.
    pub fn segment_mean(&mut self, x: Var, segment: Arc<[u32]>, segments: usize) -> Result<Var> {
        let (out, inv_count) = {
            let xv = self.check_segment("segment_mean", x, &segment, segments)?;
            let mut count = vec![0usize; segments];
            segment.iter().for_each(|&s| count[s as usize] += 1);
            let inv_count: Vec<f32> = count
                .iter()
                .map(|&c| if c == 0 { 0.0 } else { 1.0 / c as f32 })
                .collect();
            let mut out = Matrix::zeros(xv.nrows(), segments);
            for (j, &s) in segment.iter().enumerate() {
                add_to(col_mut(&mut out, s as usize), col(xv, j));
            }
            for (s, &inv) in inv_count.iter().enumerate() {
                col_mut(&mut out, s).iter_mut().for_each(|v| *v *= inv);
            }
            (out, inv_count)
        };
        let grad = self.requires_grad(x);
        let op = Op::SegmentMean {
            x,
            segment,
            inv_count,
        };
        Ok(self.push(out, op, grad))
    }

    fn segment_mean_backward(
        &self,
        x: Var,
        segment: &[u32],
        inv_count: &[f32],
        g: Matrix,
        grads: &mut Grads,
    ) {
        if self.requires_grad(x) {
            let mut dx = Matrix::zeros(g.nrows(), segment.len());
            for (j, &s) in segment.iter().enumerate() {
                let inv = inv_count[s as usize];
                for (d, &v) in col_mut(&mut dx, j).iter_mut().zip(col(&g, s as usize)) {
                    *d = v * inv;
                }
            }
            grads.give(self, x, dx);
        }
    }

    /// Per segment max and `sum exp(x - max)` of the row `xs`.
    fn segment_max_sum(xs: &[f32], segment: &[u32], segments: usize) -> (Vec<f32>, Vec<f32>) {
        let mut max = vec![f32::NEG_INFINITY; segments];
        for (&s, &v) in segment.iter().zip(xs) {
            let m = &mut max[s as usize];
            *m = m.max(v);
        }
        let mut sum = vec![0.0f32; segments];
        for (&s, &v) in segment.iter().zip(xs) {
            sum[s as usize] += (v - max[s as usize]).exp();
        }
        (max, sum)
    }

    /// Log-softmax of the (1, n) row `x` within each segment (e.g. the actions of each state),
    /// stabilized by subtracting the segment's maximum. A segment whose entries are all −∞
    /// gives NaN.
    pub fn segment_log_softmax(
        &mut self,
        x: Var,
        segment: Arc<[u32]>,
        segments: usize,
    ) -> Result<Var> {
        let out = {
            let xs = self.segment_row("segment_log_softmax", x, &segment, segments)?;
            let (max, sum) = Self::segment_max_sum(xs, &segment, segments);
            let log_z: Vec<f32> = max.iter().zip(&sum).map(|(m, s)| m + s.ln()).collect();
            Matrix::from_iterator(
                1,
                xs.len(),
                segment.iter().zip(xs).map(|(&s, &v)| v - log_z[s as usize]),
            )
        };
        let grad = self.requires_grad(x);
        let op = Op::SegmentLogSoftmax {
            x,
            segment,
            segments,
        };
        Ok(self.push(out, op, grad))
    }

    #[allow(clippy::too_many_arguments)]
    fn segment_log_softmax_backward(
        &self,
        x: Var,
        segment: &[u32],
        segments: usize,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        let mut g_sum = vec![0.0f32; segments];
        for (&s, &gj) in segment.iter().zip(g.iter()) {
            g_sum[s as usize] += gj;
        }
        for ((gj, &s), &y) in g.iter_mut().zip(segment).zip(out.iter()) {
            *gj -= y.exp() * g_sum[s as usize];
        }
        grads.give(self, x, g);
    }

    /// Softmax of the (1, n) row `x` within each segment; see [`Tape::segment_log_softmax`].
    pub fn segment_softmax(&mut self, x: Var, segment: Arc<[u32]>, segments: usize) -> Result<Var> {
        let out = {
            let xs = self.segment_row("segment_softmax", x, &segment, segments)?;
            let (max, sum) = Self::segment_max_sum(xs, &segment, segments);
            Matrix::from_iterator(
                1,
                xs.len(),
                segment.iter().zip(xs).map(|(&s, &v)| {
                    let s = s as usize;
                    (v - max[s]).exp() / sum[s]
                }),
            )
        };
        let grad = self.requires_grad(x);
        let op = Op::SegmentSoftmax {
            x,
            segment,
            segments,
        };
        Ok(self.push(out, op, grad))
    }

    #[allow(clippy::too_many_arguments)]
    fn segment_softmax_backward(
        &self,
        x: Var,
        segment: &[u32],
        segments: usize,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        let mut dot = vec![0.0f32; segments];
        for ((&s, &gj), &y) in segment.iter().zip(g.iter()).zip(out.iter()) {
            dot[s as usize] += gj * y;
        }
        for ((gj, &s), &y) in g.iter_mut().zip(segment).zip(out.iter()) {
            *gj = y * (*gj - dot[s as usize]);
        }
        grads.give(self, x, g);
    }
}

// ---- reductions --------------------------------------------------------------------------

impl Tape<'_> {
    /// Sum of all entries, (1, 1). Rationale: accumulated in f64, so a sum over many entries
    /// keeps its small terms.
    pub fn sum(&mut self, x: Var) -> Result<Var> {
        let total = self
            .check("sum", x)?
            .iter()
            .map(|&v| f64::from(v))
            .sum::<f64>();
        let grad = self.requires_grad(x);
        Ok(self.push(
            Matrix::from_element(1, 1, total as f32),
            Op::Sum { x },
            grad,
        ))
    }

    fn sum_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let (r, c) = self.shape(x);
        grads.give(self, x, Matrix::from_element(r, c, g[0]));
    }

    /// Mean of all entries, (1, 1); `x` must not be empty.
    pub fn mean(&mut self, x: Var) -> Result<Var> {
        let xv = self.check("mean", x)?;
        if xv.is_empty() {
            return Err(shape_error("mean", "a non-empty matrix", xv.shape()));
        }
        let total = xv.iter().map(|&v| f64::from(v)).sum::<f64>();
        let mean = (total / xv.len() as f64) as f32;
        let grad = self.requires_grad(x);
        Ok(self.push(Matrix::from_element(1, 1, mean), Op::Mean { x }, grad))
    }

    fn mean_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let (r, c) = self.shape(x);
        grads.give(self, x, Matrix::from_element(r, c, g[0] / (r * c) as f32));
    }

    /// Sum over columns: (rows, 1), the total of each feature.
    pub fn row_sums(&mut self, x: Var) -> Result<Var> {
        let out = {
            let xv = self.check("row_sums", x)?;
            let mut out = Matrix::zeros(xv.nrows(), 1);
            add_row_sums(&mut out, xv);
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::RowSums { x }, grad))
    }

    fn row_sums_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let (r, c) = self.shape(x);
        grads.give(self, x, Matrix::from_fn(r, c, |i, _| g[i]));
    }

    /// Sum over rows: (1, cols), the total of each item.
    pub fn column_sums(&mut self, x: Var) -> Result<Var> {
        let out = {
            let xv = self.check("column_sums", x)?;
            Matrix::from_iterator(
                1,
                xv.ncols(),
                (0..xv.ncols()).map(|j| col(xv, j).iter().sum()),
            )
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::ColumnSums { x }, grad))
    }

    fn column_sums_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let (r, c) = self.shape(x);
        grads.give(self, x, Matrix::from_fn(r, c, |_, j| g[j]));
    }
}

#[cfg(test)]
mod tests;
