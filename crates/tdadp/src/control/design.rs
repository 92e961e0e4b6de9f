//! Design helpers for controllers built on a nominal model: the operating point of a
//! reference, fitting a function onto a basis, and the per-channel value shares of an LQ loop.
//! They run once, when a controller is built (never in the loop).

use crate::Real;
use crate::approx::{Basis, halton_points};
use crate::lq::{self, RiccatiError};
use crate::reference::Reference;
use nalgebra::{DMatrix, DVector};

/// The mean of ξ_d over a run of `steps` steps, sampled every 100 steps: the operating point a
/// design linearizes at.
pub fn mean_desired(reference: &dyn Reference, steps: usize, n: usize) -> Vec<Real> {
    let mut mean = vec![0.0; n];
    let mut xd = vec![0.0; n];
    let samples = (steps / 100).max(1);
    for j in 0..samples {
        reference.desired(j * 100, &mut xd);
        for (m, x) in mean.iter_mut().zip(&xd) {
            *m += x / samples as Real;
        }
    }
    mean
}

/// Least-squares weights w with `wᵀφ(x) ≈ f(x)` over `points` Halton points of the box
/// `[lo, hi]` (ridge 1e-10 · trace for the null directions of a basis; zeros if the normal
/// equations cannot be solved).
pub fn fit(
    basis: &dyn Basis,
    lo: &[Real],
    hi: &[Real],
    points: usize,
    f: &dyn Fn(&[Real]) -> Real,
) -> Vec<Real> {
    let n = lo.len();
    let l = basis.len();
    let pts = halton_points(points, lo, hi);
    let mut ata = DMatrix::<Real>::zeros(l, l);
    let mut atb = DVector::<Real>::zeros(l);
    let mut phi = vec![0.0; l];
    for x in pts.chunks_exact(n) {
        basis.eval(x, &mut phi);
        let y = f(x);
        for i in 0..l {
            atb[i] += phi[i] * y;
            for j in 0..l {
                ata[(i, j)] += phi[i] * phi[j];
            }
        }
    }
    let ridge = 1e-10 * ata.trace().max(1e-300);
    for i in 0..l {
        ata[(i, i)] += ridge;
    }
    ata.cholesky()
        .map(|ch| ch.solve(&atb).iter().copied().collect())
        .unwrap_or_else(|| vec![0.0; l])
}

/// The value shares of the loop `x⁺ = (A − G K) x` under a diagonal cost: P_i solves the
/// Lyapunov equation of the closed loop with channel i's own cost `q_ii e_i² + r_ii u_i²`
/// (u = −K e), so that Σ_i P_i is the loop's value matrix. For a per-channel critic bank.
pub fn value_shares(
    a: &DMatrix<Real>,
    g: &DMatrix<Real>,
    q: &DMatrix<Real>,
    r: &DMatrix<Real>,
    k: &DMatrix<Real>,
) -> Result<Vec<DMatrix<Real>>, RiccatiError> {
    let a_cl = a - g * k;
    (0..q.nrows())
        .map(|i| {
            let ki = k.row(i).into_owned();
            let mut qi = ki.transpose() * r[(i, i)] * &ki;
            qi[(i, i)] += q[(i, i)];
            lq::lyapunov(&a_cl, &qi)
        })
        .collect()
}

/// The largest ‖φ(z)‖² over 2000 Halton points of the box `[lo, hi]`.
pub fn max_square_norm(basis: &dyn Basis, lo: &[Real], hi: &[Real]) -> Real {
    let n = lo.len();
    let pts = halton_points(2000, lo, hi);
    let mut phi = vec![0.0; basis.len()];
    pts.chunks_exact(n)
        .map(|z| {
            basis.eval(z, &mut phi);
            phi.iter().map(|p| p * p).sum::<Real>()
        })
        .fold(0.0, Real::max)
}
