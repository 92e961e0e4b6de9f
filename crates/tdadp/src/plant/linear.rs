//! A linear plant with state and input delays: `x(k+1) = A x(k − T1) + B u(k − T2)`.
//!
//! The reduction of eq. (1) used by the sanity cases of the ADP core (LQR, LQ game, delayed
//! LQ): `f(x) = A x`, `g = B`, Δ = 0 unless an additive disturbance matrix is configured.

use super::{Plant, PlantInput};
use crate::Real;
use nalgebra::{DMatrix, DVector};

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
