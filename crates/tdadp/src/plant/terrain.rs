//! Terrain: the wheel–soil resistance torque T_De and the slope profile of the WMR plant.
//!
//! Per wheel side i (1 = left, 2 = right), with the smooth sign `sgn_ε(x) = tanh(x / ε)`:
//!
//! ```text
//! T_De,i = r_s · F_N,i · [ R_C0 + k_RC · s_i + A_RC · L(N_lug (ϑ_i − ξ0,i)) ] · sgn_ε(v_i)
//! L(φ)   = cos φ + Σ_{n=2}^{1+H} a_n cos(n φ)
//! F_N,i  = m g cos θ / 2,        v_1,2 = v ∓ d ω
//! ```
//!
//! `R_C(s) = R_C0 + k_RC s` is a dimensionless resistance coefficient, linear in the slip s;
//! L is the ripple each time a lug enters the soil: the paper's cosine, plus optional higher
//! harmonics of the lug-passing frequency with relative amplitudes a_2, a_3, …
//! (`lug_harmonics`, none by default, so that L = cos φ as in the paper). The paper prints the coefficient
//! without a sign; the smooth sign makes the resistance oppose each side's motion and vanish at
//! rest, so that a resting robot is not pushed backwards by the soil (see `docs/model.md`).

use crate::Real;
use crate::config::{NoSettings, all_finite, finite, non_negative, positive};
use crate::error::ConfigError;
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
    /// a_2, a_3, …: amplitudes of the 2nd, 3rd, … harmonics of the lug ripple relative to
    /// A_RC (each in [−1, 1], at most [`MAX_LUG_HARMONICS`]; default none: the paper's pure
    /// cosine). Left out of the resolved scenario when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub lug_harmonics: Vec<Real>,
    /// ξ0,i: lug phase offset of the left and right wheel, rad (default [0, π/15]).
    pub lug_phase_offset_rad: [Real; 2],
    /// How the lug phase ϑ_i advances: `paper` (ϑ = kT, the paper's Section V) or `wheel`
    /// (integrated from the wheel's rolling speed).
    pub lug_phase: LugPhase,
    /// s_i: wheel slip, dimensionless, the same on both sides (default 0.1).
    pub slip: Real,
    /// ε of the smooth sign tanh(v_i / ε), m/s (default 0.01).
    pub sign_epsilon_m_s: Real,
    /// A change of k_RC during the run (the soil changes), if any.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::config::optional_table"
    )]
    pub change: Option<SoilChange>,
}

/// The most higher harmonics `lug_harmonics` may list (the 2nd to the 9th).
pub const MAX_LUG_HARMONICS: usize = 8;

/// `[plant.soil.change]`: from `time_s` on, k_RC is `k_rc`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilChange {
    /// When the soil changes, s (≥ 0).
    pub time_s: Real,
    /// k_RC from then on, dimensionless (≥ 0).
    pub k_rc: Real,
}

impl Default for Soil {
    fn default() -> Self {
        Soil {
            rc0: 0.084,
            k_rc: 0.064,
            lug_ripple: 0.01,
            lug_count: 15,
            lug_harmonics: Vec::new(),
            lug_phase_offset_rad: [0.0, std::f64::consts::PI / 15.0],
            lug_phase: LugPhase::Paper,
            slip: 0.1,
            sign_epsilon_m_s: 0.01,
            change: None,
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
        match &self.change {
            Some(c) if t_s >= c.time_s => c.k_rc,
            _ => self.k_rc,
        }
    }

    /// Checks the soil (`prefix`: its dotted key, e.g. `plant.soil`).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        non_negative(&key("rc0"), self.rc0)?;
        non_negative(&key("k_rc"), self.k_rc)?;
        non_negative(&key("lug_ripple"), self.lug_ripple)?;
        if self.lug_harmonics.len() > MAX_LUG_HARMONICS {
            return Err(ConfigError::invalid(
                key("lug_harmonics"),
                format!("{} values", self.lug_harmonics.len()),
                format!("at most {MAX_LUG_HARMONICS} (the 2nd to the 9th harmonic)"),
            ));
        }
        for (i, &a) in self.lug_harmonics.iter().enumerate() {
            let k = format!("{prefix}.lug_harmonics[{i}]");
            finite(&k, a)?;
            if a.abs() > 1.0 {
                return Err(ConfigError::invalid(
                    k,
                    a,
                    "a relative amplitude in [−1, 1] (a fraction of lug_ripple)",
                ));
            }
        }
        all_finite(&key("lug_phase_offset_rad"), &self.lug_phase_offset_rad)?;
        non_negative(&key("slip"), self.slip)?;
        if self.slip >= 1.0 {
            return Err(ConfigError::invalid(
                key("slip"),
                self.slip,
                "a slip ratio in [0, 1)",
            ));
        }
        positive(&key("sign_epsilon_m_s"), self.sign_epsilon_m_s)?;
        if let Some(c) = &self.change {
            non_negative(&key("change.time_s"), c.time_s)?;
            non_negative(&key("change.k_rc"), c.k_rc)?;
        }
        Ok(())
    }

    /// The resistance coefficient R_C0 + k_RC s + A_RC L(N_lug (ϑ − ξ0)) at time `t_s` for
    /// wheel side `side` (0 or 1) with lug phase `lug_phase_rad` (the module's equation; with
    /// no `lug_harmonics` L is the cosine alone, computed exactly as the paper's term).
    pub fn coefficient(&self, t_s: Real, side: usize, lug_phase_rad: Real) -> Real {
        let phase = Real::from(self.lug_count) * (lug_phase_rad - self.lug_phase_offset_rad[side]);
        let mut shape = phase.cos();
        for (i, &a) in self.lug_harmonics.iter().enumerate() {
            shape += a * ((i + 2) as Real * phase).cos();
        }
        self.rc0 + self.k_rc_at(t_s) * self.slip + self.lug_ripple * shape
    }

    /// The smooth sign `tanh(v / ε)` applied to a wheel-side speed.
    pub fn smooth_sign(&self, speed_m_s: Real) -> Real {
        (speed_m_s / self.sign_epsilon_m_s).tanh()
    }
}

/// `[plant.slope]` with `kind = "constant"`: θ = `angle_deg`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstantSlope {
    /// Slope angle, degrees (|θ| < 90; default 0).
    pub angle_deg: Real,
    /// ψ: heading with respect to the fall line, degrees (default 0: straight up the slope).
    pub heading_to_fall_line_deg: Real,
}

/// `[plant.slope]` with `kind = "sine"`: θ = `amplitude_deg` · sin(2π t / `period_s`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SineSlope {
    /// Amplitude, degrees (|·| < 90; default 10).
    pub amplitude_deg: Real,
    /// Period, s (> 0; default 10).
    pub period_s: Real,
    /// ψ: heading with respect to the fall line, degrees (default 0).
    pub heading_to_fall_line_deg: Real,
}

impl Default for SineSlope {
    fn default() -> Self {
        SineSlope {
            amplitude_deg: 10.0,
            period_s: 10.0,
            heading_to_fall_line_deg: 0.0,
        }
    }
}

kinded! {
    /// The terrain slope θ as a function of time (`[plant.slope]`), by `kind`.
    pub enum Slope {
        /// θ = 0 (the paper's default).
        "flat" => Flat(NoSettings),
        /// A constant slope.
        "constant" => Constant(ConstantSlope),
        /// A sinusoidal hill profile.
        "sine" => Sine(SineSlope),
    }
}

impl Default for Slope {
    fn default() -> Self {
        Slope::Flat(NoSettings {})
    }
}

impl Slope {
    /// θ at time `t_s`, radians.
    pub fn angle_rad(&self, t_s: Real) -> Real {
        match self {
            Slope::Flat(_) => 0.0,
            Slope::Constant(c) => c.angle_deg.to_radians(),
            Slope::Sine(s) => {
                s.amplitude_deg.to_radians() * (2.0 * std::f64::consts::PI * t_s / s.period_s).sin()
            }
        }
    }

    /// ψ, the heading with respect to the fall line, radians (0 on flat ground).
    pub fn heading_rad(&self) -> Real {
        match self {
            Slope::Flat(_) => 0.0,
            Slope::Constant(c) => c.heading_to_fall_line_deg.to_radians(),
            Slope::Sine(s) => s.heading_to_fall_line_deg.to_radians(),
        }
    }

    /// Checks the slope (`prefix`: its dotted key, e.g. `plant.slope`).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let below_90 = |k: &str, v: Real| {
            finite(&key(k), v)?;
            if v.abs() >= 90.0 {
                return Err(ConfigError::invalid(key(k), v, "|·| < 90 degrees"));
            }
            Ok(())
        };
        match self {
            Slope::Flat(_) => Ok(()),
            Slope::Constant(c) => {
                below_90("angle_deg", c.angle_deg)?;
                finite(&key("heading_to_fall_line_deg"), c.heading_to_fall_line_deg)
            }
            Slope::Sine(s) => {
                below_90("amplitude_deg", s.amplitude_deg)?;
                positive(&key("period_s"), s.period_s)?;
                finite(&key("heading_to_fall_line_deg"), s.heading_to_fall_line_deg)
            }
        }
    }
}

plain_setting!(ConstantSlope, SineSlope, Soil);
