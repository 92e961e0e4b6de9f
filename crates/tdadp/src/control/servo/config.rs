//! `[controller]` with `kind = "adp-servo"`: the settings of the ADP servo tracker, their
//! checks, and its assembly (the LQI initial-policy recipe, the identifier's filters, the
//! critic and actor in their scaled coordinates). docs/servo.md derives every element;
//! docs/scenario.md lists the keys.

use super::design::{self, Knowledge, NominalWmr, ServoDesign};
use super::learning::{self, Actor, CRITIC_LEN, LstdCritic, ModelCritic};
use super::{AdpServo, CriticChoice, Derived, ServoLog, State};
use crate::Real;
use crate::config::{NoSettings, Rule, Setting};
use crate::control::disturbance::{
    DisturbanceObserver, ExtraTerms, ObserverConfig, RippleBasis, observer_keys,
};
use crate::control::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, Weights,
    read_settings,
};
use crate::error::{ConfigError, Warning};
use crate::learning::q_function::QCriticSettings;
use crate::reference::RecentDesired;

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

settings! {
    /// `[controller]` with `kind = "adp-servo"` (docs/scenario.md, docs/servo.md). Every
    /// element of the method is a setting that can be switched off. The identifier's and
    /// resistance network's keys are the disturbance observer's ([`observer_keys`]).
    pub struct ServoConfig {
        use observer_keys::delays,
        /// Predict the error and its integral D steps ahead (false: s = [e; σ]).
        delay_compensation: bool = true; "–"; Rule::ANY,
        /// What of `[controller.model]` is used: `"nominal"` (f̂ and g) or `"g-only"` (f̂ = 0).
        model_knowledge: Knowledge = Knowledge::Nominal; shown "`\"nominal\"`"; "–"; Rule::ANY,
        /// r, the cost of each wheel torque² (the tracker's S1).
        torque_weight: Real = 0.002; "(N·m)⁻²"; Rule::POSITIVE,
        /// The initial policy: `{ kind = "lqi" }`, the recipe of docs/servo.md §4; its keys:
        initial_policy: InitialPolicy = InitialPolicy::default(); shown "`{ kind = \"lqi\" }`"; "–"; Rule::ANY,
        /// Evaluate the reference D steps ahead in the feedforward (S11).
        feedforward_preview: bool = true; "–"; Rule::ANY,
        use observer_keys::ripple,
        /// The identifier also has the linear terms ξ − ξ_op.
        identifier_linear_terms: bool = false; "–"; Rule::ANY,
        /// The identifier learns each channel's relative input-gain error, and the critic and
        /// actor use the identified gain.
        identifier_gain_terms: bool = false; "–"; Rule::ANY,
        /// Prior std of the gain error (≤ 1 per step).
        gain_prior_fraction: Real = 0.3; "–"; Rule::POSITIVE,
        /// Random-walk std per step of the gain error (≤ 1 per step).
        gain_drift_fraction: Real = 1e-6; "1/step"; Rule::NON_NEGATIVE,
        /// Remove the feedback's mean over this many samples from the gain regressor (0: none).
        gain_regressor_mean_steps: usize = 0; "samples"; Rule::ANY,
        use observer_keys::drift,
        /// Random-walk std per step of the linear weights (≤ 1 per step).
        linear_drift_std: Real = 1e-9; "state units/step"; Rule::NON_NEGATIVE,
        use observer_keys::priors,
        /// Prior std of the linear weights (≤ 1 per step).
        linear_prior_std: Real = 1e-4; "state units"; Rule::POSITIVE,
        use observer_keys::innovations,
        /// The prediction of s carries the bias estimate's change since each buffered command
        /// (rejected, docs/servo.md §10).
        predict_bias_change: bool = false; "–"; Rule::ANY,
        /// The critic's law: `"model"` (HDP on the identified reduced model, (S7)), `"lstd"`
        /// (measured transitions; needs probing) or `"q"` (the Q-function critic over the
        /// register, its policy the feedback, docs/servo.md §5b); its keys:
        critic_law: ServoCriticLaw = ServoCriticLaw::default(); shown "`{ kind = \"model\" }`"; "–"; Rule::ANY,
        /// α of the actor (S10).
        actor_rate: Real = 0.5; "–"; Rule::open_closed(0.0, 1.0).says("α in (0, 1]"),
        /// ν of the actor's normalizer ν + s̃ᵀs̃.
        actor_floor: Real = 1e-12; "–"; Rule::POSITIVE,
        /// The critic learns from this step on.
        critic_start_step: usize = 500; "step"; Rule::ANY,
        /// The actor learns from this step on.
        actor_start_step: usize = 2000; "step"; Rule::ANY,
        /// Divide the actor's step by 1 + λ_max(R⁻¹B̃ᵀP̃B̃) (docs/servo.md §7).
        curvature_normalized: bool = true; "–"; Rule::ANY,
        /// Discard actor updates that leave the reduced loop not Schur-stable.
        stability_projection: bool = true; "–"; Rule::ANY,
        /// Master switch of learning: false freezes every network at its start
        /// (`adp-servo-frozen`).
        learning: bool = true; "–"; Rule::ANY,
        /// The critic learns.
        learn_critic: bool = true; "–"; Rule::ANY,
        /// The actor learns.
        learn_actor: bool = true; "–"; Rule::ANY,
        /// The identifier network (bias, linear and gain terms) learns; false removes it.
        learn_identifier: bool = true; "–"; Rule::ANY,
        /// The resistance network (the lug ripple) learns; false removes it (then no lug
        /// phases are needed).
        learn_resistance: bool = true; "–"; Rule::ANY,
        /// Integral action σ.
        integral: bool = true; "–"; Rule::ANY,
        /// The register holds sat(τ) − τ_ff and σ freezes while a command saturates.
        anti_windup: bool = true; "–"; Rule::ANY,
        use observer_keys::holdoff,
        /// Probing: `"none"` or `{ kind = "gaussian", std_nm, fraction, hold_steps }`; its keys:
        probing: Probing = Probing::default(); shown "`\"none\"`"; "–"; Rule::ANY,
        /// The filter on the error (S12): `"none"` or `{ kind = "kalman", … }`; its keys:
        error_filter: ErrorFilter = ErrorFilter::default(); shown "`{ kind = \"kalman\" }`"; "–"; Rule::ANY,
        /// Library eigenvalue routines instead of the closed forms (Schur–Cohn, Cholesky,
        /// 2 × 2 eigenvalues) in the actor's checks (slower; for verification).
        reference_arithmetic: bool = false; "–"; Rule::ANY,
        /// Start from the weights of an earlier run's `weights.json` (critic value matrix,
        /// actor gain, identifier and resistance weights; read by the caller).
        #[serde(skip_serializing_if = "Option::is_none")]
        initial_weights: Option<String> = None; "path"; Rule::ANY,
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

    /// The servo's stricter rules on keys it shares with the disturbance observer (and the
    /// same bound on its own identifier keys), checked before the declared ranges.
    pub(in crate::control::servo) fn check_identifier_bounds(&self) -> Result<(), ConfigError> {
        let key = |k: &str| format!("controller.{k}");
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
        Ok(())
    }

    /// The rules of the kinded sections that span keys (their ranges are declared).
    fn check_sections(&self) -> Result<(), ConfigError> {
        if let ServoCriticLaw::Q(q) = &self.critic_law {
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
        self.check_identifier_bounds()?;
        self.check_value("controller", Rule::ANY)?;
        self.observer_config().check_across("controller")?;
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

plain_setting!(Knowledge);
