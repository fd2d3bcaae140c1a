//! The loops and dense products the tape ([`super::Tape`]) and inference ([`super::infer`])
//! share, over column-major `f32` storage: column `j` of a matrix of `m` rows is the slice
//! `[j * m, (j + 1) * m)`, an item's features.
//!
//! A product whose weight has more than 5 rows and more than 5 columns runs matrixmultiply's
//! blocked SIMD kernel, called on the storage with each operand's strides, so a transposed
//! operand (the input in a weight's gradient `g xᵀ`, the weight in an input's gradient
//! `wᵀ g`) is read where it lies, never copied. A smaller product runs loops arranged so
//! their inner loop is a long contiguous column (a value head's single row would otherwise
//! leave the kernel's register blocks almost empty).
//!
//! Invariant: [`product`] computes each column of its output by the same arithmetic whatever
//! the number of columns, so an item's outputs do not depend on the batch it is in.
//!
//! Rationale: every product either overwrites its output (`accumulate` false; the kernel's
//! beta is then zero and the output is never read, so a buffer reused from an earlier pass
//! needs no clearing) or adds onto it (a gradient's later contributions).

use super::Matrix;

/// Below this many rows a column is too short to be an inner loop.
pub(super) const SHORT: usize = 8;

pub(super) fn add_to(dst: &mut [f32], src: &[f32]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d += s;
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

/// Row `q` of the column-major `w` of `m` rows, dotted with `x`: [`dot`] over a strided row
/// (the same lanes, so the same value as [`dot`] of the row copied out).
fn row_dot(w: &[f32], m: usize, q: usize, x: &[f32]) -> f32 {
    if m == 1 {
        return dot(w, x);
    }
    let mut lanes = [0.0f32; 8];
    let blocks = x.len() / 8;
    for b in 0..blocks {
        for (l, lane) in lanes.iter_mut().enumerate() {
            let p = b * 8 + l;
            *lane += w[q + p * m] * x[p];
        }
    }
    let tail: f32 = (blocks * 8..x.len()).map(|p| w[q + p * m] * x[p]).sum();
    lanes.iter().sum::<f32>() + tail
}

/// Whether a weight of `m` rows and `k` columns takes matrixmultiply's kernel.
fn blocked(m: usize, k: usize) -> bool {
    m > 5 && k > 5
}

/// The last entry a strided `(rows, cols)` view reaches, plus one (0 for an empty view).
fn extent(rows: usize, cols: usize, (row_stride, col_stride): (usize, usize)) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * row_stride + (cols - 1) * col_stride + 1
    }
}

/// `c = a b`, or `c += a b` when `accumulate`, for `a` (m, k) and `b` (k, n) given as
/// strided views `(row stride, column stride)` of their storage, and `c` (m, n) column-major.
#[allow(clippy::too_many_arguments)]
fn sgemm(
    (m, k, n): (usize, usize, usize),
    a: &[f32],
    a_strides: (usize, usize),
    b: &[f32],
    b_strides: (usize, usize),
    c: &mut [f32],
    accumulate: bool,
) {
    assert!(
        extent(m, k, a_strides) <= a.len() && extent(k, n, b_strides) <= b.len(),
        "sgemm: operand lengths"
    );
    assert!(c.len() >= m * n, "sgemm: output length");
    if m == 0 || n == 0 {
        return;
    }
    let beta = if accumulate { 1.0 } else { 0.0 };
    let stride = |s: usize| s as isize;
    // SAFETY: every entry the operands' strides reach lies within their slices and `c` holds
    // m x n entries with unit row stride (all checked above); `c` is exclusively borrowed, so
    // it aliases neither operand; with beta zero `c` is only written.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            stride(a_strides.0),
            stride(a_strides.1),
            b.as_ptr(),
            stride(b_strides.0),
            stride(b_strides.1),
            beta,
            c.as_mut_ptr(),
            1,
            stride(m),
        );
    }
}

/// `c = w x`, or `c += w x` when `accumulate`, for `w` (m, k), `x` (k, n) and `c` (m, n), every
/// column computed the same way whatever `n`.
pub(super) fn product(c: &mut [f32], w: &Matrix, x: &[f32], n: usize, accumulate: bool) {
    let (m, k) = w.shape();
    assert!(
        c.len() == m * n && x.len() >= k * n,
        "product: operand lengths"
    );
    if blocked(m, k) {
        sgemm((m, k, n), w.as_slice(), (1, m), x, (1, k), c, accumulate);
        return;
    }
    let w = w.as_slice();
    for j in 0..n {
        let (cj, xj) = (&mut c[j * m..(j + 1) * m], &x[j * k..(j + 1) * k]);
        if !accumulate {
            cj.fill(0.0);
        }
        if m < SHORT {
            for (q, c) in cj.iter_mut().enumerate() {
                *c += row_dot(w, m, q, xj);
            }
        } else {
            for (p, &s) in xj.iter().enumerate() {
                axpy(cj, &w[p * m..(p + 1) * m], s);
            }
        }
    }
}

/// `c = g xᵀ`, or `c += g xᵀ` when `accumulate`, for `g` (m, n), `x` (k, n) and `c` (m, k):
/// the gradient of the weight of a product `w x` whose output's gradient is `g`.
pub(super) fn weight_gradient(
    c: &mut [f32],
    g: &[f32],
    x: &[f32],
    (m, k, n): (usize, usize, usize),
    accumulate: bool,
) {
    assert!(
        c.len() == m * k && g.len() >= m * n && x.len() >= k * n,
        "weight_gradient: operand lengths"
    );
    if blocked(m, k) {
        sgemm((m, n, k), g, (1, m), x, (k, 1), c, accumulate);
        return;
    }
    if !accumulate {
        c.fill(0.0);
    }
    if m < SHORT {
        let mut rows = vec![0.0f32; m * k];
        for p in 0..n {
            let (gp, xp) = (&g[p * m..(p + 1) * m], &x[p * k..(p + 1) * k]);
            for (i, &s) in gp.iter().enumerate() {
                axpy(&mut rows[i * k..(i + 1) * k], xp, s);
            }
        }
        for (i, row) in rows.chunks_exact(k.max(1)).enumerate().take(m) {
            for (q, &v) in row.iter().enumerate() {
                c[i + q * m] += v;
            }
        }
    } else {
        for p in 0..n {
            let (gp, xp) = (&g[p * m..(p + 1) * m], &x[p * k..(p + 1) * k]);
            for (q, &s) in xp.iter().enumerate() {
                axpy(&mut c[q * m..(q + 1) * m], gp, s);
            }
        }
    }
}

/// `c = wᵀ g`, or `c += wᵀ g` when `accumulate`, for `w` (m, k), `g` (m, n) and `c` (k, n):
/// the gradient of the input of a product `w x` whose output's gradient is `g`.
pub(super) fn input_gradient(c: &mut [f32], w: &Matrix, g: &[f32], n: usize, accumulate: bool) {
    let (m, k) = w.shape();
    assert!(
        c.len() == k * n && g.len() >= m * n,
        "input_gradient: operand lengths"
    );
    let w = w.as_slice();
    if blocked(m, k) {
        sgemm((k, m, n), w, (m, 1), g, (1, m), c, accumulate);
        return;
    }
    if !accumulate {
        c.fill(0.0);
    }
    if k < SHORT {
        for j in 0..n {
            let gj = &g[j * m..(j + 1) * m];
            for q in 0..k {
                c[q + j * k] += dot(&w[q * m..(q + 1) * m], gj);
            }
        }
    } else {
        let mut rows = vec![0.0f32; k * m];
        for (q, column) in w.chunks_exact(m.max(1)).enumerate().take(k) {
            for (i, &v) in column.iter().enumerate() {
                rows[q + i * k] = v;
            }
        }
        for j in 0..n {
            let cj = &mut c[j * k..(j + 1) * k];
            for (i, &s) in g[j * m..(j + 1) * m].iter().enumerate() {
                axpy(cj, &rows[i * k..(i + 1) * k], s);
            }
        }
    }
}
