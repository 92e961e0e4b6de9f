//! The stage cost r(k) of eq. (20) (regulation) and eq. (46) (tracking, the same form on the
//! error coordinates), written once for the regulator, the tracker and the environment's
//! reward:
//!
//! ```text
//! r = xᵀQ1x + 2xᵀQ2x_d + x_dᵀQ3x_d + uᵀR1u + 2uᵀR2u_d + u_dᵀR3u_d − ΔᵀQ0Δ
//! ```
//!
//! with x_d = x(k − T̂1), u_d = u(k − T̂2) and Δ the resistance estimate (eq. (46) names the
//! same weights P1–P3, S1–S3 and P0 on the tracking error e). The weights are a [`Weight`]:
//! full matrices ([`DMatrix`], the regulator's coupled channels) or diagonals ([`Diagonal`],
//! the tracker and the reward). A diagonal cost is the general form with zero off-diagonals,
//! and it separates into one cost per channel ([`StageCost::channel`]): what the tracker's
//! per-channel critics learn from.
//!
//! ```
//! use tdadp::Real;
//! use tdadp::learning::cost::{Diagonal, StageCost};
//! let d = |w: Real| [Diagonal(vec![w]), Diagonal(vec![0.0]), Diagonal(vec![0.0])];
//! let cost = StageCost { q: d(2.0), r: d(0.5), q0: None };
//! // 2·3² + 0.5·4² = 26.
//! assert_eq!(cost.eval(&[3.0], &[0.0], &[4.0], &[0.0], &[]), 26.0);
//! ```

use crate::Real;
use nalgebra::DMatrix;

/// A weight of the stage cost: the bilinear form aᵀWb.
pub trait Weight: Clone + std::fmt::Debug {
    /// aᵀ W b (no allocation).
    fn form(&self, a: &[Real], b: &[Real]) -> Real;
}

/// A diagonal weight diag(w): one entry per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagonal(pub Vec<Real>);

impl std::ops::Deref for Diagonal {
    type Target = [Real];
    fn deref(&self) -> &[Real] {
        &self.0
    }
}

impl Weight for Diagonal {
    fn form(&self, a: &[Real], b: &[Real]) -> Real {
        let mut s = 0.0;
        for (i, w) in self.0.iter().enumerate() {
            s += a[i] * w * b[i];
        }
        s
    }
}

impl Weight for DMatrix<Real> {
    fn form(&self, a: &[Real], b: &[Real]) -> Real {
        let mut s = 0.0;
        for i in 0..self.nrows() {
            for j in 0..self.ncols() {
                s += a[i] * self[(i, j)] * b[j];
            }
        }
        s
    }
}

/// The weights of the stage cost eq. (20) / eq. (46); see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct StageCost<W = Diagonal> {
    /// Q1, Q2, Q3 (P1–P3 of eq. (46)) on the signal x and its delayed copy x_d (n × n).
    pub q: [W; 3],
    /// R1, R2, R3 (S1–S3) on the command u and its delayed copy u_d (m × m).
    pub r: [W; 3],
    /// Q0 (P0) on the resistance estimate Δ; absent: no resistance term.
    pub q0: Option<W>,
}

impl<W: Weight> StageCost<W> {
    /// r of eq. (20) (eq. (46) on the error coordinates): the signal's terms, then the
    /// command's, then the resistance term.
    pub fn eval(&self, x: &[Real], x_del: &[Real], u: &[Real], u_del: &[Real], d: &[Real]) -> Real {
        let [q1, q2, q3] = &self.q;
        let [r1, r2, r3] = &self.r;
        let mut c = q1.form(x, x) + 2.0 * q2.form(x, x_del) + q3.form(x_del, x_del);
        c += r1.form(u, u) + 2.0 * r2.form(u, u_del) + r3.form(u_del, u_del);
        if let Some(q0) = &self.q0 {
            c -= q0.form(d, d);
        }
        c
    }
}

/// The three terms q1 a² + 2 q2 a a_d + q3 a_d² of channel i of a diagonal block.
fn terms(w: &[Diagonal; 3], i: usize, a: Real, a_del: Real) -> [Real; 3] {
    [
        w[0][i] * a * a,
        2.0 * w[1][i] * a * a_del,
        w[2][i] * a_del * a_del,
    ]
}

impl StageCost<Diagonal> {
    /// r_i of eq. (46) for channel i, which takes e_i, e_i(k−T̂1), u_i, u_i(k−T̂2) and Δ_i (n
    /// = m: the tracker's channels); r = Σ_i r_i.
    pub fn channel(&self, i: usize, e: Real, e_del: Real, u: Real, u_del: Real, d: Real) -> Real {
        let [a, b, c] = terms(&self.q, i, e, e_del);
        let [f, g, h] = terms(&self.r, i, u, u_del);
        a + b + c + f + g + h - self.resistance_weight(i) * d * d
    }

    /// r without the resistance term, summed channel by channel: every signal channel's three
    /// terms, then every command channel's (n and m may differ).
    pub fn by_channel(&self, x: &[Real], x_del: &[Real], u: &[Real], u_del: &[Real]) -> Real {
        let mut r = 0.0;
        for i in 0..x.len() {
            let [a, b, c] = terms(&self.q, i, x[i], x_del[i]);
            r += a + b + c;
        }
        for j in 0..u.len() {
            let [a, b, c] = terms(&self.r, j, u[j], u_del[j]);
            r += a + b + c;
        }
        r
    }

    /// The resistance weight of channel i (0 without a resistance term).
    pub fn resistance_weight(&self, i: usize) -> Real {
        self.q0.as_ref().map_or(0.0, |w| w[i])
    }

    /// H = R1 + 2 R2 + R3 at channel i: the curvature of r in u when u_d = u (the Hessian
    /// of eq. (46) in a held command; the tracker's Ĥ2 of its action map).
    pub fn held_input_curvature(&self, i: usize) -> Real {
        self.r[0][i] + 2.0 * self.r[1][i] + self.r[2][i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diagonal(w: [[Real; 2]; 3]) -> [Diagonal; 3] {
        w.map(|w| Diagonal(w.to_vec()))
    }

    fn example() -> StageCost {
        StageCost {
            q: diagonal([[1.0, 2.0], [0.5, -0.25], [0.1, 0.3]]),
            r: diagonal([[0.01, 0.02], [0.003, 0.0], [0.04, 0.05]]),
            q0: Some(Diagonal(vec![7.0, 9.0])),
        }
    }

    #[test]
    fn a_diagonal_cost_is_the_general_form_with_zero_off_diagonals() {
        let c = example();
        let full = |w: &Diagonal| DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.0.clone()));
        let general = StageCost {
            q: c.q.each_ref().map(full),
            r: c.r.each_ref().map(full),
            q0: c.q0.as_ref().map(full),
        };
        let (x, xd, u, ud, d) = (
            [0.3, -1.2],
            [0.7, 0.4],
            [5.0, -2.0],
            [1.0, 3.0],
            [0.2, -0.1],
        );
        let (a, b) = (
            c.eval(&x, &xd, &u, &ud, &d),
            general.eval(&x, &xd, &u, &ud, &d),
        );
        // The same terms summed with zeros between them: equal up to rounding of a sum of
        // 14 terms of size ≤ 10 (≤ 14 · 10 · 2⁻⁵² ≈ 3e-14).
        assert!((a - b).abs() <= 1e-13, "{a} vs {b}");
        // The channel costs add up to the whole.
        let sum: Real = (0..2)
            .map(|i| c.channel(i, x[i], xd[i], u[i], ud[i], d[i]))
            .sum();
        assert!((sum - a).abs() <= 1e-13, "{sum} vs {a}");
    }

    #[test]
    fn each_term_has_its_weight_and_its_sign() {
        let c = example();
        // Channel 1 by hand: 2·3² + 2(−0.25)(3)(−1) + 0.3·1² + 0.02·4² + 0 + 0.05·2² − 9·0.5².
        let by_hand = 18.0 + 1.5 + 0.3 + 0.32 + 0.0 + 0.2 - 2.25;
        let r = c.channel(1, 3.0, -1.0, 4.0, 2.0, 0.5);
        assert!((r - by_hand).abs() <= 1e-13, "{r} vs {by_hand}");
        // Without the resistance term, and with n ≠ m: two signal channels, one command.
        let by_channel = c.by_channel(&[3.0, 0.0], &[-1.0, 0.0], &[4.0], &[2.0]);
        // Channel 0's signal: 1·9 + 2·0.5·3·(−1) + 0.1·1; command 0: 0.01·16 + 2·0.003·8 + 0.04·4.
        let by_hand = 9.0 - 3.0 + 0.1 + 0.16 + 0.048 + 0.16;
        assert!(
            (by_channel - by_hand).abs() <= 1e-13,
            "{by_channel} vs {by_hand}"
        );
        // s1 + 2 s2 + s3 = 0.01 + 0.006 + 0.04, up to the rounding of two additions.
        assert!((c.held_input_curvature(0) - 0.056).abs() <= 1e-16);
    }
}
