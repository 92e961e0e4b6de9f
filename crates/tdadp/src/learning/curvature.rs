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
use crate::approx::Basis;
use nalgebra::DMatrix;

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

/// The Hessian of a critic `Ĵ(x) = ŵᵀφ(x)`, `∇²Ĵ(x) = Σ_j ŵ_j ∇²φ_j(x)` (row-major n × n),
/// the curvature that normalizes the actor's step and certifies the evaluated policy.
///
/// For the quadratic basis (weights `[P_ii; 2P_ij]`, [`crate::approx::Quadratic`]) it is `2P`,
/// exactly and whatever x. For any other basis it is the central difference of the analytic
/// gradient `J_φ(x)ᵀŵ` along each coordinate, with step `h_i = 10⁻⁴ max(1, |x_i|)`: truncation
/// O(h² ‖∇³Ĵ‖) and rounding O(ε ‖∇Ĵ‖ / h), both below 10⁻⁷ relative for the Gaussians of
/// width ≥ 0.1 that the regulator uses. Buffers are preallocated: no allocation per call.
#[derive(Debug, Clone)]
pub struct CriticHessian {
    n: usize,
    quadratic: bool,
    jac: Vec<Real>,
    probe: Vec<Real>,
    plus: Vec<Real>,
}

impl CriticHessian {
    /// For a critic basis of `len` functions on ℝⁿ; `quadratic` when it is exactly
    /// [`crate::approx::Quadratic`] (the exact form 2P is used).
    pub fn new(n: usize, len: usize, quadratic: bool) -> Self {
        CriticHessian {
            n,
            quadratic,
            jac: vec![0.0; len * n],
            probe: vec![0.0; n],
            plus: vec![0.0; n],
        }
    }

    /// `∇²Ĵ(x)` of the network with weights `w` on `basis`, into `out` (n × n, overwritten).
    pub fn eval(&mut self, basis: &dyn Basis, w: &[Real], x: &[Real], out: &mut [Real]) {
        let n = self.n;
        out[..n * n].fill(0.0);
        if self.quadratic {
            let mut idx = 0;
            for i in 0..n {
                for j in i..n {
                    if i == j {
                        out[i * n + i] = 2.0 * w[idx];
                    } else {
                        out[i * n + j] = w[idx];
                        out[j * n + i] = w[idx];
                    }
                    idx += 1;
                }
            }
            return;
        }
        self.probe.copy_from_slice(&x[..n]);
        for i in 0..n {
            let h = 1e-4 * x[i].abs().max(1.0);
            self.probe[i] = x[i] + h;
            basis.jacobian(&self.probe, &mut self.jac);
            gradient_of(&self.jac, w, &mut self.plus);
            for r in 0..n {
                out[r * n + i] = self.plus[r];
            }
            self.probe[i] = x[i] - h;
            basis.jacobian(&self.probe, &mut self.jac);
            gradient_of(&self.jac, w, &mut self.plus);
            for r in 0..n {
                out[r * n + i] = (out[r * n + i] - self.plus[r]) / (2.0 * h);
            }
            self.probe[i] = x[i];
        }
        for r in 0..n {
            for q in 0..r {
                let s = 0.5 * (out[r * n + q] + out[q * n + r]);
                out[r * n + q] = s;
                out[q * n + r] = s;
            }
        }
    }
}

/// `J_φᵀ w` from the row-major `L × n` Jacobian.
fn gradient_of(jac: &[Real], w: &[Real], out: &mut [Real]) {
    let n = out.len();
    out.fill(0.0);
    for (j, wj) in w.iter().enumerate() {
        for (i, o) in out.iter_mut().enumerate() {
            *o += jac[j * n + i] * wj;
        }
    }
}

/// The critic's step of eq. (22) with its normalizer taken as the matrix instead of its norm
/// (docs/method.md §3, "the critic's step"): over the window of columns `(Δφ_i, r_i)`, with
/// `G = Σ Δφ_i Δφ_iᵀ` and `b = Σ Δφ_i r_i`,
///
/// ```text
/// ŵ ← ŵ − α_J (G + I)⁻¹ (G ŵ + b)
/// ```
///
/// a damped Gauss–Newton step on the windowed Bellman residual `½‖E_J‖²` (whose gradient is
/// `G ŵ + b` and whose curvature is G). Eigen-direction i of G contracts by
/// `1 − α_J λ_i / (1 + λ_i)` instead of eq. (22)'s `1 − α_J λ_i / ‖G + I‖_F`: the same fixed
/// point, never slower, and no longer limited by the condition number of G.
///
/// It keeps its own copy of the window (the columns the regulator also pushes to its
/// [`crate::learning::critic::Critic`], which keeps the diagnostics), G and b updated by rank-one
/// terms as a column enters and the oldest leaves and recomputed every
/// [`NewtonCritic::REFRESH`] pushes. O(L³) per step (a Cholesky factorization of G + I,
/// L ≤ 15 for a quadratic critic on ℝ⁵); no allocation after [`NewtonCritic::new`].
#[derive(Debug, Clone)]
pub struct NewtonCritic {
    len: usize,
    capacity: usize,
    columns: Vec<Real>,
    costs: Vec<Real>,
    next: usize,
    count: usize,
    pushes: usize,
    gram: Vec<Real>,
    cross: Vec<Real>,
    factor: Vec<Real>,
    rhs: Vec<Real>,
}

impl NewtonCritic {
    /// Pushes between two recomputations of G and b from the stored columns.
    pub const REFRESH: usize = 4096;

    /// For `len` weights and a window of `window` (≥ 1) columns.
    pub fn new(len: usize, window: usize) -> Self {
        NewtonCritic {
            len,
            capacity: window.max(1),
            columns: vec![0.0; window.max(1) * len],
            costs: vec![0.0; window.max(1)],
            next: 0,
            count: 0,
            pushes: 0,
            gram: vec![0.0; len * len],
            cross: vec![0.0; len],
            factor: vec![0.0; len * len],
            rhs: vec![0.0; len],
        }
    }

    /// Adds the column `(Δφ, r)`, dropping the oldest when the window is full.
    pub fn push(&mut self, delta_phi: &[Real], cost: Real) {
        let l = self.len;
        let slot = self.next;
        // An unused slot holds zeros: replacing it removes nothing.
        let old = slot * l..(slot + 1) * l;
        let old_cost = self.costs[slot];
        for i in 0..l {
            let (d, o) = (delta_phi[i], self.columns[old.start + i]);
            self.cross[i] += d * cost - o * old_cost;
            for j in 0..l {
                self.gram[i * l + j] += d * delta_phi[j] - o * self.columns[old.start + j];
            }
        }
        self.columns[old].copy_from_slice(&delta_phi[..l]);
        self.costs[slot] = cost;
        self.next = (slot + 1) % self.capacity;
        self.count = (self.count + 1).min(self.capacity);
        self.pushes += 1;
        if self.pushes.is_multiple_of(Self::REFRESH) {
            self.recompute();
        }
    }

    fn recompute(&mut self) {
        let l = self.len;
        self.gram.fill(0.0);
        self.cross.fill(0.0);
        for s in 0..self.count {
            let col = &self.columns[s * l..(s + 1) * l];
            for i in 0..l {
                self.cross[i] += col[i] * self.costs[s];
                for j in 0..l {
                    self.gram[i * l + j] += col[i] * col[j];
                }
            }
        }
    }

    /// Columns in the window.
    pub fn window_len(&self) -> usize {
        self.count
    }

    /// One step `ŵ ← ŵ − α (G + I)⁻¹ (G ŵ + b)` on `weights` (length L). No-op on an empty
    /// window.
    pub fn step(&mut self, weights: &mut [Real], rate: Real) {
        let l = self.len;
        if self.count == 0 {
            return;
        }
        for i in 0..l {
            let row = &self.gram[i * l..(i + 1) * l];
            self.rhs[i] = self.cross[i]
                + row
                    .iter()
                    .zip(weights.iter())
                    .map(|(g, w)| g * w)
                    .sum::<Real>();
        }
        self.factor.copy_from_slice(&self.gram);
        for i in 0..l {
            self.factor[i * l + i] += 1.0;
        }
        // G + I ⪰ I: the factorization cannot fail.
        let factored = cholesky_in_place(&mut self.factor, l);
        debug_assert!(factored);
        cholesky_solve(&self.factor, l, &mut self.rhs);
        for (w, d) in weights.iter_mut().zip(&self.rhs) {
            *w -= rate * d;
        }
    }

    /// The Bellman residual relative to the costs over the window, `‖ŵᵀΔΦ + Π‖ / ‖Π‖` (0 on an
    /// empty window or one without cost): 0 when ŵ evaluates exactly the policy that produced
    /// the window's transitions. O(L · window).
    pub fn relative_residual(&self, weights: &[Real]) -> Real {
        let l = self.len;
        let (mut res, mut costs) = (0.0, 0.0);
        for s in 0..self.count {
            let col = &self.columns[s * l..(s + 1) * l];
            let e = col.iter().zip(weights).map(|(c, w)| c * w).sum::<Real>() + self.costs[s];
            res += e * e;
            costs += self.costs[s] * self.costs[s];
        }
        if costs > 0.0 {
            (res / costs).sqrt()
        } else {
            0.0
        }
    }
}

/// Cholesky factorization `a = C Cᵀ` of the symmetric `n × n` matrix `a` in place (row-major,
/// C in the lower triangle); false (a partly overwritten) if `a` is not positive definite or
/// holds NaN.
fn cholesky_in_place(a: &mut [Real], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        // `d > 0` fails for NaN too.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in (j + 1)..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / d;
        }
    }
    true
}

/// Solves `C Cᵀ x = v` in place with the factor of [`cholesky_in_place`].
fn cholesky_solve(c: &[Real], n: usize, v: &mut [Real]) {
    for i in 0..n {
        let mut s = v[i];
        for k in 0..i {
            s -= c[i * n + k] * v[k];
        }
        v[i] = s / c[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = v[i];
        for k in (i + 1)..n {
            s -= c[k * n + i] * v[k];
        }
        v[i] = s / c[i * n + i];
    }
}

/// Whether the symmetric `n × n` matrix `a` (row-major, overwritten by its Cholesky factor)
/// is positive definite: the Lyapunov certificate of a critic's value (a quadratic value with
/// `P ≻ 0` that satisfies the Bellman equation `xᵀPx = r + x⁺ᵀPx⁺` with `r > 0` proves the
/// policy that produced the transitions stabilizing). No allocation.
pub fn is_positive_definite(a: &mut [Real], n: usize) -> bool {
    cholesky_in_place(a, n)
}

/// Eigen-decomposition of the symmetric `m × m` matrix `a` (row-major, overwritten) by cyclic
/// Jacobi rotations: `a = V diag(values) Vᵀ`, V's columns in `vectors` (row-major).
fn symmetric_eigen(a: &mut [Real], vectors: &mut [Real], values: &mut [Real], m: usize) {
    super::jacobi_diagonalize(a, m, 1e-30, Some(vectors));
    for i in 0..m {
        values[i] = a[i * m + i];
    }
}

#[cfg(test)]
mod tests {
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
            let greedy = -((&r + b.transpose() * &p * &b).try_inverse().unwrap()
                * b.transpose()
                * &p
                * &a
                * &x);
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
            .map(|c| {
                TargetRegression::new((0..n).map(|j| init[j * m + c]).collect(), 1, 0.05).unwrap()
            })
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
            let back =
                &vm * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(l)) * vm.transpose();
            assert!((back - &s).norm() < 1e-12 * s.norm().max(1.0));
        }
    }
}
