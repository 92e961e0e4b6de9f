//! `[controller]` with `kind = "adp-tracker"`: the settings of the Section IV tracker, their
//! checks, and its assembly, including the initial-policy recipe (TDADP-2) and the automatic
//! P0 (TDADP-3).

use super::resets_seed;
use super::{AdpTracker, TrackerChannel, TrackerParts, TrackerRun};
use crate::Real;
use crate::approx::BasisChoice;
use crate::approx::{Basis, GaussianRbf};
use crate::config::{NoSettings, Rule, Setting, half_width};
use crate::control::design::{fit, max_square_norm, mean_desired, value_shares};
use crate::control::{
    Built, ControllerContext, ControllerKind, ControllerSettings, EpisodeResets, ModelKnowledge,
    Weights, read_settings,
};
use crate::error::{ConfigError, Warning};
use crate::learning::cost::{Diagonal, StageCost};
use crate::learning::critic::{Critic, CriticLaw};
use crate::learning::identifier::IdentifierChannel;
use crate::learning::regression::TargetRegression;
use crate::lq;
use nalgebra::DMatrix;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

mod checks;
mod design;

/// The `adp-tracker` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "adp-tracker",
    summary: "the near-optimal tracker of Section IV: critic, action, resistance and identifier networks, eq. (67)",
    read: read_settings::<TrackerConfig>,
};

settings! {
    /// The least-squares critic's settings (TDADP-4).
    pub struct LeastSquaresCritic {
        /// Forgetting factor λ.
        forgetting: Real = 0.999; "–"; Rule::open_closed(0.0, 1.0).says("λ in (0, 1]"),
        /// P(0) = p·I: how far the critic may move from its initial weights before data
        /// accumulate (a ridge prior); its trace is capped there.
        initial_covariance: Real = 1e2; "–"; Rule::POSITIVE,
    }
}

kinded! {
    /// How critic-e learns (`critic_law`).
    pub enum CriticLawConfig {
        /// eq. (53): the normalized gradient step on the windowed Bellman residual.
        "gradient" => Gradient(NoSettings),
        /// Recursive least squares on the Bellman equation (TDADP-4).
        "least-squares" => LeastSquares(LeastSquaresCritic),
    }
}

impl Default for CriticLawConfig {
    fn default() -> Self {
        CriticLawConfig::Gradient(NoSettings {})
    }
}

settings! {
    /// The paper's initial weights: every weight of a channel starts at a constant.
    pub struct PaperStart {
        /// Every critic weight of channel i.
        critic: Vec<Real> = vec![0.02, 0.02]; "–"; Rule::FINITE,
        /// Every action weight of channel i.
        action: Vec<Real> = vec![0.02, 0.04]; "–"; Rule::FINITE,
    }
}

/// Where the critic of an LQR start begins.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum CriticStart {
    /// From the design's value (`critic = "design"`).
    #[default]
    Design,
    /// Every weight of channel i at a constant (`critic = [c1, c2]`): the critic must learn
    /// the value from data.
    Constant(Vec<Real>),
}

impl Serialize for CriticStart {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            CriticStart::Design => s.serialize_str("design"),
            CriticStart::Constant(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for CriticStart {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) if s == "design" => Ok(CriticStart::Design),
            v @ toml::Value::Array(_) => Vec::<Real>::deserialize(v)
                .map(CriticStart::Constant)
                .map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "expected \"design\" or one number per channel, found {}",
                crate::config::truncated(&other.to_string())
            ))),
        }
    }
}

/// Constants: finite, one per channel.
impl Setting for CriticStart {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        match self {
            CriticStart::Design => Ok(()),
            CriticStart::Constant(v) => v.check_value(key, rule),
        }
    }
    fn check_lengths(&self, key: &str, n: usize) -> Result<(), ConfigError> {
        match self {
            CriticStart::Design => Ok(()),
            CriticStart::Constant(v) => v.check_lengths(key, n),
        }
    }
}

settings! {
    /// TDADP-2: the LQR of the nominal linearized error model, fitted onto the bases.
    pub struct LqrStart {
        /// `"design"` (the design's value) or constants per channel (the critic learns the
        /// value from data).
        critic: CriticStart = CriticStart::Design; shown "`\"design\"`"; "–"; Rule::FINITE,
    }
}

kinded! {
    /// How the tracker's initial weights are chosen (`initial_policy`).
    pub enum InitialPolicy {
        /// The paper's Section V: constant initial weights.
        "paper" => Paper(PaperStart),
        /// TDADP-2: the LQR of the nominal linearized error model, fitted onto the bases
        /// (critic: each channel's share of the LQR value; action: the LQR gain).
        "lqr" => Lqr(LqrStart),
    }
}

impl Default for InitialPolicy {
    fn default() -> Self {
        InitialPolicy::Paper(PaperStart::default())
    }
}

/// P0 of the tracking cost eq. (46): a number, or `"auto"` (TDADP-3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum P0 {
    /// P0 = p0 · I.
    Value(Real),
    /// Ten times the smallest power of ten for which the game Riccati equation of the
    /// linearized error model has a solution.
    Auto,
}

impl Default for P0 {
    fn default() -> Self {
        P0::Value(1e6)
    }
}

impl Serialize for P0 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            P0::Value(v) => s.serialize_f64(*v),
            P0::Auto => s.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for P0 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(s) if s == "auto" => Ok(P0::Auto),
            toml::Value::Float(v) => Ok(P0::Value(v)),
            toml::Value::Integer(v) => Ok(P0::Value(v as Real)),
            other => Err(D::Error::custom(format!(
                "expected a number or \"auto\", found {}",
                crate::config::truncated(&other.to_string())
            ))),
        }
    }
}

/// A value: finite and > 0.
impl Setting for P0 {
    fn check_value(&self, key: &str, _rule: Rule) -> Result<(), ConfigError> {
        match self {
            P0::Value(p0) => p0.check_value(key, Rule::POSITIVE),
            P0::Auto => Ok(()),
        }
    }
}

settings! {
    /// `[controller]` with `kind = "adp-tracker"` (docs/scenario.md). Every list has one entry
    /// per state channel ([v, ω] for the WMR).
    pub struct TrackerConfig {
        /// `"gradient"` (eq. (53)) or `{ kind = "least-squares", forgetting,
        /// initial_covariance }` (TDADP-4).
        critic_law: CriticLawConfig = CriticLawConfig::default(); shown "`\"gradient\"`"; "–"; Rule::ANY,
        /// Number of Gaussian nodes of critic-e per channel.
        critic_nodes: Vec<usize> = vec![23, 30]; "–"; Rule::count(MAX_NODES),
        /// Number of Gaussian nodes of action-e per channel.
        action_nodes: Vec<usize> = vec![27, 25]; "–"; Rule::count(MAX_NODES),
        /// Number of Gaussian nodes of resistance-e per channel.
        resistance_nodes: Vec<usize> = vec![27, 25]; "–"; Rule::count(MAX_NODES),
        /// Number of Gaussian nodes of the identifier per channel.
        identifier_nodes: Vec<usize> = vec![27, 25]; "–"; Rule::count(MAX_NODES),
        /// α_ce per channel.
        critic_rate: Vec<Real> = vec![0.21, 0.43]; "–"; Rule::RATE,
        /// α_tae per channel.
        action_rate: Vec<Real> = vec![0.23, 0.18]; "–"; Rule::RATE,
        /// α_De per channel.
        resistance_rate: Vec<Real> = vec![0.2, 0.2]; "–"; Rule::RATE,
        /// α_d per channel.
        identifier_rate: Vec<Real> = vec![0.31, 0.17]; "–"; Rule::RATE,
        /// `"rbf"`, `"quadratic+rbf"` or `"quadratic"` (TDADP-1).
        critic_terms: BasisChoice = BasisChoice::Rbf; shown "`\"rbf\"`"; "–"; Rule::ANY,
        /// `"rbf"`, `"linear+rbf"` or `"linear"` (TDADP-1).
        action_terms: BasisChoice = BasisChoice::Rbf; shown "`\"rbf\"`"; "–"; Rule::ANY,
        /// `"rbf"`, `"linear+rbf"` or `"linear"`.
        resistance_terms: BasisChoice = BasisChoice::Rbf; shown "`\"rbf\"`"; "–"; Rule::ANY,
        /// Critic Gaussians without slope at e = 0, so ∇Ĵ_e(0) = 0 (TDADP-6).
        critic_flat_at_zero: bool = false; "–"; Rule::ANY,
        /// The e-networks' RBF centres fill [−a_i, a_i] per channel.
        error_box: Vec<Real> = vec![1.5, 1.5]; "state units"; Rule::POSITIVE.says("> 0"),
        /// Their width.
        error_width: Real = 1.0; "state units"; Rule::POSITIVE,
        /// Identifier basis on z: `"rbf"`, `"linear"` or `"linear+rbf"`.
        identifier_terms: BasisChoice = BasisChoice::Rbf; shown "`\"rbf\"`"; "–"; Rule::ANY,
        /// Identifier centres, lower corner per state (for both halves of z).
        identifier_box_lo: Vec<Real> = vec![-0.5, -1.5]; "state units"; Rule::FINITE,
        /// Upper corner (above the lower one).
        identifier_box_hi: Vec<Real> = vec![2.0, 1.5]; "state units"; Rule::FINITE,
        /// Identifier RBF width.
        identifier_width: Real = 0.8; "state units"; Rule::POSITIVE,
        /// Critic window j + 1.
        #[serde(skip_serializing_if = "Option::is_none")]
        window: Option<usize> = None; shown "the channel's number of critic weights"; "columns"; Rule::count(100_000),
        /// n_L (RESOLVED-7.16).
        learning_period: usize = 1; "samples"; Rule::count(100_000),
        /// `{ kind = "paper", critic, action }` (constant initial weights) or `{ kind = "lqr",
        /// critic }` (TDADP-2).
        initial_policy: InitialPolicy = InitialPolicy::default(); shown "`\"paper\"`"; "–"; Rule::ANY,
        /// Action-e and resistance-e learn from this step on.
        actor_start_step: usize = 0; "steps"; Rule::ANY,
        /// Train action-e/resistance-e on the sample k − 1 − T̂2 whose command e(k) answers
        /// (TDADP-7).
        delay_aligned_actor: bool = false; "–"; Rule::ANY,
        /// Every resistance weight of channel i.
        initial_resistance: Vec<Real> = vec![0.02, 0.02]; "–"; Rule::FINITE,
        /// Every identifier weight of channel i.
        initial_identifier: Vec<Real> = vec![0.02, 0.02]; "–"; Rule::FINITE,
        /// Diagonal of P1 in eq. (46).
        p1: Vec<Real> = vec![1.0, 1.0]; "–"; Rule::NON_NEGATIVE.says("≥ 0"),
        /// Diagonal of P2 (p2² ≤ p1·p3).
        p2: Vec<Real> = vec![0.0, 0.0]; "–"; Rule::FINITE,
        /// Diagonal of P3.
        p3: Vec<Real> = vec![0.1, 0.1]; "–"; Rule::NON_NEGATIVE.says("≥ 0"),
        /// Diagonal of S1.
        s1: Vec<Real> = vec![0.01, 0.01]; "–"; Rule::POSITIVE.says("> 0"),
        /// Diagonal of S2 (s2² ≤ s1·s3).
        s2: Vec<Real> = vec![0.0, 0.0]; "–"; Rule::FINITE,
        /// Diagonal of S3.
        s3: Vec<Real> = vec![0.0, 0.0]; "–"; Rule::NON_NEGATIVE.says("≥ 0"),
        /// P0 = p0·I, the resistance weight (a warning if the game has no saddle point), or
        /// `"auto"`: from the game Riccati equation (TDADP-3).
        p0: P0 = P0::default(); shown "1e6"; "–"; Rule::POSITIVE,
        /// K_d of the identifier (a warning from 1/√3 on).
        identifier_gain: Real = 0.3; "–"; Rule::open(0.0, 1.0).says("K_d in (0, 1)"),
        /// Normalize the identifier step by 1 + φᵀφ (RESOLVED-7.25).
        identifier_normalized: bool = false; "–"; Rule::ANY,
        /// The identifier learns the increment f − ξ(k) (RESOLVED-7.9).
        identifier_increment: bool = true; "–"; Rule::ANY,
        /// Evaluate the feedforward T̂2 samples ahead (RESOLVED-7.15).
        preview: bool = false; "–"; Rule::ANY,
        /// T̂1.
        state_delay_estimate: usize = 18; "samples"; Rule::samples(crate::delay::MAX_DELAY_STEPS),
        /// T̂2.
        input_delay_estimate: usize = 12; "samples"; Rule::samples(crate::delay::MAX_DELAY_STEPS),
        /// Critic-e learns.
        learn_critic: bool = true; "–"; Rule::ANY,
        /// Action-e learns.
        learn_action: bool = true; "–"; Rule::ANY,
        /// Resistance-e learns.
        learn_resistance: bool = true; "–"; Rule::ANY,
        /// The identifier learns.
        learn_identifier: bool = true; "–"; Rule::ANY,
        /// Probing noise: each of 4 incommensurate sinusoids has this amplitude.
        noise_amplitude: Real = 0.0; "N·m"; Rule::NON_NEGATIVE,
        /// The noise acts over this first fraction of the run.
        noise_fraction: Real = 0.5; "–"; Rule::closed(0.0, 1.0).says("a fraction in [0, 1]"),
        /// Perturb the state by U(−a, a) every this many steps (0 = never).
        reset_every: usize = 0; "steps"; Rule::ANY,
        /// a (> 0 and its double finite when `reset_every` > 0).
        reset_amplitude: Real = 0.1; "state units"; Rule::ANY,
        /// Straightforward loops instead of the fast path: eq. (22) literally from the stored
        /// window every step, Gaussians node by node (slower; for verification).
        reference_arithmetic: bool = false; "–"; Rule::ANY,
        /// The Gaussians' exponentials from the C library's `exp` instead of the project's
        /// vectorizable `exp_poly` (≤ 1 ulp apart; slower; for verification).
        libm_exp: bool = false; "–"; Rule::ANY,
        /// Start from an earlier run's `weights.json` (relative to the scenario file; read by
        /// `tdadp run` only: compare, sweep and Python refuse it). A learned (non-zero) critic
        /// is loaded only with `learn_critic = false` or `learn_action = false`: the critic and
        /// actor of an earlier run's end, both learning again from the start's errors, are no
        /// sound start (on `paper`'s own weights they diverged within 400 steps); the refusal is
        /// exit 2.
        #[serde(skip_serializing_if = "Option::is_none")]
        initial_weights: Option<String> = None; shown "none"; "path"; Rule::ANY,
    }
}

/// The most Gaussian nodes one network may have.
pub const MAX_NODES: usize = 10_000;

/// The nominal model a designer has: the input gain g and the linearized error dynamics A_e
/// (e(k+1) ≈ A_e e(k) + g τ_e(k)) at the mean desired state.
pub struct NominalModel {
    /// g (n × n).
    pub g: DMatrix<Real>,
    /// A_e (n × n).
    pub a: DMatrix<Real>,
}

impl TrackerConfig {
    /// (T̂1, T̂2), samples.
    pub fn delay_estimates(&self) -> (usize, usize) {
        (self.state_delay_estimate, self.input_delay_estimate)
    }

    /// How far the feedforward previews the reference, samples: T̂2 with `preview`, else 0
    /// (RESOLVED-7.15).
    pub fn preview_steps(&self) -> usize {
        if self.preview {
            self.input_delay_estimate
        } else {
            0
        }
    }
}

impl ControllerSettings for TrackerConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    /// The feedforward eq. (66) and the identifier use g; the LQR start is designed on the
    /// nominal model's linearization.
    fn knowledge(&self) -> ModelKnowledge {
        match self.initial_policy {
            InitialPolicy::Lqr(_) => ModelKnowledge::Nominal,
            InitialPolicy::Paper(_) => ModelKnowledge::InputGain,
        }
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        let n = ctx.state_dim;
        if ctx.input_dim != n {
            return Err(ConfigError::invalid(
                "controller.kind",
                "\"adp-tracker\"",
                format!(
                    "a plant with as many inputs as states (g invertible); this one has {} and {n}",
                    ctx.input_dim
                ),
            ));
        }
        self.check_lengths("controller", n)?;
        self.check_value("controller", Rule::ANY)?;
        self.check_channels()?;
        self.check_cost(n)?;
        self.check_learning()?;
        self.check_memory(n)?;
        let model = self.nominal_model(ctx)?;
        if model.g.clone().try_inverse().is_none() {
            return Err(ConfigError::invalid(
                "controller.model",
                "g singular",
                "a model whose input gain g is invertible",
            ));
        }
        let warnings = self.theorem_warnings(n, &model)?;
        if matches!(self.initial_policy, InitialPolicy::Lqr(_)) {
            self.lqr_design(&model)?;
        }
        Ok(warnings)
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        let n = ctx.state_dim;
        let model = self.nominal_model(ctx)?;
        let p0 = match self.p0 {
            P0::Value(v) => v,
            P0::Auto => self.auto_p0(&model).ok_or_else(|| {
                ConfigError::invalid(
                    "controller.p0",
                    "\"auto\"",
                    "a model for which some P0 ≤ 1e13 gives a game solution",
                )
            })?,
        };
        let design = match self.initial_policy {
            InitialPolicy::Lqr(_) => Some(self.lqr_design(&model)?),
            InitialPolicy::Paper(_) => None,
        };
        let channels = self.channels(n, design.as_ref())?;
        let seed = crate::seed::stream_seed(ctx.seed, crate::seed::TRACKER);
        let run = TrackerRun {
            noise_until_step: (self.noise_fraction * ctx.steps as Real) as usize,
            torque_limit: ctx.input_limit,
            seed,
            dt_s: ctx.dt_s,
        };
        let diagonal = |w: &Vec<Real>| Diagonal(w.clone());
        let cost = StageCost {
            q: [&self.p1, &self.p2, &self.p3].map(diagonal),
            r: [&self.s1, &self.s2, &self.s3].map(diagonal),
            q0: Some(Diagonal(vec![p0; n])),
        };
        let mut tracker = AdpTracker::new(
            self.clone(),
            run,
            TrackerParts {
                channels,
                g: model.g,
                cost,
            },
        )?;
        let learned_critic = weights
            .and_then(|w| w.0.get("critic"))
            .is_some_and(|c| c.iter().flatten().any(|x| *x != 0.0));
        if learned_critic && self.learn_critic && self.learn_action {
            // A loaded non-zero critic with its actor is the pair learned along the end of
            // the earlier run (small errors about the reference), not an initial policy with
            // the critic learned from it, which is where the convergence argument starts (a
            // zero critic and an admissible actor, as an initial policy, are allowed). Both
            // learning again from the start's errors diverged on the `paper` preset's own
            // weights at step 372, whatever the seed. With one of the two frozen, the other
            // learns against a fixed partner (the value of a fixed actor, or the actor's step
            // on a fixed critic): that round trip runs.
            return Err(ConfigError::invalid(
                "controller.initial_weights",
                self.initial_weights.as_deref().unwrap_or("(given)"),
                "a warm start with learn_critic = false or learn_action = false: a loaded critic and actor that both learn again from the start's errors are not a sound start (on paper's own weights they diverged)",
            ));
        }
        if let Some(w) = weights {
            crate::control::Controller::load_weights(&mut tracker, w).map_err(|e| {
                ConfigError::invalid(
                    "controller.initial_weights",
                    self.initial_weights.as_deref().unwrap_or("(given)"),
                    format!("weights for this controller's bases: {e}"),
                )
            })?;
        } else if let Some(path) = &self.initial_weights {
            return Err(ConfigError::invalid(
                "controller.initial_weights",
                path,
                "a weights.json read by the caller and passed to the build",
            ));
        }
        // Excitation resets perturb the current state by U(−a, a) per component.
        let resets = (self.reset_every > 0).then(|| {
            EpisodeResets::new(
                self.reset_every,
                self.reset_amplitude,
                true,
                resets_seed(seed),
            )
        });
        Ok(Built {
            controller: Box::new(tracker),
            resets,
        })
    }
    fn initial_weights(&self) -> Option<&str> {
        self.initial_weights.as_deref()
    }
    fn diagnostic_count(&self, ctx: &ControllerContext<'_>) -> Option<usize> {
        // Per channel: four weight norms, two Bellman residuals, excitation, identifier error.
        Some(8 * ctx.state_dim)
    }
}
