//! The online identifier of the internal dynamics, eq. (61)–(65).
//!
//! The prediction eq. (63), in the implementable form of RESOLVED-7.9/7.13, is
//!
//! ```text
//! ξ̂(k+1) = ξ(k) + ĝ0 τ̂_applied(k) + ŵ_dᵀ φ_d(z(k)) + Δ̂(k) − K_d ξ̃(k),   ξ̃ = ξ − ξ̂
//! ```
//!
//! with `z(k) = [ξ(k); ξ(k − T̂1)]` (the delay-augmented state: one network for
//! `Σ f̃_i + f = f(ξ(k − T1))` up to the delay-estimate error) and `ŵ_dᵀφ_d` the increment
//! `f(ξ(k − T1)) − ξ(k)`. The update eq. (65), written in error form by the paper, is implemented as
//!
//! ```text
//! ŵ_d ← ŵ_d + α_d φ_d(z(k−1)) (ξ̃(k) − K_d ξ̃(k−1))ᵀ                               (65)
//! ```
//!
//! which is eq. (65) with eq. (64) substituted. Optionally normalized by 1 + φ_dᵀφ_d
//! (RESOLVED-7.25). One network per output channel (the paper's node counts differ by channel).

use crate::Real;
use crate::approx::Basis;
use crate::kernels::{dot, sum_of_squares};

/// One identifier channel: ŵ_d,iᵀ φ_d,i(z).
#[derive(Debug)]
pub struct IdentifierChannel {
    /// φ_d,i on z.
    pub basis: Box<dyn Basis>,
    /// ŵ_d,i.
    pub weights: Vec<Real>,
    /// α_d,i.
    pub rate: Real,
}

impl IdentifierChannel {
    /// ŵᵀφ for a precomputed φ.
    pub fn output(&self, phi: &[Real]) -> Real {
        dot(&self.weights, phi)
    }

    /// eq. (65) with regressor φ and innovation `ξ̃_i(k) − K_d ξ̃_i(k−1)`.
    pub fn update(&mut self, phi: &[Real], innovation: Real, normalized: bool) {
        let step = if normalized {
            self.rate / (1.0 + sum_of_squares(phi))
        } else {
            self.rate
        };
        for (w, p) in self.weights.iter_mut().zip(phi) {
            *w += step * p * innovation;
        }
    }

    /// ‖ŵ_d,i‖.
    pub fn norm(&self) -> Real {
        sum_of_squares(&self.weights).sqrt()
    }
}
