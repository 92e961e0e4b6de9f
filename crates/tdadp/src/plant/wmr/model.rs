//! `[controller.model]` of a `wmr` plant: the robot as a controller's designer knows it, and
//! the nominal model built from it.

use super::WmrParams;
use crate::Real;
use crate::error::ConfigError;
use crate::plant::terrain::{Slope, Soil};
use crate::plant::{Model, ModelSettings};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// The soil as a nominal model knows it: no lug ripple, no change during the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NominalSoil {
    /// R_C0 (default 0.084).
    pub rc0: Real,
    /// k_RC (default 0.064).
    pub k_rc: Real,
    /// s (default 0.1).
    pub slip: Real,
    /// ε of the smooth sign, m/s (default 0.01).
    pub sign_epsilon_m_s: Real,
}

impl Default for NominalSoil {
    fn default() -> Self {
        let soil = Soil::default();
        NominalSoil {
            rc0: soil.rc0,
            k_rc: soil.k_rc,
            slip: soil.slip,
            sign_epsilon_m_s: soil.sign_epsilon_m_s,
        }
    }
}

/// `[controller.model]` for a `wmr` plant: the robot as a controller's designer knows it (flat
/// ground, nominal soil, no lug ripple, no delay). Defaults: the paper's parameter table
/// (docs/model.md), whatever the true plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WmrModelConfig {
    /// m, kg.
    pub mass_kg: Real,
    /// I, kg·m².
    pub inertia_kg_m2: Real,
    /// r, m.
    pub wheel_radius_m: Real,
    /// h, m.
    pub lug_height_m: Real,
    /// λ_s.
    pub lug_ratio: Real,
    /// d, m.
    pub half_track_m: Real,
    /// d2, m.
    pub com_offset_m: Real,
    /// g, m/s².
    pub gravity_m_s2: Real,
    /// β, degrees.
    pub body_pitch_deg: Real,
    /// c_v, N·s/m.
    pub viscous_v_n_s_m: Real,
    /// c_ω, N·m·s.
    pub viscous_omega_n_m_s: Real,
    /// The nominal soil.
    #[serde(deserialize_with = "crate::config::table")]
    pub soil: NominalSoil,
}

impl Default for WmrModelConfig {
    fn default() -> Self {
        let p = WmrParams::default();
        WmrModelConfig {
            mass_kg: p.mass_kg,
            inertia_kg_m2: p.inertia_kg_m2,
            wheel_radius_m: p.wheel_radius_m,
            lug_height_m: p.lug_height_m,
            lug_ratio: p.lug_ratio,
            half_track_m: p.half_track_m,
            com_offset_m: p.com_offset_m,
            gravity_m_s2: p.gravity_m_s2,
            body_pitch_deg: p.body_pitch_deg,
            viscous_v_n_s_m: p.viscous_v_n_s_m,
            viscous_omega_n_m_s: p.viscous_omega_n_m_s,
            soil: NominalSoil::default(),
        }
    }
}

impl WmrModelConfig {
    /// The model as plant parameters (no ripple, flat ground, no soil change).
    pub fn params(&self) -> WmrParams {
        WmrParams {
            mass_kg: self.mass_kg,
            inertia_kg_m2: self.inertia_kg_m2,
            wheel_radius_m: self.wheel_radius_m,
            lug_height_m: self.lug_height_m,
            lug_ratio: self.lug_ratio,
            half_track_m: self.half_track_m,
            com_offset_m: self.com_offset_m,
            gravity_m_s2: self.gravity_m_s2,
            body_pitch_deg: self.body_pitch_deg,
            viscous_v_n_s_m: self.viscous_v_n_s_m,
            viscous_omega_n_m_s: self.viscous_omega_n_m_s,
            soil: Soil {
                rc0: self.soil.rc0,
                k_rc: self.soil.k_rc,
                lug_ripple: 0.0,
                slip: self.soil.slip,
                sign_epsilon_m_s: self.soil.sign_epsilon_m_s,
                ..Soil::default()
            },
            slope: Slope::default(),
        }
    }
}

impl ModelSettings for WmrModelConfig {
    fn check(&self, path: &str) -> Result<(), ConfigError> {
        self.params().check(path)
    }
    fn build(&self, dt_s: Real) -> Box<dyn Model> {
        Box::new(WmrModel {
            params: self.params(),
            dt_s,
        })
    }
}

/// The WMR's nominal model: the Euler step of eq. (72) on flat ground with the nominal soil,
/// no lug ripple, no delay.
#[derive(Debug, Clone, PartialEq)]
pub struct WmrModel {
    /// The nominal parameters.
    pub params: WmrParams,
    /// T, s.
    pub dt_s: Real,
}

impl Model for WmrModel {
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn input_gain(&self) -> DMatrix<Real> {
        let g = self.params.input_gain(self.dt_s);
        DMatrix::from_fn(2, 2, |i, j| g[i][j])
    }
    /// The Jacobian of the nominal step at `x` under the torque that holds it (central
    /// differences of the nominal acceleration, h = 1e-6): `A = I + T ∂ξ̇/∂ξ`.
    fn linearize(&self, x: &[Real]) -> DMatrix<Real> {
        let p = &self.params;
        let x = [x[0], x[1]];
        let tau0 = p.nominal_inverse_dynamics(x, [0.0, 0.0]);
        let h = 1e-6;
        let mut a = DMatrix::identity(2, 2);
        for j in 0..2 {
            let (mut plus, mut minus) = (x, x);
            plus[j] += h;
            minus[j] -= h;
            let (fp, fm) = (p.nominal_accel(plus, tau0), p.nominal_accel(minus, tau0));
            for i in 0..2 {
                a[(i, j)] += self.dt_s * (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        a
    }
    fn predict(&self, x: &[Real], u: &[Real], next: &mut [Real]) {
        let accel = self.params.nominal_accel([x[0], x[1]], [u[0], u[1]]);
        next[0] = x[0] + self.dt_s * accel[0];
        next[1] = x[1] + self.dt_s * accel[1];
    }
    fn inverse(&self, x: &[Real], next: &[Real], u: &mut [Real]) {
        let rate = [(next[0] - x[0]) / self.dt_s, (next[1] - x[1]) / self.dt_s];
        let tau = self.params.nominal_inverse_dynamics([x[0], x[1]], rate);
        u[0] = tau[0];
        u[1] = tau[1];
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
