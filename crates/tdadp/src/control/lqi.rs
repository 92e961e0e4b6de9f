//! `lqi`: an LQ servo with integral action, designed on the delay-augmented nominal linearized
//! model of the WMR.
//!
//! **Model.** The controller's own nominal model (`[controller.model]`: the Euler step of
//! eq. (72) on flat ground, nominal soil, no ripple), linearized at the operating point ξ̄
//! (default: the mean of the reference over the run) under the nominal torque that holds it:
//! A = I + T ∂f_nom/∂ξ (central differences), G = T Γ = T M⁻¹ B (eq. (71), (73)). With the
//! tracking error e = ξ − ξ_d (eq. (44)), the feedforward τ_ff (previewed by D = T̂2) and the
//! feedback part ũ = τ − τ_ff, the input delay of eq. (1) gives
//!
//! ```text
//! e(k+1) ≈ A e(k) + G ũ(k − D)
//! σ(k+1) = σ(k) + T e(k)                                 (integral of the error)
//! X(k)   = [e(k); σ(k); ũ(k−1); …; ũ(k−D)]  ∈ R^(4+2D)   (the register of the D commands in flight)
//! X(k+1) = 𝒜 X(k) + ℬ ũ(k)                              (delay-free: the oldest register entry
//!                                                          drives e, ũ(k) enters the register)
//! J      = Σ_k eᵀ Q_e e + σᵀ Q_σ σ + ũᵀ R ũ,   Q_e = diag(q_e), Q_σ = diag(q_σ), R = r I
//! ũ(k)   = −K X(k)                                       K from the DARE of (𝒜, ℬ, Q, R)
//! τ(k)   = τ_ff(k + D) + ũ(k)
//! ```
//!
//! **The Riccati solve.** The cost does not weight the register and ũ(k) first acts on
//! s = [e; σ] at k + D + 1, so the DARE of the augmented model has the gain K = K₀ Π, where
//! K₀ (2 × 4) is the DARE gain of the delay-free s-model (Ā = [[A, 0], [T I, I]], B̄ = [G; 0],
//! the same Q and R; [`crate::lq::dare`]) and Π maps X(k) to the prediction
//! ŝ(k+D|k) = Ā^D s(k) + Σ_{j=1..D} Ā^{j−1} B̄ ũ(k−j) (the finite-spectrum / Artstein
//! reduction, exact for the linear model). This is how [`LqiDesign`] computes it; a test checks
//! it against `lq::dare` on the full augmented model.
//!
//! **Anti-windup.** The register holds the command the plant actually gets, sat(τ) − τ_ff, and
//! with `anti_windup = "freeze"` σ is frozen (σ(k+1) = σ(k)) while any channel saturates.
//!
//! The state delay T1 enters this plant only through −d2 ω ω(k − T1), whose derivative is zero
//! at the operating point ω̄ = 0 of the paper's reference: the design ignores it.
//!
//! **Weights from bandwidths.** [`LqiConfig::set_bandwidths`] sets, per channel i,
//! q_e,i = r (ω_p,i / b_i)² and q_σ,i = r (ω_I,i / b_i)² with b_i = ‖row i of Γ‖
//! ([`channel_input_gain`]): for the delay-free continuous error ė = b u this LQ gives the loop
//! s² + b k₁ s + b k₂ with b k₂ = ω_I and b k₁ = √(ω_p² + 2 ω_I), i.e. a PI with Kp ≈ ω_p and
//! Ki = ω_I (1/s, 1/s²), the same scale as the PID's gains.
//!
//! Model knowledge: `nominal model` whatever the feedforward, since A is the Jacobian of the
//! nominal drift.

use super::baseline::{IntegratorWindup, WindupLaw, baseline_model, build_on_wmr};
use super::controller::{Controller, ControllerReport, Observation, Weights};
use super::nominal::{Feedforward, saturate};
use super::registry::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, read_settings,
};
use crate::Real;
use crate::config::{NoSettings, Rule, Setting};
use crate::control::disturbance::{ObserverConfig, check_observer};
use crate::delay::MAX_DELAY_STEPS;
use crate::error::{ConfigError, Warning};
use crate::lq;
use crate::plant::Model;
use crate::plant::wmr::{WmrModel, WmrParams};
use nalgebra::{DMatrix, DVector};

/// The `lqi` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "lqi",
    summary: "LQ servo with integral action on the delay-augmented nominal linearized model (wmr plants)",
    read: read_settings::<LqiConfig>,
};

kinded! {
    /// How the integrator of the LQ servo is kept from winding up.
    pub enum LqiAntiWindup {
        /// No protection (the register still holds the saturated command).
        "none" => None(NoSettings),
        /// σ frozen while any channel saturates (default).
        "freeze" => Freeze(NoSettings),
    }
}

impl Default for LqiAntiWindup {
    fn default() -> Self {
        LqiAntiWindup::Freeze(NoSettings {})
    }
}

settings! {
    /// Settings of the LQ servo (`[controller]` with `kind = "lqi"`).
    pub struct LqiConfig {
        /// Per-sample weight on e_v², e_ω², in r·(N·m)² per (m/s)², (rad/s)² (the default:
        /// ω_p = 40 1/s on the default model, b = [0.5639, 2.977]).
        q_e: [Real; 2] = [5032.0, 180.5]; "–"; Rule::POSITIVE,
        /// Per-sample weight on σ_v², σ_ω² (σ in m, rad), in r·(N·m)² per m², rad² (the
        /// default: ω_I = 400 1/s² on the default model).
        q_sigma: [Real; 2] = [5.032e5, 1.805e4]; "–"; Rule::NON_NEGATIVE,
        /// Weight r on each wheel torque² (R = r I).
        r: Real = 1.0; "(N·m)⁻²"; Rule::POSITIVE,
        /// D = T̂2: the number of commands in flight in the register.
        input_delay_estimate: usize = 12; "samples"; Rule::samples(MAX_DELAY_STEPS),
        /// `"none"`, `"reference"` or `"nominal"`, evaluated at k + D.
        feedforward: Feedforward = Feedforward::Nominal; shown "`\"nominal\"`"; "–"; Rule::ANY,
        /// `"freeze"` (σ frozen while any channel saturates) or `"none"`.
        anti_windup: LqiAntiWindup = LqiAntiWindup::default(); shown "`\"freeze\"`"; "–"; Rule::ANY,
        /// ξ̄ = [v, ω] where the nominal model is linearized, [m/s, rad/s] (absent: the mean of
        /// the reference over the run).
        #[serde(skip_serializing_if = "Option::is_none")]
        operating_point: Option<[Real; 2]> = None; shown "mean of the reference"; "m/s, rad/s"; Rule::FINITE,
        /// The disturbance observer, `[controller.disturbance_observer]` (the `-dob` variants:
        /// the servo's bias and lug-ripple observer with preview, docs/servo.md §6; absent: none).
        #[serde(skip_serializing_if = "Option::is_none")]
        disturbance_observer: Option<ObserverConfig> = None; "–"; Rule::ANY,
    }
}

/// b_i = ‖row i of Γ‖ of a model: the acceleration of channel i per unit torque norm,
/// [(m/s²)/(N·m), (rad/s²)/(N·m)].
pub fn channel_input_gain(model: &WmrParams) -> [Real; 2] {
    let c1 = model.input_accel([1.0, 0.0]);
    let c2 = model.input_accel([0.0, 1.0]);
    [c1[0].hypot(c2[0]), c1[1].hypot(c2[1])]
}

impl LqiConfig {
    /// Sets the weights from per-channel bandwidths ω_p (1/s) and integral gains ω_I (1/s²) on
    /// the nominal `model` (see the module docs), keeping r.
    pub fn set_bandwidths(&mut self, model: &WmrParams, omega_p: [Real; 2], omega_i: [Real; 2]) {
        let b = channel_input_gain(model);
        for i in 0..2 {
            self.q_e[i] = self.r * (omega_p[i] / b[i]).powi(2);
            self.q_sigma[i] = self.r * (omega_i[i] / b[i]).powi(2);
        }
    }

    /// The default settings with the weights of bandwidths ω_p and integral gains ω_I on the
    /// nominal `model`.
    pub fn from_bandwidths(model: &WmrParams, omega_p: [Real; 2], omega_i: [Real; 2]) -> Self {
        let mut c = LqiConfig::default();
        c.set_bandwidths(model, omega_p, omega_i);
        c
    }

    /// The (ω_p, ω_I) these weights correspond to on the nominal `model` (the inverse of
    /// [`Self::set_bandwidths`]).
    pub fn bandwidths(&self, model: &WmrParams) -> ([Real; 2], [Real; 2]) {
        let b = channel_input_gain(model);
        let f = |q: Real, i: usize| b[i] * (q / self.r).sqrt();
        (
            [f(self.q_e[0], 0), f(self.q_e[1], 1)],
            [f(self.q_sigma[0], 0), f(self.q_sigma[1], 1)],
        )
    }

    /// Checks the settings alone (errors name the key under `controller.`); the design is
    /// checked by [`LqiDesign::new`].
    pub fn check_settings(&self) -> Result<(), ConfigError> {
        self.check_value("controller", Rule::ANY)
    }

    /// ξ̄: the operating point given, or the mean of the reference over the run.
    pub fn operating_point_in(&self, ctx: &ControllerContext<'_>) -> [Real; 2] {
        self.operating_point.unwrap_or_else(|| {
            let m = super::design::mean_desired(ctx.reference, ctx.steps, 2);
            [m[0], m[1]]
        })
    }
}

impl ControllerSettings for LqiConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(0)
    }
    /// The design linearizes the nominal drift; the feedforward uses the model too.
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::Nominal
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        let model = baseline_model(ctx, KIND.name)?;
        self.check_settings()?;
        LqiDesign::new(self, model, self.operating_point_in(ctx))?;
        check_observer(self.disturbance_observer.as_ref(), ctx)?;
        Ok(Vec::new())
    }
    fn lug_model(&self) -> Option<u32> {
        self.disturbance_observer
            .as_ref()
            .and_then(ObserverConfig::lug_model)
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        build_on_wmr(
            ctx,
            KIND.name,
            self.disturbance_observer.as_ref(),
            |model| {
                self.check_settings()?;
                let design = LqiDesign::new(self, model, self.operating_point_in(ctx))?;
                Ok(Box::new(Lqi::new(
                    self.clone(),
                    model.clone(),
                    design,
                    ctx.input_limit,
                )))
            },
        )
    }
}

/// The delay-free model of s = [e; σ]: Ā = [[A, 0], [T I, I]], B̄ = [G; 0].
pub fn servo_model(
    a: &DMatrix<Real>,
    g: &DMatrix<Real>,
    dt_s: Real,
) -> (DMatrix<Real>, DMatrix<Real>) {
    let mut abar = DMatrix::zeros(4, 4);
    abar.view_mut((0, 0), (2, 2)).copy_from(a);
    for i in 0..2 {
        abar[(2 + i, i)] = dt_s;
        abar[(2 + i, 2 + i)] = 1.0;
    }
    let mut bbar = DMatrix::zeros(4, 2);
    bbar.view_mut((0, 0), (2, 2)).copy_from(g);
    (abar, bbar)
}

/// The delay-augmented model of X = [e; σ; ũ(k−1); …; ũ(k−D)]: (𝒜, ℬ), 4 + 2D states.
pub fn augmented_model(
    a: &DMatrix<Real>,
    g: &DMatrix<Real>,
    dt_s: Real,
    d: usize,
) -> (DMatrix<Real>, DMatrix<Real>) {
    let (abar, bbar) = servo_model(a, g, dt_s);
    if d == 0 {
        return (abar, bbar);
    }
    let n = 4 + 2 * d;
    let mut big_a = DMatrix::zeros(n, n);
    big_a.view_mut((0, 0), (4, 4)).copy_from(&abar);
    // e(k+1) += G ũ(k−D): the last register block.
    big_a
        .view_mut((0, 4 + 2 * (d - 1)), (4, 2))
        .copy_from(&bbar);
    // Shift: slot j (ũ(k−j−1)) ← slot j−1 (ũ(k−j)).
    for j in 1..d {
        for c in 0..2 {
            big_a[(4 + 2 * j + c, 4 + 2 * (j - 1) + c)] = 1.0;
        }
    }
    let mut big_b = DMatrix::zeros(n, 2);
    big_b[(4, 0)] = 1.0;
    big_b[(5, 1)] = 1.0;
    (big_a, big_b)
}

/// The designed gain K of the LQ servo (ũ = −K X), and what it was designed on.
#[derive(Debug, Clone)]
pub struct LqiDesign {
    /// K, 2 × (4 + 2D), row-major.
    pub gain: Vec<Real>,
    /// K₀ of the delay-free s-model, 2 × 4.
    pub k0: DMatrix<Real>,
    /// A = I + T ∂f_nom/∂ξ at the operating point (2 × 2).
    pub a: DMatrix<Real>,
    /// G = T M⁻¹ B (2 × 2).
    pub g: DMatrix<Real>,
    /// ξ̄, [m/s, rad/s].
    pub operating_point: [Real; 2],
    /// D.
    pub delay: usize,
}

impl LqiDesign {
    /// Designs K for the settings `c` on the nominal `model` linearized at `op`. An error names
    /// `controller.q_e` when the Riccati equation has no solution or the gain is not finite.
    pub fn new(c: &LqiConfig, model: &WmrModel, op: [Real; 2]) -> Result<Self, ConfigError> {
        let a = model.linearize(&op);
        let g = model.input_gain();
        let (abar, bbar) = servo_model(&a, &g, model.dt_s);
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&[
            c.q_e[0],
            c.q_e[1],
            c.q_sigma[0],
            c.q_sigma[1],
        ]));
        let r = DMatrix::identity(2, 2) * c.r;
        let weights = || format!("q_e {:?}, q_sigma {:?}, r {}", c.q_e, c.q_sigma, c.r);
        let sol = lq::dare(&abar, &bbar, &q, &r).map_err(|e| {
            ConfigError::invalid(
                "controller.q_e",
                weights(),
                format!("weights whose Riccati equation has a solution ({e})"),
            )
        })?;
        let d = c.input_delay_estimate;
        // Π = [Ā^D, B̄, Ā B̄, …, Ā^{D−1} B̄].
        let n = 4 + 2 * d;
        let mut pi = DMatrix::zeros(4, n);
        let mut power = DMatrix::identity(4, 4);
        for j in 0..d {
            let col = &power * &bbar;
            pi.view_mut((0, 4 + 2 * j), (4, 2)).copy_from(&col);
            power = &abar * &power;
        }
        pi.view_mut((0, 0), (4, 4)).copy_from(&power);
        let k = &sol.k * &pi;
        let gain: Vec<Real> = (0..2)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| k[(i, j)])
            .collect();
        if gain.iter().any(|x| !x.is_finite()) {
            return Err(ConfigError::invalid(
                "controller.q_e",
                weights(),
                "weights giving a finite gain",
            ));
        }
        Ok(LqiDesign {
            gain,
            k0: sol.k,
            a,
            g,
            operating_point: op,
            delay: d,
        })
    }
}

/// The LQ servo. See the module docs for the law.
#[derive(Debug, Clone)]
pub struct Lqi {
    config: LqiConfig,
    model: WmrModel,
    design: LqiDesign,
    torque_limit_nm: Option<Real>,
    /// σ, the integral of the error, with its anti-windup.
    sigma: IntegratorWindup,
    /// ũ(k−1) … ũ(k−D); the slot of ũ(k−1) at `newest`, flattened pairs.
    register: Vec<Real>,
    newest: usize,
}

impl Lqi {
    /// The servo for checked settings with a design made on the nominal `model`, with the
    /// actuator limit the plant applies.
    pub fn new(
        config: LqiConfig,
        model: WmrModel,
        design: LqiDesign,
        torque_limit_nm: Option<Real>,
    ) -> Self {
        let slots = design.delay.max(1);
        let law = match config.anti_windup {
            LqiAntiWindup::Freeze(_) => WindupLaw::Freeze,
            LqiAntiWindup::None(_) => WindupLaw::None,
        };
        // σ(k+1) = σ + T e: the integrator of unit gain.
        let sigma = IntegratorWindup::new(law, [1.0; 2], model.dt_s, torque_limit_nm);
        Lqi {
            config,
            model,
            design,
            torque_limit_nm,
            sigma,
            register: vec![0.0; 2 * slots],
            newest: 0,
        }
    }

    /// The design.
    pub fn design(&self) -> &LqiDesign {
        &self.design
    }
}

impl Controller for Lqi {
    fn name(&self) -> &str {
        "lqi"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let d = self.design.delay;
        let n = 4 + 2 * d;
        let mut xd = [0.0; 2];
        obs.reference.desired(obs.step, &mut xd);
        let e = [obs.state[0] - xd[0], obs.state[1] - xd[1]];
        let k = &self.design.gain;
        let slots = self.register.len() / 2;
        let mut u = [0.0; 2];
        for i in 0..2 {
            let row = &k[i * n..(i + 1) * n];
            let mut acc = row[0] * e[0]
                + row[1] * e[1]
                + row[2] * self.sigma.state[0]
                + row[3] * self.sigma.state[1];
            for j in 0..d {
                // Register entry j holds ũ(k−1−j).
                let s = (self.newest + slots - j) % slots;
                acc += row[4 + 2 * j] * self.register[2 * s]
                    + row[5 + 2 * j] * self.register[2 * s + 1];
            }
            u[i] = -acc;
        }
        let ff = self
            .config
            .feedforward
            .torque(&self.model, obs.reference, obs.step + d);
        let tau = [ff[0] + u[0], ff[1] + u[1]];
        let applied = saturate(tau, self.torque_limit_nm);
        if d > 0 {
            self.newest = (self.newest + 1) % slots;
            self.register[2 * self.newest] = applied[0] - ff[0];
            self.register[2 * self.newest + 1] = applied[1] - ff[1];
        }
        self.sigma.update(e, tau, &self.model.params);
        command[0] = tau[0];
        command[1] = tau[1];
    }

    fn report(&self) -> ControllerReport {
        let c = &self.config;
        let (omega_p, omega_i) = c.bandwidths(&self.model.params);
        let k0: Vec<Vec<Real>> = (0..2)
            .map(|i| (0..4).map(|j| self.design.k0[(i, j)]).collect())
            .collect();
        match serde_json::json!({
            "q_e": c.q_e,
            "q_sigma": c.q_sigma,
            "r": c.r,
            "omega_p": omega_p,
            "omega_i": omega_i,
            "k0": k0,
            "operating_point": self.design.operating_point,
            "input_delay_estimate": self.design.delay,
            "sigma_end": self.sigma.state,
        }) {
            serde_json::Value::Object(map) => ControllerReport(map),
            _ => ControllerReport::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::wmr::WmrModelConfig;

    fn nominal(dt: Real) -> WmrModel {
        WmrModel {
            params: WmrModelConfig::default().params(),
            dt_s: dt,
        }
    }

    #[test]
    fn the_reduced_gain_equals_the_dare_of_the_augmented_model() {
        // K₀ Π against lq::dare on the full delay-augmented model, D = 3 (small enough for the
        // value iteration on 10 states to be quick).
        let model = nominal(0.001);
        let mut c = LqiConfig::from_bandwidths(&model.params, [20.0, 30.0], [100.0, 200.0]);
        c.input_delay_estimate = 3;
        let design = LqiDesign::new(&c, &model, [1.2, 0.0]).unwrap();
        let (a, b) = augmented_model(&design.a, &design.g, model.dt_s, 3);
        let n = a.nrows();
        let mut q = DMatrix::zeros(n, n);
        q[(0, 0)] = c.q_e[0];
        q[(1, 1)] = c.q_e[1];
        q[(2, 2)] = c.q_sigma[0];
        q[(3, 3)] = c.q_sigma[1];
        let full = lq::dare(&a, &b, &q, &(DMatrix::identity(2, 2) * c.r)).unwrap();
        for i in 0..2 {
            let scale = full.k.row(i).norm();
            for j in 0..n {
                let reduced = design.gain[i * n + j];
                assert!(
                    (full.k[(i, j)] - reduced).abs() < 1e-6 * scale,
                    "K[{i},{j}]: full {} vs reduced {reduced}",
                    full.k[(i, j)]
                );
            }
        }
    }

    #[test]
    fn bandwidths_round_trip_and_give_the_pi_scale() {
        let model = nominal(0.001);
        let c = LqiConfig::from_bandwidths(&model.params, [40.0, 60.0], [400.0, 900.0]);
        let (wp, wi) = c.bandwidths(&model.params);
        for i in 0..2 {
            assert!((wp[i] - [40.0, 60.0][i]).abs() < 1e-9);
            assert!((wi[i] - [400.0, 900.0][i]).abs() < 1e-9);
        }
        // The delay-free design's e-gain in acceleration units is about √(ω_p² + 2ω_I).
        let mut c0 = c.clone();
        c0.input_delay_estimate = 0;
        let d = LqiDesign::new(&c0, &model, [1.2, 0.0]).unwrap();
        let g = &d.g / model.dt_s;
        let kp_accel = (&g * &d.k0)[(0, 0)];
        let expect = (40.0f64.powi(2) + 800.0).sqrt();
        assert!(
            (kp_accel - expect).abs() < 0.1 * expect,
            "{kp_accel} vs {expect}"
        );
    }

    #[test]
    fn the_documented_defaults_are_the_bandwidths_they_claim() {
        let (wp, wi) = LqiConfig::default().bandwidths(&nominal(0.001).params);
        for i in 0..2 {
            assert!(
                (wp[i] - 40.0).abs() < 0.01 && (wi[i] - 400.0).abs() < 0.1,
                "{wp:?} {wi:?}"
            );
        }
    }

    #[test]
    fn a_bad_setting_names_its_key() {
        for (config, key) in [
            (
                LqiConfig {
                    r: 0.0,
                    ..LqiConfig::default()
                },
                "controller.r",
            ),
            (
                LqiConfig {
                    q_e: [1.0, 0.0],
                    ..LqiConfig::default()
                },
                "controller.q_e[1]",
            ),
            (
                LqiConfig {
                    q_sigma: [-1.0, 0.0],
                    ..LqiConfig::default()
                },
                "controller.q_sigma[0]",
            ),
            (
                LqiConfig {
                    operating_point: Some([1.2, Real::INFINITY]),
                    ..LqiConfig::default()
                },
                "controller.operating_point[1]",
            ),
            (
                LqiConfig {
                    input_delay_estimate: MAX_DELAY_STEPS + 1,
                    ..LqiConfig::default()
                },
                "controller.input_delay_estimate",
            ),
        ] {
            assert_eq!(config.check_settings().unwrap_err().key(), Some(key));
        }
        // Weights whose Riccati equation has no finite solution name controller.q_e.
        let huge = LqiConfig {
            q_e: [1e300, 1e300],
            ..LqiConfig::default()
        };
        let err = LqiDesign::new(&huge, &nominal(0.001), [1.2, 0.0]).unwrap_err();
        assert_eq!(err.key(), Some("controller.q_e"));
    }
}
