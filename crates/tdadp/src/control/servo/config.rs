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
use crate::plant::wmr::WmrModel;
use crate::reference::RecentDesired;
use serde::{Deserialize, Serialize};

/// The `adp-servo` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "adp-servo",
    summary: "the ADP servo tracker: critic, actor, resistance and identifier networks on the delay-compensated, integral-augmented error (wmr plants; docs/servo.md)",
    read: read_settings::<ServoConfig>,
};

/// The names of the lug-phase measurements the resistance network reads (the WMR declares
/// them).
pub const LUG_PHASES: [&str; 2] = ["lug_phase_1_rad", "lug_phase_2_rad"];

/// The LQI recipe of the initial policy (docs/servo.md §4): the bandwidth rule, the Riccati
/// design of the reduced model, the critic and actor started from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqiStart {
    /// κ of the rule ω_n = min(ω_max, κ / (T̂2 T)) (default 1.3).
    pub bandwidth_delay_product: Real,
    /// Whether ω_n follows the delay estimate by the rule (default true); false: ω_n = ω_max.
    pub bandwidth_from_delay: bool,
    /// ω_max per channel [v, ω], rad/s (default [150, 150]).
    pub bandwidth_max_rad_s: [Real; 2],
    /// ζ of the designed poles (default 1).
    pub damping: Real,
    /// The critic starts at the design's value times this (default 1).
    pub critic_scale: Real,
    /// … and each of its weights times (1 + p·u), u uniform in [−1, 1], seeded (default 0).
    pub critic_perturbation: Real,
    /// The actor starts at the design's gain times this (default 1).
    pub actor_scale: Real,
}

impl Default for LqiStart {
    fn default() -> Self {
        LqiStart {
            bandwidth_delay_product: 1.3,
            bandwidth_from_delay: true,
            bandwidth_max_rad_s: [150.0, 150.0],
            damping: 1.0,
            critic_scale: 1.0,
            critic_perturbation: 0.0,
            actor_scale: 1.0,
        }
    }
}

kinded! {
    /// How the servo's initial policy is made (`initial_policy`).
    pub enum InitialPolicy {
        /// The LQI design of the nominal reduced model, its weights from the bandwidth rule.
        "lqi" => Lqi(LqiStart),
    }
}

impl Default for InitialPolicy {
    fn default() -> Self {
        InitialPolicy::Lqi(LqiStart::default())
    }
}

/// The model critic's settings (HDP with the identifier as model network).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelCriticSettings {
    /// RLS forgetting λ in (0, 1] (memory 1/(1 − λ) updates; default 0.999).
    pub forgetting: Real,
    /// Initial covariance p0 · I, in scaled value units whose design diagonal is 1 (default
    /// 1e3: a weak prior); its trace is capped at 10 · p0 · 10.
    pub initial_covariance: Real,
    /// Virtual states per step beside the visited one, cycled from 64 Halton points of the
    /// scaled box s̃ ∈ [−1, 1]⁴ (default 1).
    pub virtual_states: usize,
}

impl Default for ModelCriticSettings {
    fn default() -> Self {
        ModelCriticSettings {
            forgetting: 0.999,
            initial_covariance: 1e3,
            virtual_states: 1,
        }
    }
}

/// The LSTD critic's settings (measured transitions; docs/servo.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LstdCriticSettings {
    /// Ridge ρ toward the initial weights (default 1e-3).
    pub ridge: Real,
    /// Column length without probing, samples (default 1; with probing the probe's hold).
    pub period: usize,
    /// The critic and actor learn only while probing (default false).
    pub only_while_probing: bool,
}

impl Default for LstdCriticSettings {
    fn default() -> Self {
        LstdCriticSettings {
            ridge: 1e-3,
            period: 1,
            only_while_probing: false,
        }
    }
}

/// The Q-function critic law's settings (docs/servo.md §5b): the data-driven critic of
/// `learning::q_function` on the measured error, its integral and the register of the
/// feedback commands sent, its policy the servo's feedback.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QServoSettings {
    /// σ_e, N·m: the white Gaussian probing added to each feedback torque while learning
    /// (default 0.05; 0: none, and the critic learns only where the loop excites it).
    pub probing_std_nm: Real,
    /// D̄, samples: the declared upper bound of the input delay, the register's length
    /// (default T̂2 + the identifier's delay uncertainty δ: 14 at the paper's T̂2 = 12; at
    /// least T̂2, so that the design policy is expressible on the register).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_delay_bound: Option<usize>,
    /// N, transitions per policy evaluation (default twice the unknowns
    /// dim z (dim z + 1) / 2 + 1: 1 192 at D̄ = 14).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    /// Apply the policy improvement K = H_uu⁻¹ H_us after each evaluation (default true;
    /// false: the frozen twin that probes and evaluates the design policy but never changes
    /// it).
    pub improve: bool,
    /// The critic learns and probes from max(`critic_start_step`, `actor_start_step`) to this
    /// fraction of the run, then its last gain is kept (default 0.5: the tail, the last
    /// quarter, is free of probing).
    pub learn_fraction: Real,
    /// The trust region: an improved gain that moves by more than this fraction
    /// ‖K_new − K‖_F / ‖K‖_F is rejected (default 0.25; `inf`: no limit).
    pub max_gain_change: Real,
    /// The measured-cost guard: a window under a newly improved gain whose mean stage cost
    /// exceeds (1 + this) × the window before restores the old gain and stops improvement
    /// (default 0.5; `inf`: no guard).
    pub cost_guard: Real,
    /// A scaled error or command beyond this magnitude is divergence (default 1e8).
    pub divergence_bound: Real,
}

impl Default for QServoSettings {
    fn default() -> Self {
        QServoSettings {
            probing_std_nm: 0.05,
            input_delay_bound: None,
            window: None,
            improve: true,
            learn_fraction: 0.5,
            max_gain_change: 0.25,
            cost_guard: 0.5,
            divergence_bound: 1e8,
        }
    }
}

kinded! {
    /// How the critic evaluates the policy (`critic_law`).
    pub enum ServoCriticLaw {
        /// HDP with the identifier as model network: the normalized Bellman residual of the
        /// current policy on the identified reduced model, by recursive least squares.
        "model" => Model(ModelCriticSettings),
        /// LSTD on measured transitions (needs probing; measured biased under delay errors).
        "lstd" => Lstd(LstdCriticSettings),
        /// The Q-function of the feedback over the measured error, its integral and the
        /// register of the commands sent, from measured transitions only; the feedback is
        /// its policy (docs/servo.md §5b).
        "q" => Q(QServoSettings),
    }
}

impl Default for ServoCriticLaw {
    fn default() -> Self {
        ServoCriticLaw::Model(ModelCriticSettings::default())
    }
}

/// Gaussian probing torque.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaussianProbing {
    /// Standard deviation per wheel torque, N·m (default 0.5).
    pub std_nm: Real,
    /// Over this first fraction of the run (default 0.5).
    pub fraction: Real,
    /// Each draw is held this many samples (default T̂2 + 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hold_steps: Option<usize>,
}

impl Default for GaussianProbing {
    fn default() -> Self {
        GaussianProbing {
            std_nm: 0.5,
            fraction: 0.5,
            hold_steps: None,
        }
    }
}

kinded! {
    /// Persistent excitation added to the feedback (`probing`).
    pub enum Probing {
        /// None (the model critic needs none).
        "none" => None(NoSettings),
        /// Held white Gaussian torque.
        "gaussian" => Gaussian(GaussianProbing),
    }
}

impl Default for Probing {
    fn default() -> Self {
        Probing::None(NoSettings {})
    }
}

/// The error filter's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KalmanErrorFilter {
    /// Process-noise standard deviation per step, state units: the one-step accuracy of the
    /// model with the identifier (default 3e-6).
    pub process_std: Real,
    /// σ integrates the filtered error (default true; false: the measured one).
    pub integrate_filtered: bool,
}

impl Default for KalmanErrorFilter {
    fn default() -> Self {
        KalmanErrorFilter {
            process_std: 3e-6,
            integrate_filtered: true,
        }
    }
}

kinded! {
    /// The filter on the measured tracking error (`error_filter`), for sensor noise.
    pub enum ErrorFilter {
        /// The measured error is used as it is.
        "none" => None(NoSettings),
        /// A Kalman filter on e(k+1) = A e + G u(k − D) + (identified residual), its
        /// measurement-noise level from the identifier's innovations.
        "kalman" => Kalman(KalmanErrorFilter),
    }
}

impl Default for ErrorFilter {
    fn default() -> Self {
        ErrorFilter::Kalman(KalmanErrorFilter::default())
    }
}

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

/// The WMR model the servo needs (its design, feedforward and identifier are the WMR's).
fn wmr_model<'a>(ctx: &ControllerContext<'a>) -> Result<&'a WmrModel, ConfigError> {
    ctx.model
        .and_then(|m| m.as_any().downcast_ref::<WmrModel>())
        .ok_or_else(|| {
            ConfigError::invalid(
                "controller.kind",
                "\"adp-servo\"",
                format!(
                    "\"adp-servo\" needs plant.kind = \"wmr\" (its nominal model and lug phases), not \"{}\"",
                    ctx.plant_kind
                ),
            )
        })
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

    /// D̄ of the q law: its setting, or T̂2 + δ (δ the identifier's delay uncertainty).
    fn q_delay_bound(&self, q: &QServoSettings) -> usize {
        q.input_delay_bound.unwrap_or_else(|| {
            self.input_delay_estimate + self.observer_config().delay_uncertainty()
        })
    }

    /// The Q-function critic's settings of the q law, in its scaled coordinates: the stage
    /// weights `state_weights` on the scaled [e; σ] and `torque_weight` r on the command.
    pub(super) fn q_critic_settings(
        &self,
        q: &QServoSettings,
        state_weights: &[Real; 4],
        torque_weight: Real,
    ) -> QCriticSettings {
        QCriticSettings {
            state_weights: state_weights.to_vec(),
            input_weights: vec![torque_weight; 2],
            input_delay_bound: self.q_delay_bound(q),
            state_history: 0,
            window: q.window,
            // The critic's commands are in units of σ_e (1 without probing).
            probing_std: if q.probing_std_nm > 0.0 { 1.0 } else { 0.0 },
            improve: q.improve,
            max_gain_change: q.max_gain_change.is_finite().then_some(q.max_gain_change),
            cost_guard: q.cost_guard.is_finite().then_some(q.cost_guard),
            divergence_bound: q.divergence_bound,
        }
    }

    /// The q law, started from the design gain's exact equivalent on the register (the
    /// actor's start, `actor_scale` included), its stage weights the servo's cost.
    #[allow(clippy::too_many_arguments)]
    fn q_law(
        &self,
        q: &QServoSettings,
        settings: &ServoSettings,
        design: &ServoDesign,
        model: &NominalWmr,
        scale: &[Real; 4],
        ctx: &ControllerContext<'_>,
        seed: u64,
    ) -> Result<super::q_law::QLaw, ConfigError> {
        let d_bar = self.q_delay_bound(q);
        let l = self.lqi();
        let k = design.k.map(|row| row.map(|v| l.actor_scale * v));
        let raw = super::q_law::design_gain_on_register(
            design,
            &model.g,
            ctx.dt_s,
            settings.d,
            d_bar,
            settings.delay_compensation,
            &k,
        );
        // q̄_i / scale_i² on the scaled [e; σ]: the servo's cost over σ_e² (module docs).
        let weights = [0, 1, 2, 3].map(|i| design.q_bar[i] / (scale[i] * scale[i]));
        let critic = self.q_critic_settings(q, &weights, design.r);
        let steps = ctx.steps as Real;
        super::q_law::QLaw::new(
            &critic,
            &raw,
            *scale,
            q.probing_std_nm,
            settings.learn_critic,
            // From the actor's start: the policy changes only after the start-up transient.
            (
                settings.critic_start_step.max(settings.actor_start_step),
                (q.learn_fraction * steps) as usize,
            ),
            crate::seed::stream_seed(seed, 23),
        )
    }

    /// The nominal model as the servo uses it (f̂ and g, or g alone).
    fn nominal(&self, ctx: &ControllerContext<'_>) -> Result<NominalWmr, ConfigError> {
        let model = wmr_model(ctx)?;
        Ok(NominalWmr::new(
            model.params.clone(),
            ctx.dt_s,
            self.model_knowledge,
        ))
    }

    /// The LQI design of the reduced model at the operating point (the mean desired state).
    fn lqi_design(
        &self,
        model: &NominalWmr,
        operating_point: [Real; 2],
    ) -> Result<ServoDesign, ConfigError> {
        let l = self.lqi();
        let weights = design::weights_by_rule(
            model,
            self.input_delay_estimate,
            design::Bandwidth {
                kappa: l.bandwidth_delay_product,
                from_delay: l.bandwidth_from_delay,
                omega_max: l.bandwidth_max_rad_s,
                damping: l.damping,
            },
            self.torque_weight,
        );
        let a = model.linearize(operating_point);
        design::lqi_design(a, model.g, model.dt_s, weights, self.integral)
            .map_err(|e| ConfigError::invalid("controller.initial_policy", "\"lqi\"", e))
    }

    /// The disturbance observer's settings: the servo's keys of the same names.
    pub fn observer_config(&self) -> ObserverConfig {
        ObserverConfig {
            state_delay_estimate: self.state_delay_estimate,
            input_delay_estimate: self.input_delay_estimate,
            lug_count: self.lug_count,
            ripple_harmonics: self.ripple_harmonics,
            ripple_basis: self.ripple_basis.clone(),
            ripple_preview: self.ripple_preview,
            bias_drift_std: self.bias_drift_std,
            ripple_drift_std: self.ripple_drift_std,
            bias_prior_std: self.bias_prior_std,
            ripple_prior_std: self.ripple_prior_std,
            bias_gain_delay_product: self.bias_gain_delay_product,
            bias_jump_sigmas: self.bias_jump_sigmas,
            noise_smoothing: self.noise_smoothing,
            identifier_calibration_steps: self.identifier_calibration_steps,
            identifier_delay_uncertainty: self.identifier_delay_uncertainty,
            saturation_holdoff: self.saturation_holdoff,
        }
    }

    /// The observer's blocks: the identifier network (bias, linear terms, gain error) and the
    /// resistance network (the ripple), as the learning switches leave them.
    fn observer_terms(&self) -> ExtraTerms {
        let (_, _, identifier, resistance) = self.learns();
        ExtraTerms {
            bias: identifier,
            linear: self
                .identifier_linear_terms
                .then_some((self.linear_prior_std, self.linear_drift_std)),
            gain: self
                .identifier_gain_terms
                .then_some((self.gain_prior_fraction, self.gain_drift_fraction)),
            ripple: resistance,
        }
    }

    /// Whether the resistance network has a ripple block (it needs the lug phases).
    fn has_ripple(&self) -> bool {
        self.observer_terms().ripple && self.observer_config().has_ripple_block()
    }

    /// The settings the controller reads every step.
    fn settings(&self, ctx: &ControllerContext<'_>) -> ServoSettings {
        let d = self.input_delay_estimate;
        let (critic, actor, _, _) = self.learns();
        let (probing_std, probing_fraction, probe_hold) = match &self.probing {
            Probing::Gaussian(g) if g.std_nm > 0.0 => {
                (g.std_nm, g.fraction, Some(g.hold_steps.unwrap_or(d + 1)))
            }
            Probing::Gaussian(g) => (0.0, g.fraction, None),
            Probing::None(_) => (0.0, GaussianProbing::default().fraction, None),
        };
        let (critic_law, virtual_states, only_while_probing, period, p0, forgetting, ridge) =
            match &self.critic_law {
                ServoCriticLaw::Model(m) => (
                    CriticChoice::Model,
                    m.virtual_states,
                    false,
                    1,
                    m.initial_covariance,
                    m.forgetting,
                    LstdCriticSettings::default().ridge,
                ),
                ServoCriticLaw::Lstd(l) => {
                    let m = ModelCriticSettings::default();
                    let (p0, lam) = (m.initial_covariance, m.forgetting);
                    (
                        CriticChoice::Lstd,
                        0,
                        l.only_while_probing,
                        l.period,
                        p0,
                        lam,
                        l.ridge,
                    )
                }
                ServoCriticLaw::Q(_) => {
                    let m = ModelCriticSettings::default();
                    (
                        CriticChoice::Q,
                        0,
                        false,
                        1,
                        m.initial_covariance,
                        m.forgetting,
                        LstdCriticSettings::default().ridge,
                    )
                }
            };
        let (error_filter, process_std, integrate_filtered) = match &self.error_filter {
            ErrorFilter::Kalman(f) => (true, f.process_std, f.integrate_filtered),
            ErrorFilter::None(_) => (false, 0.0, true),
        };
        ServoSettings {
            d,
            t1: self.state_delay_estimate,
            dt: ctx.dt_s,
            holdoff: self.saturation_holdoff.unwrap_or(2 * d + 10),
            hold: probe_hold.unwrap_or(period),
            learn_critic: critic,
            learn_actor: actor,
            critic_law,
            virtual_states,
            only_while_probing,
            critic_initial_covariance: p0,
            critic_forgetting: forgetting,
            critic_ridge: ridge,
            critic_start_step: self.critic_start_step,
            actor_start_step: self.actor_start_step,
            delay_compensation: self.delay_compensation,
            feedforward_preview: self.feedforward_preview,
            predict_bias_change: self.predict_bias_change,
            integral: self.integral,
            anti_windup: self.anti_windup,
            probing_std,
            probe_until: (probing_fraction * ctx.steps as Real) as usize,
            error_filter,
            error_filter_process_std: process_std,
            integrate_filtered,
            gain_regressor_mean_steps: self.gain_regressor_mean_steps,
            torque_limit: ctx.input_limit,
        }
    }

    /// The lug-phase measurements' positions in [`crate::control::Observation::measurements`].
    fn phase_indices(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<Option<[usize; 2]>, ConfigError> {
        DisturbanceObserver::phase_indices(
            &ctx.measurement_names,
            self.has_ripple(),
            "controller.learn_resistance",
        )
    }

    /// The servo, assembled (docs/servo.md §4: scale, critic and actor from the design).
    pub(super) fn assemble(&self, ctx: &ControllerContext<'_>) -> Result<AdpServo, ConfigError> {
        let model = self.nominal(ctx)?;
        let mean = crate::control::design::mean_desired(ctx.reference, ctx.steps, 2);
        let operating_point = [mean[0], mean[1]];
        let design = self.lqi_design(&model, operating_point)?;
        let l = self.lqi();
        let mut scale = [1.0; 4];
        for i in 0..4 {
            if design.p[i][i] > 0.0 {
                scale[i] = design.p[i][i].sqrt();
            }
        }
        let mut b_tilde = [[0.0; 2]; 4];
        let mut p_tilde = [[0.0; 4]; 4];
        let mut k_tilde = [[0.0; 4]; 2];
        for i in 0..4 {
            for c in 0..2 {
                b_tilde[i][c] = scale[i] * design.b_bar[i][c];
                k_tilde[c][i] = l.actor_scale * design.k[c][i] / scale[i];
            }
            for j in 0..4 {
                p_tilde[i][j] = design.p[i][j] / (scale[i] * scale[j]);
            }
        }
        let riccati = learning::weights_of(&p_tilde);
        let seed = crate::seed::stream_seed(ctx.seed, crate::seed::SERVO);
        let mut w0 = riccati;
        let mut rng = crate::seed::stream_seed(seed, 21);
        for w in &mut w0 {
            rng = crate::seed::stream_seed(rng, 1);
            let u = (rng >> 11) as Real / (1u64 << 53) as Real * 2.0 - 1.0;
            *w *= l.critic_scale * (1.0 + l.critic_perturbation * u);
        }
        let settings = self.settings(ctx);
        let observer = DisturbanceObserver::new(
            &self.observer_config(),
            self.observer_terms(),
            model.clone(),
            operating_point,
            self.phase_indices(ctx)?,
        );
        let actor = Actor {
            k: k_tilde,
            rate: self.actor_rate,
            floor: self.actor_floor,
            curvature_normalized: self.curvature_normalized,
            projected: self.stability_projection,
            reference_arithmetic: self.reference_arithmetic,
            applied: 0,
            rejected: 0,
            curvature: 0.0,
        };
        let p0 = settings.critic_initial_covariance;
        let (d, t1) = (settings.d, settings.t1);
        let q_law = match &self.critic_law {
            ServoCriticLaw::Q(q) => {
                Some(self.q_law(q, &settings, &design, &model, &scale, ctx, seed)?)
            }
            _ => None,
        };
        let mut servo = AdpServo {
            q_law,
            lstd: LstdCritic::new(w0, settings.critic_ridge),
            model_critic: ModelCritic::new(
                w0,
                p0,
                settings.critic_forgetting,
                10.0 * p0 * CRITIC_LEN as Real,
            ),
            critic_start: w0,
            riccati,
            virtual_states: crate::approx::halton_points(64, &[-1.0; 4], &[1.0; 4])
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            virtual_next: 0,
            actor,
            desired: RecentDesired::new(2, d + t1 + 3),
            state: State::new(d, seed),
            observer,
            log: ServoLog {
                tail_start: crate::metrics::tail_start(ctx.steps),
                ..ServoLog::default()
            },
            critic_raw: [0.0; 16],
            actor_raw: [[0.0; 4]; 2],
            operating_point,
            b_tilde,
            scale,
            design,
            model,
            settings,
        };
        servo.refresh_exports();
        Ok(servo)
    }
}

impl ControllerSettings for ServoConfig {
    fn kind(&self) -> &'static str {
        "adp-servo"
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
