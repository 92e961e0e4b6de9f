//! The actor's curvature against finite differences, the critic's Hessian, the Newton critic's
//! step and the dense factorizations.

use super::*;
use rand::{RngExt, SeedableRng};

fn random(rng: &mut impl rand::Rng, r: usize, c: usize) -> DMatrix<Real> {
    DMatrix::from_fn(r, c, |_, _| rng.random_range(-1.0..1.0))
}

#[test]
fn curvature_is_the_jacobian_of_the_lagged_error() {
    // M̂ = I + Ĥ⁻¹ ½ ĝᵀ (2P) ĝ = I + R⁻¹BᵀPB for a quadratic critic: its eigenvalues, its
    // inverse (on a vector), and the Newton target = the greedy action.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for (n, m) in [(1usize, 1usize), (3, 1), (4, 2), (5, 3)] {
        let a = random(&mut rng, n, n);
        let b = random(&mut rng, n, m);
        let x = random(&mut rng, n, 1);
        let r0 = random(&mut rng, m, m);
        let r = &r0 * r0.transpose() + DMatrix::identity(m, m) * 0.3;
        let p0 = random(&mut rng, n, n) * 3.0;
        let p = &p0 * p0.transpose();
        let mut c = ActorCurvature::new(&r, &b, 1.0).unwrap();
        let hess: Vec<Real> = (0..n * n).map(|k| 2.0 * p[(k / n, k % n)]).collect();
        c.set_hessian(&hess);
        let r_inv = r.clone().try_inverse().unwrap();
        let mhat = DMatrix::identity(m, m) + &r_inv * b.transpose() * &p * &b;
        let mut want: Vec<Real> = mhat.complex_eigenvalues().iter().map(|z| z.re).collect();
        let mut got: Vec<Real> = c.eigenvalues().iter().map(|l| 1.0 + l).collect();
        want.sort_by(Real::total_cmp);
        got.sort_by(Real::total_cmp);
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g - w).abs() < 1e-10 * w.abs().max(1.0),
                "{got:?} vs {want:?}"
            );
        }
        assert!((c.step_scale() - 1.0 / want[m - 1]).abs() < 1e-10);
        // Newton target from u = −K x: the greedy action (R + BᵀPB)⁻¹BᵀPA x.
        let k = random(&mut rng, m, n);
        let u = -&k * &x;
        let xn = &a * &x + &b * &u;
        let y_star = -(&r_inv * b.transpose() * &p * &xn);
        let mut out = vec![0.0; m];
        c.newton_target(u.as_slice(), y_star.as_slice(), &mut out);
        let greedy =
            -((&r + b.transpose() * &p * &b).try_inverse().unwrap() * b.transpose() * &p * &a * &x);
        for i in 0..m {
            assert!(
                (out[i] - greedy[i]).abs() < 1e-9 * (1.0 + greedy.norm()),
                "{out:?} vs {greedy}"
            );
        }
    }
}

#[test]
fn a_bank_of_critics_and_single_output_actors_normalizes_as_one_network() {
    // The tracker's layout: per-channel critics whose values add, and one single-output
    // action network per input. Summing the critics' Hessians and forming the Newton target
    // from the vector of the bank's predictions gives the same weights as one critic with
    // the total value and one multi-output network.
    use crate::approx::{Basis, Quadratic};
    use crate::learning::regression::TargetRegression;
    let (n, m) = (3, 2);
    let q = Quadratic::new(n);
    let w1 = [2.0, 0.1, -0.2, 1.5, 0.3, 1.0];
    let w2 = [0.5, 0.0, 0.1, 0.7, -0.1, 2.0];
    let total: Vec<Real> = w1.iter().zip(&w2).map(|(a, b)| a + b).collect();
    let g = DMatrix::from_row_slice(n, m, &[0.3, 0.0, -0.5, 0.4, 0.2, 0.9]);
    let h = DMatrix::from_row_slice(m, m, &[1.0, 0.2, 0.2, 0.5]);
    let (mut bank_c, mut one_c) = (
        ActorCurvature::new(&h, &g, 1.0).unwrap(),
        ActorCurvature::new(&h, &g, 1.0).unwrap(),
    );
    let x = [0.4, -1.0, 0.7];
    let (mut hb, mut ho, mut h2) = (vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut hess = CriticHessian::new(n, q.len(), true);
    hess.eval(&q, &w1, &x, &mut hb);
    hess.eval(&q, &w2, &x, &mut h2);
    for (a, b) in hb.iter_mut().zip(&h2) {
        *a += b;
    }
    hess.eval(&q, &total, &x, &mut ho);
    bank_c.set_hessian(&hb);
    one_c.set_hessian(&ho);
    let init = [0.1, -0.3, 0.2, 0.4, -0.5, 0.6];
    let mut one = TargetRegression::new(init.to_vec(), m, 0.05).unwrap();
    let mut bank: Vec<TargetRegression> = (0..m)
        .map(|c| TargetRegression::new((0..n).map(|j| init[j * m + c]).collect(), 1, 0.05).unwrap())
        .collect();
    let phi = [1.0, -0.5, 2.0];
    let target = [0.3, -0.8];
    let (mut y, mut t) = (vec![0.0; m], vec![0.0; m]);
    one.predict(&phi, &mut y);
    one_c.newton_target(&y.clone(), &target, &mut t);
    one.update(&phi, &t);
    for c in 0..m {
        bank[c].predict(&phi, &mut y[c..=c]);
    }
    bank_c.newton_target(&y.clone(), &target, &mut t);
    for c in 0..m {
        bank[c].update(&phi, &t[c..=c]);
    }
    for c in 0..m {
        for j in 0..n {
            let (a, b) = (bank[c].weights()[j], one.weights()[j * m + c]);
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
    }
}

#[test]
fn critic_hessians_are_2p_for_quadratics_and_match_second_differences_otherwise() {
    use crate::approx::{Basis, GaussianRbf, Quadratic, Stacked};
    let n = 3;
    let q = Quadratic::new(n);
    let w: Vec<Real> = (0..q.len())
        .map(|j| ((j * 7 % 11) as Real - 5.0) / 3.0)
        .collect();
    let p = q.to_matrix(&w);
    let x = [0.3, -0.7, 1.1];
    let mut exact = vec![0.0; n * n];
    CriticHessian::new(n, q.len(), true).eval(&q, &w, &x, &mut exact);
    for k in 0..n * n {
        assert!(
            (exact[k] - 2.0 * p[k]).abs() < 1e-15,
            "{exact:?} vs 2·{p:?}"
        );
    }
    // The difference path on the same quadratic: the gradient is linear, so only rounding,
    // O(ε ‖∇Ĵ‖ / h) ≈ 1e-16 · 10 / 1e-4 ≈ 1e-11.
    let mut fd = vec![0.0; n * n];
    CriticHessian::new(n, q.len(), false).eval(&q, &w, &x, &mut fd);
    for k in 0..n * n {
        assert!((fd[k] - exact[k]).abs() < 1e-9, "{fd:?} vs {exact:?}");
    }
    // Quadratic + Gaussians against second differences of the value (an independent path:
    // no Jacobian), whose truncation O(h² ‖∇⁴Ĵ‖) at h = 1e-3 and rounding O(ε |Ĵ| / h²)
    // ≈ 1e-10 stay below 1e-5.
    let rbf = GaussianRbf::on_halton(27, &[-1.5; 3], &[1.5; 3], 0.8, true);
    let stacked = Stacked::new(vec![Box::new(Quadratic::new(n)), Box::new(rbf)]);
    let l = stacked.len();
    let w: Vec<Real> = (0..l).map(|j| ((j * 5 % 13) as Real - 6.0) / 4.0).collect();
    let value = |x: &[Real]| {
        let mut phi = vec![0.0; l];
        stacked.eval(x, &mut phi);
        phi.iter().zip(&w).map(|(a, b)| a * b).sum::<Real>()
    };
    let mut hess = vec![0.0; n * n];
    CriticHessian::new(n, l, false).eval(&stacked, &w, &x, &mut hess);
    let h = 1e-3;
    for i in 0..n {
        for j in 0..n {
            let at = |di: Real, dj: Real| {
                let mut y = x.to_vec();
                y[i] += di;
                y[j] += dj;
                value(&y)
            };
            let want = (at(h, h) - at(h, -h) - at(-h, h) + at(-h, -h)) / (4.0 * h * h);
            assert!(
                (hess[i * n + j] - want).abs() < 1e-5 * (1.0 + want.abs()),
                "H[{i}][{j}] = {} vs {want}",
                hess[i * n + j]
            );
        }
    }
}

#[test]
fn the_newton_critic_contracts_every_direction_by_its_own_factor() {
    // e = ŵ − ŵ*, ŵ* = −G⁻¹b: one step maps e to (I − α (G + I)⁻¹ G) e, so eigen-direction i
    // shrinks by 1 − α λ_i/(1 + λ_i) (checked against nalgebra's solve, to rounding), and
    // the incremental window sums agree with sums formed afresh after many pushes (more
    // than REFRESH, so a recomputation happened and later rank-one terms followed it).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (l, window) = (6, 9);
    let mut critic = NewtonCritic::new(l, window);
    let mut cols = Vec::new();
    for _ in 0..(NewtonCritic::REFRESH + 37) {
        let c: Vec<Real> = (0..l).map(|_| rng.random_range(-1.0..1.0)).collect();
        let r: Real = rng.random_range(0.0..2.0);
        critic.push(&c, r);
        cols.push((c, r));
    }
    let recent = &cols[cols.len() - window..];
    let g = recent.iter().fold(DMatrix::zeros(l, l), |acc, (c, _)| {
        let v = nalgebra::DVector::from_column_slice(c);
        acc + &v * v.transpose()
    });
    let b = recent
        .iter()
        .fold(nalgebra::DVector::zeros(l), |acc, (c, r)| {
            acc + nalgebra::DVector::from_column_slice(c) * *r
        });
    for k in 0..l * l {
        assert!((critic.gram[k] - g[(k / l, k % l)]).abs() < 1e-12);
    }
    let w_star = -g.clone().lu().solve(&b).unwrap();
    let w0: Vec<Real> = (0..l).map(|_| rng.random_range(-3.0..3.0)).collect();
    let mut w = w0.clone();
    let alpha = 0.9;
    critic.step(&mut w, alpha);
    let e0 = nalgebra::DVector::from_column_slice(&w0) - &w_star;
    let gi = &g + DMatrix::identity(l, l);
    let want = &e0 - alpha * gi.lu().solve(&(&g * &e0)).unwrap();
    let got = nalgebra::DVector::from_column_slice(&w) - &w_star;
    assert!(
        (&got - &want).norm() < 1e-10 * (1.0 + e0.norm()),
        "{got} vs {want}"
    );
    // The relative residual vanishes at the fixed point of a consistent window.
    let mut exact = NewtonCritic::new(2, 4);
    let truth = [0.5, -2.0];
    for c in [[1.0, 0.1], [0.2, -1.0], [0.7, 0.3]] {
        exact.push(&c, -(truth[0] * c[0] + truth[1] * c[1]));
    }
    assert!(exact.relative_residual(&truth) < 1e-15);
    assert!(exact.relative_residual(&[0.0, 0.0]) > 0.99);
}

#[test]
fn negative_curvature_is_clipped() {
    // A maximizing player (sign −1) with P > 0 has curvature ≤ 0: no normalization.
    let b = DMatrix::from_row_slice(2, 1, &[0.3, -0.5]);
    let mut c = ActorCurvature::new(&DMatrix::identity(1, 1), &b, -1.0).unwrap();
    c.set_hessian(&[4.0, 1.0, 1.0, 2.0]);
    assert!(c.eigenvalues()[0] < 0.0);
    assert!((c.step_scale() - 1.0).abs() < 1e-15);
    let mut v = [0.7];
    c.precondition(&mut v);
    assert!((v[0] - 0.7).abs() < 1e-15);
}

#[test]
fn positive_definiteness() {
    let mut a = [4.0, 1.0, 1.0, 2.0];
    assert!(is_positive_definite(&mut a, 2));
    let mut b = [1.0, 2.0, 2.0, 1.0];
    assert!(!is_positive_definite(&mut b, 2));
    let mut c = [1.0, 0.0, 0.0, 0.0];
    assert!(!is_positive_definite(&mut c, 2));
}

#[test]
fn jacobi_eigen_decomposes() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    for m in [1usize, 2, 3, 6] {
        let s0 = random(&mut rng, m, m);
        let s = &s0 + s0.transpose();
        let mut a: Vec<Real> = (0..m * m).map(|k| s[(k / m, k % m)]).collect();
        let (mut v, mut l) = (vec![0.0; m * m], vec![0.0; m]);
        symmetric_eigen(&mut a, &mut v, &mut l, m);
        let vm = DMatrix::from_row_slice(m, m, &v);
        let back = &vm * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(l)) * vm.transpose();
        assert!((back - &s).norm() < 1e-12 * s.norm().max(1.0));
    }
}

#[test]
fn the_shared_cholesky_is_nalgebras_to_the_bit_and_solves() {
    // The in-place factor must equal nalgebra's `Cholesky::new` exactly (same products in the
    // same order: the byte-identical outputs rest on it), on a column-major matrix and on the
    // row-major view of the regulator's slices; the solve must invert L Lᵀ to rounding
    // (κ ≤ ~1e2 here, so 1e-12 relative leaves four orders of margin over n ε κ).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for n in [1usize, 2, 3, 7, 15] {
        let a0 = random(&mut rng, n, n);
        let a = &a0 * a0.transpose() + DMatrix::identity(n, n) * 0.5;
        let want = a.clone().cholesky().unwrap().l();
        let mut col_major = a.clone();
        assert!(dense::cholesky_in_place(&mut col_major));
        let mut row_major: Vec<Real> = (0..n * n).map(|k| a[(k / n, k % n)]).collect();
        assert!(dense::cholesky_in_place(&mut dense::row_major_view(
            &mut row_major,
            n
        )));
        for i in 0..n {
            for j in 0..=i {
                assert_eq!(col_major[(i, j)].to_bits(), want[(i, j)].to_bits());
                assert_eq!(row_major[i * n + j].to_bits(), want[(i, j)].to_bits());
            }
        }
        let b = random(&mut rng, n, 3);
        let mut x = b.clone();
        dense::cholesky_solve(&col_major, &mut x);
        assert!((&a * &x - &b).norm() < 1e-12 * b.norm());
    }
}
