//! The stage cost of the regulator, eq. (20), with its delayed and resistance terms: the
//! full-matrix case of the one stage cost, [`crate::learning::cost::StageCost`] (the
//! regulator's channels are coupled through Q1–Q3, R1–R3 and Q0; the tracker's diagonal weights
//! are the same form with zero off-diagonals).

use crate::Real;
use nalgebra::DMatrix;

/// The weights of the stage cost eq. (20),
/// `r = ξᵀQ1ξ + 2ξᵀQ2ξ_d1 + ξ_d1ᵀQ3ξ_d1 + τᵀR1τ + 2τᵀR2τ_d2 + τ_d2ᵀR3τ_d2 − Δ̂ᵀQ0Δ̂`, with
/// ξ_d1 = ξ(k−T̂1), τ_d2 = τ(k−T̂2): Q1–Q3 and R1–R3 full matrices (n × n, m × m), Q0 (q × q)
/// absent for no resistance term.
pub type StageCost = crate::learning::cost::StageCost<DMatrix<Real>>;
