//! `[controller]` with `kind = "adp-servo"`: the settings of the ADP servo tracker, their
//! checks, and its assembly (the LQI initial-policy recipe, the identifier's filters, the
//! critic and actor in their scaled coordinates). docs/servo.md derives every element;
//! docs/scenario.md lists the keys.

use super::design::{self, Knowledge, NominalWmr, ServoDesign};
use super::learning::{self, Actor, CRITIC_LEN, LstdCritic, ModelCritic};
use super::{AdpServo, CriticChoice, ServoLog, ServoSettings, State};
use crate::Real;
use crate::config::{NoSettings, count, non_negative, positive};
use crate::control::disturbance::{DisturbanceObserver, ExtraTerms, ObserverConfig, RippleBasis};
use crate::control::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, Weights,
    read_settings,
};
use crate::error::{ConfigError, Warning};
use crate::learning::q_function::QCriticSettings;
use crate::reference::RecentDesired;
use serde::{Deserialize, Serialize};

mod assembly;
mod sections;

pub use sections::*;

/// The `adp-servo` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "adp-servo",
    summary: "the ADP servo tracker: critic, actor, resistance and identifier networks on the delay-compensated, integral-augmented error (wmr plants; docs/servo.md)",
    read: read_settings::<ServoConfig>,
};

/// The names of the lug-phase measurements the resistance network reads (the WMR declares
/// them).
pub const LUG_PHASES: [&str; 2] = ["lug_phase_1_rad", "lug_phase_2_rad"];

/// `[controller]` with `kind = "adp-servo"` (docs/scenario.md, docs/servo.md). Every element
/// of the method is a setting that can be switched off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// T̂1, samples (default 18, the paper's).
    pub state_delay_estimate: usize,
    /// T̂2 = D, samples (default 12, the paper's).
    pub input_delay_estimate: usize,
    /// Predict the error and its integral D steps ahead (default true; false: s = [e; σ]).
    pub delay_compensation: bool,
    /// What of `[controller.model]` is used: `nominal` (default: f̂ and g) or `g-only`.
    pub model_knowledge: Knowledge,
    /// r, the cost of each wheel torque (default 0.002, the tracker's S1).
    pub torque_weight: Real,
    /// The initial policy: `lqi` (the recipe, docs/servo.md §4).
    pub initial_policy: InitialPolicy,
    /// Preview the reference by D in the feedforward (default true).
    pub feedforward_preview: bool,
    /// N, lugs per wheel, for the ripple basis (default 15): wheel-design knowledge.
    pub lug_count: u32,
    /// H, harmonics of the ripple basis, 0 ..= 3 (default 1).
    pub ripple_harmonics: usize,
    /// The resistance network's basis: `lug-model` (default: cos, sin of jNϑ, told N) or
    /// `wheel-fourier` (cos, sin of mϑ for a declared set of orders: not told N).
    #[serde(skip_serializing_if = "RippleBasis::is_lug_model")]
    pub ripple_basis: RippleBasis,
    /// Cancel the ripple at the lug phase predicted D steps ahead (default true).
    pub ripple_preview: bool,
    /// The identifier also has the linear terms ξ − ξ_op (default false).
    pub identifier_linear_terms: bool,
    /// The identifier learns the relative input-gain error of each channel, and the critic
    /// and actor use the identified gain (default false).
    pub identifier_gain_terms: bool,
    /// Prior standard deviation of the gain error (default 0.3).
    pub gain_prior_fraction: Real,
    /// Random-walk standard deviation per step of the gain error (default 1e-6).
    pub gain_drift_fraction: Real,
    /// Remove the feedback's mean over this many samples from the gain regressor (default 0:
    /// none).
    pub gain_regressor_mean_steps: usize,
    /// Random-walk standard deviation per step of the bias weights [v, ω], state units
    /// (default [1e-6, 1e-6]).
    pub bias_drift_std: [Real; 2],
    /// Random-walk standard deviation per step of the ripple weights (default 1e-7).
    pub ripple_drift_std: Real,
    /// Random-walk standard deviation per step of the linear weights (default 1e-9).
    pub linear_drift_std: Real,
    /// Prior standard deviation of the bias weights (default 1e-3).
    pub bias_prior_std: Real,
    /// Prior standard deviation of the ripple weights (default 1e-3).
    pub ripple_prior_std: Real,
    /// Prior standard deviation of the linear weights (default 1e-4).
    pub linear_prior_std: Real,
    /// κ_b: the bias gain is capped at min(0.5, κ_b / T̂2) (default 1.2).
    pub bias_gain_delay_product: Real,
    /// An innovation beyond this many standard deviations is a bias jump: 0 (default: none)
    /// or 1 ..= 1000 (below one standard deviation every ordinary innovation would be a
    /// "jump" whose excess ν² − S is negative).
    pub bias_jump_sigmas: Real,
    /// Forgetting of the innovation statistics, per step, (0, 1] (default 1e-3).
    pub noise_smoothing: Real,
    /// Learning steps that only estimate the innovation statistics (default 50).
    pub identifier_calibration_steps: usize,
    /// ±δ, samples: the input-delay uncertainty the identifier allows for; the spread of the
    /// buffered commands over T̂2 ± δ is added to the residual's variance, eq. (S8a) (default
    /// round(T̂2 / 6): ±2 at T̂2 = 12, the paper's bounds; 0: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identifier_delay_uncertainty: Option<usize>,
    /// The prediction of s carries the bias estimate's change since each buffered command
    /// (default false).
    pub predict_bias_change: bool,
    /// The critic's law: `model` (default) or `lstd`.
    pub critic_law: ServoCriticLaw,
    /// α of the actor, (0, 1] (default 0.5).
    pub actor_rate: Real,
    /// ν of the actor's normalizer ν + s̃ᵀs̃ (default 1e-12).
    pub actor_floor: Real,
    /// The critic learns from this step on (default 500).
    pub critic_start_step: usize,
    /// The actor learns from this step on (default 2000).
    pub actor_start_step: usize,
    /// Divide the actor's step by 1 + λ_max(R⁻¹B̃ᵀP̃B̃) (default true).
    pub curvature_normalized: bool,
    /// Discard actor updates that leave the reduced loop unstable (default true).
    pub stability_projection: bool,
    /// Master switch of learning: false freezes every network at its start (default true).
    pub learning: bool,
    /// The critic learns (default true).
    pub learn_critic: bool,
    /// The actor learns (default true).
    pub learn_actor: bool,
    /// The identifier (bias, linear and gain terms) learns (default true).
    pub learn_identifier: bool,
    /// The resistance network (the lug ripple) learns (default true).
    pub learn_resistance: bool,
    /// Integral action σ (default true).
    pub integral: bool,
    /// The register holds sat(τ) − τ_ff and σ freezes while a command saturates (default
    /// true).
    pub anti_windup: bool,
    /// Learning waits until the last saturated command is this many steps old (default
    /// 2 T̂2 + 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation_holdoff: Option<usize>,
    /// Probing: `none` (default) or `{ kind = "gaussian", … }`.
    pub probing: Probing,
    /// The error filter: `kalman` (default) or `none`.
    pub error_filter: ErrorFilter,
    /// Library eigenvalue routines instead of the closed forms (Schur–Cohn, Cholesky, 2 × 2
    /// eigenvalues) in the actor's checks (slower; for verification; default false).
    pub reference_arithmetic: bool,
    /// Start from the weights of an earlier run's `weights.json` (path; read by the caller).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_weights: Option<String>,
}

impl Default for ServoConfig {
    fn default() -> Self {
        ServoConfig {
            state_delay_estimate: 18,
            input_delay_estimate: 12,
            delay_compensation: true,
            model_knowledge: Knowledge::Nominal,
            torque_weight: 0.002,
            initial_policy: InitialPolicy::default(),
            feedforward_preview: true,
            lug_count: 15,
            ripple_harmonics: 1,
            ripple_basis: RippleBasis::default(),
            ripple_preview: true,
            identifier_linear_terms: false,
            identifier_gain_terms: false,
            gain_prior_fraction: 0.3,
            gain_drift_fraction: 1e-6,
            gain_regressor_mean_steps: 0,
            bias_drift_std: [1e-6, 1e-6],
            ripple_drift_std: 1e-7,
            linear_drift_std: 1e-9,
            bias_prior_std: 1e-3,
            ripple_prior_std: 1e-3,
            linear_prior_std: 1e-4,
            bias_gain_delay_product: 1.2,
            bias_jump_sigmas: 0.0,
            noise_smoothing: 1e-3,
            identifier_calibration_steps: 50,
            identifier_delay_uncertainty: None,
            predict_bias_change: false,
            critic_law: ServoCriticLaw::default(),
            actor_rate: 0.5,
            actor_floor: 1e-12,
            critic_start_step: 500,
            actor_start_step: 2000,
            curvature_normalized: true,
            stability_projection: true,
            learning: true,
            learn_critic: true,
            learn_actor: true,
            learn_identifier: true,
            learn_resistance: true,
            integral: true,
            anti_windup: true,
            saturation_holdoff: None,
            probing: Probing::default(),
            error_filter: ErrorFilter::default(),
            reference_arithmetic: false,
            initial_weights: None,
        }
    }
}

impl ServoConfig {
    /// The recipe's settings.
    fn lqi(&self) -> &LqiStart {
        match &self.initial_policy {
            InitialPolicy::Lqi(l) => l,
        }
    }

    /// The learning switches with the master switch applied: (critic, actor, identifier,
    /// resistance).
    fn learns(&self) -> (bool, bool, bool, bool) {
        let on = self.learning;
        (
            on && self.learn_critic,
            on && self.learn_actor,
            on && self.learn_identifier,
            on && self.learn_resistance,
        )
    }

    /// Positive, non-negative and interval settings.
    fn check_ranges(&self) -> Result<(), ConfigError> {
        let key = |k: &str| format!("controller.{k}");
        let l = self.lqi();
        let p = |k: &str| format!("controller.initial_policy.{k}");
        for (k, v) in [
            (key("torque_weight"), self.torque_weight),
            (p("bandwidth_delay_product"), l.bandwidth_delay_product),
            (p("damping"), l.damping),
            (p("critic_scale"), l.critic_scale),
            (p("actor_scale"), l.actor_scale),
            (p("bandwidth_max_rad_s[0]"), l.bandwidth_max_rad_s[0]),
            (p("bandwidth_max_rad_s[1]"), l.bandwidth_max_rad_s[1]),
            (key("linear_prior_std"), self.linear_prior_std),
            (key("gain_prior_fraction"), self.gain_prior_fraction),
            (key("actor_floor"), self.actor_floor),
        ] {
            positive(&k, v)?;
        }
        for (k, v) in [
            (p("critic_perturbation"), l.critic_perturbation),
            (key("linear_drift_std"), self.linear_drift_std),
            (key("gain_drift_fraction"), self.gain_drift_fraction),
        ] {
            non_negative(&k, v)?;
        }
        let j = self.bias_jump_sigmas;
        if j != 0.0 && !(1.0..=1000.0).contains(&j) {
            return Err(ConfigError::invalid(
                key("bias_jump_sigmas"),
                j,
                "0 (no jump test) or 1 ..= 1000 standard deviations",
            ));
        }
        // The identifier's weights are in state units per step (m/s and rad/s per sample):
        // a prior or drift standard deviation beyond 1 per step is no prior, and with the
        // measurement variance near its floor (≈ 1e-12) a prior variance beyond 1 puts the
        // Kalman update's P − PhhᵀP/s past the 1e-16 relative precision of a double.
        for (k, v) in [
            (key("bias_prior_std"), self.bias_prior_std),
            (key("ripple_prior_std"), self.ripple_prior_std),
            (key("linear_prior_std"), self.linear_prior_std),
            (key("gain_prior_fraction"), self.gain_prior_fraction),
            (key("ripple_drift_std"), self.ripple_drift_std),
            (key("linear_drift_std"), self.linear_drift_std),
            (key("gain_drift_fraction"), self.gain_drift_fraction),
            (key("bias_drift_std[0]"), self.bias_drift_std[0]),
            (key("bias_drift_std[1]"), self.bias_drift_std[1]),
        ] {
            if v > 1.0 {
                return Err(ConfigError::invalid(
                    k,
                    v,
                    "≤ 1 per step (a standard deviation of the identifier's weights)",
                ));
            }
        }
        let interval = |k: &str, v: Real, what: &str| {
            if v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                Err(ConfigError::invalid(k, v, what))
            }
        };
        interval(&key("actor_rate"), self.actor_rate, "α in (0, 1]")?;
        // The identifier's and resistance network's keys: the disturbance observer's.
        self.observer_config().check("controller")?;
        Ok(())
    }

    /// The kinded sections' own settings.
    fn check_sections(&self) -> Result<(), ConfigError> {
        match &self.critic_law {
            ServoCriticLaw::Model(m) => {
                positive(
                    "controller.critic_law.initial_covariance",
                    m.initial_covariance,
                )?;
                if !(m.forgetting > 0.0 && m.forgetting <= 1.0) {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.forgetting",
                        m.forgetting,
                        "λ in (0, 1]",
                    ));
                }
                if m.virtual_states > 64 {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.virtual_states",
                        m.virtual_states,
                        "0 ..= 64",
                    ));
                }
            }
            ServoCriticLaw::Lstd(l) => {
                positive("controller.critic_law.ridge", l.ridge)?;
                count("controller.critic_law.period", l.period, 100_000)?;
            }
            ServoCriticLaw::Q(q) => {
                non_negative("controller.critic_law.probing_std_nm", q.probing_std_nm)?;
                // `inf` switches either off; NaN and non-positive values are errors.
                if q.max_gain_change.is_nan() || q.max_gain_change <= 0.0 {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.max_gain_change",
                        q.max_gain_change,
                        "a fraction > 0, or inf (no trust region)",
                    ));
                }
                if q.cost_guard.is_nan() || q.cost_guard < 0.0 {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.cost_guard",
                        q.cost_guard,
                        "a relative rise ≥ 0, or inf (no guard)",
                    ));
                }
                if !(0.0..=1.0).contains(&q.learn_fraction) {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.learn_fraction",
                        q.learn_fraction,
                        "a fraction in [0, 1]",
                    ));
                }
                let d_bar = self.q_delay_bound(q);
                if d_bar < self.input_delay_estimate {
                    return Err(ConfigError::invalid(
                        "controller.critic_law.input_delay_bound",
                        d_bar,
                        format!(
                            "at least input_delay_estimate = {} (the design policy acts on the \
                             commands of the last T̂2 steps)",
                            self.input_delay_estimate
                        ),
                    ));
                }
                if self.initial_weights.is_some() {
                    return Err(ConfigError::invalid(
                        "controller.initial_weights",
                        self.initial_weights.as_deref().unwrap_or_default(),
                        "no initial weights with critic_law = \"q\" (it starts from the design)",
                    ));
                }
                self.q_critic_settings(q, &[1.0; 4], 1.0)
                    .check("controller.critic_law")?;
            }
        }
        if let Probing::Gaussian(g) = &self.probing {
            non_negative("controller.probing.std_nm", g.std_nm)?;
            if !(0.0..=1.0).contains(&g.fraction) {
                return Err(ConfigError::invalid(
                    "controller.probing.fraction",
                    g.fraction,
                    "a fraction in [0, 1]",
                ));
            }
            if let Some(h) = g.hold_steps {
                count("controller.probing.hold_steps", h, 100_000)?;
            }
        }
        if let ErrorFilter::Kalman(f) = &self.error_filter {
            positive("controller.error_filter.process_std", f.process_std)?;
        }
        Ok(())
    }
}

impl ControllerSettings for ServoConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    /// The feedforward, the identifier's prediction and the linearization use the nominal
    /// model's drift f̂ and input gain g; under `g-only` only g.
    fn knowledge(&self) -> ModelKnowledge {
        match self.model_knowledge {
            Knowledge::Nominal => ModelKnowledge::Nominal,
            Knowledge::GOnly => ModelKnowledge::InputGain,
        }
    }
    /// N, when the resistance network has a ripple block (given to the servo whether or not
    /// its learning is on: the frozen twin is told N too).
    fn lug_model(&self) -> Option<u32> {
        (self.learn_resistance && self.ripple_basis.is_lug_model() && self.ripple_harmonics > 0)
            .then_some(self.lug_count)
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        let model = self.nominal(ctx)?;
        self.check_ranges()?;
        self.check_sections()?;
        self.phase_indices(ctx)?;
        let mean = crate::control::design::mean_desired(ctx.reference, ctx.steps, 2);
        self.lqi_design(&model, [mean[0], mean[1]])?;
        let mut warnings = Vec::new();
        if matches!(self.critic_law, ServoCriticLaw::Lstd(_))
            && !matches!(&self.probing, Probing::Gaussian(g) if g.std_nm > 0.0)
        {
            warnings.push(Warning {
                key: "controller.critic_law".into(),
                message: "the LSTD critic learns from measured transitions and needs probing (controller.probing)".into(),
            });
        }
        Ok(warnings)
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        let mut servo = self.assemble(ctx)?;
        if let Some(w) = weights {
            crate::control::Controller::load_weights(&mut servo, w).map_err(|e| {
                ConfigError::invalid(
                    "controller.initial_weights",
                    self.initial_weights.as_deref().unwrap_or("(given)"),
                    format!("weights for this servo: {e}"),
                )
            })?;
        } else if let Some(path) = &self.initial_weights {
            return Err(ConfigError::invalid(
                "controller.initial_weights",
                path,
                "a weights.json read by the caller and passed to the build",
            ));
        }
        Ok(Built::new(Box::new(servo)))
    }
    fn initial_weights(&self) -> Option<&str> {
        self.initial_weights.as_deref()
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(super::DIAGNOSTIC_COUNT)
    }
}

plain_setting!(
    GaussianProbing,
    KalmanErrorFilter,
    LqiStart,
    LstdCriticSettings,
    ModelCriticSettings,
    QServoSettings
);
