//! The least-squares law (TDADP-4): the exact Bellman weights from columns too small for the
//! gradient law.

use super::*;

#[test]
fn least_squares_recovers_the_exact_bellman_weights_from_tiny_columns() {
    // Columns of size 1e-3 (as at T = 1 ms) with costs r = −w*ᵀΔφ: the gradient law barely
    // moves (the +I of its normalizer dominates) while least squares solves the equations.
    let w_star = [2.0, -1.0, 0.5];
    let mut ls = Critic::new(vec![0.0; 3], 0.5, 30)
        .unwrap()
        .with_law(CriticLaw::LeastSquares {
            forgetting: 1.0,
            max_trace: 1e12,
            initial_covariance: 1e10,
        });
    let mut gd = Critic::new(vec![0.0; 3], 0.5, 30).unwrap();
    for k in 0..300 {
        let t = k as Real;
        let col = [
            1e-3 * t.sin(),
            1e-3 * (1.7 * t).cos(),
            1e-3 * (0.3 * t).sin(),
        ];
        let r = -dot(&w_star, &col);
        for c in [&mut ls, &mut gd] {
            c.push(&col, r);
            c.update();
        }
    }
    // The prior P(0) = p0·I biases RLS by a factor 1/(1 + p0·λ_min(ΣΔφΔφᵀ)); with
    // p0 = 1e10 and λ_min ≈ 1e-5 (300 columns of size 1e-3) that is ≈ 1e-5 relative.
    for i in 0..3 {
        assert!(
            (ls.weights()[i] - w_star[i]).abs() < 1e-4 * w_star[i].abs(),
            "{:?}",
            ls.weights()
        );
    }
    assert!(
        gd.norm() < 0.01 * 2.3,
        "the gradient law should stall here: {:?}",
        gd.weights()
    );
}
