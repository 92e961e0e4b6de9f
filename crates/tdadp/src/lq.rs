//! Linear-quadratic reference solutions: the discrete algebraic Riccati equation (DARE) of the
//! LQR and of the LQ zero-sum game (the sanity cases of `docs/method.md` §3), solved by
//! iterating the Riccati difference equation to convergence (value iteration).
//!
//! The learners never use these; they serve the initial-policy recipe of the tracker, the
//! game-existence check on P0, reports, and tests.

use crate::Real;
use nalgebra::DMatrix;

/// Why a Riccati iteration gave no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// The iteration did not settle within the iteration budget (not stabilizable/detectable,
    /// or an ill-posed game).
    #[error("the Riccati iteration did not converge in {0} iterations")]
    NoConvergence(usize),
    /// A matrix to invert became singular or the game's `γ²I − EᵀPE` lost definiteness.
    #[error("the Riccati iteration met a singular or indefinite block: {0}")]
    Breakdown(&'static str),
}

/// The LQR solution: `P` of the DARE and the gain `K` with `u = −K x`.
#[derive(Debug, Clone, PartialEq)]
pub struct LqSolution {
    /// The value matrix: J*(x) = xᵀ P x.
    pub p: DMatrix<Real>,
    /// The control gain: u* = −K x.
    pub k: DMatrix<Real>,
    /// The disturbance gain of a game: d* = −K_d x (empty for the LQR).
    pub k_d: DMatrix<Real>,
}

const MAX_ITER: usize = 1_000_000;

/// Iterations without a new smallest step ‖P(k+1) − P(k)‖ after which an iteration is taken
/// to be stuck at the rounding level (an ill-conditioned model whose step never falls to the
/// convergence tolerance) or growing without bound, and given up: a converging iteration
/// makes a new smallest step almost every time.
const STALL_ITER: usize = 10_000;

/// Watches the step sizes of a Riccati iteration for [`STALL_ITER`].
struct Stall {
    best: Real,
    since: usize,
}

impl Stall {
    fn new() -> Self {
        Stall {
            best: Real::INFINITY,
            since: 0,
        }
    }

    /// Records one step; true once the iteration has stalled.
    fn stalled(&mut self, a: &DMatrix<Real>, b: &DMatrix<Real>) -> bool {
        let step = (a - b).norm();
        if step < self.best {
            self.best = step;
            self.since = 0;
        } else {
            self.since += 1;
        }
        self.since > STALL_ITER
    }
}

fn converged(a: &DMatrix<Real>, b: &DMatrix<Real>) -> bool {
    (a - b).norm() <= 1e-13 * (1.0 + b.norm())
}

/// `P = Q + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA`, `K = (R + BᵀPB)⁻¹ BᵀPA`.
pub fn dare(
    a: &DMatrix<Real>,
    b: &DMatrix<Real>,
    q: &DMatrix<Real>,
    r: &DMatrix<Real>,
) -> Result<LqSolution, RiccatiError> {
    let mut p = q.clone();
    let mut stall = Stall::new();
    for i in 0..MAX_ITER {
        let s = r + b.transpose() * &p * b;
        let s_inv = s.try_inverse().ok_or(RiccatiError::Breakdown("R + BᵀPB"))?;
        let bpa = b.transpose() * &p * a;
        let next = q + a.transpose() * &p * a - bpa.transpose() * &s_inv * &bpa;
        let next = 0.5 * (&next + next.transpose());
        if !next.iter().all(|v| v.is_finite()) {
            return Err(RiccatiError::NoConvergence(MAX_ITER));
        }
        if converged(&next, &p) {
            let k = (r + b.transpose() * &next * b)
                .try_inverse()
                .ok_or(RiccatiError::Breakdown("R + BᵀPB"))?
                * b.transpose()
                * &next
                * a;
            return Ok(LqSolution {
                p: next,
                k,
                k_d: DMatrix::zeros(0, a.ncols()),
            });
        }
        if stall.stalled(&next, &p) {
            return Err(RiccatiError::NoConvergence(i + 1));
        }
        p = next;
    }
    Err(RiccatiError::NoConvergence(MAX_ITER))
}

/// The LQ zero-sum game `x⁺ = Ax + Bu + Ed`, cost `xᵀQx + uᵀRu − γ² dᵀd` (docs/method.md §3): `P` of the
/// game Riccati equation and the saddle-point gains `u = −K x`, `d = −K_d x`. Fails when
/// `γ² I − EᵀPE` is not positive definite along the iteration (no saddle point: γ too small).
pub fn game_dare(
    a: &DMatrix<Real>,
    b: &DMatrix<Real>,
    e: &DMatrix<Real>,
    q: &DMatrix<Real>,
    r: &DMatrix<Real>,
    gamma2: Real,
) -> Result<LqSolution, RiccatiError> {
    let (m, md) = (b.ncols(), e.ncols());
    let mut bd = DMatrix::zeros(a.nrows(), m + md);
    bd.columns_mut(0, m).copy_from(b);
    bd.columns_mut(m, md).copy_from(e);
    let mut rd = DMatrix::zeros(m + md, m + md);
    rd.view_mut((0, 0), (m, m)).copy_from(r);
    for i in 0..md {
        rd[(m + i, m + i)] = -gamma2;
    }
    let mut p = q.clone();
    let gains = |p: &DMatrix<Real>| -> Result<DMatrix<Real>, RiccatiError> {
        let ete = gamma2 * DMatrix::identity(md, md) - e.transpose() * p * e;
        if ete.clone().cholesky().is_none() {
            return Err(RiccatiError::Breakdown(
                "γ²I − EᵀPE is not positive definite",
            ));
        }
        let s = &rd + bd.transpose() * p * &bd;
        let s_inv = s
            .try_inverse()
            .ok_or(RiccatiError::Breakdown("the game's block matrix"))?;
        Ok(s_inv * bd.transpose() * p * a)
    };
    let mut stall = Stall::new();
    for i in 0..MAX_ITER {
        let kk = gains(&p)?;
        let bpa = bd.transpose() * &p * a;
        let next = q + a.transpose() * &p * a - bpa.transpose() * &kk;
        let next = 0.5 * (&next + next.transpose());
        if !next.iter().all(|v| v.is_finite()) {
            return Err(RiccatiError::NoConvergence(MAX_ITER));
        }
        if converged(&next, &p) {
            let kk = gains(&next)?;
            return Ok(LqSolution {
                p: next,
                k: kk.rows(0, m).into_owned(),
                k_d: kk.rows(m, md).into_owned(),
            });
        }
        if stall.stalled(&next, &p) {
            return Err(RiccatiError::NoConvergence(i + 1));
        }
        p = next;
    }
    Err(RiccatiError::NoConvergence(MAX_ITER))
}

/// Spectral radius of a square matrix.
pub fn spectral_radius(m: &DMatrix<Real>) -> Real {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, Real::max)
}

/// The solution P of the discrete Lyapunov equation `P = Aᵀ P A + Q` for a Schur-stable A, by
/// doubling (Smith's method): `P = Σ_k (Aᵀ)^k Q A^k`, summed 2^j terms at a time.
pub fn lyapunov(a: &DMatrix<Real>, q: &DMatrix<Real>) -> Result<DMatrix<Real>, RiccatiError> {
    let mut p = q.clone();
    let mut ak = a.clone();
    for _ in 0..64 {
        let next = &p + ak.transpose() * &p * &ak;
        ak = &ak * &ak;
        if !next.iter().all(|v| v.is_finite()) {
            return Err(RiccatiError::NoConvergence(64));
        }
        if converged(&next, &p) {
            return Ok(next);
        }
        p = next;
    }
    Err(RiccatiError::NoConvergence(64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_dare_matches_its_closed_form() {
        // x⁺ = a x + b u, q, r: p solves b² p² − (a² − 1) r p ... the quadratic
        // b² p² + (r (1 − a²) − q b²) p − q r = 0, positive root.
        let (a, b, q, r): (Real, Real, Real, Real) = (1.2, 0.5, 2.0, 0.3);
        let (qa, qb, qc) = (b * b, r * (1.0 - a * a) - q * b * b, -q * r);
        let p = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let s = dare(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, r),
        )
        .unwrap();
        assert!((s.p[(0, 0)] - p).abs() < 1e-10 * p);
        assert!((s.k[(0, 0)] - b * p * a / (r + b * b * p)).abs() < 1e-10);
    }

    #[test]
    fn lyapunov_solves_its_equation() {
        let a = DMatrix::from_row_slice(2, 2, &[0.99, 0.01, -0.02, 0.98]);
        let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 0.5]);
        let p = lyapunov(&a, &q).unwrap();
        let residual = &p - (a.transpose() * &p * &a + &q);
        // P has norm ≈ 1/(1 − ρ²) ≈ 40; rounding of 64 doublings stays near 1e-13 relative.
        assert!(residual.norm() < 1e-10 * p.norm(), "{residual}");
    }

    #[test]
    fn game_with_large_gamma_tends_to_the_lqr() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 0.1]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        let lqr = dare(&a, &b, &q, &r).unwrap();
        let game = game_dare(&a, &b, &DMatrix::identity(2, 2), &q, &r, 1e9).unwrap();
        assert!((&game.p - &lqr.p).norm() < 1e-4 * lqr.p.norm());
        // A small γ² gives no saddle point.
        assert!(game_dare(&a, &b, &DMatrix::identity(2, 2), &q, &r, 1.0).is_err());
    }

    #[test]
    fn a_riccati_iteration_stuck_at_rounding_noise_gives_up_quickly() {
        // An uncontrollable unit mode: P grows by q every step and never settles (the step
        // size stays 1 forever). Without the stall guard this ran the full 1e6 iterations.
        let a = DMatrix::identity(1, 1);
        let b = DMatrix::zeros(1, 1);
        let q = DMatrix::identity(1, 1);
        let r = DMatrix::identity(1, 1);
        let start = std::time::Instant::now();
        match dare(&a, &b, &q, &r) {
            Err(RiccatiError::NoConvergence(n)) => assert!(n <= 2 * STALL_ITER, "{n}"),
            other => panic!("{other:?}"),
        }
        match game_dare(&a, &b, &DMatrix::identity(1, 1), &q, &r, 1e30) {
            Err(RiccatiError::NoConvergence(n)) => assert!(n <= 2 * STALL_ITER, "{n}"),
            other => panic!("{other:?}"),
        }
        assert!(start.elapsed().as_secs_f64() < 5.0);
    }
}
