//! The learning laws of Sections III and IV.
//!
//! - [`critic::Critic`]: the windowed Bellman-residual critic, eq. (21)–(22) (regulation) and
//!   eq. (53) (tracking, the same law on the error coordinates);
//! - [`regression::TargetRegression`]: the normalized regression of a network's output toward
//!   a target built from the critic's gradient: the action network, eq. (26)–(28) and eq. (55)–(56),
//!   and the resistance network, eq. (34)–(37) and eq. (58)–(59);
//! - [`curvature`]: the regulator's steps normalized by their curvature: the actor's by the
//!   critic's Hessian along ĝ ([`curvature::ActorCurvature`]), which keeps the lagged actor
//!   iteration contracting, and the critic's eq. (22) by `(G + I)⁻¹`
//!   ([`curvature::NewtonCritic`]);
//! - [`identifier::IdentifierChannel`]: the online identifier of the internal dynamics,
//!   eq. (61)–(65), behind the feedforward eq. (66);
//! - [`cost::StageCost`]: the stage cost r(k) of eq. (20) and eq. (46) every law above learns
//!   from (full-matrix or diagonal weights);
//! - [`q_function::QCritic`]: a data-driven Q-function critic and its policy iteration
//!   (LSTD-Q on measured transitions, no model; docs/q_learning.md).
//!
//! Every law is applied with the causal, lagged timing of RESOLVED-7.12: at step k a learner
//! uses the sample k − 1 and the measured ξ(k) (see `docs/method.md`).

pub mod cost;
pub mod critic;
pub mod curvature;
pub mod identifier;
pub mod q_function;
pub mod regression;

use crate::Real;

/// Diagonalizes the symmetric `m × m` matrix `a` (row-major, overwritten) by cyclic Jacobi
/// rotations until the off-diagonal squared mass is at most `rel_off` of the total (at most 60
/// sweeps): `a` ends as diag(eigenvalues), and `vectors`, if given, as the eigenvectors
/// (columns, row-major; it is reset to I first). Allocation-free; shared by the critic's
/// excitation check and the regulator's curvature.
pub(crate) fn jacobi_diagonalize(
    a: &mut [Real],
    m: usize,
    rel_off: Real,
    mut vectors: Option<&mut [Real]>,
) {
    if let Some(v) = vectors.as_deref_mut() {
        v.fill(0.0);
        for i in 0..m {
            v[i * m + i] = 1.0;
        }
    }
    let total: Real = a.iter().map(|x| x * x).sum();
    for _sweep in 0..60 {
        let mut off = 0.0;
        for p in 0..m {
            for q in (p + 1)..m {
                off += a[p * m + q] * a[p * m + q];
            }
        }
        if total == 0.0 || off <= rel_off * total {
            break;
        }
        for p in 0..m {
            for q in (p + 1)..m {
                let apq = a[p * m + q];
                if apq.abs() <= Real::MIN_POSITIVE {
                    continue;
                }
                let theta = (a[q * m + q] - a[p * m + p]) / (2.0 * apq);
                let t = if theta == 0.0 {
                    1.0
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..m {
                    let (akp, akq) = (a[k * m + p], a[k * m + q]);
                    a[k * m + p] = c * akp - s * akq;
                    a[k * m + q] = s * akp + c * akq;
                }
                for k in 0..m {
                    let (apk, aqk) = (a[p * m + k], a[q * m + k]);
                    a[p * m + k] = c * apk - s * aqk;
                    a[q * m + k] = s * apk + c * aqk;
                }
                if let Some(v) = vectors.as_deref_mut() {
                    for k in 0..m {
                        let (vkp, vkq) = (v[k * m + p], v[k * m + q]);
                        v[k * m + p] = c * vkp - s * vkq;
                        v[k * m + q] = s * vkp + c * vkq;
                    }
                }
            }
        }
    }
}
