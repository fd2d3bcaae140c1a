use std::sync::Arc;

use super::*;
use crate::nn::{Init, ParamStore, SplitMix64, Tape};

fn random(rows: usize, cols: usize, seed: u64) -> Matrix {
    Init::uniform(rows, cols, 1.0, &mut SplitMix64::new(seed))
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-5 * x.abs().max(y.abs()).max(1.0))
}

/// Weight shapes that take each way of computing a product: matrixmultiply's kernel, dot
/// products of (strided) rows, and axpy over a short depth.
const SHAPES: [(usize, usize); 8] = [
    (64, 64),
    (6, 6),
    (1, 64),
    (3, 40),
    (6, 4),
    (7, 9),
    (64, 3),
    (9, 0),
];

/// A product's column is the same, bit for bit, computed alone or among many (and added onto
/// an accumulator or not), and within rounding of the tape's product.
#[test]
fn a_products_columns_do_not_depend_on_the_column_count() {
    for (seed, (m, k)) in SHAPES.into_iter().enumerate() {
        let seed = seed as u64;
        let w = random(m, k, seed);
        let x = random(k, 37, seed + 100);
        let acc = random(m, 37, seed + 200);
        let mut ws = Workspace::new();
        let mut pass = ws.pass();
        let all = pass.matmul(&w, Value::Input(&x), None);
        let base = pass.matmul(&Matrix::identity(m, m), Value::Input(&acc), None);
        let added = pass.matmul(&w, Value::Input(&x), Some(base));
        let ws = pass.finish();
        let (all, added) = (ws.read(all).to_vec(), ws.read(added).to_vec());
        for j in [0, 5, 36] {
            let column = x.columns(j, 1).into_owned();
            let mut alone = Workspace::new();
            let mut pass = alone.pass();
            let one = pass.matmul(&w, Value::Input(&column), None);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(pass.finish().read(one)),
                bits(&all[j * m..(j + 1) * m]),
                "{m}x{k} column {j}"
            );
        }
        let mut store = ParamStore::new();
        let (wi, xi) = (store.add("w", w).unwrap(), store.add("x", x).unwrap());
        let mut tape = Tape::new(&store);
        let (wv, xv) = (tape.param(wi), tape.param(xi));
        let product = tape.matmul(wv, xv).unwrap();
        let expected = tape.value(product);
        assert!(close(&all, expected.as_slice()), "{m}x{k}");
        let sum = expected + &acc;
        assert!(close(&added, sum.as_slice()), "{m}x{k} accumulated");
    }
}

/// The gather, segment and softmax ops against the tape's, on the same operands.
#[test]
fn the_ops_compute_the_tapes() {
    let (r, n) = (6, 9);
    let mut store = ParamStore::new();
    let x = store.add("x", random(r, n, 1)).unwrap();
    let y = store.add("y", random(r, 4, 2)).unwrap();
    let b = store.add("b", random(r, 1, 3)).unwrap();
    let row = store.add("row", random(1, n, 4)).unwrap();
    let index: [u32; 9] = [3, 0, 0, 2, 1, 3, 3, 0, 2];
    let segment: [u32; 9] = [0, 0, 1, 1, 1, 3, 3, 3, 3];
    let mut tape = Tape::new(&store);
    let (xv, yv, bv, rowv) = (tape.param(x), tape.param(y), tape.param(b), tape.param(row));
    let identity: Arc<[u32]> = (0..n as u32).collect();
    let terms = [(xv, identity), (yv, Arc::from(index))];
    let relu = tape.gather_add_relu(&terms, Some(bv)).unwrap();
    let pre = tape.gather_add(&terms, Some(bv)).unwrap();
    let tanh = tape.tanh(pre).unwrap();
    let sums = tape.segment_sum(xv, segment.into(), 5).unwrap();
    let means = tape.segment_mean(xv, segment.into(), 5).unwrap();
    let gathered = tape.gather_cols(yv, index.into()).unwrap();
    let placed = tape.segment_sum(gathered, segment.into(), 5).unwrap();
    let runs = tape.gather_cols(xv, Arc::from([2, 3, 6, 7])).unwrap();
    let run_means = tape.segment_mean(runs, Arc::from([0, 0, 1, 1]), 2).unwrap();
    let softmax = tape.segment_log_softmax(rowv, segment.into(), 5).unwrap();

    let mut ws = Workspace::new();
    let mut pass = ws.pass();
    let (xm, ym, bm, rowm) = (
        store.value(x),
        store.value(y),
        store.value(b),
        store.value(row),
    );
    let copy = |pass: &mut Pass<'_>| pass.matmul(&Matrix::identity(r, r), Value::Input(xm), None);
    let gather = [Some((Value::Input(ym), &index[..]))];
    let acc = copy(&mut pass);
    let inferred_relu = pass.gather_add(acc, gather, bm, Nonlinearity::Relu);
    let acc = copy(&mut pass);
    let inferred_tanh = pass.gather_add(acc, gather, bm, Nonlinearity::Tanh);
    let inferred_sums = pass.segment_sum(Value::Input(xm), None, &segment, 5);
    let inferred_means = pass.segment_mean(Value::Input(xm), &segment, 5);
    let inferred_placed = pass.segment_sum(Value::Input(ym), Some(&index), &segment, 5);
    let inferred_runs = pass.run_means(Value::Input(xm), &[2, 6], 2);
    let first_row = pass.matmul(&Matrix::identity(1, 1), Value::Input(rowm), None);
    let inferred_softmax = pass.segment_log_softmax(first_row, &segment, 5);
    let ws = pass.finish();
    for (what, tape_out, out) in [
        ("gather_add relu", relu, inferred_relu),
        ("gather_add tanh", tanh, inferred_tanh),
        ("segment_sum", sums, inferred_sums),
        ("segment_mean", means, inferred_means),
        ("gathered segment_sum", placed, inferred_placed),
        ("run_means", run_means, inferred_runs),
        ("segment_log_softmax", softmax, inferred_softmax),
    ] {
        let expected = tape.value(tape_out);
        assert_eq!((out.rows, out.cols), expected.shape(), "{what}");
        assert!(close(ws.read(out), expected.as_slice()), "{what}");
    }
}

/// Once a pass has run, a pass of the same ops over operands no larger writes into the same
/// buffers (it allocates nothing), and what a buffer held before changes nothing.
#[test]
fn a_warm_workspace_allocates_nothing_and_remembers_nothing() {
    let w = random(16, 8, 1);
    let b = random(16, 1, 2);
    let segment: Vec<u32> = (0..40).map(|j| j / 10).collect();
    let run = |ws: &mut Workspace, cols: usize| {
        let x = random(8, cols, 3 + cols as u64);
        let mut pass = ws.pass();
        let h = pass.matmul(&w, Value::Input(&x), None);
        let h = pass.gather_add(h, [], &b, Nonlinearity::Relu);
        let means = pass.segment_mean(h.into(), &segment[..cols], 4);
        pass.finish().read(means).to_vec()
    };
    let mut ws = Workspace::new();
    run(&mut ws, 40);
    let pointers = |ws: &Workspace| ws.buffers.iter().map(|b| b.as_ptr()).collect::<Vec<_>>();
    let warm = pointers(&ws);
    let small = run(&mut ws, 25);
    assert_eq!(pointers(&ws), warm);
    assert_eq!(small, run(&mut Workspace::new(), 25));
    run(&mut ws, 40);
    assert_eq!(pointers(&ws), warm);
}
