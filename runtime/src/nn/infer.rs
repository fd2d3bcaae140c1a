//! Forward passes that record nothing: the ops a policy's forward pass records on a
//! [`Tape`](super::Tape), computed into a [`Workspace`] whose buffers outlive the pass, for
//! evaluations that want no gradient (the rollouts).
//!
//! A [`Pass`] numbers its ops in the order they run and writes the output of its `k`-th op
//! into the workspace's buffer `k`. A buffer grows to the largest output its op has given and
//! is never shrunk or freed, so a pass of the same ops over a batch no larger than an earlier
//! one allocates nothing. Nothing is cleared that is then overwritten: only a sum over
//! segments starts from zeros (a segment without items is zero). A product can add into an
//! earlier output in place, and [`Pass::gather_add`] adds the gathered parts, the bias and the
//! nonlinearity into it, so a first layer over several input parts writes one buffer.
//!
//! Invariant: an item's outputs depend on its own inputs alone, not on the other items of its
//! batch nor on what the workspace held: a product computes each column by the same
//! arithmetic whatever the number of columns ([`super::kernels::product`], which the tape's
//! forward products share), and a sum over a segment adds its items in their order. A state
//! evaluated in a batch of many gives exactly what it gives alone, and a pass over some of a
//! graph's items gives their latents of a pass over all ([`crate::model::Incremental`]).
//!
//! Rationale: a product that took matrixmultiply's kernel only above some item count (as
//! nalgebra's does) would change a state's outputs in the last bits with the size of its
//! batch; the kernel for every item count is what makes a batched rollout's episodes those of
//! one-at-a-time rollouts, bit for bit.
//!
//! Rationale: the ops assume consistent shapes and in-range indices and panic otherwise; they
//! are crate-private, and their one caller checks the batch it is given before the pass
//! (`Policy::infer`), its own ops fitting by construction.
//!
//! Measured (`gasp bench forward --hidden 64`, one droneworld_simple state, one thread, the
//! median of 20 repetitions; the machine shared with other work): at 100x100 (10,001 nodes,
//! 32,034 edges) this pass 32 ms in a warm workspace of 61 MB, the tape's forward pass 36 ms
//! over its reused buffers (63 ms when it allocated and cleared fresh ones each pass); at
//! 15x15 (226 nodes, 680 edges) 0.51 ms and 0.53 ms. At both sizes most of it is the
//! products.

use super::kernels::{add_to, product};
use super::Matrix;

/// The buffers of forward passes that record nothing ([`crate::model::Policy::infer`]),
/// kept from one pass to the next: once a pass has run, a pass over a batch no larger
/// allocates nothing, and what the buffers held never changes a pass's outputs.
#[derive(Debug, Default)]
pub struct Workspace {
    buffers: Vec<Vec<f32>>,
    /// Per segment its item count, for [`Pass::segment_mean`].
    counts: Vec<u32>,
}

/// The output of an op of a pass: the buffer that holds it, and its shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Out {
    buffer: usize,
    rows: usize,
    cols: usize,
}

/// What an op reads: an input matrix or an earlier op's output.
#[derive(Clone, Copy, Debug)]
pub enum Value<'a> {
    Input(&'a Matrix),
    Output(Out),
}

impl From<Out> for Value<'_> {
    fn from(out: Out) -> Self {
        Value::Output(out)
    }
}

impl Value<'_> {
    fn shape(self) -> (usize, usize) {
        match self {
            Value::Input(m) => m.shape(),
            Value::Output(o) => (o.rows, o.cols),
        }
    }
}

/// The elementwise function an op ends with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Nonlinearity {
    Identity,
    Relu,
    Tanh,
}

impl Nonlinearity {
    fn apply(self, xs: &mut [f32]) {
        match self {
            Nonlinearity::Identity => {}
            Nonlinearity::Relu => xs.iter_mut().for_each(|v| *v = v.max(0.0)),
            Nonlinearity::Tanh => xs.iter_mut().for_each(|v| *v = v.tanh()),
        }
    }
}

/// One forward pass, writing into a [`Workspace`].
pub struct Pass<'w> {
    ws: &'w mut Workspace,
    next: usize,
}

impl Workspace {
    pub fn new() -> Workspace {
        Workspace::default()
    }

    /// A pass over these buffers; it overwrites the outputs of the pass before.
    pub(crate) fn pass(&mut self) -> Pass<'_> {
        Pass { ws: self, next: 0 }
    }

    /// Bytes of the buffers held.
    pub fn bytes(&self) -> usize {
        let floats: usize = self.buffers.iter().map(Vec::capacity).sum();
        floats * std::mem::size_of::<f32>() + self.counts.capacity() * std::mem::size_of::<u32>()
    }

    /// The entries of `out` (an output of this workspace's latest pass), column by column.
    pub(crate) fn read(&self, out: Out) -> &[f32] {
        &self.buffers[out.buffer][..out.rows * out.cols]
    }
}

impl<'w> Pass<'w> {
    /// The workspace, to read the pass's outputs from.
    pub fn finish(self) -> &'w Workspace {
        self.ws
    }

    /// The entries of `out`, an output of an earlier op of this pass, column by column.
    pub(crate) fn read(&self, out: Out) -> &[f32] {
        self.ws.read(out)
    }

    fn value<'s>(&'s self, v: Value<'s>) -> &'s [f32] {
        match v {
            Value::Input(m) => m.as_slice(),
            Value::Output(o) => self.ws.read(o),
        }
    }

    /// The next op's buffer, at least `len` long, out of the workspace until [`Pass::put`]
    /// returns it. A buffer that must grow is replaced by zeroed memory (fresh pages the
    /// system zeroes lazily), its contents not copied.
    fn take(&mut self, len: usize) -> (usize, Vec<f32>) {
        if self.next == self.ws.buffers.len() {
            self.ws.buffers.push(Vec::new());
        }
        let index = self.next;
        self.next += 1;
        let mut buffer = std::mem::take(&mut self.ws.buffers[index]);
        if buffer.len() < len {
            drop(buffer);
            buffer = vec![0.0; len];
        }
        (index, buffer)
    }

    /// The buffer of an earlier output, to update in place.
    fn take_back(&mut self, out: Out) -> Vec<f32> {
        std::mem::take(&mut self.ws.buffers[out.buffer])
    }

    fn put(&mut self, index: usize, buffer: Vec<f32>, rows: usize, cols: usize) -> Out {
        self.ws.buffers[index] = buffer;
        Out {
            buffer: index,
            rows,
            cols,
        }
    }

    /// `w x` for `w` (m, k) and `x` (k, n), or `acc + w x` into `acc`'s buffer: the
    /// counterpart of [`Tape::matmul`](super::Tape::matmul), and with `acc` of a
    /// [`Tape::gather_add`](super::Tape::gather_add) term without an index.
    pub fn matmul(&mut self, w: &Matrix, x: Value<'_>, acc: Option<Out>) -> Out {
        let (m, k) = w.shape();
        let (rows, n) = x.shape();
        assert_eq!(rows, k, "matmul: x has {rows} rows for w of {k} columns");
        let (index, mut c) = match acc {
            Some(a) => {
                assert_eq!((a.rows, a.cols), (m, n), "matmul: accumulator shape");
                (a.buffer, self.take_back(a))
            }
            None => self.take(m * n),
        };
        product(&mut c[..m * n], w, self.value(x), n, acc.is_some());
        self.put(index, c, m, n)
    }

    /// `act(acc + sum_t x_t[:, index_t] + b)` into `acc`'s buffer, `b` (rows, 1): the
    /// counterpart of [`Tape::gather_add`](super::Tape::gather_add) over `acc`'s terms and
    /// `terms`, and with no terms of the bias and activation of
    /// [`Tape::linear`](super::Tape::linear). Absent (`None`) terms are skipped.
    pub fn gather_add<const T: usize>(
        &mut self,
        acc: Out,
        terms: [Option<(Value<'_>, &[u32])>; T],
        b: &Matrix,
        act: Nonlinearity,
    ) -> Out {
        let (r, n) = (acc.rows, acc.cols);
        assert_eq!(b.shape(), (r, 1), "gather_add: bias shape");
        let mut out = self.take_back(acc);
        {
            let terms = terms.map(|t| {
                t.map(|(x, index)| {
                    assert_eq!(x.shape().0, r, "gather_add: term rows");
                    assert_eq!(index.len(), n, "gather_add: index length");
                    (self.value(x), index)
                })
            });
            let b = b.as_slice();
            for (j, oj) in out[..r * n].chunks_exact_mut(r.max(1)).enumerate() {
                for (x, index) in terms.iter().flatten() {
                    let i = index[j] as usize;
                    add_to(oj, &x[i * r..(i + 1) * r]);
                }
                add_to(oj, b);
                act.apply(oj);
            }
        }
        self.put(acc.buffer, out, r, n)
    }

    /// `out[:, segment[j]] += x[:, index[j]]` over `j` from zeros (`x[:, j]` without an index),
    /// `out` (rows, segments): [`Tape::segment_sum`](super::Tape::segment_sum), after
    /// [`Tape::gather_cols`](super::Tape::gather_cols) with an index.
    pub fn segment_sum(
        &mut self,
        x: Value<'_>,
        index: Option<&[u32]>,
        segment: &[u32],
        segments: usize,
    ) -> Out {
        let (r, c) = x.shape();
        assert_eq!(
            index.map_or(c, <[u32]>::len),
            segment.len(),
            "segment_sum: one segment entry per item"
        );
        let (i, mut out) = self.take(r * segments);
        {
            let sums = &mut out[..r * segments];
            sums.fill(0.0);
            let xs = self.value(x);
            for (j, &s) in segment.iter().enumerate() {
                let from = index.map_or(j, |index| index[j] as usize);
                let s = s as usize;
                add_to(&mut sums[s * r..(s + 1) * r], &xs[from * r..(from + 1) * r]);
            }
        }
        self.put(i, out, r, segments)
    }

    /// [`Pass::segment_sum`] without an index, divided by each segment's size (an empty
    /// segment gives zeros): [`Tape::segment_mean`](super::Tape::segment_mean).
    pub fn segment_mean(&mut self, x: Value<'_>, segment: &[u32], segments: usize) -> Out {
        let sums = self.segment_sum(x, None, segment, segments);
        let mut counts = std::mem::take(&mut self.ws.counts);
        counts.clear();
        counts.resize(segments, 0);
        segment.iter().for_each(|&s| counts[s as usize] += 1);
        let mut out = self.take_back(sums);
        let r = sums.rows;
        for (column, &count) in out[..r * segments].chunks_exact_mut(r.max(1)).zip(&counts) {
            let inv = if count == 0 { 0.0 } else { 1.0 / count as f32 };
            column.iter_mut().for_each(|v| *v *= inv);
        }
        self.ws.counts = counts;
        self.put(sums.buffer, out, r, segments)
    }

    /// `out[:, g]` the mean of the `len` columns of `x` from `starts[g]` on, `out` (rows,
    /// starts): [`Tape::segment_mean`](super::Tape::segment_mean) after
    /// [`Tape::gather_cols`](super::Tape::gather_cols) of each start's run.
    pub fn run_means(&mut self, x: Value<'_>, starts: &[u32], len: usize) -> Out {
        let (r, _) = x.shape();
        let (i, mut out) = self.take(r * starts.len());
        {
            let xs = self.value(x);
            let inv = 1.0 / len as f32;
            for (column, &start) in out[..r * starts.len()]
                .chunks_exact_mut(r.max(1))
                .zip(starts)
            {
                let start = start as usize;
                column.copy_from_slice(&xs[start * r..(start + 1) * r]);
                for k in start + 1..start + len {
                    add_to(column, &xs[k * r..(k + 1) * r]);
                }
                column.iter_mut().for_each(|v| *v *= inv);
            }
        }
        self.put(i, out, r, starts.len())
    }

    /// Log-softmax of the (1, n) row `x` within each segment:
    /// [`Tape::segment_log_softmax`](super::Tape::segment_log_softmax).
    pub fn segment_log_softmax(&mut self, x: Out, segment: &[u32], segments: usize) -> Out {
        assert_eq!(x.rows, 1, "segment_log_softmax: one row");
        assert_eq!(
            x.cols,
            segment.len(),
            "segment_log_softmax: one entry per item"
        );
        let n = x.cols;
        let (mi, mut max) = self.take(segments);
        let (si, mut sum) = self.take(segments);
        let (i, mut out) = self.take(n);
        {
            let (max, sum) = (&mut max[..segments], &mut sum[..segments]);
            let xs = self.ws.read(x);
            max.fill(f32::NEG_INFINITY);
            for (&s, &v) in segment.iter().zip(xs) {
                let m = &mut max[s as usize];
                *m = m.max(v);
            }
            sum.fill(0.0);
            for (&s, &v) in segment.iter().zip(xs) {
                sum[s as usize] += (v - max[s as usize]).exp();
            }
            for (m, s) in max.iter_mut().zip(sum.iter()) {
                *m += s.ln();
            }
            for ((o, &s), &v) in out[..n].iter_mut().zip(segment).zip(xs) {
                *o = v - max[s as usize];
            }
        }
        self.put(mi, max, 1, segments);
        self.put(si, sum, 1, segments);
        self.put(i, out, 1, n)
    }
}

#[cfg(test)]
mod tests;
