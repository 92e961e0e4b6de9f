//! The Hessian of a critic's value, ∇²Ĵ(x) = Σ_j ŵ_j ∇²φ_j(x): exact for a quadratic basis,
//! central differences of the analytic gradient for any other.

use crate::Real;
use crate::approx::Basis;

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
