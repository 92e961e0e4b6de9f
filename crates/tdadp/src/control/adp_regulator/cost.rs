//! The stage cost of the regulator, eq. (20), with its delayed and resistance terms.

use crate::Real;
use nalgebra::DMatrix;

/// The weights of the stage cost eq. (20): `r = ξᵀQ1ξ + 2ξᵀQ2ξ_d1 + ξ_d1ᵀQ3ξ_d1 + τᵀR1τ
/// + 2τᵀR2τ_d2 + τ_d2ᵀR3τ_d2 − Δ̂ᵀQ0Δ̂` with ξ_d1 = ξ(k−T̂1), τ_d2 = τ(k−T̂2).
#[derive(Debug, Clone)]
pub struct StageCost {
    /// Q1, Q2, Q3 (n × n).
    pub q: [DMatrix<Real>; 3],
    /// R1, R2, R3 (m × m).
    pub r: [DMatrix<Real>; 3],
    /// Q0 (q × q), absent: no resistance term.
    pub q0: Option<DMatrix<Real>>,
}

fn quad(m: &DMatrix<Real>, a: &[Real], b: &[Real]) -> Real {
    let mut s = 0.0;
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            s += a[i] * m[(i, j)] * b[j];
        }
    }
    s
}

impl StageCost {
    /// eq. (20) (and eq. (46) on the error coordinates).
    pub fn eval(&self, x: &[Real], x_del: &[Real], u: &[Real], u_del: &[Real], d: &[Real]) -> Real {
        let mut c = quad(&self.q[0], x, x)
            + 2.0 * quad(&self.q[1], x, x_del)
            + quad(&self.q[2], x_del, x_del);
        c += quad(&self.r[0], u, u)
            + 2.0 * quad(&self.r[1], u, u_del)
            + quad(&self.r[2], u_del, u_del);
        if let Some(q0) = &self.q0 {
            c -= quad(q0, d, d);
        }
        c
    }
}
