//! Normalized regression of a network's output toward a target: the action and resistance laws.
//!
//! A network `ŷ(x) = Ŵᵀ φ(x)` (Ŵ: L × m) is moved toward a target `y*` by
//!
//! ```text
//! Ŵ ← Ŵ − α φ (Ŵᵀφ − y*)ᵀ / (1 + φᵀφ),        0 < α < 1.
//! ```
//!
//! - Action network, eq. (26)–(28) (and eq. (55)–(56) for tracking): `y* = −½ H⁻¹ g0ᵀ ∇Ĵ(x(k+1))`,
//!   the stationarity condition eq. (15) of the DT-HJB with the critic's gradient.
//! - Resistance network, eq. (34)–(37) (and eq. (58)–(59)): `y* = +½ Q0⁻¹ ∇Ĵ(x(k+1))`, the
//!   worst-case disturbance eq. (35) of the zero-sum game.
//!
//! With the lagged timing (RESOLVED-7.12) the regressor is φ(x(k−1)) and x(k+1) is the
//! measured x(k); the fixed point of this regression is the implicit solution of eq. (15).

use crate::Real;
use crate::error::ConfigError;
use crate::kernels::{dot, sum_of_squares};

/// `Ŵᵀφ` trained by normalized regression toward a target (eq. (28), eq. (37), eq. (56), eq. (59)).
#[derive(Debug, Clone)]
pub struct TargetRegression {
    weights: Vec<Real>,
    outputs: usize,
    rate: Real,
    error: Vec<Real>,
}

impl TargetRegression {
    /// A network of L = `initial.len() / outputs` basis functions and `outputs` outputs, with
    /// weights `initial` (row-major L × m: `initial[j * m + c]` = weight of φ_j in output c).
    pub fn new(initial: Vec<Real>, outputs: usize, rate: Real) -> Result<Self, ConfigError> {
        if outputs == 0 || !initial.len().is_multiple_of(outputs) {
            return Err(ConfigError::invalid(
                "weights",
                format!("{} weights for {outputs} outputs", initial.len()),
                "at least one output and a whole number of weights per output",
            ));
        }
        Ok(TargetRegression {
            weights: initial,
            outputs,
            rate,
            error: vec![0.0; outputs],
        })
    }

    /// Number of outputs m.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// Ŵ, row-major L × m.
    pub fn weights(&self) -> &[Real] {
        &self.weights
    }

    /// Replaces Ŵ.
    pub fn set_weights(&mut self, w: &[Real]) {
        self.weights.copy_from_slice(w);
    }

    /// ŷ = Ŵᵀ φ.
    pub fn predict(&self, phi: &[Real], out: &mut [Real]) {
        let m = self.outputs;
        if m == 1 {
            out[0] = dot(&self.weights, phi);
            return;
        }
        out[..m].fill(0.0);
        for (j, p) in phi.iter().enumerate() {
            for c in 0..m {
                out[c] += self.weights[j * m + c] * p;
            }
        }
    }

    /// One step of the law toward `target` with regressor φ.
    pub fn update(&mut self, phi: &[Real], target: &[Real]) {
        let m = self.outputs;
        if m == 1 {
            // A single output (the tracker's per-channel networks): the same law, without the
            // output index.
            let w = &mut self.weights[..phi.len()];
            let err = dot(w, phi) - target[0];
            let step = self.rate / (1.0 + sum_of_squares(phi));
            for (wj, pj) in w.iter_mut().zip(phi) {
                *wj -= step * pj * err;
            }
            return;
        }
        let mut err = std::mem::take(&mut self.error);
        self.predict(phi, &mut err);
        for c in 0..m {
            err[c] -= target[c];
        }
        let step = self.rate / (1.0 + sum_of_squares(phi));
        for (j, p) in phi.iter().enumerate() {
            for c in 0..m {
                self.weights[j * m + c] -= step * p * err[c];
            }
        }
        self.error = err;
    }

    /// ‖Ŵ‖_F.
    pub fn norm(&self) -> Real {
        sum_of_squares(&self.weights).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_to_a_linear_target_under_persistent_excitation() {
        // Target y* = A x with x cycling through a basis: the normalized LMS contracts the
        // error by (1 − α/(1+|x|²)) per visit, so 2000 visits leave nothing measurable.
        let mut net = TargetRegression::new(vec![0.0; 6], 2, 0.5).unwrap();
        let a = [[1.0, -2.0, 0.5], [0.3, 0.0, 4.0]];
        let xs = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.5, -0.5, 1.0],
        ];
        for k in 0..2000 {
            let x = xs[k % 4];
            let t = [
                a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
                a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
            ];
            net.update(&x, &t);
        }
        for j in 0..3 {
            for c in 0..2 {
                assert!((net.weights()[j * 2 + c] - a[c][j]).abs() < 1e-9);
            }
        }
    }
}
