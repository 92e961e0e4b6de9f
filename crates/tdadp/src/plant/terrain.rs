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
use crate::config::{NoSettings, Rule};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

settings! {
    /// Soil and wheel–soil interaction parameters (`[plant.soil]` of a `wmr` plant).
    pub struct Soil {
        /// R_C0, resistance coefficient at zero slip.
        rc0: Real = 0.084; "–"; Rule::NON_NEGATIVE,
        /// k_RC, growth of the resistance coefficient with slip.
        k_rc: Real = 0.064; "–"; Rule::NON_NEGATIVE,
        /// A_RC, amplitude of the lug ripple.
        lug_ripple: Real = 0.01; "–"; Rule::NON_NEGATIVE,
        /// N_lug, lugs per wheel.
        lug_count: u32 = 15; "lugs"; Rule::ANY,
        /// [a_2, a_3, …]: amplitudes of the 2nd, 3rd, … harmonics of the lug ripple as
        /// fractions of `lug_ripple`, at most 8 values (empty: the paper's pure cosine, and the
        /// key is left out of the resolved scenario; docs/model.md §3).
        #[serde(skip_serializing_if = "Vec::is_empty")]
        lug_harmonics: Vec<Real> = Vec::new(); shown "`[]`"; "–";
            Rule::closed(-1.0, 1.0).says("a finite relative amplitude in [−1, 1] (a fraction of lug_ripple)"),
        /// ξ0, the lug phase offset of the left and right wheel.
        lug_phase_offset_rad: [Real; 2] = [0.0, std::f64::consts::PI / 15.0]; shown "[0, π/15]"; "rad"; Rule::FINITE,
        /// How the lug phase ϑ_i advances: `"paper"` (ϑ = kT, the paper's Section V) or
        /// `"wheel"` (integrated from the wheel's rolling speed).
        lug_phase: LugPhase = LugPhase::Paper; shown "`\"paper\"`"; "–"; Rule::ANY,
        /// s, the wheel slip, the same on both sides.
        slip: Real = 0.1; "–"; Rule::closed_open(0.0, 1.0).says("a slip ratio in [0, 1)"),
        /// ε of the smooth sign tanh(v_i / ε).
        sign_epsilon_m_s: Real = 0.01; "m/s"; Rule::POSITIVE,
        /// A change of k_RC during the run, `{ time_s, k_rc }` (absent: none); its keys:
        #[serde(
            skip_serializing_if = "Option::is_none",
            deserialize_with = "crate::config::optional_table"
        )]
        change: Option<SoilChange> = None; "–"; Rule::ANY,
    }
}

/// The most higher harmonics `lug_harmonics` may list (the 2nd to the 9th).
pub const MAX_LUG_HARMONICS: usize = 8;

settings! {
    /// `[plant.soil.change]`: from `time_s` on, k_RC is `k_rc`.
    pub struct SoilChange required {
        /// `change`: when the soil changes.
        time_s: Real; "s"; Rule::NON_NEGATIVE,
        /// `change`: k_RC from then on.
        k_rc: Real; "–"; Rule::NON_NEGATIVE,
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

    /// The rule the declaration cannot state: at most [`MAX_LUG_HARMONICS`] harmonics
    /// (`prefix`: the soil's dotted key, e.g. `plant.soil`; each key's range is checked with
    /// the section holding the soil, [`Setting::check_value`](crate::config::Setting::check_value)).
    pub fn check_harmonics(&self, prefix: &str) -> Result<(), ConfigError> {
        if self.lug_harmonics.len() > MAX_LUG_HARMONICS {
            return Err(ConfigError::invalid(
                format!("{prefix}.lug_harmonics"),
                format!("{} values", self.lug_harmonics.len()),
                format!("at most {MAX_LUG_HARMONICS} (the 2nd to the 9th harmonic)"),
            ));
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

settings! {
    /// `[plant.slope]` with `kind = "constant"`: θ = `angle_deg`.
    pub struct ConstantSlope {
        /// θ, the slope angle.
        angle_deg: Real = 0.0; "deg"; Rule::open(-90.0, 90.0).says("|·| < 90 degrees"),
        /// ψ, the heading with respect to the fall line (0: straight up the slope).
        heading_to_fall_line_deg: Real = 0.0; "deg"; Rule::FINITE,
    }
}

settings! {
    /// `[plant.slope]` with `kind = "sine"`: θ = `amplitude_deg` · sin(2π t / `period_s`).
    pub struct SineSlope {
        /// The amplitude of θ = amplitude · sin(2π t / period).
        amplitude_deg: Real = 10.0; "deg"; Rule::open(-90.0, 90.0).says("|·| < 90 degrees"),
        /// Its period.
        period_s: Real = 10.0; "s"; Rule::POSITIVE,
        /// ψ, the heading with respect to the fall line.
        heading_to_fall_line_deg: Real = 0.0; "deg"; Rule::FINITE,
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
}

plain_setting!(LugPhase);
