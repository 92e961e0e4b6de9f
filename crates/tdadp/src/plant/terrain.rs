//! Terrain: the wheel–soil resistance torque T_De and the slope profile of the WMR plant.
//!
//! Per wheel side i (1 = left, 2 = right), with the smooth sign `sgn_ε(x) = tanh(x / ε)`:
//!
//! ```text
//! T_De,i = r_s · F_N,i · [ R_C0 + k_RC · s_i + A_RC · cos(N_lug (ϑ_i − ξ0,i)) ] · sgn_ε(v_i)
//! F_N,i  = m g cos θ / 2,        v_1,2 = v ∓ d ω
//! ```
//!
//! `R_C(s) = R_C0 + k_RC s` is a dimensionless resistance coefficient, linear in the slip s;
//! the cosine is the ripple each time a lug enters the soil. The paper prints the coefficient
//! without a sign; the smooth sign makes the resistance oppose each side's motion and vanish at
//! rest, so that a resting robot is not pushed backwards by the soil (see `docs/model.md`).

use crate::Real;
use serde::{Deserialize, Serialize};

/// Soil and wheel–soil interaction parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Soil {
    /// R_C0: resistance coefficient at zero slip, dimensionless (default 0.084).
    pub rc0: Real,
    /// k_RC: growth of the resistance coefficient with slip, dimensionless (default 0.064).
    pub k_rc: Real,
    /// A_RC: amplitude of the lug ripple, dimensionless (default 0.01).
    pub lug_ripple: Real,
    /// N_lug: number of lugs per wheel (default 15).
    pub lug_count: u32,
    /// ξ0,i: lug phase offset of the left and right wheel, rad (default [0, π/15]).
    pub lug_phase_offset_rad: [Real; 2],
    /// How the lug phase ϑ_i advances: `paper` (ϑ = kT, the paper's Section V) or `wheel`
    /// (integrated from the wheel's rolling speed).
    pub lug_phase: LugPhase,
    /// s_i: wheel slip, dimensionless, the same on both sides (default 0.1).
    pub slip: Real,
    /// ε of the smooth sign tanh(v_i / ε), m/s (default 0.01).
    pub sign_epsilon_m_s: Real,
    /// Optional time at which k_RC changes (soil changes during the run), s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_rc_step_time_s: Option<Real>,
    /// k_RC after `k_rc_step_time_s`, dimensionless.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_rc_after_step: Option<Real>,
}

impl Default for Soil {
    fn default() -> Self {
        Soil {
            rc0: 0.084,
            k_rc: 0.064,
            lug_ripple: 0.01,
            lug_count: 15,
            lug_phase_offset_rad: [0.0, std::f64::consts::PI / 15.0],
            lug_phase: LugPhase::Paper,
            slip: 0.1,
            sign_epsilon_m_s: 0.01,
            k_rc_step_time_s: None,
            k_rc_after_step: None,
        }
    }
}

/// How the lug phase ϑ_i of the resistance ripple advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LugPhase {
    /// ϑ_i(k) = kT, the paper's "θ(k) = kT" read as the lug phase (RESOLVED-7.19).
    Paper,
    /// ϑ̇_i = v_i / (r_s (1 − s_i)): the phase follows the wheel's rotation.
    Wheel,
}

impl Soil {
    /// k_RC in force at time `t_s`.
    pub fn k_rc_at(&self, t_s: Real) -> Real {
        match (self.k_rc_step_time_s, self.k_rc_after_step) {
            (Some(t0), Some(after)) if t_s >= t0 => after,
            _ => self.k_rc,
        }
    }

    /// The resistance coefficient R_C0 + k_RC s + A_RC cos(N_lug (ϑ − ξ0)) at time `t_s` for
    /// wheel side `side` (0 or 1) with lug phase `lug_phase_rad`.
    pub fn coefficient(&self, t_s: Real, side: usize, lug_phase_rad: Real) -> Real {
        let ripple = self.lug_ripple
            * (Real::from(self.lug_count) * (lug_phase_rad - self.lug_phase_offset_rad[side]))
                .cos();
        self.rc0 + self.k_rc_at(t_s) * self.slip + ripple
    }

    /// The smooth sign `tanh(v / ε)` applied to a wheel-side speed.
    pub fn smooth_sign(&self, speed_m_s: Real) -> Real {
        (speed_m_s / self.sign_epsilon_m_s).tanh()
    }
}

/// The terrain slope θ as a function of time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Slope {
    /// `flat` (θ = 0, the paper's default), `constant` (θ = `angle_deg`) or `sine`
    /// (θ = `amplitude_deg` · sin(2π t / `period_s`)).
    pub kind: SlopeKind,
    /// Constant slope angle, degrees (default 0). Used by `constant`.
    pub angle_deg: Real,
    /// Amplitude of the sinusoidal slope, degrees (default 10). Used by `sine`.
    pub amplitude_deg: Real,
    /// Period of the sinusoidal slope, s (default 10). Used by `sine`.
    pub period_s: Real,
    /// ψ: heading with respect to the fall line, degrees (default 0: straight up the slope).
    pub heading_to_fall_line_deg: Real,
}

impl Default for Slope {
    fn default() -> Self {
        Slope {
            kind: SlopeKind::Flat,
            angle_deg: 0.0,
            amplitude_deg: 10.0,
            period_s: 10.0,
            heading_to_fall_line_deg: 0.0,
        }
    }
}

/// Shapes of the slope profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SlopeKind {
    /// θ = 0.
    Flat,
    /// θ = `angle_deg`.
    Constant,
    /// θ = `amplitude_deg` · sin(2π t / `period_s`).
    Sine,
}

impl Slope {
    /// θ at time `t_s`, radians.
    pub fn angle_rad(&self, t_s: Real) -> Real {
        match self.kind {
            SlopeKind::Flat => 0.0,
            SlopeKind::Constant => self.angle_deg.to_radians(),
            SlopeKind::Sine => {
                self.amplitude_deg.to_radians()
                    * (2.0 * std::f64::consts::PI * t_s / self.period_s).sin()
            }
        }
    }
}
