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
use super::{Model, ModelSettings, Plant, PlantInput, PlantKind, PlantSettings};
use crate::Real;
use crate::config::{Rule, Setting, check_vector, from_value};
use crate::error::{ConfigError, Warning};
use crate::reference::ReferenceConfig;
use nalgebra::DMatrix;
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
        /// Wheel–soil interaction, `[plant.soil]`.
        #[serde(deserialize_with = "crate::config::table")]
        soil: Soil = Soil::default(); shown "see below"; "–"; Rule::ANY,
        /// Terrain slope profile, `[plant.slope]`.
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
        self.soil.check(&format!("{prefix}.soil"))?;
        self.slope.check(&format!("{prefix}.slope"))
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

impl Plant for Wmr {
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn dt_s(&self) -> Real {
        self.dt_s
    }
    fn state_names(&self) -> Vec<String> {
        vec!["v".into(), "omega".into()]
    }
    fn state_units(&self) -> Vec<String> {
        vec!["m/s".into(), "rad/s".into()]
    }
    fn input_unit(&self) -> String {
        "N·m".into()
    }
    fn initial_state(&self) -> Vec<Real> {
        self.initial_state.to_vec()
    }
    /// The lug phases ϑ_1, ϑ_2 (rad).
    fn aux_dim(&self) -> usize {
        2
    }
    fn signal_names(&self) -> Vec<String> {
        Self::SIGNALS.iter().map(|s| s.to_string()).collect()
    }
    /// The wheels' lug phases ϑ_1, ϑ_2 as the encoders give them, rad: the integrated rolling
    /// angle under `lug_phase = "wheel"`, and kT under `"paper"` (where the paper ties the
    /// ripple's phase to time, RESOLVED-7.19).
    fn measurement_names(&self) -> Vec<String> {
        vec!["lug_phase_1_rad".into(), "lug_phase_2_rad".into()]
    }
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

/// The `wmr` plant kind.
pub const KIND: PlantKind = PlantKind {
    name: "wmr",
    summary: "the wheeled mobile robot on deformable soil of Section V, eq. (70)–(73)",
    read: read_wmr,
};

fn read_wmr(value: toml::Value, path: &str) -> Result<Box<dyn PlantSettings>, ConfigError> {
    let toml::Value::Table(mut t) = value else {
        return Err(ConfigError::parse(path, "expected a table"));
    };
    let mut config = WmrConfig::default();
    if let Some(v) = t.remove("discretization") {
        config.discretization = from_value(v, &format!("{path}.discretization"))?;
    }
    if let Some(v) = t.remove("initial_state") {
        config.initial_state = from_value(v, &format!("{path}.initial_state"))?;
    }
    config.params = from_value(toml::Value::Table(t), path)?;
    Ok(Box::new(config))
}

/// `[plant]` with `kind = "wmr"`: the discretization, the initial state and the robot's
/// physical parameters, soil and slope.
/// (Read by hand, as three sections of one table; written as one, with the parameters
/// flattened.)
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct WmrConfig {
    /// `euler` (default, Euler step of eq. (72)) or `literal-73` (eq. (73) as printed).
    pub discretization: Discretization,
    /// ξ(0) = [v, ω], [m/s, rad/s] (default [0, 0]).
    pub initial_state: [Real; 2],
    /// Physical parameters, soil and slope.
    #[serde(flatten)]
    pub params: WmrParams,
}

impl PlantSettings for WmrConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn dims(&self) -> (usize, usize) {
        (2, 2)
    }
    fn check(&self) -> Result<Vec<Warning>, ConfigError> {
        self.params.check("plant")?;
        check_vector("plant.initial_state", &self.initial_state, 2)?;
        Ok(Vec::new())
    }
    fn build(&self, dt_s: Real) -> Box<dyn Plant> {
        Box::new(Wmr {
            params: self.params.clone(),
            dt_s,
            discretization: self.discretization,
            initial_state: self.initial_state,
        })
    }
    fn default_reference(&self) -> ReferenceConfig {
        ReferenceConfig::Paper(Default::default())
    }
    fn planar_pose(&self) -> bool {
        true
    }
    /// The lug term's first harmonic in ξ(k+1) (Euler of eq. (72), flat ground, at speed where
    /// sgn ≈ 1), per step at `dt_s`: per side T F_N A_RC / (m cos β) on v and T d F_N A_RC / I
    /// on ω (F_N = m g / 2), and, when both sides share one phase (`lug_phase = "paper"`),
    /// their sum |e^{jNξ0_1} ± e^{jNξ0_2}| times that (+ on v, − on ω: the sides push ω
    /// oppositely). What the servo's resistance network should find (docs/servo.md §6).
    fn facts(&self, dt_s: Real) -> serde_json::Map<String, serde_json::Value> {
        let p = &self.params;
        let soil = &p.soil;
        let normal = p.mass_kg * p.gravity_m_s2 / 2.0;
        let per_side = [
            dt_s * normal * soil.lug_ripple / (p.mass_kg * p.body_pitch_deg.to_radians().cos()),
            dt_s * p.half_track_m * normal * soil.lug_ripple / p.inertia_kg_m2,
        ];
        let n = Real::from(soil.lug_count);
        let [a, b] = soil.lug_phase_offset_rad.map(|o| n * o);
        let sum = ((a.cos() + b.cos()).powi(2) + (a.sin() + b.sin()).powi(2)).sqrt();
        let difference = ((a.cos() - b.cos()).powi(2) + (a.sin() - b.sin()).powi(2)).sqrt();
        let mut out = serde_json::Map::new();
        out.insert(
            "lug_term_first_harmonic_per_side".into(),
            serde_json::json!(per_side),
        );
        if soil.lug_phase == LugPhase::Paper {
            out.insert(
                "lug_term_first_harmonic_common_phase".into(),
                serde_json::json!([per_side[0] * sum, per_side[1] * difference]),
            );
        }
        out
    }
    /// The default model is the paper's parameter table, whatever the true plant: a
    /// controller's knowledge does not follow changes of the plant.
    fn read_model(
        &self,
        value: Option<toml::Value>,
        path: &str,
    ) -> Result<Box<dyn ModelSettings>, ConfigError> {
        Ok(Box::new(match value {
            Some(v) => from_value::<WmrModelConfig>(v, path)?,
            None => WmrModelConfig::default(),
        }))
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn wmr() -> Wmr {
        Wmr {
            params: WmrParams::default(),
            dt_s: 0.001,
            discretization: Discretization::Euler,
            initial_state: [0.0, 0.0],
        }
    }

    fn step(plant: &Wmr, k: usize, xi: [Real; 2], tau: [Real; 2]) -> [Real; 2] {
        let mut next = [0.0; 2];
        let mut aux = [0.0; 2];
        let mut sig = [0.0; 3];
        plant.step(
            &PlantInput {
                step: k,
                state: &xi,
                delayed_state: &xi,
                applied_input: &tau,
            },
            &mut aux,
            &mut next,
            &mut sig,
        );
        next
    }

    #[test]
    fn resistance_matches_the_scale_check_of_the_parameter_table() {
        // docs/model.md: on flat ground at 1.2 m/s each side resists with about 1.1 N·m:
        // r_s F_N (R_C0 + k_RC s) = 0.095 · 129.49 · 0.0904 = 1.112 N·m (ripple ±0.12 N·m).
        let p = WmrParams::default();
        let t = p.resistance_torque(0.0, [1.2, 0.0], 0.0, [0.0; 2], false);
        assert_relative_eq!(
            t[0],
            0.095 * 26.4 * 9.81 / 2.0 * 0.0904,
            max_relative = 1e-9
        );
        assert_relative_eq!(t[0], t[1], max_relative = 1e-12);
    }

    /// The Fourier coefficients (cos, sin) of order `n` of side `side`'s resistance torque over
    /// one lug period, the lug phase sampled at `m` equidistant points, at v = 1.2 m/s, ω = 0.
    fn lug_fourier(p: &WmrParams, side: usize, n: usize, m: usize) -> (Real, Real) {
        let lugs = Real::from(p.soil.lug_count);
        let (mut c, mut s) = (0.0, 0.0);
        for j in 0..m {
            let phase = 2.0 * std::f64::consts::PI * j as Real / (lugs * m as Real);
            let t = p.resistance_torque(0.0, [1.2, 0.0], 0.0, [phase; 2], true)[side];
            let arg = n as Real * lugs * phase;
            c += t * arg.cos();
            s += t * arg.sin();
        }
        (2.0 * c / m as Real, 2.0 * s / m as Real)
    }

    #[test]
    fn lug_harmonics_put_their_stated_amplitudes_on_n_times_the_lug_frequency() {
        // T_De,i = r_s F_N [R_C + A_RC Σ a_n cos(n N (ϑ − ξ0,i))] sgn(v_i), a_1 = 1: over one
        // lug period its Fourier coefficients of order n are r_s F_N A_RC a_n (cos, sin)(n N ξ0,i)
        // (tanh(1.2 / 0.01) is 1 in double precision). 64 samples resolve orders < 32 exactly
        // (discrete orthogonality), so the only error is rounding: 64 terms of ≈ 1.2 N·m at
        // ε = 2.2e-16 sum to < 1e-13; 1e-12 N·m is 1e-10 of the 0.12 N·m first harmonic.
        let mut p = WmrParams::default();
        p.soil.lug_harmonics = vec![0.3, -0.2];
        let amplitude = p.shear_radius_m() * p.mass_kg * p.gravity_m_s2 / 2.0 * p.soil.lug_ripple;
        let lugs = Real::from(p.soil.lug_count);
        for side in 0..2 {
            let offset = p.soil.lug_phase_offset_rad[side];
            for (n, a) in [(1, 1.0), (2, 0.3), (3, -0.2), (4, 0.0), (5, 0.0)] {
                let (c, s) = lug_fourier(&p, side, n, 64);
                let arg = n as Real * lugs * offset;
                let (wc, ws) = (amplitude * a * arg.cos(), amplitude * a * arg.sin());
                assert!(
                    (c - wc).abs() < 1e-12 && (s - ws).abs() < 1e-12,
                    "side {side}, order {n}: ({c:e}, {s:e}), want ({wc:e}, {ws:e})"
                );
            }
        }
    }

    #[test]
    fn without_lug_harmonics_the_ripple_is_the_papers_cosine_bit_for_bit() {
        // The default (and an explicit list of zeros) must give exactly the coefficient the
        // plant had before harmonics existed: R_C0 + k_RC s + A_RC cos(N (ϑ − ξ0)).
        let before = |soil: &Soil, side: usize, phase: Real| {
            soil.rc0
                + soil.k_rc * soil.slip
                + soil.lug_ripple
                    * (Real::from(soil.lug_count) * (phase - soil.lug_phase_offset_rad[side])).cos()
        };
        let default = Soil::default();
        assert!(default.lug_harmonics.is_empty());
        let zeros = Soil {
            lug_harmonics: vec![0.0, 0.0],
            ..Soil::default()
        };
        for k in 0..5000 {
            let phase = 0.00137 * k as Real - 1.0;
            for side in 0..2 {
                let want = before(&default, side, phase).to_bits();
                assert_eq!(default.coefficient(0.0, side, phase).to_bits(), want);
                assert_eq!(zeros.coefficient(0.0, side, phase).to_bits(), want);
            }
        }
    }

    #[test]
    fn inverse_dynamics_inverts_the_nominal_step() {
        // With ripple off and flat ground, the Euler step with the torque from the nominal
        // inverse dynamics must produce exactly the requested acceleration (up to rounding).
        let mut plant = wmr();
        plant.params.soil.lug_ripple = 0.0;
        let xi = [0.8, 0.3];
        let accel = [0.5, -0.2];
        let tau = plant.params.nominal_inverse_dynamics(xi, accel);
        let next = step(&plant, 7, xi, tau);
        assert_relative_eq!((next[0] - xi[0]) / plant.dt_s, accel[0], epsilon = 1e-9);
        assert_relative_eq!((next[1] - xi[1]) / plant.dt_s, accel[1], epsilon = 1e-9);
    }

    #[test]
    fn literal_73_applies_the_identity_to_the_delayed_state() {
        let mut plant = wmr();
        plant.discretization = Discretization::Literal73;
        let xi = [1.0, 0.5];
        let xi_del = [0.4, 0.2];
        let mut next = [0.0; 2];
        plant.step(
            &PlantInput {
                step: 0,
                state: &xi,
                delayed_state: &xi_del,
                applied_input: &[0.0, 0.0],
            },
            &mut [0.0; 2],
            &mut next,
            &mut [0.0; 3],
        );
        // The increment is O(T); the base must be the delayed state.
        assert!((next[0] - xi_del[0]).abs() < 0.05 && (next[1] - xi_del[1]).abs() < 0.05);
    }
}
