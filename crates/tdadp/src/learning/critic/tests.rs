//! The gradient law eq. (22): the incremental window sums and the fused step against the direct
//! computation and the literal eq. (22), the smallest eigenvalue against nalgebra.

use super::*;
use rand::{RngExt, SeedableRng};

#[test]
fn incremental_window_sums_equal_the_direct_computation() {
    // Many pushes through a short window (evictions), across a refresh boundary.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut c = Critic::new(vec![0.1; 6], 0.5, 17).unwrap();
    for k in 0..(Critic::REFRESH + 1000) {
        let col: Vec<Real> = (0..6).map(|_| rng.random_range(-2.0..2.0)).collect();
        c.push(&col, rng.random_range(0.0..5.0));
        if k % 97 == 0 {
            let (g, b) = c.window_sums();
            let (gd, bd) = c.window_sums_direct();
            // Each sum has 17 terms of size ≤ 25; rounding of adding and removing up to
            // 4096 terms of that size stays below 4096 · 25 · 2.2e-16 ≈ 2.3e-11.
            for (x, y) in g.iter().zip(&gd).chain(b.iter().zip(&bd)) {
                assert!((x - y).abs() < 1e-10, "{x} vs {y}");
            }
        }
    }
}

#[test]
fn fused_window_step_matches_the_literal_eq_22() {
    // The fast path (pending rank-two update fused with G ŵ and ‖G‖_F, rows padded to
    // vector batches, L = 13 not a multiple of the batch) against eq. (22) evaluated from
    // the stored columns, over window fills, evictions, a refresh and a cleared window,
    // with updates skipped now and then (a pending update applied on its own).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let initial: Vec<Real> = (0..13).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut fast = Critic::new(initial.clone(), 0.3, 9).unwrap();
    let mut literal = Critic::new(initial, 0.3, 9)
        .unwrap()
        .with_reference_arithmetic(true);
    for k in 0..(Critic::REFRESH + 500) {
        if k == 3000 {
            fast.clear_window();
            literal.clear_window();
        }
        let col: Vec<Real> = (0..13).map(|_| rng.random_range(-0.5..0.5)).collect();
        let cost = rng.random_range(0.0..1.0);
        for c in [&mut fast, &mut literal] {
            c.push(&col, cost);
            if k % 7 != 3 {
                c.update();
            }
        }
    }
    // Both are contractions of the same iteration (α/‖G + I‖ < 1); rounding differences of
    // a few ulps per step stay at that level: 1e-12 of weights of size ≤ 1 leaves room
    // for about 10⁴ ulps.
    for (a, b) in fast.weights().iter().zip(literal.weights()) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

#[test]
fn jacobi_smallest_eigenvalue_matches_nalgebra() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for l in [1usize, 2, 5, 33] {
        let b = nalgebra::DMatrix::<Real>::from_fn(l, l + 3, |_, _| rng.random_range(-1.0..1.0));
        let g = &b * b.transpose();
        let want = g
            .symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(Real::INFINITY, Real::min);
        let mut a: Vec<Real> = g.transpose().iter().copied().collect();
        let got = symmetric_min_eigenvalue(&mut a, l);
        // Jacobi is backward stable: errors of a few ulps of ‖G‖ ≈ l.
        assert!(
            (got - want).abs() < 1e-12 * g.norm(),
            "l = {l}: {got} vs {want}"
        );
    }
}

#[test]
fn update_is_the_normalized_gradient_of_eq_22() {
    // Compare against ΔΦ E_Jᵀ computed column by column.
    let mut c = Critic::new(vec![0.3, -0.2], 0.7, 3).unwrap();
    let cols = [[1.0, 0.5], [-0.4, 2.0], [0.3, 0.3]];
    let costs = [1.0, 0.2, 0.5];
    for (col, r) in cols.iter().zip(costs) {
        c.push(col, r);
    }
    let w0 = c.weights().to_vec();
    let mut grad = [0.0; 2];
    let mut gram = [[0.0; 2]; 2];
    for (col, r) in cols.iter().zip(costs) {
        let e = w0[0] * col[0] + w0[1] * col[1] + r;
        grad[0] += col[0] * e;
        grad[1] += col[1] * e;
        for i in 0..2 {
            for j in 0..2 {
                gram[i][j] += col[i] * col[j];
            }
        }
    }
    let norm =
        ((gram[0][0] + 1.0).powi(2) + gram[0][1].powi(2) * 2.0 + (gram[1][1] + 1.0).powi(2)).sqrt();
    c.update();
    for i in 0..2 {
        assert!((c.weights()[i] - (w0[i] - 0.7 * grad[i] / norm)).abs() < 1e-14);
    }
}
