//! Every op against central finite differences, plus the error paths.
//!
//! `check` makes each input a parameter (read directly, and through a node that scales it by
//! 1, so each backward rule writes both into parameters' gradients, which add, and into
//! nodes', whose first contribution overwrites a buffer of NaN in the crate's tests), takes
//! loss = sum(op(inputs) ⊙ R) for a fixed random R, and compares every analytic gradient
//! entry with (L(x+h) − L(x−h)) / 2h, the loss summed in f64 from the f32 forward values.
//! Inputs of kinked ops (ReLU, clamp, minimum) are kept farther than h from their kinks.

use std::sync::Arc;

use super::*;
use crate::nn::{Init, SplitMix64};

const H: f32 = 1e-2;
const RTOL: f64 = 1e-2;
const ATOL: f64 = 1e-3;

fn random(rows: usize, cols: usize, seed: u64) -> Matrix {
    Init::uniform(rows, cols, 1.0, &mut SplitMix64::new(seed))
}

/// Entries with magnitude in `[margin, 1]`, both signs.
fn away(rows: usize, cols: usize, seed: u64, margin: f32) -> Matrix {
    random(rows, cols, seed).map(|v| v.signum() * (margin + (1.0 - margin) * v.abs()))
}

fn positive(rows: usize, cols: usize, seed: u64) -> Matrix {
    random(rows, cols, seed).map(|v| 0.5 + v.abs())
}

fn idx(v: &[u32]) -> Arc<[u32]> {
    Arc::from(v)
}

fn weighted_sum(out: &Matrix, r: &Matrix) -> f64 {
    out.iter()
        .zip(r.iter())
        .map(|(&o, &r)| f64::from(o) * f64::from(r))
        .sum()
}

/// The parameters `ids` as the op's inputs: the leaves themselves, or (`through_nodes`) each
/// scaled by 1, so that the op's backward rule writes into node gradients (whose first
/// contribution must overwrite its buffer) rather than into the parameters' (which add).
fn inputs(tape: &mut Tape, ids: &[ParamId], through_nodes: bool) -> Vec<Var> {
    ids.iter()
        .map(|&id| {
            let p = tape.param(id);
            if through_nodes {
                tape.scale(p, 1.0).unwrap()
            } else {
                p
            }
        })
        .collect()
}

fn check(inputs: Vec<Matrix>, build: impl Fn(&mut Tape, &[Var]) -> Result<Var>) {
    for through_nodes in [false, true] {
        check_gradients(inputs.clone(), &build, through_nodes);
    }
}

fn check_gradients(
    values: Vec<Matrix>,
    build: impl Fn(&mut Tape, &[Var]) -> Result<Var>,
    through_nodes: bool,
) {
    let mut store = ParamStore::new();
    let ids: Vec<ParamId> = values
        .into_iter()
        .enumerate()
        .map(|(i, m)| store.add(format!("x{i}"), m).unwrap())
        .collect();
    let forward = |store: &ParamStore| {
        let mut tape = Tape::new(store);
        let vars = inputs(&mut tape, &ids, through_nodes);
        let out = build(&mut tape, &vars).unwrap();
        tape.value(out).clone()
    };
    let (rows, cols) = forward(&store).shape();
    let r = random(rows, cols, 99);
    let grads = {
        let mut tape = Tape::new(&store);
        let vars = inputs(&mut tape, &ids, through_nodes);
        let out = build(&mut tape, &vars).unwrap();
        let rv = tape.constant(r.clone());
        let weighted = tape.mul(out, rv).unwrap();
        let loss = tape.sum(weighted).unwrap();
        tape.backward(loss).unwrap()
    };
    for &id in &ids {
        for e in 0..store.value(id).len() {
            let x = store.value(id)[e];
            store.value_mut(id)[e] = x + H;
            let plus = weighted_sum(&forward(&store), &r);
            store.value_mut(id)[e] = x - H;
            let minus = weighted_sum(&forward(&store), &r);
            store.value_mut(id)[e] = x;
            let numeric = (plus - minus) / (2.0 * f64::from(H));
            let analytic = f64::from(grads.get(id)[e]);
            let tolerance = ATOL + RTOL * numeric.abs().max(analytic.abs());
            assert!(
                (numeric - analytic).abs() <= tolerance,
                "{} entry {e} (through nodes: {through_nodes}): analytic {analytic}, numeric \
                 {numeric}",
                store.name(id)
            );
        }
    }
}

macro_rules! gradient_checks {
    ($($name:ident: [$($input:expr),* $(,)?] => |$t:ident, $v:ident| $body:expr;)*) => {
        $(
            #[test]
            fn $name() {
                check(vec![$($input),*], |$t: &mut Tape, $v: &[Var]| $body);
            }
        )*
    };
}

/// `a + offset` with every offset at least 0.2 from zero: minimum and maximum see no ties.
fn apart(a: &Matrix, seed: u64) -> Matrix {
    a + away(a.nrows(), a.ncols(), seed, 0.2)
}

/// Random entries pushed away from the clamp bounds ±0.5.
fn off_bounds(rows: usize, cols: usize, seed: u64) -> Matrix {
    random(rows, cols, seed).map(|v| {
        if (v.abs() - 0.5).abs() < 0.1 {
            v.signum() * 0.3
        } else {
            v
        }
    })
}

gradient_checks! {
    matmul_blocked: [random(7, 9, 1), random(9, 8, 2)] => |t, v| t.matmul(v[0], v[1]);
    matmul_one_row: [random(1, 6, 1), random(6, 7, 2)] => |t, v| t.matmul(v[0], v[1]);
    matmul_narrow_inner: [random(6, 3, 1), random(3, 7, 2)] => |t, v| t.matmul(v[0], v[1]);
    matmul_few_columns: [random(7, 6, 1), random(6, 2, 2)] => |t, v| t.matmul(v[0], v[1]);
    matmul_with_itself: [random(6, 6, 1)] => |t, v| t.matmul(v[0], v[0]);
    linear: [random(7, 6, 1), random(6, 8, 2), random(7, 1, 3)] => |t, v| t.linear(v[0], v[1], Some(v[2]));
    linear_relu: [random(7, 6, 1) * 0.05, random(6, 8, 2), away(7, 1, 3, 0.5)]
        => |t, v| t.linear_relu(v[0], v[1], Some(v[2]));
    linear_relu_small: [random(2, 3, 1) * 0.05, random(3, 4, 2), away(2, 1, 3, 0.5)]
        => |t, v| t.linear_relu(v[0], v[1], Some(v[2]));
    add_bias: [random(4, 5, 1), random(4, 1, 2)] => |t, v| t.add_bias(v[0], v[1]);
    add: [random(3, 4, 1), random(3, 4, 2)] => |t, v| t.add(v[0], v[1]);
    add_itself: [random(3, 4, 1)] => |t, v| t.add(v[0], v[0]);
    sub: [random(3, 4, 1), random(3, 4, 2)] => |t, v| t.sub(v[0], v[1]);
    mul: [random(3, 4, 1), random(3, 4, 2)] => |t, v| t.mul(v[0], v[1]);
    mul_itself: [random(3, 4, 1)] => |t, v| t.mul(v[0], v[0]);
    div: [random(3, 4, 1), away(3, 4, 2, 0.5)] => |t, v| t.div(v[0], v[1]);
    scale: [random(3, 4, 1)] => |t, v| t.scale(v[0], 2.5);
    neg: [random(3, 4, 1)] => |t, v| t.neg(v[0]);
    relu: [away(4, 5, 1, 0.1)] => |t, v| t.relu(v[0]);
    tanh: [random(4, 5, 1) * 2.0] => |t, v| t.tanh(v[0]);
    exp: [random(4, 5, 1)] => |t, v| t.exp(v[0]);
    log: [positive(4, 5, 1)] => |t, v| t.log(v[0]);
    square: [random(4, 5, 1)] => |t, v| t.square(v[0]);
    minimum: [random(4, 5, 1), apart(&random(4, 5, 1), 2)] => |t, v| t.minimum(v[0], v[1]);
    maximum: [random(4, 5, 1), apart(&random(4, 5, 1), 2)] => |t, v| t.maximum(v[0], v[1]);
    clamp: [off_bounds(4, 6, 1)] => |t, v| t.clamp(v[0], -0.5, 0.5);
    concat_rows: [random(2, 5, 1), random(3, 5, 2), random(1, 5, 3)]
        => |t, v| t.concat_rows(&[v[0], v[1], v[2], v[0]]);
    slice_rows: [random(6, 4, 1)] => |t, v| t.slice_rows(v[0], 1, 3);
    gather_cols: [random(3, 5, 1)] => |t, v| t.gather_cols(v[0], idx(&[4, 0, 0, 2, 4, 1]));
    gather_add: [random(3, 4, 1), random(3, 2, 2), random(3, 1, 3), random(3, 1, 4)]
        => |t, v| t.gather_add(
            &[
                (v[0], idx(&[3, 0, 0, 2, 1, 3])),
                (v[1], idx(&[1, 1, 0, 0, 1, 0])),
                (v[2], idx(&[0, 0, 0, 0, 0, 0])),
                (v[0], idx(&[0, 1, 2, 3, 0, 0])),
            ],
            Some(v[3]),
        );
    gather_add_relu: [random(3, 4, 1) * 0.1, random(3, 2, 2) * 0.1, away(3, 1, 3, 0.5)]
        => |t, v| t.gather_add_relu(
            &[(v[0], idx(&[3, 0, 0, 2, 1])), (v[1], idx(&[1, 1, 0, 0, 1]))],
            Some(v[2]),
        );
    linear_gather_add: [
        random(3, 2, 1), random(2, 4, 2), random(3, 3, 3), random(3, 6, 4), random(3, 1, 5),
    ]
        => |t, v| t.linear_gather_add(
            &[
                (v[2], v[3], idx(&[0, 1, 2, 3, 4, 5])),
                (v[0], v[1], idx(&[3, 0, 0, 2, 1, 3])),
                (v[2], v[3], idx(&[5, 5, 0, 1, 1, 2])),
                (v[0], v[1], idx(&[0, 1, 2, 3, 0, 0])),
            ],
            Some(v[4]),
        );
    linear_gather_add_relu: [
        random(3, 2, 1) * 0.2, random(2, 4, 2) * 0.2, random(2, 5, 3) * 0.2, away(3, 1, 4, 0.5),
    ]
        => |t, v| t.linear_gather_add_relu(
            &[(v[0], v[1], idx(&[3, 0, 0, 2, 1])), (v[0], v[2], idx(&[0, 1, 2, 3, 4]))],
            Some(v[3]),
        );
    segment_sum: [random(3, 6, 1)] => |t, v| t.segment_sum(v[0], idx(&[0, 2, 2, 0, 3, 2]), 5);
    segment_mean: [random(3, 6, 1)] => |t, v| t.segment_mean(v[0], idx(&[0, 2, 2, 0, 3, 2]), 5);
    segment_log_softmax: [random(1, 7, 1) * 3.0]
        => |t, v| t.segment_log_softmax(v[0], idx(&[0, 0, 1, 2, 2, 2, 0]), 4);
    segment_softmax: [random(1, 7, 1) * 3.0]
        => |t, v| t.segment_softmax(v[0], idx(&[0, 0, 1, 2, 2, 2, 0]), 4);
    add_constant: [random(3, 4, 1)] => |t, v| {
        let c = t.constant(random(3, 4, 2));
        t.add(v[0], c)
    };
    sub_from_constant: [random(3, 4, 1)] => |t, v| {
        let c = t.constant(random(3, 4, 2));
        t.sub(c, v[0])
    };
    mul_constant_by: [random(3, 4, 1)] => |t, v| {
        let c = t.constant(random(3, 4, 2));
        t.mul(c, v[0])
    };
    div_constant_by: [away(3, 4, 1, 0.5)] => |t, v| {
        let c = t.constant(random(3, 4, 2));
        t.div(c, v[0])
    };
    minimum_with_constant: [random(4, 5, 1)] => |t, v| {
        let c = t.constant(apart(&random(4, 5, 1), 2));
        t.minimum(c, v[0])
    };
    maximum_with_constant: [random(4, 5, 1)] => |t, v| {
        let c = t.constant(apart(&random(4, 5, 1), 2));
        t.maximum(v[0], c)
    };
    sum: [random(3, 4, 1)] => |t, v| t.sum(v[0]);
    mean: [random(3, 4, 1)] => |t, v| t.mean(v[0]);
    row_sums: [random(3, 4, 1)] => |t, v| t.row_sums(v[0]);
    column_sums: [random(3, 4, 1)] => |t, v| t.column_sums(v[0]);
    policy_mlp: [random(8, 4, 1) * 0.1, away(8, 1, 2, 0.5), random(1, 8, 3), random(1, 1, 4)]
        => |t, v| policy_log_probs(t, v);
}

/// A two-layer MLP scoring 7 actions of 3 states, log-softmax per state, the taken actions
/// picked out.
fn policy_log_probs(t: &mut Tape, v: &[Var]) -> Result<Var> {
    let x = t.constant(random(4, 7, 10));
    let hidden = t.linear_relu(v[0], x, Some(v[1]))?;
    let logits = t.linear(v[2], hidden, Some(v[3]))?;
    let log_probs = t.segment_log_softmax(logits, idx(&[0, 0, 0, 1, 1, 2, 2]), 3)?;
    t.gather_cols(log_probs, idx(&[1, 3, 6]))
}

fn naive_product(a: &Matrix, b: &Matrix) -> Matrix {
    Matrix::from_fn(a.nrows(), b.ncols(), |i, j| {
        (0..a.ncols())
            .map(|p| f64::from(a[(i, p)]) * f64::from(b[(p, j)]))
            .sum::<f64>() as f32
    })
}

fn assert_close(got: &Matrix, want: &Matrix, what: &str) {
    assert_eq!(got.shape(), want.shape(), "{what}");
    for (g, w) in got.iter().zip(want.iter()) {
        assert!(
            (g - w).abs() <= 1e-4 * (1.0 + w.abs()),
            "{what}: {g} vs {w}"
        );
    }
}

#[test]
fn matmul_kernels_match_a_reference_at_every_shape() {
    let shapes = [
        (1, 1, 1),
        (1, 7, 9),
        (7, 1, 9),
        (7, 9, 1),
        (3, 4, 5),
        (6, 6, 6),
        (8, 7, 9),
        (2, 8, 8),
        (8, 8, 2),
        (12, 3, 10),
        (3, 4, 0),
        (0, 4, 3),
        (3, 0, 4),
    ];
    for (m, k, n) in shapes {
        let mut store = ParamStore::new();
        let w = store.add("w", random(m, k, 1)).unwrap();
        let x = store.add("x", random(k, n, 2)).unwrap();
        let g = random(m, n, 3);
        let mut tape = Tape::new(&store);
        let (wv, xv) = (tape.param(w), tape.param(x));
        let y = tape.matmul(wv, xv).unwrap();
        let gv = tape.constant(g.clone());
        let weighted = tape.mul(y, gv).unwrap();
        let loss = tape.sum(weighted).unwrap();
        let what = format!("{m}x{k} * {k}x{n}");
        let (wm, xm) = (store.value(w), store.value(x));
        assert_close(tape.value(y), &naive_product(wm, xm), &what);
        let grads = tape.backward(loss).unwrap();
        assert_close(grads.get(w), &naive_product(&g, &xm.transpose()), &what);
        assert_close(grads.get(x), &naive_product(&wm.transpose(), &g), &what);
    }
}

fn expect_err(result: Result<Var>) -> NnError {
    match result {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

#[test]
fn binary_ops_refuse_mismatched_shapes() {
    let store = ParamStore::new();
    let mut t = Tape::new(&store);
    let a = t.constant(random(2, 3, 1));
    let b = t.constant(random(3, 2, 2));
    let col3 = t.constant(random(3, 1, 3));
    type Build = fn(&mut Tape, Var, Var, Var) -> Result<Var>;
    let ops: [(&str, Build); 16] = [
        ("matmul", |t, a, _, _| t.matmul(a, a)),
        ("linear", |t, a, b, c| t.linear(a, b, Some(c))),
        ("add_bias", |t, a, _, c| t.add_bias(a, c)),
        ("add", |t, a, b, _| t.add(a, b)),
        ("sub", |t, a, b, _| t.sub(a, b)),
        ("mul", |t, a, b, _| t.mul(a, b)),
        ("div", |t, a, b, _| t.div(a, b)),
        ("minimum", |t, a, b, _| t.minimum(a, b)),
        ("maximum", |t, a, b, _| t.maximum(a, b)),
        ("greater", |t, a, b, _| t.greater(a, b)),
        ("concat_rows", |t, a, b, _| t.concat_rows(&[a, b])),
        ("slice_rows", |t, a, _, _| t.slice_rows(a, 1, 2)),
        ("gather_add", |t, a, b, _| {
            t.gather_add(&[(a, idx(&[0])), (b, idx(&[0]))], None)
        }),
        ("linear_gather_add", |t, a, _, _| {
            t.linear_gather_add(&[(a, a, idx(&[0]))], None)
        }),
        ("linear_gather_add_relu", |t, a, b, _| {
            t.linear_gather_add_relu(&[(a, b, idx(&[0])), (b, a, idx(&[0]))], None)
        }),
        ("segment_sum", |t, a, _, _| {
            t.segment_sum(a, idx(&[0, 0]), 1)
        }),
    ];
    for (name, op) in ops {
        match expect_err(op(&mut t, a, b, col3)) {
            NnError::Shape { op, .. } => assert_eq!(op, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    let uneven = t.gather_add(&[(a, idx(&[0, 1])), (a, idx(&[0]))], None);
    assert!(matches!(expect_err(uneven), NnError::Shape { .. }));
    let two_rows = t.segment_log_softmax(a, idx(&[0, 0, 0]), 1);
    assert!(matches!(expect_err(two_rows), NnError::Shape { .. }));
    let empty = t.constant(Matrix::zeros(0, 3));
    assert!(matches!(expect_err(t.mean(empty)), NnError::Shape { .. }));
    assert!(matches!(
        expect_err(t.concat_rows(&[])),
        NnError::Argument { .. }
    ));
    assert!(matches!(
        expect_err(t.clamp(a, 1.0, -1.0)),
        NnError::Argument { .. }
    ));
}

#[test]
fn indices_out_of_range_are_errors() {
    let store = ParamStore::new();
    let mut t = Tape::new(&store);
    let x = t.constant(random(2, 3, 1));
    let row = t.constant(random(1, 3, 2));
    let index_error = |e: NnError| match e {
        NnError::Index { index, bound, .. } => (index, bound),
        other => panic!("{other:?}"),
    };
    assert_eq!(
        index_error(expect_err(t.gather_cols(x, idx(&[0, 3])))),
        (3, 3)
    );
    assert_eq!(
        index_error(expect_err(t.gather_add(&[(x, idx(&[7]))], None))),
        (7, 3)
    );
    let w = t.constant(random(4, 2, 3));
    assert_eq!(
        index_error(expect_err(
            t.linear_gather_add(&[(w, x, idx(&[0, 3]))], None)
        )),
        (3, 3)
    );
    assert_eq!(
        index_error(expect_err(t.segment_sum(x, idx(&[0, 2, 1]), 2))),
        (2, 2)
    );
    assert_eq!(
        index_error(expect_err(t.segment_mean(x, idx(&[0, 0, 4]), 2))),
        (4, 2)
    );
    assert_eq!(
        index_error(expect_err(t.segment_log_softmax(row, idx(&[0, 1, 1]), 1))),
        (1, 1)
    );
    assert!(matches!(
        t.argmax_segments(row, &[0, 5, 0], 2),
        Err(NnError::Index { index: 5, .. })
    ));
    let foreign = Var(1000);
    assert!(matches!(
        expect_err(t.relu(foreign)),
        NnError::UnknownVar { var: 1000, .. }
    ));
}

#[test]
fn backward_refuses_a_non_scalar_loss() {
    let mut store = ParamStore::new();
    let w = store.add("w", random(2, 1, 1)).unwrap();
    let mut t = Tape::new(&store);
    let wv = t.param(w);
    let y = t.scale(wv, 2.0).unwrap();
    assert_eq!(
        t.backward(y).unwrap_err(),
        NnError::NotScalar { rows: 2, cols: 1 }
    );
}

#[test]
fn backward_refuses_a_non_finite_loss() {
    let mut store = ParamStore::new();
    let w = store.add("w", Matrix::from_element(1, 2, -1.0)).unwrap();
    let mut t = Tape::new(&store);
    let wv = t.param(w);
    let log = t.log(wv).unwrap();
    let loss = t.sum(log).unwrap();
    assert!(matches!(t.backward(loss), Err(NnError::NonFinite { .. })));
}

#[test]
fn a_gradient_through_a_comparison_is_an_error_unless_detached() {
    let mut store = ParamStore::new();
    let w = store.add("w", random(2, 3, 1)).unwrap();
    let mut t = Tape::new(&store);
    let wv = t.param(w);
    let zero = t.constant(Matrix::zeros(2, 3));
    let positive = t.greater(wv, zero).unwrap();
    let masked = t.mul(positive, wv).unwrap();
    let loss = t.sum(masked).unwrap();
    assert_eq!(
        t.backward(loss).unwrap_err(),
        NnError::NotDifferentiable { op: "greater" }
    );

    let mut t = Tape::new(&store);
    let wv = t.param(w);
    let zero = t.constant(Matrix::zeros(2, 3));
    let detached = t.detach(wv);
    let positive = t.greater(detached, zero).unwrap();
    let signs = t.sign(detached).unwrap();
    let masked = t.mul(positive, wv).unwrap();
    let signed = t.mul(masked, signs).unwrap();
    let loss = t.sum(signed).unwrap();
    let grads = t.backward(loss).unwrap();
    let want = store.value(w).map(|v| if v > 0.0 { 1.0 } else { 0.0 });
    assert_eq!(grads.get(w), &want);
}

#[test]
fn detach_stops_the_gradient_and_shares_storage() {
    let mut store = ParamStore::new();
    let w = store.add("w", random(3, 2, 1)).unwrap();
    let unused = store.add("unused", random(2, 2, 2)).unwrap();
    let mut t = Tape::new(&store);
    let wv = t.param(w);
    assert_eq!(t.param(w), wv);
    let doubled = t.scale(wv, 2.0).unwrap();
    let bytes = t.bytes();
    let stopped = t.detach(doubled);
    assert_eq!(t.bytes(), bytes);
    assert!(!t.requires_grad(stopped));
    let product = t.mul(wv, stopped).unwrap();
    let loss = t.sum(product).unwrap();
    let grads = t.backward(loss).unwrap();
    assert_eq!(grads.get(w), &(store.value(w) * 2.0));
    assert_eq!(grads.get(unused), &Matrix::zeros(2, 2));
}

#[test]
fn bytes_counts_owned_matrices_only() {
    let mut store = ParamStore::new();
    let w = store.add("w", random(4, 4, 1)).unwrap();
    let mut t = Tape::new(&store);
    let wv = t.param(w);
    assert_eq!(t.bytes(), 0);
    let c = t.constant(Matrix::zeros(2, 3));
    assert_eq!(t.bytes(), 24);
    let _ = t.detach(c);
    let _ = t.relu(wv).unwrap();
    assert_eq!(t.bytes(), 24 + 64);
}

#[test]
fn argmax_segments_takes_the_first_maximum() {
    let store = ParamStore::new();
    let mut t = Tape::new(&store);
    let x = t.constant(Matrix::from_row_slice(
        1,
        6,
        &[0.5, 2.0, 2.0, -1.0, 3.0, -4.0],
    ));
    let best = t.argmax_segments(x, &[0, 0, 0, 2, 3, 2], 4).unwrap();
    assert_eq!(best, vec![Some(1), None, Some(3), Some(4)]);
}

#[test]
fn segment_softmax_sums_to_one_and_matches_log_softmax() {
    let store = ParamStore::new();
    let mut t = Tape::new(&store);
    let x = t.constant(random(1, 6, 1) * 50.0);
    let segment = idx(&[1, 1, 0, 1, 2, 2]);
    let p = t.segment_softmax(x, segment.clone(), 4).unwrap();
    let log_p = t.segment_log_softmax(x, segment.clone(), 4).unwrap();
    let sums = t.segment_sum(p, segment, 4).unwrap();
    let sums = t.value(sums);
    for (s, want) in [(0, 1.0), (1, 1.0), (2, 1.0), (3, 0.0)] {
        assert!((sums[s] - want).abs() < 1e-6);
    }
    for (p, lp) in t.value(p).iter().zip(t.value(log_p).iter()) {
        assert!((p - lp.exp()).abs() < 1e-6);
    }
}

fn composite_gradients(store: &ParamStore, ids: &[ParamId]) -> Gradients {
    let mut t = Tape::new(store);
    let v: Vec<Var> = ids.iter().map(|&id| t.param(id)).collect();
    let x = t.constant(random(16, 40, 7));
    let senders = idx(&(0..90).map(|j| (j * 7 % 40) as u32).collect::<Vec<_>>());
    let receivers = idx(&(0..90).map(|j| (j * 13 % 40) as u32).collect::<Vec<_>>());
    let projected = t.matmul(v[0], x).unwrap();
    let edges = t
        .gather_add_relu(
            &[(projected, senders), (projected, receivers.clone())],
            Some(v[1]),
        )
        .unwrap();
    let messages = t.segment_mean(edges, receivers, 40).unwrap();
    let logits = t.linear(v[2], messages, None).unwrap();
    let segment = idx(&(0..40).map(|j| j / 5).collect::<Vec<_>>());
    let log_p = t.segment_log_softmax(logits, segment, 8).unwrap();
    let loss = t.mean(log_p).unwrap();
    t.backward(loss).unwrap()
}

/// The fused projections and gather give the values and gradients of a product node per term
/// and a gather over them, bit for bit: with ReLU and without, through an identity index and
/// gathering, two terms reading one input, an input without gradient, and inputs that are
/// nodes (whose gradients' first contributions overwrite their buffers) as well as
/// parameters.
#[test]
fn linear_gather_add_is_matmul_then_gather_add_bit_for_bit() {
    let mut store = ParamStore::new();
    let ids = [
        store.add("we", Init::linear(24, 6, 1, 0)).unwrap(),
        store.add("wv", Init::linear(24, 8, 1, 1)).unwrap(),
        store.add("wd", Init::linear(24, 8, 1, 2)).unwrap(),
        store.add("wu", Init::linear(24, 3, 1, 3)).unwrap(),
        store.add("b", random(24, 1, 4)).unwrap(),
        store.add("head", Init::linear(1, 24, 1, 5)).unwrap(),
        store.add("nodes", random(8, 40, 6)).unwrap(),
    ];
    let senders = idx(&(0..90).map(|j| (j * 7 % 40) as u32).collect::<Vec<_>>());
    let receivers = idx(&(0..90).map(|j| (j * 13 % 40) as u32).collect::<Vec<_>>());
    let graph = idx(&(0..90).map(|j| (j / 30) as u32).collect::<Vec<_>>());
    let edges = idx(&(0..90).collect::<Vec<_>>());
    let run = |fused: bool, relu: bool, through_nodes: bool| {
        let mut t = Tape::new(&store);
        let [we, wv, wd, wu, b, head, nodes] = ids.map(|id| t.param(id));
        let v = if through_nodes {
            t.scale(nodes, 1.0).unwrap()
        } else {
            nodes
        };
        let e = t.constant(random(6, 90, 7));
        let u = t.constant(random(3, 3, 8));
        let parts = [
            (we, e, edges.clone()),
            (wv, v, senders.clone()),
            (wd, v, receivers.clone()),
            (wu, u, graph.clone()),
        ];
        let out = if fused {
            if relu {
                t.linear_gather_add_relu(&parts, Some(b))
            } else {
                t.linear_gather_add(&parts, Some(b))
            }
        } else {
            let terms: Vec<_> = parts
                .iter()
                .map(|(w, x, index)| (t.matmul(*w, *x).unwrap(), index.clone()))
                .collect();
            if relu {
                t.gather_add_relu(&terms, Some(b))
            } else {
                t.gather_add(&terms, Some(b))
            }
        }
        .unwrap();
        let messages = t.segment_sum(out, receivers.clone(), 40).unwrap();
        let logits = t.linear(head, messages, None).unwrap();
        let scores = t.sum(logits).unwrap();
        let squared = t.square(v).unwrap();
        let norm = t.sum(squared).unwrap();
        let loss = t.add(scores, norm).unwrap();
        let value: Vec<u32> = t.value(out).iter().map(|x| x.to_bits()).collect();
        let grads = t.backward(loss).unwrap();
        let grads: Vec<Vec<u32>> = ids
            .iter()
            .map(|&id| grads.get(id).iter().map(|x| x.to_bits()).collect())
            .collect();
        (value, grads)
    };
    for relu in [false, true] {
        for through_nodes in [false, true] {
            let fused = run(true, relu, through_nodes);
            assert!(fused.1.iter().all(|g| g.iter().any(|&x| x != 0)));
            assert_eq!(
                fused,
                run(false, relu, through_nodes),
                "{relu} {through_nodes}"
            );
        }
    }
}

#[test]
fn gradients_are_bit_identical_across_runs() {
    let mut store = ParamStore::new();
    let ids = [
        store.add("w", Init::linear(32, 16, 1, 0)).unwrap(),
        store.add("b", Init::bias(32)).unwrap(),
        store.add("head", Init::linear(1, 32, 1, 1)).unwrap(),
    ];
    let first = composite_gradients(&store, &ids);
    let second = composite_gradients(&store, &ids);
    assert!(first.global_norm() > 0.0);
    for id in ids {
        let bits = |g: &Gradients| g.get(id).iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&first), bits(&second));
    }
}

/// A tape's outputs come from the buffers the tape before it on its thread left: a pass of
/// the same ops over the same shapes draws every output from them.
#[test]
fn a_tape_draws_its_outputs_from_the_buffers_the_one_before_left() {
    std::thread::spawn(|| {
        let store = ParamStore::new();
        let segment = idx(&(0..30).map(|j| j % 4).collect::<Vec<_>>());
        let pass = || {
            let mut t = Tape::new(&store);
            let x = t.constant(random(8, 30, 1));
            let y = t.relu(x).unwrap();
            let z = t.gather_cols(y, idx(&[3, 1, 4, 1, 5])).unwrap();
            let s = t.segment_sum(y, segment.clone(), 4).unwrap();
            [x, y, z, s].map(|v| t.value(v).as_ptr() as usize)
        };
        let first = pass();
        let second = pass();
        for output in &second[1..] {
            assert!(first.contains(output), "{second:?} from {first:?}");
        }
    })
    .join()
    .unwrap();
}

/// What the buffers of earlier tapes held never reaches a value or a gradient: after a tape
/// that left buffers full of NaN, large enough for every output and gradient, a pass gives
/// what it gives on a fresh thread, bit for bit; and [`Tape::release_buffers`] leaves a
/// thread as fresh.
#[test]
fn buffers_left_by_earlier_tapes_change_nothing() {
    let mut store = ParamStore::new();
    let ids = [
        store.add("w", Init::linear(32, 16, 1, 0)).unwrap(),
        store.add("b", Init::bias(32)).unwrap(),
        store.add("head", Init::linear(1, 32, 1, 1)).unwrap(),
    ];
    let bits = |g: &Gradients| {
        ids.iter()
            .flat_map(|&id| g.get(id).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let (fresh, after_nan, released) = std::thread::scope(|s| {
        let fresh = s.spawn(|| bits(&composite_gradients(&store, &ids)));
        let after_nan = s.spawn(|| {
            {
                let mut t = Tape::new(&store);
                for _ in 0..60 {
                    let c = t.constant(Matrix::from_element(32, 100, f32::NAN));
                    t.exp(c).unwrap();
                }
            }
            let after_nan = bits(&composite_gradients(&store, &ids));
            Tape::release_buffers();
            (after_nan, bits(&composite_gradients(&store, &ids)))
        });
        let (after_nan, released) = after_nan.join().unwrap();
        (fresh.join().unwrap(), after_nan, released)
    });
    assert_eq!(fresh, after_nan);
    assert_eq!(fresh, released);
}
