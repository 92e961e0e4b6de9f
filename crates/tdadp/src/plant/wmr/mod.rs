//! The wheeled mobile robot on deformable soil of the seed paper's Section V, eq. (70)–(73).
//!
//! State ξ = [v, ω] (forward speed m/s, yaw rate rad/s), input τ = [τ1, τ2] (left and right
//! wheel-side torques, N·m). The dynamics, eq. (70):
//!
//! ```text
//! M ξ̇ + A ξ + G = B (τ − T_De) − F_R
//! M = [[m cos β, 0], [0, I]]            A = [[−m β̇ sin β, m d2 ω], [0, 0]]
//! G = [m g sin θ cos ψ, 0]ᵀ             B = (1/r_s) [[1, 1], [−d, d]]
//! F_R = [c_v v, c_ω ω]ᵀ                 r_s = r + λ_s h
//! ```
//!
//! rewritten as eq. (71), `ξ̇ = Υ ξ + Γ τ + Ω` with `Υ = −M⁻¹A`, `Γ = M⁻¹B` and
//! `Ω = −M⁻¹(B T_De + F_R + G)` (the sign of Ω derived from eq. (70); the paper's printed Ω
//! contradicts it). With the delays of eq. (72), `ξ̇(t) = Υ ξ(t − μ1) + Γ τ(t − μ2) + Ω(t)`,
//! sampled at T:
//!
//! - [`Discretization::Euler`] (default): `ξ(k+1) = ξ(k) + T Υ ξ(k − T1) + T Γ τ(k − T2) + T Ω(k)`;
//! - [`Discretization::Literal73`]: eq. (73) as printed,
//!   `ξ(k+1) = (I + T Υ) ξ(k − T1) + T Γ τ(k − T2) + T Ω(k)`, which delays the identity too.
//!
//! Υ is evaluated with the current ω (A holds φ̇ = ω), so the delayed state enters only through
//! the `−d2 ω(k) ω(k − T1)` term of the first row (β = 0).

use super::terrain::{LugPhase, Slope, Soil};
use super::{Plant, PlantInput, PlantNames};
use crate::Real;
use crate::config::{Rule, Setting};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// How eq. (72) is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Discretization {
    /// Euler step of eq. (72): the identity acts on ξ(k). Default.
    #[default]
    Euler,
    /// eq. (73) literally: the identity acts on ξ(k − T1).
    #[serde(rename = "literal-73")]
    Literal73,
}

settings! {
    /// Physical parameters of the robot (SI units). Defaults are the parameter table of
    /// `docs/model.md`.
    pub struct WmrParams {
        /// m, total mass.
        mass_kg: Real = 26.4; "kg"; Rule::POSITIVE,
        /// I, yaw moment of inertia.
        inertia_kg_m2: Real = 1.0; "kg·m²"; Rule::POSITIVE,
        /// r, wheel radius.
        wheel_radius_m: Real = 0.09; "m"; Rule::POSITIVE,
        /// h, lug height.
        lug_height_m: Real = 0.01; "m"; Rule::NON_NEGATIVE,
        /// λ_s, lug effectiveness ratio in r_s = r + λ_s h.
        lug_ratio: Real = 0.5; "–"; Rule::NON_NEGATIVE,
        /// d, half track (wheel side to centre line).
        half_track_m: Real = 0.20; "m"; Rule::POSITIVE,
        /// d2, centre of mass ahead of the axle.
        com_offset_m: Real = 0.05; "m"; Rule::FINITE,
        /// g, gravitational acceleration (1.62 for the Moon).
        gravity_m_s2: Real = 9.81; "m/s²"; Rule::NON_NEGATIVE,
        /// β, body pitch, constant (so β̇ = 0), \|β\| < 90.
        body_pitch_deg: Real = 0.0; "deg"; Rule::FINITE,
        /// c_v, viscous drive-train loss on v.
        viscous_v_n_s_m: Real = 0.5; "N·s/m"; Rule::NON_NEGATIVE,
        /// c_ω, viscous drive-train loss on ω.
        viscous_omega_n_m_s: Real = 0.05; "N·m·s"; Rule::NON_NEGATIVE,
        /// Wheel–soil interaction, `[plant.soil]`; its keys:
        #[serde(deserialize_with = "crate::config::table")]
        soil: Soil = Soil::default(); shown "a table"; "–"; Rule::ANY,
        /// Terrain slope profile, `[plant.slope]`: `"flat"` (θ = 0, no other keys),
        /// `"constant"` or `"sine"`, by `kind`; their keys:
        slope: Slope = Slope::default(); shown "`\"flat\"`"; "–"; Rule::ANY,
    }
}

impl WmrParams {
    /// Checks the physical parameters, the soil and the slope (`prefix`: their dotted key).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        self.check_value(prefix, Rule::ANY)?;
        if self.body_pitch_deg.abs() >= 90.0 {
            return Err(ConfigError::invalid(
                format!("{prefix}.body_pitch_deg"),
                self.body_pitch_deg,
                "|β| < 90",
            ));
        }
        self.soil.check_harmonics(&format!("{prefix}.soil"))
    }

    /// r_s = r + λ_s h: the lug-corrected (equivalent shearing) wheel radius, m.
    pub fn shear_radius_m(&self) -> Real {
        self.wheel_radius_m + self.lug_ratio * self.lug_height_m
    }

    /// Diagonal of M: [m cos β, I].
    fn mass_diag(&self) -> [Real; 2] {
        [
            self.mass_kg * self.body_pitch_deg.to_radians().cos(),
            self.inertia_kg_m2,
        ]
    }

    /// B τ: generalized force [F, N] of wheel torques τ.
    pub fn input_force(&self, tau: [Real; 2]) -> [Real; 2] {
        let rs = self.shear_radius_m();
        [
            (tau[0] + tau[1]) / rs,
            self.half_track_m * (tau[1] - tau[0]) / rs,
        ]
    }

    /// B⁻¹ [F, N]: the wheel torques producing the generalized force [F, N].
    pub fn force_to_torque(&self, force: [Real; 2]) -> [Real; 2] {
        let rs = self.shear_radius_m();
        let n_over_d = force[1] / self.half_track_m;
        [
            0.5 * rs * (force[0] - n_over_d),
            0.5 * rs * (force[0] + n_over_d),
        ]
    }

    /// Γ τ = M⁻¹ B τ: the acceleration [v̇, ω̇] the torques τ produce.
    pub fn input_accel(&self, tau: [Real; 2]) -> [Real; 2] {
        let f = self.input_force(tau);
        let m = self.mass_diag();
        [f[0] / m[0], f[1] / m[1]]
    }

    /// The torques that produce the acceleration `accel` (the inverse of [`Self::input_accel`]).
    pub fn accel_to_torque(&self, accel: [Real; 2]) -> [Real; 2] {
        let m = self.mass_diag();
        self.force_to_torque([m[0] * accel[0], m[1] * accel[1]])
    }

    /// Wheel-side speeds v_1,2 = v ∓ d ω, m/s.
    pub fn side_speeds(&self, xi: [Real; 2]) -> [Real; 2] {
        [
            xi[0] - self.half_track_m * xi[1],
            xi[0] + self.half_track_m * xi[1],
        ]
    }

    /// T_De: wheel–soil resistance torque per side, N·m, at time `t_s`, state `xi`, slope
    /// `theta_rad`, lug phases `lug_phase_rad`; `with_ripple = false` drops the lug term.
    pub fn resistance_torque(
        &self,
        t_s: Real,
        xi: [Real; 2],
        theta_rad: Real,
        lug_phase_rad: [Real; 2],
        with_ripple: bool,
    ) -> [Real; 2] {
        let normal_load = self.mass_kg * self.gravity_m_s2 * theta_rad.cos() / 2.0;
        let rs = self.shear_radius_m();
        let speeds = self.side_speeds(xi);
        let mut out = [0.0; 2];
        for side in 0..2 {
            let coeff = if with_ripple {
                self.soil.coefficient(t_s, side, lug_phase_rad[side])
            } else {
                self.soil.rc0 + self.soil.k_rc * self.soil.slip
            };
            out[side] = rs * normal_load * coeff * self.soil.smooth_sign(speeds[side]);
        }
        out
    }

    /// The continuous-time right-hand side pieces of eq. (71)–(72): returns
    /// `(Υ(ω) ξ_delayed, Γ τ, Ω)` for the current ω, the delayed state, the applied torque, the
    /// resistance torque `t_de` and slope θ.
    fn rates(
        &self,
        xi: [Real; 2],
        xi_delayed: [Real; 2],
        tau: [Real; 2],
        t_de: [Real; 2],
        theta_rad: Real,
    ) -> ([Real; 2], [Real; 2], [Real; 2]) {
        let m = self.mass_diag();
        // Υ ξ(k−T1) = −M⁻¹ A(ω(k)) ξ(k−T1); β̇ = 0 leaves only the m d2 ω term of A.
        let a_xi = self.mass_kg * self.com_offset_m * xi[1] * xi_delayed[1];
        let upsilon_xi = [-a_xi / m[0], 0.0];
        let gamma_tau = self.input_accel(tau);
        // Ω = −M⁻¹ (B T_De + F_R + G), eq. (71) with the sign derived from eq. (70).
        let b_tde = self.input_force(t_de);
        let f_r = [
            self.viscous_v_n_s_m * xi[0],
            self.viscous_omega_n_m_s * xi[1],
        ];
        let psi = self.slope.heading_rad();
        let g = [
            self.mass_kg * self.gravity_m_s2 * theta_rad.sin() * psi.cos(),
            0.0,
        ];
        let omega = [
            -(b_tde[0] + f_r[0] + g[0]) / m[0],
            -(b_tde[1] + f_r[1] + g[1]) / m[1],
        ];
        (upsilon_xi, gamma_tau, omega)
    }

    /// Nominal acceleration ξ̇ = Υξ + Γτ + Ω at state `xi` under torque `tau`, on flat ground
    /// with the nominal soil (no lug ripple), no delay: the model a designer may linearize.
    pub fn nominal_accel(&self, xi: [Real; 2], tau: [Real; 2]) -> [Real; 2] {
        let t_de = self.resistance_torque(0.0, xi, 0.0, [0.0; 2], false);
        let (u, g, o) = self.rates(xi, xi, tau, t_de, 0.0);
        [u[0] + g[0] + o[0], u[1] + g[1] + o[1]]
    }

    /// The input gain of the sampled model, g = T Γ = T M⁻¹ B (eq. (73)), row-major 2 × 2.
    pub fn input_gain(&self, dt_s: Real) -> [[Real; 2]; 2] {
        let c1 = self.input_accel([1.0, 0.0]);
        let c2 = self.input_accel([0.0, 1.0]);
        [[dt_s * c1[0], dt_s * c2[0]], [dt_s * c1[1], dt_s * c2[1]]]
    }

    /// Nominal inverse dynamics: the torque that gives acceleration `accel` at state `xi` on
    /// flat ground with the nominal soil (no lug ripple, no soil change), no delay.
    /// This is the model a model-based feedforward may know.
    pub fn nominal_inverse_dynamics(&self, xi: [Real; 2], accel: [Real; 2]) -> [Real; 2] {
        let t_de = self.resistance_torque(0.0, xi, 0.0, [0.0; 2], false);
        let (upsilon_xi, _, omega) = self.rates(xi, xi, [0.0; 2], t_de, 0.0);
        // accel = Υξ + Γτ + Ω  ⇒  Γτ = accel − Υξ − Ω.
        self.accel_to_torque([
            accel[0] - upsilon_xi[0] - omega[0],
            accel[1] - upsilon_xi[1] - omega[1],
        ])
    }
}

/// The WMR plant: [`WmrParams`] plus the sampling period and discretization.
#[derive(Debug, Clone)]
pub struct Wmr {
    /// Physical parameters.
    pub params: WmrParams,
    /// Sampling period T, s.
    pub dt_s: Real,
    /// How eq. (72) is sampled.
    pub discretization: Discretization,
    /// ξ(0) = [v, ω].
    pub initial_state: [Real; 2],
}

impl Wmr {
    /// Index of the signals this plant reports, in [`Plant::signal_names`] order.
    pub const SIGNALS: [&'static str; 3] = ["resistance_1_nm", "resistance_2_nm", "slope_rad"];
}

/// The state ξ = [v, ω] of the robot's plants (`wmr`, `wmr-terra`).
pub const STATE_NAMES: [&str; 2] = ["v", "omega"];
/// Their units.
pub const STATE_UNITS: [&str; 2] = ["m/s", "rad/s"];
/// What the robot's encoders give a controller besides ξ: the wheels' lug phases ϑ_1, ϑ_2, rad
/// (declared alike by both plants, so that every controller runs on both).
pub const MEASUREMENTS: [&str; 2] = ["lug_phase_1_rad", "lug_phase_2_rad"];

/// The names of a robot plant reporting `signals`, as [`PlantNames`] (its settings know them
/// without building it).
pub(crate) fn robot_names(signals: &[&str]) -> PlantNames {
    let owned = |names: &[&str]| names.iter().map(|s| s.to_string()).collect();
    PlantNames {
        states: owned(&STATE_NAMES),
        signals: owned(signals),
        measurements: owned(&MEASUREMENTS),
    }
}

/// The [`Plant`] methods that size and name a robot plant (two states, two wheel-side torques
/// in N·m, its `SIGNALS`, the lug phases as measurements): one copy for `wmr` and `wmr-terra`.
macro_rules! robot_plant_names {
    () => {
        fn state_dim(&self) -> usize {
            2
        }
        fn input_dim(&self) -> usize {
            2
        }
        fn state_names(&self) -> Vec<String> {
            $crate::plant::wmr::robot_names(&Self::SIGNALS).states
        }
        fn state_units(&self) -> Vec<String> {
            $crate::plant::wmr::STATE_UNITS.map(String::from).to_vec()
        }
        fn input_unit(&self) -> String {
            "N·m".into()
        }
        fn signal_names(&self) -> Vec<String> {
            $crate::plant::wmr::robot_names(&Self::SIGNALS).signals
        }
        fn measurement_names(&self) -> Vec<String> {
            $crate::plant::wmr::robot_names(&Self::SIGNALS).measurements
        }
    };
}
pub(crate) use robot_plant_names;

impl Plant for Wmr {
    robot_plant_names!();
    fn dt_s(&self) -> Real {
        self.dt_s
    }
    fn initial_state(&self) -> Vec<Real> {
        self.initial_state.to_vec()
    }
    /// The lug phases ϑ_1, ϑ_2 (rad).
    fn aux_dim(&self) -> usize {
        2
    }
    /// The wheels' lug phases ϑ_1, ϑ_2 as the encoders give them, rad: the integrated rolling
    /// angle under `lug_phase = "wheel"`, and kT under `"paper"` (where the paper ties the
    /// ripple's phase to time, RESOLVED-7.19).
    fn measure(&self, step: usize, _state: &[Real], aux: &[Real], out: &mut [Real]) {
        match self.params.soil.lug_phase {
            LugPhase::Paper => out.fill(step as Real * self.dt_s),
            LugPhase::Wheel => out.copy_from_slice(&aux[..2]),
        }
    }

    fn step(
        &self,
        input: &PlantInput<'_>,
        aux: &mut [Real],
        next: &mut [Real],
        signals: &mut [Real],
    ) {
        let t = input.step as Real * self.dt_s;
        let p = &self.params;
        let xi = [input.state[0], input.state[1]];
        let xi_del = [input.delayed_state[0], input.delayed_state[1]];
        let tau = [input.applied_input[0], input.applied_input[1]];
        let lug = match p.soil.lug_phase {
            LugPhase::Paper => [t, t],
            LugPhase::Wheel => [aux[0], aux[1]],
        };
        let theta = p.slope.angle_rad(t);
        let t_de = p.resistance_torque(t, xi, theta, lug, true);
        let (upsilon_xi, gamma_tau, omega) = p.rates(xi, xi_del, tau, t_de, theta);
        let base = match self.discretization {
            Discretization::Euler => xi,
            Discretization::Literal73 => xi_del,
        };
        for i in 0..2 {
            next[i] = base[i] + self.dt_s * (upsilon_xi[i] + gamma_tau[i] + omega[i]);
        }
        if p.soil.lug_phase == LugPhase::Wheel {
            let speeds = p.side_speeds(xi);
            let rolling = p.shear_radius_m() * (1.0 - p.soil.slip);
            for side in 0..2 {
                aux[side] += self.dt_s * speeds[side] / rolling;
            }
        }
        signals[0] = t_de[0];
        signals[1] = t_de[1];
        signals[2] = theta;
    }
}

mod config;
mod model;
#[cfg(test)]
mod tests;

pub use config::{KIND, WmrConfig};
pub use model::{NominalSoil, WmrModel, WmrModelConfig};
