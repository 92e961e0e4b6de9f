//! Which terms a basis has, as a scenario names them (`critic_basis`, `action_terms`, …), and
//! the one factory that stacks them: every controller builds its bases here, giving only its
//! Gaussian part (where the nodes are, how wide).

use super::{Basis, Linear, Quadratic, Stacked};

/// The terms of a basis on ℝⁿ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BasisChoice {
    /// All monomials x_i x_j (critic).
    #[serde(rename = "quadratic")]
    Quadratic,
    /// φ(x) = x (action, resistance).
    #[serde(rename = "linear")]
    Linear,
    /// Zero-shifted Gaussian RBFs on a Halton set.
    #[serde(rename = "rbf")]
    Rbf,
    /// Quadratic terms and zero-shifted RBFs.
    #[serde(rename = "quadratic+rbf")]
    QuadraticRbf,
    /// Linear terms and zero-shifted RBFs.
    #[serde(rename = "linear+rbf")]
    LinearRbf,
}

crate::plain_setting!(BasisChoice);

impl BasisChoice {
    /// The basis on ℝⁿ with these terms; `rbf` makes its Gaussian part when it has one.
    ///
    /// ```
    /// use tdadp::approx::{Basis, BasisChoice, GaussianRbf};
    /// let rbf = || Box::new(GaussianRbf::on_halton(5, &[-1.0; 2], &[1.0; 2], 0.5, true)) as Box<dyn Basis>;
    /// assert_eq!(BasisChoice::Quadratic.build(2, rbf).len(), 3);
    /// assert_eq!(BasisChoice::LinearRbf.build(2, rbf).len(), 2 + 5);
    /// ```
    pub fn build(self, n: usize, rbf: impl FnOnce() -> Box<dyn Basis>) -> Box<dyn Basis> {
        match self {
            BasisChoice::Quadratic => Box::new(Quadratic::new(n)),
            BasisChoice::Linear => Box::new(Linear::new(n)),
            BasisChoice::Rbf => rbf(),
            BasisChoice::QuadraticRbf => {
                Box::new(Stacked::new(vec![Box::new(Quadratic::new(n)), rbf()]))
            }
            BasisChoice::LinearRbf => Box::new(Stacked::new(vec![Box::new(Linear::new(n)), rbf()])),
        }
    }
}
