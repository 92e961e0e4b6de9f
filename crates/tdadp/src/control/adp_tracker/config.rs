//! `[controller]` with `kind = "adp-tracker"`: the settings of the Section IV tracker, their
//! checks, and its assembly, including the initial-policy recipe (TDADP-2) and the automatic
//! P0 (TDADP-3).

use super::{AdpTracker, LearningSwitches, TrackerChannel, TrackerParts, TrackerSettings};
use super::{TrackingCost, resets_seed};
use crate::Real;
use crate::approx::{Basis, GaussianRbf, Linear, Quadratic, Stacked};
use crate::config::{NoSettings, count, finite, per_channel, positive, rate};
use crate::control::adp_regulator::BasisChoice;
use crate::control::design::{fit, max_square_norm, mean_desired, value_shares};
use crate::control::{
    Built, ControllerContext, ControllerKind, ControllerSettings, EpisodeResets, ModelKnowledge,
    Weights, read_settings,
};
use crate::error::{ConfigError, Warning};
use crate::learning::critic::{Critic, CriticLaw};
use crate::learning::identifier::IdentifierChannel;
use crate::learning::regression::TargetRegression;
use crate::lq;
use nalgebra::DMatrix;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The `adp-tracker` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "adp-tracker",
    summary: "the near-optimal tracker of Section IV: critic, action, resistance and identifier networks, eq. (67)",
    read: read_settings::<TrackerConfig>,
};

/// The least-squares critic's settings (TDADP-4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LeastSquaresCritic {
    /// Forgetting factor λ in (0, 1] (default 0.999).
    pub forgetting: Real,
    /// Initial covariance p, P(0) = p·I: how far the critic may move from its initial weights
    /// before data accumulate (a ridge prior; its trace is capped there; default 100).
    pub initial_covariance: Real,
}

impl Default for LeastSquaresCritic {
    fn default() -> Self {
        LeastSquaresCritic {
            forgetting: 0.999,
            initial_covariance: 1e2,
        }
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

/// The paper's initial weights: every weight of a channel starts at a constant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperStart {
    /// Every critic weight of channel i (the paper's: [0.02, 0.02]).
    pub critic: Vec<Real>,
    /// Every action weight of channel i (the paper's: [0.02, 0.04]).
    pub action: Vec<Real>,
}

impl Default for PaperStart {
    fn default() -> Self {
        PaperStart {
            critic: vec![0.02, 0.02],
            action: vec![0.02, 0.04],
        }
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

/// TDADP-2: the LQR of the nominal linearized error model, fitted onto the bases.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrStart {
    /// The critic's start: `"design"` (default: the design's value) or constants per channel.
    pub critic: CriticStart,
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

/// `[controller]` with `kind = "adp-tracker"` (docs/scenario.md). Per-channel settings are
/// vectors with one entry per state channel ([v, ω] for the WMR).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// How critic-e learns: `gradient` (eq. (53), the paper) or `least-squares` (TDADP-4).
    pub critic_law: CriticLawConfig,
    /// Gaussian nodes of critic-e per channel (paper: [23, 30]).
    pub critic_nodes: Vec<usize>,
    /// Gaussian nodes of action-e per channel (paper: [27, 25]).
    pub action_nodes: Vec<usize>,
    /// Gaussian nodes of resistance-e per channel (as the action).
    pub resistance_nodes: Vec<usize>,
    /// Gaussian nodes of the identifier per channel (paper: [27, 25]).
    pub identifier_nodes: Vec<usize>,
    /// α_ce per channel (paper: [0.21, 0.43]).
    pub critic_rate: Vec<Real>,
    /// α_tae per channel (paper: [0.23, 0.18]).
    pub action_rate: Vec<Real>,
    /// α_De per channel ([0.2, 0.2]).
    pub resistance_rate: Vec<Real>,
    /// α_d per channel (paper: [0.31, 0.17]).
    pub identifier_rate: Vec<Real>,
    /// Critic basis: `rbf` (the paper), `quadratic+rbf` or `quadratic` (TDADP-1).
    pub critic_terms: BasisChoice,
    /// Action basis: `rbf` (the paper), `linear+rbf` or `linear` (TDADP-1).
    pub action_terms: BasisChoice,
    /// Resistance basis: `rbf`, `linear+rbf` or `linear`.
    pub resistance_terms: BasisChoice,
    /// Critic Gaussians also lose their slope at e = 0, so ∇Ĵ_e(0) = 0 (TDADP-6, default false).
    pub critic_flat_at_zero: bool,
    /// RBF centres of the e-networks fill [−a_i, a_i] per channel (default [1.5, 1.5]).
    pub error_box: Vec<Real>,
    /// Width of the e-network RBFs (default 1.0).
    pub error_width: Real,
    /// Identifier basis on z: `rbf` (the paper), `linear` or `linear+rbf`.
    pub identifier_terms: BasisChoice,
    /// Identifier RBF centres: lower corner per state, for both halves of z (default [−0.5, −1.5]).
    pub identifier_box_lo: Vec<Real>,
    /// Upper corner (default [2.0, 1.5]).
    pub identifier_box_hi: Vec<Real>,
    /// Width of the identifier RBFs (default 0.8).
    pub identifier_width: Real,
    /// Critic window j + 1, columns (default: the channel's number of critic weights, the
    /// paper's j + 1 = L).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    /// Learning period n_L (RESOLVED-7.16), samples (default 1).
    pub learning_period: usize,
    /// How the initial weights are chosen: `paper` (default) or `lqr` (TDADP-2).
    pub initial_policy: InitialPolicy,
    /// The action-e and resistance-e networks learn from this step on (default 0).
    pub actor_start_step: usize,
    /// Train action-e and resistance-e on the sample whose command the measured error answers,
    /// k − 1 − T̂2, instead of k − 1 (TDADP-7, default false = the paper's timing).
    pub delay_aligned_actor: bool,
    /// Initial resistance weight per channel (paper: [0.02, 0.02]).
    pub initial_resistance: Vec<Real>,
    /// Initial identifier weight per channel (paper: [0.02, 0.02]).
    pub initial_identifier: Vec<Real>,
    /// P1 diagonal of eq. (46) (default [1, 1]).
    pub p1: Vec<Real>,
    /// P2 diagonal (default [0, 0]).
    pub p2: Vec<Real>,
    /// P3 diagonal (default [0.1, 0.1]).
    pub p3: Vec<Real>,
    /// S1 diagonal (default [0.01, 0.01]).
    pub s1: Vec<Real>,
    /// S2 diagonal (default [0, 0]).
    pub s2: Vec<Real>,
    /// S3 diagonal (default [0, 0]).
    pub s3: Vec<Real>,
    /// P0 = p0 · I, the resistance weight of eq. (46) (default 1e6), or `"auto"` (TDADP-3).
    pub p0: P0,
    /// K_d of the identifier (default 0.3; theory: < 1/√3).
    pub identifier_gain: Real,
    /// Normalize the identifier step (RESOLVED-7.25, default false).
    pub identifier_normalized: bool,
    /// The identifier learns the increment f − ξ(k) (default true, RESOLVED-7.9).
    pub identifier_increment: bool,
    /// Preview the feedforward by T̂2 (RESOLVED-7.15, default false).
    pub preview: bool,
    /// T̂1, samples (paper: 18).
    pub state_delay_estimate: usize,
    /// T̂2, samples (paper: 12).
    pub input_delay_estimate: usize,
    /// Critic-e learns (default true).
    pub learn_critic: bool,
    /// Action-e learns (default true).
    pub learn_action: bool,
    /// Resistance-e learns (default true).
    pub learn_resistance: bool,
    /// The identifier learns (default true).
    pub learn_identifier: bool,
    /// Probing noise per sinusoid (4 incommensurate sinusoids), input units (default 0).
    pub noise_amplitude: Real,
    /// Probing noise over the first this fraction of the run (default 0.5).
    pub noise_fraction: Real,
    /// Perturb the state every this many steps, 0 = never (default 0).
    pub reset_every: usize,
    /// Perturbation amplitude, state units (default 0.1).
    pub reset_amplitude: Real,
    /// Use the straightforward loops of the learning laws instead of the fast path (slower;
    /// the reference the fast path is tested against, default false).
    pub reference_arithmetic: bool,
    /// Take the Gaussians' exponentials with the C library's `exp` instead of the project's
    /// vectorizable one (they differ by at most one ulp; default false).
    pub libm_exp: bool,
    /// Start from the weights of an earlier run's `weights.json` (path; read by the caller).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_weights: Option<String>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            critic_law: CriticLawConfig::default(),
            critic_nodes: vec![23, 30],
            action_nodes: vec![27, 25],
            resistance_nodes: vec![27, 25],
            identifier_nodes: vec![27, 25],
            critic_rate: vec![0.21, 0.43],
            action_rate: vec![0.23, 0.18],
            resistance_rate: vec![0.2, 0.2],
            identifier_rate: vec![0.31, 0.17],
            critic_terms: BasisChoice::Rbf,
            action_terms: BasisChoice::Rbf,
            resistance_terms: BasisChoice::Rbf,
            critic_flat_at_zero: false,
            error_box: vec![1.5, 1.5],
            error_width: 1.0,
            identifier_terms: BasisChoice::Rbf,
            identifier_box_lo: vec![-0.5, -1.5],
            identifier_box_hi: vec![2.0, 1.5],
            identifier_width: 0.8,
            window: None,
            learning_period: 1,
            initial_policy: InitialPolicy::default(),
            actor_start_step: 0,
            delay_aligned_actor: false,
            initial_resistance: vec![0.02, 0.02],
            initial_identifier: vec![0.02, 0.02],
            p1: vec![1.0, 1.0],
            p2: vec![0.0, 0.0],
            p3: vec![0.1, 0.1],
            s1: vec![0.01, 0.01],
            s2: vec![0.0, 0.0],
            s3: vec![0.0, 0.0],
            p0: P0::default(),
            identifier_gain: 0.3,
            identifier_normalized: false,
            identifier_increment: true,
            preview: false,
            state_delay_estimate: 18,
            input_delay_estimate: 12,
            learn_critic: true,
            learn_action: true,
            learn_resistance: true,
            learn_identifier: true,
            noise_amplitude: 0.0,
            noise_fraction: 0.5,
            reset_every: 0,
            reset_amplitude: 0.1,
            reference_arithmetic: false,
            libm_exp: false,
            initial_weights: None,
        }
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
    /// The nominal error model of the context: the model linearized at the mean desired state.
    pub fn nominal_model(&self, ctx: &ControllerContext<'_>) -> Result<NominalModel, ConfigError> {
        let model = ctx.model()?;
        let mean = mean_desired(ctx.reference, ctx.steps, ctx.state_dim);
        Ok(NominalModel {
            g: model.input_gain(),
            a: model.linearize(&mean),
        })
    }

    fn design_weights(&self) -> (DMatrix<Real>, DMatrix<Real>) {
        let n = self.p1.len();
        let diag = |f: &dyn Fn(usize) -> Real| {
            DMatrix::from_fn(n, n, |i, j| if i == j { f(i) } else { 0.0 })
        };
        (
            diag(&|i| self.p1[i] + 2.0 * self.p2[i] + self.p3[i]),
            diag(&|i| self.s1[i] + 2.0 * self.s2[i] + self.s3[i]),
        )
    }

    /// TDADP-3: ten times the smallest power of ten (1 … 1e12) for which the game Riccati
    /// equation of the linearized error model has a solution; None if none does.
    pub fn auto_p0(&self, model: &NominalModel) -> Option<Real> {
        let (q, r) = self.design_weights();
        let e = DMatrix::identity(model.a.nrows(), model.a.nrows());
        (0..=12)
            .map(|j| 10f64.powi(j))
            .find(|&g2| lq::game_dare(&model.a, &model.g, &e, &q, &r, g2).is_ok())
            .map(|g2| 10.0 * g2)
    }

    /// The LQR design of TDADP-2: per-channel value matrices P_i (channel i's share of the cost
    /// under the LQR policy) and the gain K.
    pub fn lqr_design(
        &self,
        model: &NominalModel,
    ) -> Result<(Vec<DMatrix<Real>>, DMatrix<Real>), ConfigError> {
        let (q, r) = self.design_weights();
        let sol = lq::dare(&model.a, &model.g, &q, &r).map_err(|e| {
            ConfigError::invalid(
                "controller.initial_policy",
                "\"lqr\"",
                format!("a nominal model with an LQR solution ({e})"),
            )
        })?;
        let shares = value_shares(&model.a, &model.g, &q, &r, &sol.k).map_err(|e| {
            ConfigError::invalid(
                "controller.initial_policy",
                "\"lqr\"",
                format!("a stable LQR loop ({e})"),
            )
        })?;
        Ok((shares, sol.k))
    }

    fn error_basis(&self, choice: BasisChoice, nodes: usize, flat: bool) -> Box<dyn Basis> {
        let n = self.error_box.len();
        let lo: Vec<Real> = self.error_box.iter().map(|b| -b).collect();
        let rbf = || {
            let g = GaussianRbf::on_halton(nodes, &lo, &self.error_box, self.error_width, true)
                .with_reference_loops(self.reference_arithmetic)
                .with_library_exp(self.libm_exp);
            Box::new(if flat { g.flat_at_zero() } else { g }) as Box<dyn Basis>
        };
        match choice {
            BasisChoice::Rbf => rbf(),
            BasisChoice::Quadratic => Box::new(Quadratic::new(n)),
            BasisChoice::Linear => Box::new(Linear::new(n)),
            BasisChoice::QuadraticRbf => {
                Box::new(Stacked::new(vec![Box::new(Quadratic::new(n)), rbf()]))
            }
            BasisChoice::LinearRbf => Box::new(Stacked::new(vec![Box::new(Linear::new(n)), rbf()])),
        }
    }

    /// The identifier's box for z = [ξ(k); ξ(k − T̂1)]: the state box twice.
    fn identifier_box(&self) -> (Vec<Real>, Vec<Real>) {
        let twice = |v: &[Real]| v.iter().chain(v).copied().collect::<Vec<Real>>();
        (
            twice(&self.identifier_box_lo),
            twice(&self.identifier_box_hi),
        )
    }

    fn identifier_basis(&self, n: usize, channel: usize) -> Box<dyn Basis> {
        let (lo, hi) = self.identifier_box();
        let rbf = || {
            Box::new(
                GaussianRbf::on_halton(
                    self.identifier_nodes[channel],
                    &lo,
                    &hi,
                    self.identifier_width,
                    false,
                )
                .with_reference_loops(self.reference_arithmetic)
                .with_library_exp(self.libm_exp),
            ) as Box<dyn Basis>
        };
        match self.identifier_terms {
            BasisChoice::Linear => Box::new(Linear::new(2 * n)),
            BasisChoice::LinearRbf => {
                Box::new(Stacked::new(vec![Box::new(Linear::new(2 * n)), rbf()]))
            }
            _ => rbf(),
        }
    }

    /// The critic law; the least-squares covariance trace is capped at its initial value (no
    /// wind-up beyond the prior when excitation fades).
    fn critic_law(&self, len: usize) -> CriticLaw {
        match &self.critic_law {
            CriticLawConfig::LeastSquares(ls) => CriticLaw::LeastSquares {
                forgetting: ls.forgetting,
                max_trace: ls.initial_covariance * len as Real,
                initial_covariance: ls.initial_covariance,
            },
            CriticLawConfig::Gradient(_) => CriticLaw::Gradient,
        }
    }

    /// The per-channel settings: lengths, node counts, rates, finite values.
    fn check_channels(&self, n: usize) -> Result<(), ConfigError> {
        for (key, v) in [
            ("controller.critic_nodes", &self.critic_nodes),
            ("controller.action_nodes", &self.action_nodes),
            ("controller.resistance_nodes", &self.resistance_nodes),
            ("controller.identifier_nodes", &self.identifier_nodes),
        ] {
            per_channel(key, v, n)?;
            for (i, x) in v.iter().enumerate() {
                count(&format!("{key}[{i}]"), *x, MAX_NODES)?;
            }
        }
        for (key, v) in [
            ("controller.critic_rate", &self.critic_rate),
            ("controller.action_rate", &self.action_rate),
            ("controller.resistance_rate", &self.resistance_rate),
            ("controller.identifier_rate", &self.identifier_rate),
        ] {
            per_channel(key, v, n)?;
            for (i, r) in v.iter().enumerate() {
                rate(&format!("{key}[{i}]"), *r)?;
            }
        }
        let mut finite_vectors = vec![
            ("controller.error_box", &self.error_box),
            ("controller.identifier_box_lo", &self.identifier_box_lo),
            ("controller.identifier_box_hi", &self.identifier_box_hi),
            ("controller.initial_resistance", &self.initial_resistance),
            ("controller.initial_identifier", &self.initial_identifier),
        ];
        match &self.initial_policy {
            InitialPolicy::Paper(p) => {
                finite_vectors.push(("controller.initial_policy.critic", &p.critic));
                finite_vectors.push(("controller.initial_policy.action", &p.action));
            }
            InitialPolicy::Lqr(LqrStart {
                critic: CriticStart::Constant(c),
            }) => finite_vectors.push(("controller.initial_policy.critic", c)),
            InitialPolicy::Lqr(_) => {}
        }
        for (key, v) in finite_vectors {
            per_channel(key, v, n)?;
            for (i, x) in v.iter().enumerate() {
                finite(&format!("{key}[{i}]"), *x)?;
            }
        }
        for (i, (lo, hi)) in self
            .identifier_box_lo
            .iter()
            .zip(&self.identifier_box_hi)
            .enumerate()
        {
            if hi <= lo {
                return Err(ConfigError::invalid(
                    format!("controller.identifier_box_hi[{i}]"),
                    hi,
                    format!("> identifier_box_lo[{i}] = {lo}"),
                ));
            }
        }
        if let Some((i, b)) = self.error_box.iter().enumerate().find(|(_, b)| **b <= 0.0) {
            return Err(ConfigError::invalid(
                format!("controller.error_box[{i}]"),
                b,
                "> 0",
            ));
        }
        positive("controller.error_width", self.error_width)?;
        positive("controller.identifier_width", self.identifier_width)
    }

    /// The weights of the tracking cost eq. (46).
    fn check_cost(&self, n: usize) -> Result<(), ConfigError> {
        for (key, v, strict) in [
            ("controller.p1", &self.p1, false),
            ("controller.p3", &self.p3, false),
            ("controller.s1", &self.s1, true),
            ("controller.s3", &self.s3, false),
            ("controller.p2", &self.p2, false),
            ("controller.s2", &self.s2, false),
        ] {
            per_channel(key, v, n)?;
            for (i, x) in v.iter().enumerate() {
                let is_cross = key.ends_with('2');
                let ok = x.is_finite() && (is_cross || if strict { *x > 0.0 } else { *x >= 0.0 });
                if !ok {
                    let allowed = if is_cross {
                        "a finite number"
                    } else if strict {
                        "> 0"
                    } else {
                        "≥ 0"
                    };
                    return Err(ConfigError::invalid(format!("{key}[{i}]"), x, allowed));
                }
            }
        }
        // Ĥ2 = S1 + 2 S2 + S3 (diagonal) is inverted by the build: its diagonal and its
        // determinant must be positive normal numbers (S1 = 5e-324 passed `> 0` and made the
        // determinant underflow to 0, a build refused after `check` accepted).
        let h2: Vec<Real> = (0..n)
            .map(|i| self.s1[i] + 2.0 * self.s2[i] + self.s3[i])
            .collect();
        let det: Real = h2.iter().product();
        if let Some(i) = (0..n)
            .find(|&i| !(h2[i].is_normal() && h2[i] > 0.0))
            .or((!(det.is_normal() && det > 0.0)).then_some(0))
        {
            return Err(ConfigError::invalid(
                format!("controller.s1[{i}]"),
                self.s1[i],
                "S1 + 2 S2 + S3 positive with a determinant that is a normal number (≥ 2.2e-308)",
            ));
        }
        for i in 0..n {
            if self.p2[i] * self.p2[i] > self.p1[i] * self.p3[i] {
                return Err(ConfigError::invalid(
                    format!("controller.p2[{i}]"),
                    self.p2[i],
                    "p2² ≤ p1·p3 (a non-negative cost)",
                ));
            }
            if self.s2[i] * self.s2[i] > self.s1[i] * self.s3[i] {
                return Err(ConfigError::invalid(
                    format!("controller.s2[{i}]"),
                    self.s2[i],
                    "s2² ≤ s1·s3 (a non-negative cost)",
                ));
            }
        }
        if let P0::Value(p0) = self.p0 {
            positive("controller.p0", p0)?;
        }
        Ok(())
    }

    /// The memory the networks will take (the critics' windows and matrices, the LQR start's
    /// normal equations), against [`crate::budget::CONTROLLER_BYTES`], before any is allocated.
    fn check_memory(&self, n: usize) -> Result<(), ConfigError> {
        let least_squares = matches!(self.critic_law, CriticLawConfig::LeastSquares(_));
        let fit = matches!(self.initial_policy, InitialPolicy::Lqr(_));
        let mut bytes = 0usize;
        for i in 0..n {
            let l = self
                .error_basis(
                    self.critic_terms,
                    self.critic_nodes[i],
                    self.critic_flat_at_zero,
                )
                .len();
            let window = self.window.unwrap_or(l);
            bytes = bytes
                .saturating_add(crate::learning::critic::Critic::memory_bytes(
                    l,
                    window,
                    least_squares,
                ))
                .saturating_add(if fit {
                    l.saturating_mul(l).saturating_mul(8)
                } else {
                    0
                });
        }
        let (key, value) = match self.window {
            Some(w) => ("controller.window", w.to_string()),
            None => (
                "controller.critic_nodes",
                format!("{:?}", self.critic_nodes),
            ),
        };
        crate::budget::check_bytes(
            key,
            value,
            "critic networks",
            bytes,
            crate::budget::CONTROLLER_BYTES,
            "fewer critic nodes or a shorter controller.window",
        )
    }

    /// The learning and excitation settings, the bases' terms and the window's size.
    fn check_learning(&self) -> Result<(), ConfigError> {
        if !(self.identifier_gain.is_finite()
            && self.identifier_gain > 0.0
            && self.identifier_gain < 1.0)
        {
            return Err(ConfigError::invalid(
                "controller.identifier_gain",
                self.identifier_gain,
                "K_d in (0, 1)",
            ));
        }
        if let CriticLawConfig::LeastSquares(ls) = &self.critic_law {
            positive(
                "controller.critic_law.initial_covariance",
                ls.initial_covariance,
            )?;
            if !(ls.forgetting > 0.0 && ls.forgetting <= 1.0) {
                return Err(ConfigError::invalid(
                    "controller.critic_law.forgetting",
                    ls.forgetting,
                    "λ in (0, 1]",
                ));
            }
        }
        if let Some(w) = self.window {
            count("controller.window", w, 100_000)?;
        }
        count("controller.learning_period", self.learning_period, 100_000)?;
        crate::config::non_negative("controller.noise_amplitude", self.noise_amplitude)?;
        if !(0.0..=1.0).contains(&self.noise_fraction) {
            return Err(ConfigError::invalid(
                "controller.noise_fraction",
                self.noise_fraction,
                "a fraction in [0, 1]",
            ));
        }
        if self.reset_every > 0 {
            positive("controller.reset_amplitude", self.reset_amplitude)?;
            // The draw is uniform on [−a, a]: its span 2a must be finite (a = 1.8e308 panicked).
            if self.reset_amplitude > Real::MAX / 2.0 {
                return Err(ConfigError::invalid(
                    "controller.reset_amplitude",
                    self.reset_amplitude,
                    "a finite number > 0 whose double is finite (≤ 8.9e307)",
                ));
            }
        }
        for (key, v) in [
            ("controller.state_delay_estimate", self.state_delay_estimate),
            ("controller.input_delay_estimate", self.input_delay_estimate),
        ] {
            if v > crate::delay::MAX_DELAY_STEPS {
                return Err(ConfigError::invalid(
                    key,
                    v,
                    format!("≤ {} samples", crate::delay::MAX_DELAY_STEPS),
                ));
            }
        }
        if matches!(
            self.critic_terms,
            BasisChoice::Linear | BasisChoice::LinearRbf
        ) {
            return Err(ConfigError::invalid(
                "controller.critic_terms",
                format!("{:?}", self.critic_terms),
                "\"rbf\", \"quadratic+rbf\" or \"quadratic\"",
            ));
        }
        for (key, b) in [
            ("controller.action_terms", self.action_terms),
            ("controller.resistance_terms", self.resistance_terms),
            ("controller.identifier_terms", self.identifier_terms),
        ] {
            if matches!(b, BasisChoice::Quadratic | BasisChoice::QuadraticRbf) {
                return Err(ConfigError::invalid(
                    key,
                    format!("{b:?}"),
                    "\"rbf\", \"linear+rbf\" or \"linear\"",
                ));
            }
        }
        Ok(())
    }

    /// The sufficient conditions of Theorem 2 that these settings violate (warnings only:
    /// only undefined maths is an error).
    fn theorem_warnings(
        &self,
        n: usize,
        model: &NominalModel,
    ) -> Result<Vec<Warning>, ConfigError> {
        let mut warnings = Vec::new();
        let mut warn = |key: &str, message: String| {
            warnings.push(Warning {
                key: key.into(),
                message,
            })
        };
        if self.identifier_gain >= 1.0 / 3f64.sqrt() {
            warn(
                "controller.identifier_gain",
                format!(
                    "K_d = {} ≥ 1/√3: Theorem 2's condition 1 − 3K_d² > 0 fails",
                    self.identifier_gain
                ),
            );
        }
        if !self.identifier_normalized {
            let basis = self.identifier_basis(n, 0);
            let (lo, hi) = self.identifier_box();
            let max_phi2 = max_square_norm(basis.as_ref(), &lo, &hi);
            for (i, rate) in self.identifier_rate.iter().enumerate() {
                if rate * max_phi2 >= 0.4 {
                    warn(
                        &format!("controller.identifier_rate[{i}]"),
                        format!(
                            "α_d·max‖φ_d‖² ≈ {:.2} ≥ 0.4: Theorem 2's identifier condition fails (identifier_normalized = true restores it)",
                            rate * max_phi2
                        ),
                    );
                }
            }
        }
        match self.p0 {
            P0::Value(p0) => {
                let (q, r) = self.design_weights();
                let e = DMatrix::identity(n, n);
                if lq::game_dare(&model.a, &model.g, &e, &q, &r, p0).is_err() {
                    warn(
                        "controller.p0",
                        format!(
                            "P0 = {p0:e}·I: the game Riccati equation of the linearized error model has no solution (no saddle point)"
                        ),
                    );
                }
            }
            P0::Auto => {
                if self.auto_p0(model).is_none() {
                    return Err(ConfigError::invalid(
                        "controller.p0",
                        "\"auto\"",
                        "a model for which some P0 ≤ 1e13 gives a game solution",
                    ));
                }
            }
        }
        if matches!(self.initial_policy, InitialPolicy::Paper(_)) {
            warn(
                "controller.initial_policy",
                "the paper's constant initial weights are not known to be an admissible policy (Theorem 2 assumes one)".into(),
            );
        }
        Ok(warnings)
    }

    /// The channels' networks with their initial weights.
    fn channels(
        &self,
        n: usize,
        design: Option<&(Vec<DMatrix<Real>>, DMatrix<Real>)>,
    ) -> Result<Vec<TrackerChannel>, ConfigError> {
        let lo: Vec<Real> = self.error_box.iter().map(|b| -b).collect();
        let points = 400 * n;
        let mut channels = Vec::with_capacity(n);
        for i in 0..n {
            let critic_basis = self.error_basis(
                self.critic_terms,
                self.critic_nodes[i],
                self.critic_flat_at_zero,
            );
            let action_basis = self.error_basis(self.action_terms, self.action_nodes[i], false);
            let resistance_basis =
                self.error_basis(self.resistance_terms, self.resistance_nodes[i], false);
            let identifier = self.identifier_basis(n, i);
            let constant = |c: &[Real], len: usize| vec![c[i]; len];
            let (critic_w, action_w) = match (&self.initial_policy, design) {
                (InitialPolicy::Lqr(start), Some((shares, k))) => {
                    let p = &shares[i];
                    let value = |e: &[Real]| {
                        let v = nalgebra::DVector::from_column_slice(e);
                        (v.transpose() * p * &v)[(0, 0)]
                    };
                    let gain = |e: &[Real]| -(0..n).map(|j| k[(i, j)] * e[j]).sum::<Real>();
                    let critic_w = match &start.critic {
                        CriticStart::Design => {
                            fit(critic_basis.as_ref(), &lo, &self.error_box, points, &value)
                        }
                        CriticStart::Constant(c) => constant(c, critic_basis.len()),
                    };
                    let action_w = fit(action_basis.as_ref(), &lo, &self.error_box, points, &gain);
                    (critic_w, action_w)
                }
                (InitialPolicy::Paper(p), _) => (
                    constant(&p.critic, critic_basis.len()),
                    constant(&p.action, action_basis.len()),
                ),
                (InitialPolicy::Lqr(_), None) => {
                    return Err(ConfigError::invalid(
                        "controller.initial_policy",
                        "\"lqr\"",
                        "a design (internal: none was computed)",
                    ));
                }
            };
            let window = self.window.unwrap_or(critic_basis.len());
            let critic = Critic::new(critic_w, self.critic_rate[i], window)
                .map_err(|e| e.for_key("controller.window"))?
                .with_law(self.critic_law(critic_basis.len()))
                .with_reference_arithmetic(self.reference_arithmetic);
            channels.push(TrackerChannel {
                critic,
                action: TargetRegression::new(action_w, 1, self.action_rate[i])
                    .map_err(|e| e.for_key("controller.action_nodes"))?,
                resistance: TargetRegression::new(
                    constant(&self.initial_resistance, resistance_basis.len()),
                    1,
                    self.resistance_rate[i],
                )
                .map_err(|e| e.for_key("controller.resistance_nodes"))?,
                identifier: IdentifierChannel {
                    weights: constant(&self.initial_identifier, identifier.len()),
                    rate: self.identifier_rate[i],
                    basis: identifier,
                },
                resistance_shares_action_basis: self.resistance_terms == self.action_terms
                    && self.resistance_nodes[i] == self.action_nodes[i],
                critic_basis,
                action_basis,
                resistance_basis,
            });
        }
        Ok(channels)
    }
}

impl ControllerSettings for TrackerConfig {
    fn kind(&self) -> &'static str {
        "adp-tracker"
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
        self.check_channels(n)?;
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
        let settings = TrackerSettings {
            delay_estimates: (self.state_delay_estimate, self.input_delay_estimate),
            identifier_gain: self.identifier_gain,
            identifier_normalized: self.identifier_normalized,
            identifier_increment: self.identifier_increment,
            preview_steps: if self.preview {
                self.input_delay_estimate
            } else {
                0
            },
            learning_period: self.learning_period,
            actor_start_step: self.actor_start_step,
            delay_aligned_actor: self.delay_aligned_actor,
            learn: LearningSwitches {
                critic: self.learn_critic,
                action: self.learn_action,
                resistance: self.learn_resistance,
                identifier: self.learn_identifier,
            },
            noise_amplitude: self.noise_amplitude,
            noise_until_step: (self.noise_fraction * ctx.steps as Real) as usize,
            torque_limit: ctx.input_limit,
            seed,
            dt_s: ctx.dt_s,
        };
        let cost = TrackingCost {
            p: [self.p1.clone(), self.p2.clone(), self.p3.clone()],
            s: [self.s1.clone(), self.s2.clone(), self.s3.clone()],
            p0: vec![p0; n],
        };
        let mut tracker = AdpTracker::new(
            settings,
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
