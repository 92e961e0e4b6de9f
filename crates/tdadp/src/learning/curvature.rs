//! Curvature normalization of the regulator's learning steps (docs/method.md §3, "the actor's
//! step" and "the critic's step"): the lagged actor regression ([`ActorCurvature`]) and the
//! critic's windowed Bellman step ([`NewtonCritic`]).
//!
//! The action law eq. (28) moves the output `u = Ŵᵀφ(x(k−1))` toward `y* = −½ Ĥ⁻¹ ĝᵀ ∇Ĵ(x(k))`,
//! but with the lagged timing (RESOLVED-7.12) the measured `x(k) = f + ĝ u` itself depends on
//! u. The regression error `e(u) = u − y*(f + ĝ u)` therefore has the Jacobian
//!
//! ```text
//! M̂ = ∂e/∂u = I + Ĥ⁻¹ N,     N = ½ ĝᵀ ∇²Ĵ(x(k)) ĝ       (m × m)
//! ```
//!
//! and one step of the law multiplies the output error along φ by `1 − α s M̂`, with
//! `s = φᵀφ / (1 + φᵀφ) < 1`. `M̂ = L⁻ᵀ (I + H̃) Lᵀ` with `Ĥ = L Lᵀ` and the symmetric
//! `H̃ = L⁻¹ N L⁻ᵀ`, so its eigenvalues are `1 + λ_i(H̃)`, real. The step is a contraction iff
//! `α s (1 + λ_i) ∈ (0, 2)` for every i: with a plain rate α this fails once the critic's
//! curvature along ĝ exceeds about 2/α (at α = 0.05, λ_max ≈ 39). Two normalizations restore
//! it whatever the curvature (both leave the fixed point `e = 0` where it is):
//!
//! - [`ActorNormalization::Curvature`]: the rate divided by `1 + λ⁺_max`
//!   ([`ActorCurvature::step_scale`]), λ⁺ = max(λ, 0): the factors `1 − α s (1+λ_i)/(1+λ⁺_max)`
//!   lie in `[1 − α, 1)`;
//! - [`ActorNormalization::Newton`]: the error premultiplied by `M̂₊⁻¹`, the Jacobian with the
//!   negative curvature clipped ([`ActorCurvature::newton_target`]): every direction contracts
//!   by `1 − α s`. Equivalently the target becomes `u + M̂₊⁻¹ (y* − u)`, one Newton step on the
//!   implicit stationarity condition `u = y*(f + ĝ u)` of eq. (15); for a quadratic critic on a
//!   linear plant that is exactly the greedy action `(R + BᵀP̂B)⁻¹BᵀP̂A x(k−1)`.
//!
//! The curvature is taken from the critic's Hessian at the target point, `∇²Ĵ(x(k)) =
//! Σ_j ŵ_j ∇²φ_j(x(k))` ([`CriticHessian`]): exact (and constant) for a quadratic critic, the
//! local curvature (central differences of the analytic gradient) for bases with Gaussians.
//!
//! A **bank of critics** whose values add (the tracker's per-channel critics, `Ĵ_e = Σ_i Ĵ_e,i`,
//! whose total gradient builds the action target) has the Hessian `Σ_i ∇²Ĵ_e,i`: sum the
//! channels' Hessians into one buffer, then call [`ActorCurvature::set_hessian`] once. A **bank
//! of single-output action networks** (one per input channel, each with its own basis) sees
//! the output map `I − α S M̂` with `S = diag(s_c)`; `S^{1/2} M̂ S^{1/2}` has the same bound, so the
//! common scale `1/(1 + λ⁺_max)` for every channel, or the Newton target formed from the vector
//! of all channels' predictions, normalizes the bank as it does one network.
//!
//! For the maximizing player (the resistance network, target `+½ Q0⁻¹ Eᵀ∇Ĵ`) the sign of N
//! flips ([`ActorCurvature::new`] with `sign = −1`): its curvature is ≤ 0 where the game has a
//! saddle point and the clipped normalization leaves it unchanged.

use crate::Real;
use nalgebra::DMatrix;

pub(crate) mod dense;
mod hessian;
mod newton_critic;
#[cfg(test)]
mod tests;

pub use dense::is_positive_definite;
pub use hessian::CriticHessian;
pub use newton_critic::NewtonCritic;

use dense::symmetric_eigen;

/// How the actor's step is normalized by the critic's curvature (`controller.actor_normalization`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ActorNormalization {
    /// The plain law eq. (28): stable only while α (1 + λ_max) < 2.
    #[serde(rename = "none")]
    None,
    /// The rate divided by `1 + λ⁺_max(Ĥ⁻¹ N)`.
    #[serde(rename = "curvature")]
    Curvature,
    /// The error premultiplied by `(I + Ĥ⁻¹ N)₊⁻¹` (a Newton step on the implicit target).
    #[serde(rename = "newton")]
    Newton,
}

/// The curvature `M̂ = I + σ Ĥ⁻¹ ½ ĝᵀ ∇²Ĵ ĝ` of the lagged regression toward a gradient target,
/// with preallocated buffers (nothing allocates after [`ActorCurvature::new`]).
#[derive(Debug, Clone)]
pub struct ActorCurvature {
    n: usize,
    m: usize,
    /// L with Ĥ = L Lᵀ (row-major m × m, lower triangular).
    chol: Vec<Real>,
    /// G̃ = ĝ L⁻ᵀ (row-major n × m).
    g_tilde: Vec<Real>,
    sign: Real,
    /// ∇²Ĵ G̃ (n × m).
    work: Vec<Real>,
    /// H̃ (m × m), overwritten by the eigen-decomposition.
    h_tilde: Vec<Real>,
    /// Eigenvectors of H̃ (columns, row-major m × m) and eigenvalues.
    vectors: Vec<Real>,
    values: Vec<Real>,
    v1: Vec<Real>,
    v2: Vec<Real>,
}

impl ActorCurvature {
    /// For the target `−½ Ĥ⁻¹ ĝᵀ ∇Ĵ` (`sign = 1`, the minimizing actor) or `+½ Ĥ⁻¹ ĝᵀ ∇Ĵ`
    /// (`sign = −1`, a maximizing player with Ĥ = Q0); ĝ is n × m. None unless Ĥ (m × m) is
    /// symmetric positive definite. Until [`ActorCurvature::set_hessian`] is called the
    /// curvature is 0.
    pub fn new(h: &DMatrix<Real>, g: &DMatrix<Real>, sign: Real) -> Option<Self> {
        let (n, m) = (g.nrows(), g.ncols());
        if (h.nrows(), h.ncols()) != (m, m) {
            return None;
        }
        let l = h.clone().cholesky()?.l();
        let l_inv = l.clone().try_inverse()?;
        let g_tilde = g * l_inv.transpose();
        let row_major = |a: &DMatrix<Real>| -> Vec<Real> {
            (0..a.nrows())
                .flat_map(|i| (0..a.ncols()).map(move |j| a[(i, j)]))
                .collect()
        };
        let mut c = ActorCurvature {
            n,
            m,
            chol: row_major(&l),
            g_tilde: row_major(&g_tilde),
            sign,
            work: vec![0.0; n * m],
            h_tilde: vec![0.0; m * m],
            vectors: vec![0.0; m * m],
            values: vec![0.0; m],
            v1: vec![0.0; m],
            v2: vec![0.0; m],
        };
        for i in 0..m {
            c.vectors[i * m + i] = 1.0;
        }
        Some(c)
    }

    /// Number of outputs m.
    pub fn outputs(&self) -> usize {
        self.m
    }

    /// Sets the curvature from the critic's Hessian `∇²Ĵ` at the target point (row-major
    /// n × n; symmetric): `H̃ = σ ½ G̃ᵀ ∇²Ĵ G̃` and its eigen-decomposition. O(n²m + m³).
    pub fn set_hessian(&mut self, hessian: &[Real]) {
        let (n, m) = (self.n, self.m);
        for i in 0..n {
            for c in 0..m {
                self.work[i * m + c] = (0..n)
                    .map(|j| hessian[i * n + j] * self.g_tilde[j * m + c])
                    .sum();
            }
        }
        for a in 0..m {
            for b in 0..m {
                self.h_tilde[a * m + b] = 0.5
                    * self.sign
                    * (0..n)
                        .map(|i| self.g_tilde[i * m + a] * self.work[i * m + b])
                        .sum::<Real>();
            }
        }
        for a in 0..m {
            for b in 0..a {
                let s = 0.5 * (self.h_tilde[a * m + b] + self.h_tilde[b * m + a]);
                self.h_tilde[a * m + b] = s;
                self.h_tilde[b * m + a] = s;
            }
        }
        symmetric_eigen(&mut self.h_tilde, &mut self.vectors, &mut self.values, m);
    }

    /// The eigenvalues of H̃, which are those of `σ Ĥ⁻¹ N` (M̂'s are 1 + these).
    pub fn eigenvalues(&self) -> &[Real] {
        &self.values
    }

    /// `λ⁺_max = max(0, λ_max(Ĥ⁻¹ N))`; the largest eigenvalue of M̂₊ is `1 + λ⁺_max`.
    pub fn lambda_max(&self) -> Real {
        self.values.iter().copied().fold(0.0, Real::max)
    }

    /// `1 / (1 + λ⁺_max)`: the factor of the rate that keeps every direction of the lagged
    /// regression contracting (factors in `[1 − α, 1)`).
    pub fn step_scale(&self) -> Real {
        1.0 / (1.0 + self.lambda_max())
    }

    /// `v ← M̂₊⁻¹ v` with `M̂₊ = L⁻ᵀ (I + H̃₊) Lᵀ` (negative curvature clipped to 0, so
    /// `‖Lᵀ M̂₊⁻¹ v‖ ≤ ‖Lᵀ v‖`).
    pub fn precondition(&mut self, v: &mut [Real]) {
        let m = self.m;
        let l = &self.chol;
        // v1 = Lᵀ v.
        for i in 0..m {
            self.v1[i] = (i..m).map(|j| l[j * m + i] * v[j]).sum();
        }
        // v2 = (I + Λ₊)⁻¹ Vᵀ v1.
        for a in 0..m {
            let p: Real = (0..m).map(|i| self.vectors[i * m + a] * self.v1[i]).sum();
            self.v2[a] = p / (1.0 + self.values[a].max(0.0));
        }
        // v1 = V v2.
        for i in 0..m {
            self.v1[i] = (0..m).map(|a| self.vectors[i * m + a] * self.v2[a]).sum();
        }
        // Solve Lᵀ v = v1 (back substitution).
        for i in (0..m).rev() {
            let s: Real = ((i + 1)..m).map(|j| l[j * m + i] * v[j]).sum();
            v[i] = (self.v1[i] - s) / l[i * m + i];
        }
    }

    /// The Newton target `ŷ + M̂₊⁻¹ (y* − ŷ)` from the current prediction ŷ and the gradient
    /// target y*, into `out`: regressing toward it moves every direction by `1 − α s`.
    pub fn newton_target(&mut self, predicted: &[Real], target: &[Real], out: &mut [Real]) {
        let m = self.m;
        for c in 0..m {
            out[c] = target[c] - predicted[c];
        }
        self.precondition(&mut out[..m]);
        for c in 0..m {
            out[c] += predicted[c];
        }
    }
}
