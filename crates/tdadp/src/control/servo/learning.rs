//! The servo's critic and actor on the reduced state s = [ê(k+D|k); σ̂(k+D|k)].
//!
//! Coordinates: the critic and actor work on the scaled state `s̃_i = s_i √P0_ii` (P0 the
//! design's Riccati matrix), in which the design value has a unit diagonal, so that the
//! quadratic features are equally scaled.
//!
//! **Critic** `Ĵ(s) = wᵀ φ(s̃)`, `φ = [s̃_i s̃_j]_{i≤j}` (10 features; `P̃_ii = w_ii`,
//! `P̃_ij = w_ij / 2`). Policy evaluation by least-squares temporal differences on columns that
//! span n_L samples (the multi-step Bellman equation of the policy that ran):
//!
//! ```text
//! wᵀ (φ(s̃(k − n_L)) − φ(s̃(k))) = Σ_{j=k−n_L}^{k−1} r(j),    r = sᵀ Q̄ s + uᵀ R u
//! (Σ z Δφᵀ + ρ I) w = Σ z c + ρ w_0,    z = φ(s̃(k − n_L))   (the instrument)
//! ```
//!
//! The sums are not normalized, so each column counts with its energy (|s̃|⁴): transients and
//! the excitation phase teach the critic, the near-zero tail (where the residual ripple and the
//! delay jitter make the Bellman equation of s(k) alone inexact) barely moves it. ρ is a ridge
//! toward the critic's initial weights w_0, a prior that data outweigh. Zero-mean probing (the
//! excitation the PE condition asks for) adds a constant to the expected stage cost, so the
//! Bellman equation carries an average cost λ, an eleventh unknown with regressor
//! n_L: `wᵀ Δφ + λ n_L = Σ r` (instrument `[z; 1]`); the quadratic part is still the value
//! matrix of the policy.
//!
//! **Actor** `u = −K̃ s̃`, trained on the lagged sample (s(k−1), u(k−1)) toward the stationarity
//! target built from the critic at the measured successor s(k) (the implicit solution, whose
//! fixed point is `K = (R + B̄ᵀPB̄)⁻¹ B̄ᵀ P Ā` for the plant that produced the data):
//!
//! ```text
//! u*(k) = −R⁻¹ B̃ᵀ P̃ s̃(k),    B̃ = diag(√P0_ii) B̄
//! K̃ ← K̃ + β (u(k−1) − u*(k)) s̃(k−1)ᵀ / (ν + s̃(k−1)ᵀ s̃(k−1)),   β = α / (1 + λ_max(R⁻¹ B̃ᵀ P̃ B̃))
//! ```
//!
//! The target contains the actor's own output through `s(k) = Ā s(k−1) + B̄ u(k−1)`, which
//! multiplies the effective step by `1 + λ(R⁻¹B̄ᵀPB̄)`; dividing by its largest value keeps
//! every mode of the iteration `K_{n+1} − K* = (I − β(I + R⁻¹B̄ᵀPB̄)) (K_n − K*)` contracting
//! for α ∈ (0, 1]. An update is applied only if the critic's P̃ is positive definite and the
//! new K keeps the nominal reduced loop Ā − B̄K Schur stable (otherwise it is discarded: a
//! projection onto the stabilizing set).

use super::design::{closed_loop_radius, closed_loop_stable};
use crate::Real;

/// Number of critic features (quadratic monomials of a 4-vector).
pub const CRITIC_LEN: usize = 10;

/// The quadratic monomials of s̃, in the order (0,0), (0,1), …, (0,3), (1,1), …, (3,3).
pub fn quad_features(s: &[Real; 4], out: &mut [Real; CRITIC_LEN]) {
    let mut idx = 0;
    for i in 0..4 {
        for j in i..4 {
            out[idx] = s[i] * s[j];
            idx += 1;
        }
    }
}

/// P̃ from the critic weights.
pub fn value_matrix(w: &[Real; CRITIC_LEN]) -> [[Real; 4]; 4] {
    let mut p = [[0.0; 4]; 4];
    let mut idx = 0;
    for i in 0..4 {
        for j in i..4 {
            if i == j {
                p[i][i] = w[idx];
            } else {
                p[i][j] = 0.5 * w[idx];
                p[j][i] = 0.5 * w[idx];
            }
            idx += 1;
        }
    }
    p
}

/// Critic weights of a value matrix P̃.
pub fn weights_of(p: &[[Real; 4]; 4]) -> [Real; CRITIC_LEN] {
    let mut w = [0.0; CRITIC_LEN];
    let mut idx = 0;
    for i in 0..4 {
        for j in i..4 {
            w[idx] = if i == j { p[i][i] } else { p[i][j] + p[j][i] };
            idx += 1;
        }
    }
    w
}

/// Whether a symmetric 4 × 4 matrix is positive definite (Cholesky).
pub fn positive_definite(p: &[[Real; 4]; 4]) -> bool {
    let mut l = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..=i {
            let mut sum = p[i][j];
            for k in 0..j {
                sum -= l[i][k] * l[j][k];
            }
            if i == j {
                // NaN-safe: a NaN pivot is not positive either.
                if sum.is_nan() || sum <= 0.0 {
                    return false;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    true
}

/// Unknowns of the LSTD system: the critic weights and the average cost λ.
const LS: usize = CRITIC_LEN + 1;

/// Solves `m x = b` in place (nalgebra's LU with partial pivoting on the stack: LS is a
/// constant); false if singular or the solution is not finite.
fn solve(m: &mut [[Real; LS]; LS], b: &mut [Real; LS]) -> bool {
    let lu = nalgebra::SMatrix::<Real, LS, LS>::from_fn(|i, j| m[i][j]).lu();
    let mut x = nalgebra::SVector::<Real, LS>::from_column_slice(b);
    if !lu.solve_mut(&mut x) {
        return false;
    }
    b.copy_from_slice(x.as_slice());
    b.iter().all(|x| x.is_finite())
}

/// The LSTD critic.
#[derive(Debug, Clone)]
pub struct LstdCritic {
    /// Current weights.
    pub w: [Real; CRITIC_LEN],
    /// The prior (initial) weights.
    pub w0: [Real; CRITIC_LEN],
    /// Σ x dᵀ with x = [z; 1], d = [Δφ; n_L].
    a: [[Real; LS]; LS],
    /// Σ x c.
    b: [Real; LS],
    /// The average cost λ per step.
    pub average_cost: Real,
    /// Ridge toward w0.
    ridge: Real,
    /// Columns accumulated.
    pub columns: usize,
    /// Σ of column energies |z|² (how much the critic has seen).
    pub energy: Real,
    scratch_m: [[Real; LS]; LS],
    scratch_b: [Real; LS],
}

impl LstdCritic {
    /// A critic starting at (and regularized toward) `w0`, with ridge ρ.
    pub fn new(w0: [Real; CRITIC_LEN], ridge: Real) -> Self {
        LstdCritic {
            w: w0,
            w0,
            a: [[0.0; LS]; LS],
            b: [0.0; LS],
            average_cost: 0.0,
            ridge,
            columns: 0,
            energy: 0.0,
            scratch_m: [[0.0; LS]; LS],
            scratch_b: [0.0; LS],
        }
    }

    /// Adds a column (φ at the start, φ at the end, the cost of the `steps` samples between).
    pub fn push(
        &mut self,
        z: &[Real; CRITIC_LEN],
        z_end: &[Real; CRITIC_LEN],
        cost: Real,
        steps: usize,
    ) {
        let mut x = [1.0; LS];
        let mut d = [steps as Real; LS];
        for j in 0..CRITIC_LEN {
            x[j] = z[j];
            d[j] = z[j] - z_end[j];
        }
        for i in 0..LS {
            for j in 0..LS {
                self.a[i][j] += x[i] * d[j];
            }
            self.b[i] += x[i] * cost;
        }
        self.columns += 1;
        self.energy += z.iter().map(|x| x * x).sum::<Real>();
    }

    /// Re-solves for w; keeps the old weights if the system is singular.
    pub fn solve(&mut self) -> bool {
        self.scratch_m = self.a;
        for i in 0..LS {
            self.scratch_m[i][i] += self.ridge;
            let prior = if i < CRITIC_LEN { self.w0[i] } else { 0.0 };
            self.scratch_b[i] = self.b[i] + self.ridge * prior;
        }
        if solve(&mut self.scratch_m, &mut self.scratch_b) {
            self.w.copy_from_slice(&self.scratch_b[..CRITIC_LEN]);
            self.average_cost = self.scratch_b[CRITIC_LEN];
            true
        } else {
            false
        }
    }

    /// Ĵ at scaled state s̃.
    pub fn value(&self, s: &[Real; 4]) -> Real {
        let mut phi = [0.0; CRITIC_LEN];
        quad_features(s, &mut phi);
        phi.iter().zip(&self.w).map(|(a, b)| a * b).sum()
    }

    /// Restarts from new prior weights (a warm start): the data sums are cleared.
    pub fn reset_to(&mut self, w0: [Real; CRITIC_LEN]) {
        *self = LstdCritic::new(w0, self.ridge);
    }
}

/// The model-based critic (HDP with the identifier as model network): at each visited state
/// s(k) the Bellman residual of the current policy over n_m model steps,
///
/// ```text
/// E(s) = wᵀ (φ(s̃) − φ(s̃_m)) − Σ_{j<n_m} r(s_j, −K s_j),   s_{j+1} = Ā s_j + B̄_id (−K s_j),
/// ```
///
/// normalized by |s̃|² (it is homogeneous of degree 2 in s, so every visited direction counts
/// alike, whatever its size), is driven to zero by recursive least squares with forgetting λ
/// (memory 1/(1−λ) samples) and a capped covariance. Its fixed point is the value of the policy
/// on the identified reduced model: the Lyapunov solution of Ā − B̄_id K; for the design policy
/// on the nominal model, the Riccati value.
#[derive(Debug, Clone)]
pub struct ModelCritic {
    /// Current weights.
    pub w: [Real; CRITIC_LEN],
    /// The weights it started from (for the initial critic's residual on the same data).
    pub w_initial: [Real; CRITIC_LEN],
    cov: [[Real; CRITIC_LEN]; CRITIC_LEN],
    forgetting: Real,
    max_trace: Real,
    /// Updates applied.
    pub updates: usize,
    /// RMS of the normalized residual over the recent updates (exponential, 1/(1−λ)).
    pub residual_rms: Real,
    /// The same with the initial weights, on the same regressions.
    pub residual_initial_rms: Real,
    ph: [Real; CRITIC_LEN],
}

impl ModelCritic {
    /// Starts at `w0` with covariance p0·I, forgetting λ, trace cap `max_trace`.
    pub fn new(w0: [Real; CRITIC_LEN], p0: Real, forgetting: Real, max_trace: Real) -> Self {
        let mut cov = [[0.0; CRITIC_LEN]; CRITIC_LEN];
        for (i, row) in cov.iter_mut().enumerate() {
            row[i] = p0;
        }
        ModelCritic {
            w: w0,
            w_initial: w0,
            cov,
            forgetting,
            max_trace,
            updates: 0,
            residual_rms: 0.0,
            residual_initial_rms: 0.0,
            ph: [0.0; CRITIC_LEN],
        }
    }

    /// One RLS step on the normalized regression wᵀψ = y.
    pub fn update(&mut self, psi: &[Real; CRITIC_LEN], y: Real) {
        const N: usize = CRITIC_LEN;
        let lam = self.forgetting;
        let mut denom = lam;
        for i in 0..N {
            let mut acc = 0.0;
            for j in 0..N {
                acc += self.cov[i][j] * psi[j];
            }
            self.ph[i] = acc;
            denom += psi[i] * acc;
        }
        let err = y - (0..N).map(|i| self.w[i] * psi[i]).sum::<Real>();
        for i in 0..N {
            self.w[i] += self.ph[i] * err / denom;
        }
        let mut trace = 0.0;
        for i in 0..N {
            for j in i..N {
                let v = (self.cov[i][j] - self.ph[i] * self.ph[j] / denom) / lam;
                self.cov[i][j] = v;
                self.cov[j][i] = v;
            }
            trace += self.cov[i][i];
        }
        if trace > self.max_trace {
            let f = self.max_trace / trace;
            for row in &mut self.cov {
                for v in row.iter_mut() {
                    *v *= f;
                }
            }
        }
        self.updates += 1;
        let a = (1.0 - lam).max(1.0 / self.updates as Real);
        let smooth = |rms: Real, e: Real| (rms.powi(2) + a * (e * e - rms.powi(2))).max(0.0).sqrt();
        self.residual_rms = smooth(self.residual_rms, err);
        let err0 = y - (0..N).map(|i| self.w_initial[i] * psi[i]).sum::<Real>();
        self.residual_initial_rms = smooth(self.residual_initial_rms, err0);
    }

    /// Restarts at new weights (a warm start), keeping the settings.
    pub fn reset_to(&mut self, w0: [Real; CRITIC_LEN], p0: Real) {
        *self = ModelCritic::new(w0, p0, self.forgetting, self.max_trace);
    }
}

/// The actor and its normalized, projected update.
#[derive(Debug, Clone)]
pub struct Actor {
    /// K̃ (u = −K̃ s̃), 2 × 4.
    pub k: [[Real; 4]; 2],
    /// α.
    pub rate: Real,
    /// ν of the normalizer ν + s̃ᵀs̃.
    pub floor: Real,
    /// Divide the step by 1 + λ_max(R⁻¹B̃ᵀP̃B̃).
    pub curvature_normalized: bool,
    /// Reject updates that leave the nominal stabilizing set.
    pub projected: bool,
    /// Library eigenvalue routines in place of the closed forms (Cholesky, 2 × 2
    /// eigenvalues, Schur–Cohn): the reference the closed forms are tested against.
    pub reference_arithmetic: bool,
    /// Updates applied and rejected.
    pub applied: usize,
    /// Updates rejected by the projection.
    pub rejected: usize,
    /// The last curvature λ_max(R⁻¹B̃ᵀP̃B̃).
    pub curvature: Real,
}

impl Actor {
    /// Whether the critic's P̃ is positive definite (the actor learns only then).
    pub fn positive_definite(&self, p: &[[Real; 4]; 4]) -> bool {
        if self.reference_arithmetic {
            let m = nalgebra::Matrix4::from_fn(|i, j| p[i][j]);
            m.iter().all(|x| x.is_finite()) && m.symmetric_eigenvalues().min() > 0.0
        } else {
            positive_definite(p)
        }
    }

    /// The stationarity target u* = −R⁻¹ B̃ᵀ P̃ s̃ and the curvature λ_max(R⁻¹B̃ᵀP̃B̃),
    /// eq. (S9).
    pub fn target(
        &self,
        p: &[[Real; 4]; 4],
        b_tilde: &[[Real; 2]; 4],
        r: Real,
        s_next: &[Real; 4],
    ) -> ([Real; 2], Real) {
        let mut ps = [0.0; 4];
        for i in 0..4 {
            ps[i] = (0..4).map(|j| p[i][j] * s_next[j]).sum();
        }
        let mut u = [0.0; 2];
        for c in 0..2 {
            u[c] = -(0..4).map(|i| b_tilde[i][c] * ps[i]).sum::<Real>() / r;
        }
        // M = B̃ᵀ P̃ B̃ / r (2 × 2, symmetric).
        let mut pb = [[0.0; 2]; 4];
        for i in 0..4 {
            for c in 0..2 {
                pb[i][c] = (0..4).map(|j| p[i][j] * b_tilde[j][c]).sum();
            }
        }
        let mut m = [[0.0; 2]; 2];
        for a in 0..2 {
            for c in 0..2 {
                m[a][c] = (0..4).map(|i| b_tilde[i][a] * pb[i][c]).sum::<Real>() / r;
            }
        }
        let lam = if self.reference_arithmetic {
            let sym = nalgebra::Matrix2::new(
                m[0][0],
                0.5 * (m[0][1] + m[1][0]),
                0.5 * (m[0][1] + m[1][0]),
                m[1][1],
            );
            sym.symmetric_eigenvalues().max()
        } else {
            let tr = m[0][0] + m[1][1];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            0.5 * (tr + (tr * tr - 4.0 * det).max(0.0).sqrt())
        };
        (u, lam)
    }

    /// One update on the lagged sample; `scale` = √P0_ii maps K̃ to K = K̃ diag(scale) for the
    /// stability check. Returns whether it was applied.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        s_prev: &[Real; 4],
        u_prev: [Real; 2],
        target: [Real; 2],
        curvature: Real,
        scale: &[Real; 4],
        a_bar: &[[Real; 4]; 4],
        b_bar: &[[Real; 2]; 4],
    ) -> bool {
        self.curvature = curvature;
        let beta = if self.curvature_normalized {
            self.rate / (1.0 + curvature)
        } else {
            self.rate
        };
        let norm = self.floor + s_prev.iter().map(|x| x * x).sum::<Real>();
        let mut next = self.k;
        for c in 0..2 {
            let err = u_prev[c] - target[c];
            for j in 0..4 {
                next[c][j] += beta * err * s_prev[j] / norm;
            }
        }
        if self.projected {
            let mut raw = [[0.0; 4]; 2];
            for c in 0..2 {
                for j in 0..4 {
                    raw[c][j] = next[c][j] * scale[j];
                }
            }
            let stable = if self.reference_arithmetic {
                closed_loop_radius(a_bar, b_bar, &raw) < 1.0
            } else {
                closed_loop_stable(a_bar, b_bar, &raw)
            };
            if !stable {
                self.rejected += 1;
                return false;
            }
        }
        self.k = next;
        self.applied += 1;
        true
    }

    /// u = −K̃ s̃.
    pub fn act(&self, s: &[Real; 4]) -> [Real; 2] {
        let mut u = [0.0; 2];
        for c in 0..2 {
            u[c] = -(0..4).map(|j| self.k[c][j] * s[j]).sum::<Real>();
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lstd_recovers_the_lyapunov_value_of_a_linear_loop() {
        // s(k+1) = M s(k), cost sᵀ s: the value solves P = I + MᵀPM.
        let m = [
            [0.9, 0.05, 0.0, 0.0],
            [0.0, 0.8, 0.1, 0.0],
            [0.02, 0.0, 0.95, 0.0],
            [0.0, 0.03, 0.0, 0.85],
        ];
        let mut p = [[0.0; 4]; 4];
        for i in 0..4 {
            p[i][i] = 1.0;
        }
        for _ in 0..5000 {
            let mut next = [[0.0; 4]; 4];
            for i in 0..4 {
                for j in 0..4 {
                    let mut acc = if i == j { 1.0 } else { 0.0 };
                    for a in 0..4 {
                        for b in 0..4 {
                            acc += m[a][i] * p[a][b] * m[b][j];
                        }
                    }
                    next[i][j] = acc;
                }
            }
            p = next;
        }
        let mut critic = LstdCritic::new([0.0; CRITIC_LEN], 1e-9);
        let starts: [[Real; 4]; 4] = [
            [1.0, 0.0, 0.0, 0.0],
            [0.3, 1.0, -0.5, 0.2],
            [0.0, -0.4, 1.0, 0.7],
            [-0.6, 0.1, 0.2, 1.0],
        ];
        for s0 in starts {
            let mut s = s0;
            for _ in 0..200 {
                let mut n = [0.0; 4];
                for i in 0..4 {
                    n[i] = (0..4).map(|j| m[i][j] * s[j]).sum();
                }
                let (mut z, mut z1) = ([0.0; CRITIC_LEN], [0.0; CRITIC_LEN]);
                quad_features(&s, &mut z);
                quad_features(&n, &mut z1);
                critic.push(&z, &z1, s.iter().map(|x| x * x).sum(), 1);
                s = n;
            }
        }
        assert!(critic.solve());
        let learned = value_matrix(&critic.w);
        for i in 0..4 {
            for j in 0..4 {
                assert!((learned[i][j] - p[i][j]).abs() < 1e-6 * p[0][0], "{i},{j}");
            }
        }
        assert!(positive_definite(&learned));
    }
}
