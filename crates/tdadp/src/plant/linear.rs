//! A linear plant with state and input delays: `x(k+1) = A x(k − T1) + B u(k − T2)`.
//!
//! The reduction of eq. (1) used by the sanity cases of the ADP core (LQR, LQ game, delayed
//! LQ): `f(x) = A x`, `g = B`, Δ = 0 unless an additive disturbance matrix is configured.

use super::{Model, ModelSettings, Plant, PlantInput, PlantKind, PlantSettings, read_settings};
use crate::Real;
use crate::config::{check_matrix, check_vector, from_value, matrix};
use crate::error::{ConfigError, Warning};
use crate::reference::ReferenceConfig;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The `linear` plant kind.
pub const KIND: PlantKind = PlantKind {
    name: "linear",
    summary: "x(k+1) = A x(k − T1) + B u(k − T2) of any size",
    read: read_settings::<LinearConfig>,
};

/// The largest linear plant a scenario may name (states and inputs).
pub const MAX_DIM: usize = 64;

/// `[plant]` with `kind = "linear"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearConfig {
    /// A, n × n, rows.
    pub a: Vec<Vec<Real>>,
    /// B, n × m, rows.
    pub b: Vec<Vec<Real>>,
    /// x(0), length n.
    pub x0: Vec<Real>,
}

impl PlantSettings for LinearConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn dims(&self) -> (usize, usize) {
        (self.a.len(), self.b.first().map_or(0, Vec::len))
    }
    fn check(&self) -> Result<Vec<Warning>, ConfigError> {
        let n = self.a.len();
        if n == 0 || n > MAX_DIM {
            return Err(ConfigError::invalid(
                "plant.a",
                format!("{n} rows"),
                format!("a square matrix of 1 ..= {MAX_DIM} rows"),
            ));
        }
        check_matrix("plant.a", &self.a, n, Some(n))?;
        check_matrix("plant.b", &self.b, n, None)?;
        let m = self.b[0].len();
        if m > MAX_DIM {
            return Err(ConfigError::invalid(
                "plant.b",
                format!("{m} columns"),
                format!("at most {MAX_DIM} inputs"),
            ));
        }
        check_vector("plant.x0", &self.x0, n)?;
        Ok(Vec::new())
    }
    fn build(&self, dt_s: Real) -> Box<dyn Plant> {
        Box::new(LinearPlant {
            a: matrix(&self.a),
            b: matrix(&self.b),
            x0: DVector::from_column_slice(&self.x0),
            dt_s,
        })
    }
    fn default_reference(&self) -> ReferenceConfig {
        ReferenceConfig::Zero(Default::default())
    }
    /// The default model is the plant itself (A and B exactly).
    fn read_model(
        &self,
        value: Option<toml::Value>,
        path: &str,
    ) -> Result<Box<dyn ModelSettings>, ConfigError> {
        let mut model = LinearModelConfig {
            a: self.a.clone(),
            b: self.b.clone(),
        };
        if let Some(v) = value {
            let given: PartialLinearModel = from_value(v, path)?;
            model.a = given.a.unwrap_or(model.a);
            model.b = given.b.unwrap_or(model.b);
        }
        Ok(Box::new(model))
    }
}

/// `[controller.model]` as given: either matrix may be left to the plant's.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialLinearModel {
    a: Option<Vec<Vec<Real>>>,
    b: Option<Vec<Vec<Real>>>,
}

/// `[controller.model]` for a `linear` plant: the A and B a controller knows (default: the
/// plant's own).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinearModelConfig {
    /// A, rows.
    pub a: Vec<Vec<Real>>,
    /// B, rows.
    pub b: Vec<Vec<Real>>,
}

impl ModelSettings for LinearModelConfig {
    fn check(&self, path: &str) -> Result<(), ConfigError> {
        let n = self.a.len();
        check_matrix(&format!("{path}.a"), &self.a, n, Some(n))?;
        check_matrix(&format!("{path}.b"), &self.b, n, None)
    }
    fn build(&self, _dt_s: Real) -> Box<dyn Model> {
        Box::new(LinearModel::new(matrix(&self.a), matrix(&self.b)))
    }
}

/// The nominal model `x(k+1) = A x(k) + B u(k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// A.
    pub a: DMatrix<Real>,
    /// B.
    pub b: DMatrix<Real>,
    b_inverse: Option<DMatrix<Real>>,
}

impl LinearModel {
    /// The model of A and B.
    pub fn new(a: DMatrix<Real>, b: DMatrix<Real>) -> Self {
        let b_inverse = if b.is_square() {
            b.clone().try_inverse()
        } else {
            None
        };
        LinearModel { a, b, b_inverse }
    }
}

impl Model for LinearModel {
    fn state_dim(&self) -> usize {
        self.a.nrows()
    }
    fn input_dim(&self) -> usize {
        self.b.ncols()
    }
    fn input_gain(&self) -> DMatrix<Real> {
        self.b.clone()
    }
    fn linearize(&self, _x: &[Real]) -> DMatrix<Real> {
        self.a.clone()
    }
    fn predict(&self, x: &[Real], u: &[Real], next: &mut [Real]) {
        for (i, out) in next.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, xj) in x.iter().enumerate() {
                acc += self.a[(i, j)] * xj;
            }
            for (j, uj) in u.iter().enumerate() {
                acc += self.b[(i, j)] * uj;
            }
            *out = acc;
        }
    }
    /// u = B⁻¹ (next − A x) for a square, invertible B (else zero).
    fn inverse(&self, x: &[Real], next: &[Real], u: &mut [Real]) {
        u.fill(0.0);
        let Some(b_inv) = &self.b_inverse else {
            return;
        };
        let n = x.len();
        for (i, ui) in u.iter_mut().enumerate() {
            for j in 0..n {
                let ax_j: Real = (0..n).map(|l| self.a[(j, l)] * x[l]).sum();
                *ui += b_inv[(i, j)] * (next[j] - ax_j);
            }
        }
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// `x(k+1) = A x(k − T1) + B u(k − T2)` of any size.
#[derive(Debug, Clone)]
pub struct LinearPlant {
    /// A (n × n).
    pub a: DMatrix<Real>,
    /// B (n × m).
    pub b: DMatrix<Real>,
    /// x(0).
    pub x0: DVector<Real>,
    /// Nominal sampling period, s (only the time axis depends on it).
    pub dt_s: Real,
}

impl Plant for LinearPlant {
    fn state_dim(&self) -> usize {
        self.a.nrows()
    }
    fn input_dim(&self) -> usize {
        self.b.ncols()
    }
    fn dt_s(&self) -> Real {
        self.dt_s
    }
    fn state_names(&self) -> Vec<String> {
        (1..=self.a.nrows()).map(|i| format!("x{i}")).collect()
    }
    fn initial_state(&self) -> Vec<Real> {
        self.x0.iter().copied().collect()
    }
    fn step(
        &self,
        input: &PlantInput<'_>,
        _aux: &mut [Real],
        next: &mut [Real],
        _signals: &mut [Real],
    ) {
        let (n, m) = (self.a.nrows(), self.b.ncols());
        for (i, out) in next.iter_mut().enumerate().take(n) {
            let mut acc = 0.0;
            for j in 0..n {
                acc += self.a[(i, j)] * input.delayed_state[j];
            }
            for j in 0..m {
                acc += self.b[(i, j)] * input.applied_input[j];
            }
            *out = acc;
        }
    }
}
