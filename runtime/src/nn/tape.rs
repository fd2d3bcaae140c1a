//! The tape: a forward pass records one node per op, `backward` walks the nodes in reverse
//! and applies each op's backward rule, written next to its forward method.
//!
//! Layout: a value is a [`Matrix`] with features as rows and items (nodes, edges, graphs,
//! actions) as columns, so gathering or scattering items moves contiguous columns, and every
//! per-item loop of a forward op or a backward rule runs over contiguous slices of the
//! storage (never over nalgebra's element iterators, which the compiler does not vectorize).
//!
//! Memory: parameter leaves borrow the [`ParamStore`]; `detach` aliases its input; each op
//! keeps only what its backward rule reads (inputs are on the tape anyway, activations such as
//! ReLU read their own output, gathers keep only their index lists), the fused ops
//! ([`Tape::linear_relu`], [`Tape::gather_add_relu`], [`Tape::linear_gather_add_relu`])
//! never store their pre-activation, and [`Tape::linear_gather_add`] never stores the
//! projections it gathers (no backward rule reads them). During `backward`, which spends the
//! tape, each node's gradient buffer is created on its first contribution (moved in when
//! possible), and it and the node's value are returned to the spare buffers once the node is
//! processed (no rule reads a value after its node: consumers come after their operands);
//! parameter gradients accumulate in place into one preallocated [`Gradients`].
//!
//! Buffers: every value and node gradient a tape makes is drawn from its spare buffers, the
//! smallest that is long enough (a new one, with an eighth more room, when none is); the
//! projections of [`Tape::linear_gather_add`] go back to them once gathered, for a later
//! value, and a node's gradient and value once `backward` has processed the node, for a later
//! gradient of the same pass. A
//! dropped tape leaves to the next tape made on its thread the buffers it used, and those it
//! inherited from a tape that used them but did not use itself (a small chunk between large
//! ones); older ones are freed, and [`Tape::release_buffers`] frees them all. So a thread's
//! passes over chunks of similar sizes allocate nothing once warm, and a thread holds at most
//! the buffers of its latest two tapes. A drawn buffer holds whatever it held before: an op
//! writes every entry of its output, and a gradient's first contribution overwrites its
//! buffer (a product with beta zero, a copy) where later ones add; only the contributions
//! that scatter (the backward rules of gathers) clear theirs first.
//!
//! Invariant: what a buffer held never reaches a value or a gradient, so a pass's results do
//! not depend on the passes before it on its thread. The crate's tests hold every op to it:
//! there every drawn buffer is filled with NaN, which an entry read before it is written
//! would carry into the results.
//!
//! Rationale: the tape is single-threaded and every reduction runs in a fixed order, so the
//! same inputs give bit-identical values and gradients; parallelism belongs above it (one tape
//! per micro-batch, gradients summed in a fixed order).
//!
//! Measured (`gasp bench memory --width W --batch 200 --hidden H --threads T`: the forward
//! and backward passes of the PPO loss as an update's gradient step runs them, in chunks of
//! 32 states; states per second, the median of 3 runs of 5 passes; the machine's 2 cores
//! shared with other work, so 2 threads gained nothing here), before this design (fresh
//! cleared buffers for every value and gradient, nalgebra's products and element iterators,
//! the ReLU mask a branch per entry) and after:
//!
//! | H  | W  | T = 1          | T = 2          |
//! |----|----|----------------|----------------|
//! | 64 | 5  | 3,406 → 6,293  | 2,844 → 5,861  |
//! | 64 | 15 | 300 → 531      | 284 → 481      |
//! | 64 | 20 | 161 → 286      | 136 → 262      |
//! | 32 | 5  | 7,693 → 16,204 | 7,414 → 15,866 |
//! | 32 | 15 | 597 → 1,190    | 549 → 1,192    |
//! | 32 | 20 | 342 → 738      | 328 → 633      |
//!
//! The ReLU mask alone was a third of a pass (3.4k to 5.1k states/s at 5x5); reusing buffers
//! instead of allocating cleared ones gained 15% on one thread (5x5 and 20x20) and 40% on two
//! (20x20). What remains is mostly the products: at hidden 64 matrixmultiply's kernel takes 40
//! to 46% of a pass and its packing of the operands 15 to 19%.
//!
//! Memory measured (2026-12-24, `gasp bench memory --mode sparse --width 20 --batch 200
//! --hidden 512 --chunk-edges 16384 --repeats 1`, 2 threads, the paper's Table 1 row: chunks of
//! 12 or 13 states, about 16,000 edges and 5,200 nodes): the tape of a chunk held 373.7 MB
//! after its forward pass when every split layer's projections `W_k x_k` stayed on it (an
//! edge-sized and two node-sized matrices per edge update, three node-sized per node update,
//! at hidden 512 a 32 MB and 10 MB each), 208.5 MB since [`Tape::linear_gather_add`]; the
//! buffers a dropped tape left its thread (values and the gradients drawn beside them) came
//! to 536 MiB, and to 339 MiB since, `backward` handing the values back; the process's peak
//! resident set went from 1.197 to 0.848 GB (`/usr/bin/time -v`), the pass's time unchanged
//! (6.3 to 6.6 s both, alternated). Every row of the table is in the README.

use std::cell::RefCell;
use std::sync::Arc;

use super::kernels::{add_to, input_gradient, product, weight_gradient};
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
    LinearGatherAdd {
        terms: Vec<(Var, Var, Arc<[u32]>)>,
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

thread_local! {
    /// The buffers the latest tape dropped on this thread left.
    static LEFT: RefCell<Left> = const {
        RefCell::new(Left {
            used: Vec::new(),
            idle: Vec::new(),
        })
    };
}

/// What a dropped tape leaves to the next one on its thread, each list sorted by capacity.
#[derive(Default)]
struct Left {
    /// The buffers it used.
    used: Vec<Vec<f32>>,
    /// The buffers it inherited from a tape that used them and left unused itself.
    idle: Vec<Vec<f32>>,
}

/// A new buffer gets room for `1 / SLACK` more entries than asked, for a later pass over a
/// slightly larger chunk.
const SLACK: usize = 8;

/// The spare buffers of a tape, each list sorted by capacity.
#[derive(Default)]
struct Spare {
    /// Used by this tape and free again.
    free: Vec<Vec<f32>>,
    /// Left by the thread's previous tape, and not used by this one yet.
    left: Left,
}

impl Spare {
    /// A buffer of `len` entries holding whatever it held before: the smallest spare one
    /// whose capacity suffices, else a new one (and the largest idle or else inherited buffer,
    /// too short for this one, is freed, so the spare buffers do not grow in number).
    fn take(&mut self, len: usize) -> Vec<f32> {
        if len == 0 {
            return Vec::new();
        }
        let lists = [&mut self.free, &mut self.left.used, &mut self.left.idle];
        let best = lists
            .iter()
            .enumerate()
            .filter_map(|(l, list)| {
                let i = list.partition_point(|b| b.capacity() < len);
                list.get(i).map(|b| (b.capacity(), l, i))
            })
            .min();
        let mut buffer = match best {
            Some((_, l, i)) => lists
                .into_iter()
                .nth(l)
                .expect("one of the lists")
                .remove(i),
            None => {
                if self.left.idle.pop().is_none() {
                    self.left.used.pop();
                }
                Vec::with_capacity(len + len / SLACK)
            }
        };
        if buffer.len() >= len {
            buffer.truncate(len);
        } else {
            buffer.resize(len, 0.0);
        }
        #[cfg(test)]
        buffer.fill(f32::NAN);
        buffer
    }

    /// A matrix over a buffer from [`Spare::take`]: its entries are unspecified.
    fn matrix(&mut self, rows: usize, cols: usize) -> Matrix {
        Matrix::from_vec(rows, cols, self.take(rows * cols))
    }

    fn give(&mut self, m: Matrix) {
        let buffer = Vec::from(m.data);
        if buffer.capacity() == 0 {
            return;
        }
        let i = self
            .free
            .partition_point(|b| b.capacity() < buffer.capacity());
        self.free.insert(i, buffer);
    }
}

/// A recording of one forward pass over parameters borrowed from a [`ParamStore`].
pub struct Tape<'p> {
    params: &'p ParamStore,
    nodes: Vec<Node>,
    param_vars: Vec<Option<Var>>,
    /// Out of the tape while `backward` runs.
    spare: RefCell<Spare>,
}

impl Drop for Tape<'_> {
    fn drop(&mut self) {
        let spare = std::mem::take(self.spare.get_mut());
        let mut used = spare.free;
        used.extend(self.nodes.drain(..).filter_map(|n| match n.value {
            Value::Owned(m) => Some(Vec::from(m.data)).filter(|b| b.capacity() > 0),
            Value::Param(_) | Value::Alias(_) => None,
        }));
        used.sort_by_key(Vec::capacity);
        let left = Left {
            used,
            idle: spare.left.used,
        };
        let _ = LEFT.try_with(|l| *l.borrow_mut() = left);
    }
}

impl Tape<'_> {
    /// Frees the buffers the tapes dropped on this thread left to the next one, for a thread
    /// that records no tape for a while (the workers of a PPO update once it ends).
    pub fn release_buffers() {
        let _ = LEFT.try_with(|l| l.take());
    }
}

impl<'p> Tape<'p> {
    pub fn new(params: &'p ParamStore) -> Self {
        let left = LEFT.try_with(|l| l.take()).unwrap_or_default();
        Self {
            params,
            nodes: Vec::new(),
            param_vars: vec![None; params.len()],
            spare: RefCell::new(Spare {
                free: Vec::new(),
                left,
            }),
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

    /// An output buffer of `rows x cols` whose entries the op must all write.
    fn output(&self, rows: usize, cols: usize) -> Matrix {
        self.spare.borrow_mut().matrix(rows, cols)
    }

    /// Gradients of the 1x1 `loss` with respect to every parameter of the store: a parameter
    /// the loss does not depend on gets zeros. The tape is spent: read the values needed
    /// before.
    ///
    /// The nodes are walked in reverse, and each node's value goes back to the spare buffers
    /// once the walk has passed it (a value is read only by its own backward rule and those of
    /// the nodes after it, its consumers), so the gradients of the earlier nodes reuse the
    /// buffers of the later nodes' values.
    ///
    /// Fails with `NotScalar` unless the loss is 1x1, `NonFinite` if it is NaN or infinite,
    /// and `NotDifferentiable` if a gradient reaches a non-differentiable op whose input
    /// depends on a parameter (structurally, whatever the gradient's values).
    pub fn backward(mut self, loss: Var) -> Result<Gradients> {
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
            spare: std::mem::take(self.spare.get_mut()),
        };
        grads.give(&self, loss, Matrix::from_element(1, 1, 1.0));
        let mut result = Ok(());
        for i in (0..=loss.index()).rev() {
            if let Some(g) = grads.nodes[i].take() {
                result = self.backward_node(i, g, &mut grads);
                if result.is_err() {
                    break;
                }
            }
            if let Value::Owned(m) = &mut self.nodes[i].value {
                grads.spare.give(std::mem::replace(m, Matrix::zeros(0, 0)));
            }
        }
        for g in grads.nodes.iter_mut().filter_map(Option::take) {
            grads.spare.give(g);
        }
        *self.spare.get_mut() = grads.spare;
        result.map(|()| grads.params)
    }

    fn backward_node(&self, i: usize, g: Matrix, grads: &mut Grads) -> Result<()> {
        let node = &self.nodes[i];
        let out = self.value(Var(i as u32));
        match &node.op {
            Op::Leaf => grads.spare.give(g),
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
            Op::LinearGatherAdd { terms, bias, relu } => {
                self.linear_gather_add_backward(terms, *bias, *relu, out, g, grads)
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
            Op::NotDifferentiable { op } => {
                grads.spare.give(g);
                return Err(NnError::NotDifferentiable { op });
            }
        }
        Ok(())
    }
}

/// The gradient buffer a backward rule writes a contribution into.
struct Slot<'g> {
    m: &'g mut Matrix,
    /// Whether this is the first contribution: the buffer's entries are unspecified, so the
    /// contribution must overwrite every one of them.
    first: bool,
}

impl<'g> Slot<'g> {
    /// The buffer for a contribution that scatters (reaches some entries, or one entry
    /// several times), cleared on the first contribution.
    fn cleared(self) -> &'g mut Matrix {
        if self.first {
            self.m.as_mut_slice().fill(0.0);
        }
        self.m
    }
}

/// `dst = src` on a first contribution, else `dst += src`.
fn contribute(dst: &mut [f32], src: &[f32], first: bool) {
    if first {
        dst.copy_from_slice(src);
    } else {
        add_to(dst, src);
    }
}

/// Gradient buffers of one backward pass.
struct Grads {
    /// Invariant: only nodes with `grad` set and not parameter leaves ever get a buffer.
    nodes: Vec<Option<Matrix>>,
    params: Gradients,
    /// The tape's spare buffers, while the pass runs.
    spare: Spare,
}

impl Grads {
    /// The buffer to write a contribution to `v`'s gradient into, or `None` if no gradient
    /// flows into `v`. A parameter's buffer already holds its earlier contributions (zeros at
    /// first).
    fn slot(&mut self, tape: &Tape, v: Var) -> Option<Slot<'_>> {
        let node = &tape.nodes[v.index()];
        if !node.grad {
            return None;
        }
        match node.value {
            Value::Param(id) => Some(Slot {
                m: self.params.get_mut(id),
                first: false,
            }),
            Value::Owned(_) | Value::Alias(_) => {
                let (r, c) = tape.shape(v);
                let entry = &mut self.nodes[v.index()];
                let first = entry.is_none();
                let spare = &mut self.spare;
                Some(Slot {
                    m: entry.get_or_insert_with(|| spare.matrix(r, c)),
                    first,
                })
            }
        }
    }

    /// Adds `contribution` to `v`'s gradient, moving it in when `v` has none yet.
    fn give(&mut self, tape: &Tape, v: Var, contribution: Matrix) {
        let node = &tape.nodes[v.index()];
        if !node.grad {
            return self.spare.give(contribution);
        }
        let acc = match node.value {
            Value::Param(id) => self.params.get_mut(id),
            Value::Owned(_) | Value::Alias(_) => match &mut self.nodes[v.index()] {
                Some(acc) => acc,
                empty => {
                    *empty = Some(contribution);
                    return;
                }
            },
        };
        add_to(acc.as_mut_slice(), contribution.as_slice());
        self.spare.give(contribution);
    }

    /// Adds `contribution` to `v`'s gradient, copying it when `v` has none yet.
    fn add(&mut self, tape: &Tape, v: Var, contribution: &Matrix) {
        if let Some(slot) = self.slot(tape, v) {
            contribute(slot.m.as_mut_slice(), contribution.as_slice(), slot.first);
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

/// Whether `index` picks every one of `cols` columns in order.
fn is_identity(index: &[u32], cols: usize) -> bool {
    index.len() == cols && index.iter().enumerate().all(|(j, &i)| i as usize == j)
}

fn col(m: &Matrix, j: usize) -> &[f32] {
    let r = m.nrows();
    &m.as_slice()[j * r..(j + 1) * r]
}

fn col_mut(m: &mut Matrix, j: usize) -> &mut [f32] {
    let r = m.nrows();
    &mut m.as_mut_slice()[j * r..(j + 1) * r]
}

/// The columns of `m` in order (none for an empty matrix).
fn columns(m: &Matrix) -> std::slice::ChunksExact<'_, f32> {
    m.as_slice().chunks_exact(m.nrows().max(1))
}

fn columns_mut(m: &mut Matrix) -> std::slice::ChunksExactMut<'_, f32> {
    let r = m.nrows().max(1);
    m.as_mut_slice().chunks_exact_mut(r)
}

/// `dst[:, 0] += sum_j m[:, j]`.
fn add_row_sums(dst: &mut Matrix, m: &Matrix) {
    let dst = dst.as_mut_slice();
    for column in columns(m) {
        add_to(dst, column);
    }
}

/// Zeroes `g` where the ReLU's output is not positive (a select the compiler vectorizes).
fn relu_mask(g: &mut [f32], out: &[f32]) {
    for (g, &o) in g.iter_mut().zip(out) {
        *g = if o > 0.0 { *g } else { 0.0 };
    }
}

/// The start of the backward rule of an op ending in a bias and an optional ReLU, in one
/// pass over `g`: the mask applied to `g` (when `relu`), then each column added to the
/// bias's gradient `db` (when there is one).
fn mask_and_sum(g: &mut Matrix, out: &Matrix, relu: bool, db: Option<&mut Matrix>) {
    let mut db = db.map(|d| d.as_mut_slice());
    for (gj, oj) in columns_mut(g).zip(columns(out)) {
        if relu {
            relu_mask(gj, oj);
        }
        if let Some(db) = db.as_deref_mut() {
            add_to(db, gj);
        }
    }
}

/// `out[:, j] = sum_t terms[t].0[:, terms[t].1[j]] (+ bias)`, then the ReLU if `relu`.
fn gather_sum(out: &mut Matrix, terms: &[(&Matrix, &[u32])], bias: Option<&[f32]>, relu: bool) {
    let ((first, first_index), rest) = terms.split_first().expect("a gather has terms");
    for (j, oj) in columns_mut(out).enumerate() {
        oj.copy_from_slice(col(first, first_index[j] as usize));
        for (x, index) in rest {
            add_to(oj, col(x, index[j] as usize));
        }
        if let Some(b) = bias {
            add_to(oj, b);
        }
        if relu {
            oj.iter_mut().for_each(|v| *v = v.max(0.0));
        }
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

    /// Rationale: the product is inference's ([`product`]), written over the output, then the
    /// bias and the ReLU are applied in one pass: each output column is computed as
    /// [`crate::nn::Workspace`]'s passes compute it, whatever the column count.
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
            let bias = match b {
                Some(b) => {
                    let bv = self.check(op, b)?;
                    if bv.shape() != (wv.nrows(), 1) {
                        return Err(shape_error(
                            op,
                            format!("bias {}x1", wv.nrows()),
                            bv.shape(),
                        ));
                    }
                    Some(bv.as_slice())
                }
                None => None,
            };
            let n = xv.ncols();
            let mut out = self.output(wv.nrows(), n);
            product(out.as_mut_slice(), wv, xv.as_slice(), n, false);
            match (bias, relu) {
                (Some(bias), _) => {
                    for column in columns_mut(&mut out) {
                        for (o, &b) in column.iter_mut().zip(bias) {
                            *o = if relu { (*o + b).max(0.0) } else { *o + b };
                        }
                    }
                }
                (None, true) => out.as_mut_slice().iter_mut().for_each(|v| *v = v.max(0.0)),
                (None, false) => {}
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
        let db = b.and_then(|b| grads.slot(self, b)).map(Slot::cleared);
        mask_and_sum(&mut g, out, relu, db);
        let (wv, xv) = (self.value(w), self.value(x));
        let (m, k, n) = (wv.nrows(), wv.ncols(), xv.ncols());
        if let Some(dw) = grads.slot(self, w) {
            let (dw, first) = (dw.m.as_mut_slice(), dw.first);
            weight_gradient(dw, g.as_slice(), xv.as_slice(), (m, k, n), !first);
        }
        if let Some(dx) = grads.slot(self, x) {
            input_gradient(dx.m.as_mut_slice(), wv, g.as_slice(), n, !dx.first);
        }
        grads.spare.give(g);
    }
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
            let mut out = self.output(xv.nrows(), xv.ncols());
            for (oj, xj) in columns_mut(&mut out).zip(columns(xv)) {
                for ((o, &x), &b) in oj.iter_mut().zip(xj).zip(bv.as_slice()) {
                    *o = x + b;
                }
            }
            out
        };
        let grad = self.requires_grad(x) || self.requires_grad(b);
        Ok(self.push(out, Op::AddBias { x, b }, grad))
    }

    fn add_bias_backward(&self, x: Var, b: Var, g: Matrix, grads: &mut Grads) {
        if let Some(db) = grads.slot(self, b) {
            add_row_sums(db.cleared(), &g);
        }
        grads.give(self, x, g);
    }

    fn unary(&mut self, name: &'static str, x: Var, f: impl Fn(f32) -> f32, op: Op) -> Result<Var> {
        let out = {
            let xv = self.check(name, x)?;
            let mut out = self.output(xv.nrows(), xv.ncols());
            for (o, &v) in out.as_mut_slice().iter_mut().zip(xv.as_slice()) {
                *o = f(v);
            }
            out
        };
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
            let mut out = self.output(av.nrows(), av.ncols());
            let pairs = av.as_slice().iter().zip(bv.as_slice());
            for (o, (&x, &y)) in out.as_mut_slice().iter_mut().zip(pairs) {
                *o = f(x, y);
            }
            out
        };
        let grad = self.requires_grad(a) || self.requires_grad(b);
        Ok(self.push(out, op, grad))
    }

    /// `g` with each entry replaced by `f(g, x)` over the entries `x` of `a`.
    fn map_gradient(mut g: Matrix, a: &Matrix, f: impl Fn(f32, f32) -> f32) -> Matrix {
        for (g, &x) in g.as_mut_slice().iter_mut().zip(a.as_slice()) {
            *g = f(*g, x);
        }
        g
    }

    /// A copy of `g` from the spare buffers.
    fn copy_of(g: &Matrix, grads: &mut Grads) -> Matrix {
        let mut copy = grads.spare.matrix(g.nrows(), g.ncols());
        copy.as_mut_slice().copy_from_slice(g.as_slice());
        copy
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
        g.as_mut_slice().iter_mut().for_each(|v| *v = -*v);
        grads.give(self, b, g);
    }

    /// Elementwise product.
    pub fn mul(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("mul", a, b, |x, y| x * y, Op::Mul { a, b })
    }

    fn mul_backward(&self, a: Var, b: Var, g: Matrix, grads: &mut Grads) {
        let (av, bv) = (self.value(a), self.value(b));
        if self.requires_grad(a) {
            let da = Self::map_gradient(Self::copy_of(&g, grads), bv, |g, y| g * y);
            grads.give(self, a, da);
        }
        if self.requires_grad(b) {
            grads.give(self, b, Self::map_gradient(g, av, |g, x| g * x));
        } else {
            grads.spare.give(g);
        }
    }

    /// Elementwise quotient (division by zero follows IEEE: infinities or NaN).
    pub fn div(&mut self, a: Var, b: Var) -> Result<Var> {
        self.binary("div", a, b, |x, y| x / y, Op::Div { a, b })
    }

    fn div_backward(&self, a: Var, b: Var, out: &Matrix, g: Matrix, grads: &mut Grads) {
        let bv = self.value(b);
        let g = Self::map_gradient(g, bv, |g, y| g / y);
        if self.requires_grad(b) {
            let db = Self::map_gradient(Self::copy_of(&g, grads), out, |g, q| -(g * q));
            grads.give(self, b, db);
        }
        grads.give(self, a, g);
    }

    /// `c x`.
    pub fn scale(&mut self, x: Var, c: f32) -> Result<Var> {
        self.unary("scale", x, |v| c * v, Op::Scale { x, c })
    }

    fn scale_backward(&self, x: Var, c: f32, mut g: Matrix, grads: &mut Grads) {
        g.as_mut_slice().iter_mut().for_each(|v| *v *= c);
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
        relu_mask(g.as_mut_slice(), out.as_slice());
        grads.give(self, x, g);
    }

    pub fn tanh(&mut self, x: Var) -> Result<Var> {
        self.unary("tanh", x, f32::tanh, Op::Tanh { x })
    }

    fn tanh_backward(&self, x: Var, out: &Matrix, g: Matrix, grads: &mut Grads) {
        let g = Self::map_gradient(g, out, |g, o| g * (1.0 - o * o));
        grads.give(self, x, g);
    }

    pub fn exp(&mut self, x: Var) -> Result<Var> {
        self.unary("exp", x, f32::exp, Op::Exp { x })
    }

    fn exp_backward(&self, x: Var, out: &Matrix, g: Matrix, grads: &mut Grads) {
        grads.give(self, x, Self::map_gradient(g, out, |g, o| g * o));
    }

    /// Natural logarithm; a non-positive entry gives NaN or −∞ (which `backward` then refuses
    /// if it reaches the loss).
    pub fn log(&mut self, x: Var) -> Result<Var> {
        self.unary("log", x, f32::ln, Op::Log { x })
    }

    fn log_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let xv = self.value(x);
        grads.give(self, x, Self::map_gradient(g, xv, |g, v| g / v));
    }

    pub fn square(&mut self, x: Var) -> Result<Var> {
        self.unary("square", x, |v| v * v, Op::Square { x })
    }

    fn square_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let xv = self.value(x);
        grads.give(self, x, Self::map_gradient(g, xv, |g, v| g * (2.0 * v)));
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
            let pairs = av.as_slice().iter().zip(bv.as_slice());
            for (g, (&x, &y)) in g.as_mut_slice().iter_mut().zip(pairs) {
                if to_a(x, y) != side_a {
                    *g = 0.0;
                }
            }
            g
        };
        match (self.requires_grad(a), self.requires_grad(b)) {
            (true, true) => {
                let da = keep(Self::copy_of(&g, grads), true);
                grads.give(self, a, da);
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

    fn clamp_backward(&self, x: Var, lo: f32, hi: f32, g: Matrix, grads: &mut Grads) {
        let xv = self.value(x);
        let inside = |g: f32, v: f32| if (lo..=hi).contains(&v) { g } else { 0.0 };
        grads.give(self, x, Self::map_gradient(g, xv, inside));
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
            let mut out = self.output(rows, cols);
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
            if let Some(dp) = grads.slot(self, p) {
                for (dj, gj) in columns_mut(dp.m).zip(columns(&g)) {
                    contribute(dj, &gj[offset..offset + rows], dp.first);
                }
            }
            offset += rows;
        }
        grads.spare.give(g);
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
            let mut out = self.output(len, xv.ncols());
            for (oj, xj) in columns_mut(&mut out).zip(columns(xv)) {
                oj.copy_from_slice(&xj[start..start + len]);
            }
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::SliceRows { x, start }, grad))
    }

    fn slice_rows_backward(&self, x: Var, start: usize, g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            for (dj, gj) in columns_mut(dx.cleared()).zip(columns(&g)) {
                add_to(&mut dj[start..start + gj.len()], gj);
            }
        }
        grads.spare.give(g);
    }

    /// `out[:, j] = x[:, index[j]]`.
    pub fn gather_cols(&mut self, x: Var, index: Arc<[u32]>) -> Result<Var> {
        let out = {
            let xv = self.check("gather_cols", x)?;
            check_index("gather_cols", &index, xv.ncols())?;
            let mut out = self.output(xv.nrows(), index.len());
            for (oj, &i) in columns_mut(&mut out).zip(index.iter()) {
                oj.copy_from_slice(col(xv, i as usize));
            }
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::GatherCols { x, index }, grad))
    }

    fn gather_cols_backward(&self, x: Var, index: &[u32], g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            let dx = dx.cleared();
            for (gj, &i) in columns(&g).zip(index) {
                add_to(col_mut(dx, i as usize), gj);
            }
        }
        grads.spare.give(g);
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
            let bias_value = self.check_bias(op, bias, rows)?;
            let values: Vec<(&Matrix, &[u32])> = terms
                .iter()
                .map(|(x, index)| (self.value(*x), &index[..]))
                .collect();
            let mut out = self.output(rows, n);
            gather_sum(&mut out, &values, bias_value, relu);
            out
        };
        let grad = terms.iter().any(|(x, _)| self.requires_grad(*x))
            || bias.is_some_and(|b| self.requires_grad(b));
        let terms = terms.to_vec();
        Ok(self.push(out, Op::GatherAdd { terms, bias, relu }, grad))
    }

    /// The bias of a gather, `(rows, 1)`, as a slice.
    fn check_bias(
        &self,
        op: &'static str,
        bias: Option<Var>,
        rows: usize,
    ) -> Result<Option<&[f32]>> {
        match bias {
            Some(b) => {
                let bv = self.check(op, b)?;
                if bv.shape() != (rows, 1) {
                    return Err(shape_error(op, format!("bias {rows}x1"), bv.shape()));
                }
                Ok(Some(bv.as_slice()))
            }
            None => Ok(None),
        }
    }

    /// `out[:, j] = sum_t (w_t x_t)[:, index_t[j]] (+ bias)` for `terms[t] = (w_t, x_t,
    /// index_t)`: [`Tape::gather_add`] over the products of its terms, as one node that never
    /// stores them (each is computed into a spare buffer, gathered and given back); its
    /// backward rule computes each product's gradient in turn, and a term through an identity
    /// index takes the node's gradient itself. The results are those of [`Tape::matmul`] per
    /// term then [`Tape::gather_add`], bit for bit.
    pub fn linear_gather_add(
        &mut self,
        terms: &[(Var, Var, Arc<[u32]>)],
        bias: Option<Var>,
    ) -> Result<Var> {
        self.linear_gather_add_op("linear_gather_add", terms, bias, false)
    }

    /// `relu(linear_gather_add(terms, bias))` as one node that stores only its output.
    pub fn linear_gather_add_relu(
        &mut self,
        terms: &[(Var, Var, Arc<[u32]>)],
        bias: Option<Var>,
    ) -> Result<Var> {
        self.linear_gather_add_op("linear_gather_add_relu", terms, bias, true)
    }

    fn linear_gather_add_op(
        &mut self,
        op: &'static str,
        terms: &[(Var, Var, Arc<[u32]>)],
        bias: Option<Var>,
        relu: bool,
    ) -> Result<Var> {
        let out = {
            let Some((first, _, first_index)) = terms.first() else {
                return Err(NnError::Argument {
                    op,
                    detail: "no terms".into(),
                });
            };
            let rows = self.check(op, *first)?.nrows();
            let n = first_index.len();
            for (w, x, index) in terms {
                let wv = self.check(op, *w)?;
                let xv = self.check(op, *x)?;
                if wv.nrows() != rows {
                    return Err(shape_error(op, format!("w with {rows} rows"), wv.shape()));
                }
                if wv.ncols() != xv.nrows() {
                    return Err(shape_error(
                        op,
                        format!("x with {} rows (the columns of w)", wv.ncols()),
                        xv.shape(),
                    ));
                }
                if index.len() != n {
                    return Err(shape_error(op, format!("{n} indices"), (index.len(), 1)));
                }
                check_index(op, index, xv.ncols())?;
            }
            let bias_value = self.check_bias(op, bias, rows)?;
            let products: Vec<Matrix> = terms
                .iter()
                .map(|(w, x, _)| {
                    let (wv, xv) = (self.value(*w), self.value(*x));
                    let mut p = self.output(rows, xv.ncols());
                    product(p.as_mut_slice(), wv, xv.as_slice(), xv.ncols(), false);
                    p
                })
                .collect();
            let mut out = self.output(rows, n);
            let values: Vec<(&Matrix, &[u32])> = products
                .iter()
                .zip(terms)
                .map(|(p, (_, _, index))| (p, &index[..]))
                .collect();
            gather_sum(&mut out, &values, bias_value, relu);
            drop(values);
            let mut spare = self.spare.borrow_mut();
            products.into_iter().for_each(|p| spare.give(p));
            out
        };
        let grad = terms
            .iter()
            .any(|(w, x, _)| self.requires_grad(*w) || self.requires_grad(*x))
            || bias.is_some_and(|b| self.requires_grad(b));
        let terms = terms.to_vec();
        Ok(self.push(out, Op::LinearGatherAdd { terms, bias, relu }, grad))
    }

    /// Rationale: the terms are taken last to first, as the nodes of [`Tape::matmul`] per term
    /// then [`Tape::gather_add`] would be walked, so each input's gradient receives its
    /// contributions in the same order (two terms may read one input: a node's latents as
    /// sender and as receiver).
    fn linear_gather_add_backward(
        &self,
        terms: &[(Var, Var, Arc<[u32]>)],
        bias: Option<Var>,
        relu: bool,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        let db = bias.and_then(|b| grads.slot(self, b)).map(Slot::cleared);
        mask_and_sum(&mut g, out, relu, db);
        for (w, x, index) in terms.iter().rev() {
            if !self.requires_grad(*w) && !self.requires_grad(*x) {
                continue;
            }
            let (wv, xv) = (self.value(*w), self.value(*x));
            let (m, k, n) = (wv.nrows(), wv.ncols(), xv.ncols());
            let scattered = (!is_identity(index, n)).then(|| {
                let mut s = grads.spare.matrix(m, n);
                s.as_mut_slice().fill(0.0);
                for (gj, &i) in columns(&g).zip(index.iter()) {
                    add_to(col_mut(&mut s, i as usize), gj);
                }
                s
            });
            let gk = scattered.as_ref().unwrap_or(&g);
            if let Some(dw) = grads.slot(self, *w) {
                let (dw, first) = (dw.m.as_mut_slice(), dw.first);
                weight_gradient(dw, gk.as_slice(), xv.as_slice(), (m, k, n), !first);
            }
            if let Some(dx) = grads.slot(self, *x) {
                input_gradient(dx.m.as_mut_slice(), wv, gk.as_slice(), n, !dx.first);
            }
            if let Some(s) = scattered {
                grads.spare.give(s);
            }
        }
        grads.spare.give(g);
    }

    /// Rationale: a term through an identity index (a part on the updated items themselves)
    /// has the node's gradient as its own: the last such term takes `g`'s buffer, the others a
    /// copy; only a term that really gathers scatters into a cleared buffer.
    fn gather_add_backward(
        &self,
        terms: &[(Var, Arc<[u32]>)],
        bias: Option<Var>,
        relu: bool,
        out: &Matrix,
        mut g: Matrix,
        grads: &mut Grads,
    ) {
        let db = bias.and_then(|b| grads.slot(self, b)).map(Slot::cleared);
        mask_and_sum(&mut g, out, relu, db);
        let mut identity = Vec::new();
        for (x, index) in terms {
            if !self.requires_grad(*x) {
                continue;
            }
            if is_identity(index, self.value(*x).ncols()) {
                identity.push(*x);
            } else if let Some(dx) = grads.slot(self, *x) {
                let dx = dx.cleared();
                for (gj, &i) in columns(&g).zip(index.iter()) {
                    add_to(col_mut(dx, i as usize), gj);
                }
            }
        }
        match identity.split_last() {
            Some((&last, others)) => {
                for &x in others {
                    grads.add(self, x, &g);
                }
                grads.give(self, last, g);
            }
            None => grads.spare.give(g),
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

    /// Per segment the sum of `xv`'s columns, into a buffer of `rows x segments`.
    fn segment_sums(&self, xv: &Matrix, segment: &[u32], segments: usize) -> Matrix {
        let mut out = self.output(xv.nrows(), segments);
        out.as_mut_slice().fill(0.0);
        for (xj, &s) in columns(xv).zip(segment) {
            add_to(col_mut(&mut out, s as usize), xj);
        }
        out
    }

    /// `out[:, s] = sum of x[:, j] over segment[j] == s` (scatter-add), `out` (rows, segments).
    pub fn segment_sum(&mut self, x: Var, segment: Arc<[u32]>, segments: usize) -> Result<Var> {
        let out = {
            let xv = self.check_segment("segment_sum", x, &segment, segments)?;
            self.segment_sums(xv, &segment, segments)
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::SegmentSum { x, segment }, grad))
    }

    fn segment_sum_backward(&self, x: Var, segment: &[u32], g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            for (dj, &s) in columns_mut(dx.m).zip(segment) {
                contribute(dj, col(&g, s as usize), dx.first);
            }
        }
        grads.spare.give(g);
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
            let mut out = self.segment_sums(xv, &segment, segments);
            for (column, &inv) in columns_mut(&mut out).zip(&inv_count) {
                column.iter_mut().for_each(|v| *v *= inv);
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
        if let Some(dx) = grads.slot(self, x) {
            for (dj, &s) in columns_mut(dx.m).zip(segment) {
                let inv = inv_count[s as usize];
                let gs = col(&g, s as usize);
                if dx.first {
                    for (d, &v) in dj.iter_mut().zip(gs) {
                        *d = v * inv;
                    }
                } else {
                    for (d, &v) in dj.iter_mut().zip(gs) {
                        *d += v * inv;
                    }
                }
            }
        }
        grads.spare.give(g);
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
            let mut out = self.output(1, xs.len());
            for ((o, &s), &v) in out.as_mut_slice().iter_mut().zip(segment.iter()).zip(xs) {
                *o = v - log_z[s as usize];
            }
            out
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
        for (&s, &gj) in segment.iter().zip(g.as_slice()) {
            g_sum[s as usize] += gj;
        }
        let entries = segment.iter().zip(out.as_slice());
        for (gj, (&s, &y)) in g.as_mut_slice().iter_mut().zip(entries) {
            *gj -= y.exp() * g_sum[s as usize];
        }
        grads.give(self, x, g);
    }

    /// Softmax of the (1, n) row `x` within each segment; see [`Tape::segment_log_softmax`].
    pub fn segment_softmax(&mut self, x: Var, segment: Arc<[u32]>, segments: usize) -> Result<Var> {
        let out = {
            let xs = self.segment_row("segment_softmax", x, &segment, segments)?;
            let (max, sum) = Self::segment_max_sum(xs, &segment, segments);
            let mut out = self.output(1, xs.len());
            for ((o, &s), &v) in out.as_mut_slice().iter_mut().zip(segment.iter()).zip(xs) {
                let s = s as usize;
                *o = (v - max[s]).exp() / sum[s];
            }
            out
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
        for ((&s, &gj), &y) in segment.iter().zip(g.as_slice()).zip(out.as_slice()) {
            dot[s as usize] += gj * y;
        }
        let entries = segment.iter().zip(out.as_slice());
        for (gj, (&s, &y)) in g.as_mut_slice().iter_mut().zip(entries) {
            *gj = y * (*gj - dot[s as usize]);
        }
        grads.give(self, x, g);
    }
}

// ---- reductions --------------------------------------------------------------------------

impl Tape<'_> {
    /// A 1x1 output holding `v`.
    fn scalar(&self, v: f32) -> Matrix {
        let mut out = self.output(1, 1);
        out[0] = v;
        out
    }

    /// Sum of all entries, (1, 1). Rationale: accumulated in f64, so a sum over many entries
    /// keeps its small terms.
    pub fn sum(&mut self, x: Var) -> Result<Var> {
        let total = self
            .check("sum", x)?
            .as_slice()
            .iter()
            .map(|&v| f64::from(v))
            .sum::<f64>();
        let grad = self.requires_grad(x);
        Ok(self.push(self.scalar(total as f32), Op::Sum { x }, grad))
    }

    /// Adds `c` to every entry of `x`'s gradient.
    fn broadcast_scalar(&self, x: Var, c: f32, g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            let first = dx.first;
            for d in dx.m.as_mut_slice() {
                *d = if first { c } else { *d + c };
            }
        }
        grads.spare.give(g);
    }

    fn sum_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        self.broadcast_scalar(x, g[0], g, grads);
    }

    /// Mean of all entries, (1, 1); `x` must not be empty.
    pub fn mean(&mut self, x: Var) -> Result<Var> {
        let xv = self.check("mean", x)?;
        if xv.is_empty() {
            return Err(shape_error("mean", "a non-empty matrix", xv.shape()));
        }
        let total = xv.as_slice().iter().map(|&v| f64::from(v)).sum::<f64>();
        let mean = (total / xv.len() as f64) as f32;
        let grad = self.requires_grad(x);
        Ok(self.push(self.scalar(mean), Op::Mean { x }, grad))
    }

    fn mean_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        let (r, c) = self.shape(x);
        self.broadcast_scalar(x, g[0] / (r * c) as f32, g, grads);
    }

    /// Sum over columns: (rows, 1), the total of each feature.
    pub fn row_sums(&mut self, x: Var) -> Result<Var> {
        let out = {
            let xv = self.check("row_sums", x)?;
            let mut out = self.output(xv.nrows(), 1);
            out.as_mut_slice().fill(0.0);
            add_row_sums(&mut out, xv);
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::RowSums { x }, grad))
    }

    fn row_sums_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            for dj in columns_mut(dx.m) {
                contribute(dj, g.as_slice(), dx.first);
            }
        }
        grads.spare.give(g);
    }

    /// Sum over rows: (1, cols), the total of each item.
    pub fn column_sums(&mut self, x: Var) -> Result<Var> {
        let out = {
            let xv = self.check("column_sums", x)?;
            let mut out = self.output(1, xv.ncols());
            for (j, o) in out.as_mut_slice().iter_mut().enumerate() {
                *o = col(xv, j).iter().sum();
            }
            out
        };
        let grad = self.requires_grad(x);
        Ok(self.push(out, Op::ColumnSums { x }, grad))
    }

    fn column_sums_backward(&self, x: Var, g: Matrix, grads: &mut Grads) {
        if let Some(dx) = grads.slot(self, x) {
            let first = dx.first;
            for (dj, &gj) in columns_mut(dx.m).zip(g.as_slice()) {
                for d in dj {
                    *d = if first { gj } else { *d + gj };
                }
            }
        }
        grads.spare.give(g);
    }
}

#[cfg(test)]
mod tests;
