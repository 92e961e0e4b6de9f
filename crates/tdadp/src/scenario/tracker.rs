//! `[controller]` with `kind = "adp-tracker"`: settings, checks, and assembly of the Section IV
//! tracker, including the initial-policy recipe (TDADP-2) and the automatic P0 (TDADP-3).

use super::{LinearConfig, PlantConfig, Scenario, check};
use crate::Real;
use crate::approx::{Basis, GaussianRbf, Linear, Quadratic, Stacked};
use crate::control::adp_regulator::BasisChoice;
use crate::control::adp_tracker::{
    AdpTracker, LearningSwitches, TrackerChannel, TrackerParts, TrackerSettings, TrackingCost,
};
use crate::control::{Built, EpisodeResets};
use crate::error::{ConfigError, Warning};
use crate::learning::critic::Critic;
use crate::learning::critic::CriticLaw;
use crate::learning::identifier::IdentifierChannel;
use crate::learning::regression::TargetRegression;
use crate::lq;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// How the tracker's initial weights are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialPolicy {
    /// The paper's Section V: every weight of a channel starts at the given constant.
    Paper,
    /// TDADP-2: the LQR of the nominal linearized error model, fitted onto the bases
    /// (critic: each channel's share of the LQR value; action: the LQR gain).
    Lqr,
}

/// `[controller]` with `kind = "adp-tracker"` (docs/scenario.md). Per-channel settings are
/// vectors with one entry per state channel ([v, ω] for the WMR).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Always `adp-tracker`.
    pub kind: String,
    /// `gradient` (eq. 53, the paper) or `least-squares` (TDADP-4).
    pub critic_law: String,
    /// Forgetting factor λ of the least-squares critic, in (0, 1].
    pub ls_forgetting: Real,
    /// Initial covariance p of the least-squares critic, P(0) = p·I: how far it may move from
    /// its initial weights before data accumulate (a ridge prior; default 1e2).
    pub ls_initial_covariance: Real,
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
    /// Critic window j + 1; 0 (default) = the channel's number of critic weights.
    pub window: usize,
    /// Learning period n_L (RESOLVED-7.16), samples (default 1).
    pub learning_period: usize,
    /// `paper` or `lqr` (TDADP-2).
    pub initial_policy: InitialPolicy,
    /// With `initial_policy = "lqr"`: the critic starts from the design's value too (true,
    /// default) or from `initial_critic` (false: the critic must learn the value from data).
    pub critic_from_design: bool,
    /// The action-e and resistance-e networks learn from this step on (default 0).
    pub actor_start_step: usize,
    /// Train action-e and resistance-e on the sample whose command the measured error answers,
    /// k − 1 − T̂2, instead of k − 1 (TDADP-7, default false = the paper's timing).
    pub delay_aligned_actor: bool,
    /// Initial critic weight per channel (initial_policy = paper; paper: [0.02, 0.02]).
    pub initial_critic: Vec<Real>,
    /// Initial action weight per channel (initial_policy = paper; paper: [0.02, 0.04]).
    pub initial_action: Vec<Real>,
    /// Initial resistance weight per channel (paper: [0.02, 0.02]).
    pub initial_resistance: Vec<Real>,
    /// Initial identifier weight per channel (paper: [0.02, 0.02]).
    pub initial_identifier: Vec<Real>,
    /// P1 diagonal of (46) (default [1, 1]).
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
    /// P0 = p0 · I, the resistance weight of (46) (default 1e6).
    pub p0: Real,
    /// Choose P0 automatically (TDADP-3): ten times the smallest power of ten for which the
    /// game Riccati equation of the linearized error model has a solution.
    pub p0_auto: bool,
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
    /// Start from the weights of an earlier run's `weights.json` (path; read by the CLI).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_weights: Option<String>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            kind: "adp-tracker".into(),
            critic_law: "gradient".into(),
            ls_forgetting: 0.999,
            ls_initial_covariance: 1e2,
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
            window: 0,
            learning_period: 1,
            initial_policy: InitialPolicy::Paper,
            critic_from_design: true,
            actor_start_step: 0,
            delay_aligned_actor: false,
            initial_critic: vec![0.02, 0.02],
            initial_action: vec![0.02, 0.04],
            initial_resistance: vec![0.02, 0.02],
            initial_identifier: vec![0.02, 0.02],
            p1: vec![1.0, 1.0],
            p2: vec![0.0, 0.0],
            p3: vec![0.1, 0.1],
            s1: vec![0.01, 0.01],
            s2: vec![0.0, 0.0],
            s3: vec![0.0, 0.0],
            p0: 1e6,
            p0_auto: false,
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

/// The nominal model a designer has: the input gain g and the linearized error dynamics A_e
/// (e(k+1) ≈ A_e e(k) + g τ_e(k)).
pub struct NominalModel {
    /// g (n × n).
    pub g: DMatrix<Real>,
    /// A_e (n × n).
    pub a: DMatrix<Real>,
}

/// The nominal model of the scenario's plant: for the WMR the Jacobian of its nominal
/// dynamics (flat ground, nominal soil, no delay) at the mean desired state; for a linear plant
/// A itself.
pub fn nominal_model(s: &Scenario) -> NominalModel {
    match &s.plant {
        PlantConfig::Wmr(w) => {
            let p = &w.params;
            let g = p.input_gain(s.dt_s);
            let reference = super::build_reference(s, 2);
            let mut mean = [0.0; 2];
            let mut xd = [0.0; 2];
            let samples = (s.steps / 100).max(1);
            for j in 0..samples {
                reference.desired(j * 100, &mut xd);
                mean[0] += xd[0] / samples as Real;
                mean[1] += xd[1] / samples as Real;
            }
            let tau0 = p.nominal_inverse_dynamics(mean, [0.0, 0.0]);
            let h = 1e-6;
            let mut a = DMatrix::identity(2, 2);
            for j in 0..2 {
                let (mut plus, mut minus) = (mean, mean);
                plus[j] += h;
                minus[j] -= h;
                let (fp, fm) = (p.nominal_accel(plus, tau0), p.nominal_accel(minus, tau0));
                for i in 0..2 {
                    a[(i, j)] += s.dt_s * (fp[i] - fm[i]) / (2.0 * h);
                }
            }
            NominalModel {
                g: DMatrix::from_fn(2, 2, |i, j| g[i][j]),
                a,
            }
        }
        PlantConfig::Linear(l) => NominalModel {
            g: check::matrix(&l.b),
            a: check::matrix(&l.a),
        },
    }
}

fn design_weights(c: &TrackerConfig) -> (DMatrix<Real>, DMatrix<Real>) {
    let n = c.p1.len();
    let q = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            c.p1[i] + 2.0 * c.p2[i] + c.p3[i]
        } else {
            0.0
        }
    });
    let r = DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            c.s1[i] + 2.0 * c.s2[i] + c.s3[i]
        } else {
            0.0
        }
    });
    (q, r)
}

/// TDADP-3: ten times the smallest power of ten (1 … 1e12) for which the game Riccati equation
/// of the linearized error model has a solution; None if none does.
pub fn auto_p0(model: &NominalModel, c: &TrackerConfig) -> Option<Real> {
    let (q, r) = design_weights(c);
    let e = DMatrix::identity(model.a.nrows(), model.a.nrows());
    (0..=12)
        .map(|j| 10f64.powi(j))
        .find(|&g2| lq::game_dare(&model.a, &model.g, &e, &q, &r, g2).is_ok())
        .map(|g2| 10.0 * g2)
}

fn per_channel_len(key: &str, v: &[impl std::fmt::Debug], n: usize) -> Result<(), ConfigError> {
    if v.len() == n {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            format!("{v:?}"),
            format!("{n} values, one per state channel"),
        ))
    }
}

/// Checks the tracker's settings; pushes the theorems' violated sufficient conditions as
/// warnings (docs/method.md §6).
pub(super) fn check_tracker(
    c: &TrackerConfig,
    s: &Scenario,
    warnings: &mut Vec<Warning>,
) -> Result<(), ConfigError> {
    let n = match &s.plant {
        PlantConfig::Wmr(_) => 2,
        PlantConfig::Linear(LinearConfig { a, b, .. }) => {
            if b[0].len() != a.len() {
                return Err(ConfigError::invalid(
                    "controller.kind",
                    "\"adp-tracker\"",
                    format!(
                        "a plant with as many inputs as states (g invertible); this one has {} and {}",
                        b[0].len(),
                        a.len()
                    ),
                ));
            }
            a.len()
        }
    };
    for (key, v) in [
        ("controller.critic_nodes", &c.critic_nodes),
        ("controller.action_nodes", &c.action_nodes),
        ("controller.resistance_nodes", &c.resistance_nodes),
        ("controller.identifier_nodes", &c.identifier_nodes),
    ] {
        per_channel_len(key, v, n)?;
        if let Some(bad) = v.iter().find(|&&x| x == 0 || x > 10_000) {
            return Err(ConfigError::invalid(key, bad, "node counts in 1 ..= 10000"));
        }
    }
    for (key, v) in [
        ("controller.critic_rate", &c.critic_rate),
        ("controller.action_rate", &c.action_rate),
        ("controller.resistance_rate", &c.resistance_rate),
        ("controller.identifier_rate", &c.identifier_rate),
    ] {
        per_channel_len(key, v, n)?;
        for (i, r) in v.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0 && *r < 1.0) {
                return Err(ConfigError::invalid(
                    format!("{key}[{i}]"),
                    r,
                    "a learning rate in (0, 1)",
                ));
            }
        }
    }
    for (key, v) in [
        ("controller.error_box", &c.error_box),
        ("controller.identifier_box_lo", &c.identifier_box_lo),
        ("controller.identifier_box_hi", &c.identifier_box_hi),
        ("controller.initial_critic", &c.initial_critic),
        ("controller.initial_action", &c.initial_action),
        ("controller.initial_resistance", &c.initial_resistance),
        ("controller.initial_identifier", &c.initial_identifier),
    ] {
        per_channel_len(key, v, n)?;
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(ConfigError::invalid(
                    format!("{key}[{i}]"),
                    x,
                    "a finite number",
                ));
            }
        }
    }
    for (i, (lo, hi)) in c
        .identifier_box_lo
        .iter()
        .zip(&c.identifier_box_hi)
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
    if let Some((i, b)) = c.error_box.iter().enumerate().find(|(_, b)| **b <= 0.0) {
        return Err(ConfigError::invalid(
            format!("controller.error_box[{i}]"),
            b,
            "> 0",
        ));
    }
    for (key, v) in [
        ("controller.error_width", c.error_width),
        ("controller.identifier_width", c.identifier_width),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ConfigError::invalid(key, v, "a finite number > 0"));
        }
    }
    for (key, v, strict) in [
        ("controller.p1", &c.p1, false),
        ("controller.p3", &c.p3, false),
        ("controller.s1", &c.s1, true),
        ("controller.s3", &c.s3, false),
        ("controller.p2", &c.p2, false),
        ("controller.s2", &c.s2, false),
    ] {
        per_channel_len(key, v, n)?;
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
    for i in 0..n {
        if c.p2[i] * c.p2[i] > c.p1[i] * c.p3[i] {
            return Err(ConfigError::invalid(
                format!("controller.p2[{i}]"),
                c.p2[i],
                "p2² ≤ p1·p3 (a non-negative cost)",
            ));
        }
        if c.s2[i] * c.s2[i] > c.s1[i] * c.s3[i] {
            return Err(ConfigError::invalid(
                format!("controller.s2[{i}]"),
                c.s2[i],
                "s2² ≤ s1·s3 (a non-negative cost)",
            ));
        }
    }
    if !(c.p0.is_finite() && c.p0 > 0.0) {
        return Err(ConfigError::invalid(
            "controller.p0",
            c.p0,
            "a finite number > 0",
        ));
    }
    if !(c.identifier_gain.is_finite() && c.identifier_gain > 0.0 && c.identifier_gain < 1.0) {
        return Err(ConfigError::invalid(
            "controller.identifier_gain",
            c.identifier_gain,
            "K_d in (0, 1)",
        ));
    }
    if c.critic_law != "gradient" && c.critic_law != "least-squares" {
        return Err(ConfigError::invalid(
            "controller.critic_law",
            format!("\"{}\"", c.critic_law),
            "\"gradient\" or \"least-squares\"",
        ));
    }
    if !(c.ls_initial_covariance.is_finite() && c.ls_initial_covariance > 0.0) {
        return Err(ConfigError::invalid(
            "controller.ls_initial_covariance",
            c.ls_initial_covariance,
            "a finite number > 0",
        ));
    }
    if !(c.ls_forgetting > 0.0 && c.ls_forgetting <= 1.0) {
        return Err(ConfigError::invalid(
            "controller.ls_forgetting",
            c.ls_forgetting,
            "λ in (0, 1]",
        ));
    }
    if c.window > 100_000 {
        return Err(ConfigError::invalid(
            "controller.window",
            c.window,
            "at most 100000 columns (0 = the number of critic weights)",
        ));
    }
    if c.learning_period == 0 {
        return Err(ConfigError::invalid("controller.learning_period", 0, "≥ 1"));
    }
    if !(c.noise_amplitude.is_finite() && c.noise_amplitude >= 0.0) {
        return Err(ConfigError::invalid(
            "controller.noise_amplitude",
            c.noise_amplitude,
            "a finite number ≥ 0",
        ));
    }
    if !(0.0..=1.0).contains(&c.noise_fraction) {
        return Err(ConfigError::invalid(
            "controller.noise_fraction",
            c.noise_fraction,
            "a fraction in [0, 1]",
        ));
    }
    if c.reset_every > 0 && !(c.reset_amplitude.is_finite() && c.reset_amplitude > 0.0) {
        return Err(ConfigError::invalid(
            "controller.reset_amplitude",
            c.reset_amplitude,
            "a finite number > 0",
        ));
    }
    if c.state_delay_estimate > 100_000 || c.input_delay_estimate > 100_000 {
        return Err(ConfigError::invalid(
            "controller.state_delay_estimate",
            c.state_delay_estimate.max(c.input_delay_estimate),
            "≤ 100000 samples",
        ));
    }
    if matches!(c.critic_terms, BasisChoice::Linear | BasisChoice::LinearRbf) {
        return Err(ConfigError::invalid(
            "controller.critic_terms",
            format!("{:?}", c.critic_terms),
            "\"rbf\", \"quadratic+rbf\" or \"quadratic\"",
        ));
    }
    for (key, b) in [
        ("controller.action_terms", c.action_terms),
        ("controller.resistance_terms", c.resistance_terms),
        ("controller.identifier_terms", c.identifier_terms),
    ] {
        if matches!(b, BasisChoice::Quadratic | BasisChoice::QuadraticRbf) {
            return Err(ConfigError::invalid(
                key,
                format!("{b:?}"),
                "\"rbf\", \"linear+rbf\" or \"linear\"",
            ));
        }
    }
    let model = nominal_model(s);
    if model.g.clone().try_inverse().is_none() {
        return Err(ConfigError::invalid(
            "plant",
            "g singular",
            "a plant whose input gain g is invertible",
        ));
    }
    // Sufficient conditions of Theorem 2: warnings only.
    let warn = |warnings: &mut Vec<Warning>, key: &str, message: String| {
        warnings.push(Warning {
            key: key.into(),
            message,
        })
    };
    if c.identifier_gain >= 1.0 / 3f64.sqrt() {
        warn(
            warnings,
            "controller.identifier_gain",
            format!(
                "K_d = {} ≥ 1/√3: Theorem 2's condition 1 − 3K_d² > 0 fails",
                c.identifier_gain
            ),
        );
    }
    if !c.identifier_normalized {
        let basis = identifier_basis(c, n, 0);
        let max_phi2 = max_square_norm(basis.as_ref(), &c.identifier_box_lo, &c.identifier_box_hi);
        for (i, rate) in c.identifier_rate.iter().enumerate() {
            if rate * max_phi2 >= 0.4 {
                warn(
                    warnings,
                    &format!("controller.identifier_rate[{i}]"),
                    format!(
                        "α_d·max‖φ_d‖² ≈ {:.2} ≥ 0.4: Theorem 2's identifier condition fails (identifier_normalized = true restores it)",
                        rate * max_phi2
                    ),
                );
            }
        }
    }
    if !c.p0_auto {
        let (q, r) = design_weights(c);
        let e = DMatrix::identity(n, n);
        if lq::game_dare(&model.a, &model.g, &e, &q, &r, c.p0).is_err() {
            warn(
                warnings,
                "controller.p0",
                format!(
                    "P0 = {:e}·I: the game Riccati equation of the linearized error model has no solution (no saddle point)",
                    c.p0
                ),
            );
        }
    } else if auto_p0(&model, c).is_none() {
        return Err(ConfigError::invalid(
            "controller.p0_auto",
            true,
            "a model for which some P0 ≤ 1e13 gives a game solution",
        ));
    }
    if c.initial_policy == InitialPolicy::Paper {
        warn(warnings, "controller.initial_policy", "the paper's constant initial weights are not known to be an admissible policy (Theorem 2 assumes one)".into());
    }
    Ok(())
}

/// Largest ‖φ(z)‖² over a sample of the box (Halton points and the box corners' midpoints).
fn max_square_norm(basis: &dyn Basis, lo: &[Real], hi: &[Real]) -> Real {
    let n = lo.len();
    let (lo2, hi2): (Vec<Real>, Vec<Real>) = (
        lo.iter().chain(lo).copied().collect(),
        hi.iter().chain(hi).copied().collect(),
    );
    let pts = crate::approx::halton_points(2000, &lo2, &hi2);
    let mut phi = vec![0.0; basis.len()];
    pts.chunks_exact(2 * n)
        .map(|z| {
            basis.eval(z, &mut phi);
            phi.iter().map(|p| p * p).sum::<Real>()
        })
        .fold(0.0, Real::max)
}

fn error_basis(choice: BasisChoice, nodes: usize, c: &TrackerConfig, flat: bool) -> Box<dyn Basis> {
    let n = c.error_box.len();
    let lo: Vec<Real> = c.error_box.iter().map(|b| -b).collect();
    let rbf = || {
        let g = GaussianRbf::on_halton(nodes, &lo, &c.error_box, c.error_width, true)
            .with_reference_loops(c.reference_arithmetic)
            .with_library_exp(c.libm_exp);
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

fn identifier_basis(c: &TrackerConfig, n: usize, channel: usize) -> Box<dyn Basis> {
    let lo: Vec<Real> = c
        .identifier_box_lo
        .iter()
        .chain(&c.identifier_box_lo)
        .copied()
        .collect();
    let hi: Vec<Real> = c
        .identifier_box_hi
        .iter()
        .chain(&c.identifier_box_hi)
        .copied()
        .collect();
    let rbf = || {
        Box::new(
            GaussianRbf::on_halton(
                c.identifier_nodes[channel],
                &lo,
                &hi,
                c.identifier_width,
                false,
            )
            .with_reference_loops(c.reference_arithmetic)
            .with_library_exp(c.libm_exp),
        ) as Box<dyn Basis>
    };
    match c.identifier_terms {
        BasisChoice::Linear => Box::new(Linear::new(2 * n)),
        BasisChoice::LinearRbf => Box::new(Stacked::new(vec![Box::new(Linear::new(2 * n)), rbf()])),
        _ => rbf(),
    }
}

/// Least-squares fit of weights w with wᵀφ(x) ≈ f(x) over Halton points of the error box
/// (ridge 1e-10 · trace for the null directions of a basis).
fn fit(basis: &dyn Basis, c: &TrackerConfig, f: &dyn Fn(&[Real]) -> Real) -> Vec<Real> {
    let n = c.error_box.len();
    let l = basis.len();
    let lo: Vec<Real> = c.error_box.iter().map(|b| -b).collect();
    let pts = crate::approx::halton_points(400 * n, &lo, &c.error_box);
    let mut ata = DMatrix::<Real>::zeros(l, l);
    let mut atb = nalgebra::DVector::<Real>::zeros(l);
    let mut phi = vec![0.0; l];
    for x in pts.chunks_exact(n) {
        basis.eval(x, &mut phi);
        let y = f(x);
        for i in 0..l {
            atb[i] += phi[i] * y;
            for j in 0..l {
                ata[(i, j)] += phi[i] * phi[j];
            }
        }
    }
    let ridge = 1e-10 * ata.trace().max(1e-300);
    for i in 0..l {
        ata[(i, i)] += ridge;
    }
    ata.cholesky()
        .map(|ch| ch.solve(&atb).iter().copied().collect())
        .unwrap_or_else(|| vec![0.0; l])
}

/// The LQR design of TDADP-2: per-channel value matrices P_i (channel i's share of the cost
/// under the LQR policy) and the gain K.
pub fn lqr_design(
    model: &NominalModel,
    c: &TrackerConfig,
) -> Result<(Vec<DMatrix<Real>>, DMatrix<Real>), ConfigError> {
    let (q, r) = design_weights(c);
    let sol = lq::dare(&model.a, &model.g, &q, &r).map_err(|e| {
        ConfigError::invalid(
            "controller.initial_policy",
            "\"lqr\"",
            format!("a nominal model with an LQR solution ({e})"),
        )
    })?;
    let a_cl = &model.a - &model.g * &sol.k;
    let n = q.nrows();
    let mut shares = Vec::new();
    for i in 0..n {
        let ki = sol.k.row(i).into_owned();
        let mut qi = ki.transpose() * r[(i, i)] * &ki;
        qi[(i, i)] += q[(i, i)];
        let pi = lq::lyapunov(&a_cl, &qi).map_err(|e| {
            ConfigError::invalid(
                "controller.initial_policy",
                "\"lqr\"",
                format!("a stable LQR loop ({e})"),
            )
        })?;
        shares.push(pi);
    }
    Ok((shares, sol.k))
}

/// Assembles the tracker.
pub(super) fn build_tracker(
    c: &TrackerConfig,
    s: &Scenario,
    seed: u64,
) -> Result<Built, ConfigError> {
    let n = c.critic_nodes.len();
    let model = nominal_model(s);
    let p0 = if c.p0_auto {
        auto_p0(&model, c).expect("checked")
    } else {
        c.p0
    };
    let design = match c.initial_policy {
        InitialPolicy::Lqr => Some(lqr_design(&model, c)?),
        InitialPolicy::Paper => None,
    };
    let mut channels = Vec::with_capacity(n);
    for i in 0..n {
        let critic_basis = error_basis(c.critic_terms, c.critic_nodes[i], c, c.critic_flat_at_zero);
        let action_basis = error_basis(c.action_terms, c.action_nodes[i], c, false);
        let resistance_basis = error_basis(c.resistance_terms, c.resistance_nodes[i], c, false);
        let identifier = identifier_basis(c, n, i);
        let (critic_w, action_w) = match &design {
            Some((shares, k)) => {
                let p = &shares[i];
                let value = |e: &[Real]| {
                    let v = nalgebra::DVector::from_column_slice(e);
                    (v.transpose() * p * &v)[(0, 0)]
                };
                let gain = |e: &[Real]| -(0..n).map(|j| k[(i, j)] * e[j]).sum::<Real>();
                let critic_w = if c.critic_from_design {
                    fit(critic_basis.as_ref(), c, &value)
                } else {
                    vec![c.initial_critic[i]; critic_basis.len()]
                };
                (critic_w, fit(action_basis.as_ref(), c, &gain))
            }
            None => (
                vec![c.initial_critic[i]; critic_basis.len()],
                vec![c.initial_action[i]; action_basis.len()],
            ),
        };
        let window = if c.window == 0 {
            critic_basis.len()
        } else {
            c.window
        };
        let critic = Critic::new(critic_w, c.critic_rate[i], window)
            .with_law(critic_law(c, critic_basis.len()))
            .with_reference_arithmetic(c.reference_arithmetic);
        channels.push(TrackerChannel {
            critic,
            action: TargetRegression::new(action_w, 1, c.action_rate[i]),
            resistance: TargetRegression::new(
                vec![c.initial_resistance[i]; resistance_basis.len()],
                1,
                c.resistance_rate[i],
            ),
            identifier: IdentifierChannel {
                weights: vec![c.initial_identifier[i]; identifier.len()],
                rate: c.identifier_rate[i],
                basis: identifier,
            },
            resistance_shares_action_basis: c.resistance_terms == c.action_terms
                && c.resistance_nodes[i] == c.action_nodes[i],
            critic_basis,
            action_basis,
            resistance_basis,
        });
    }
    let cost = TrackingCost {
        p: [c.p1.clone(), c.p2.clone(), c.p3.clone()],
        s: [c.s1.clone(), c.s2.clone(), c.s3.clone()],
        p0: vec![p0; n],
    };
    let settings = TrackerSettings {
        delay_estimates: (c.state_delay_estimate, c.input_delay_estimate),
        identifier_gain: c.identifier_gain,
        identifier_normalized: c.identifier_normalized,
        identifier_increment: c.identifier_increment,
        preview_steps: if c.preview { c.input_delay_estimate } else { 0 },
        learning_period: c.learning_period,
        actor_start_step: c.actor_start_step,
        delay_aligned_actor: c.delay_aligned_actor,
        learn: LearningSwitches {
            critic: c.learn_critic,
            action: c.learn_action,
            resistance: c.learn_resistance,
            identifier: c.learn_identifier,
        },
        noise_amplitude: c.noise_amplitude,
        noise_until_step: (c.noise_fraction * s.steps as Real) as usize,
        torque_limit: s.actuator.torque_limit_nm,
        seed,
        dt_s: s.dt_s,
    };
    // Excitation resets perturb the current state by U(−a, a) per component.
    let resets = (c.reset_every > 0).then(|| {
        EpisodeResets::new(
            c.reset_every,
            c.reset_amplitude,
            true,
            crate::seed::stream_seed(seed, 12),
        )
    });
    Ok(Built {
        controller: Box::new(AdpTracker::new(
            settings,
            TrackerParts {
                channels,
                g: model.g,
                cost,
            },
        )),
        resets,
    })
}

/// The critic law of the settings; the least-squares covariance trace is capped at its initial
/// value (no wind-up beyond the prior when excitation fades).
fn critic_law(c: &TrackerConfig, len: usize) -> CriticLaw {
    match c.critic_law.as_str() {
        "least-squares" => CriticLaw::LeastSquares {
            forgetting: c.ls_forgetting,
            max_trace: c.ls_initial_covariance * len as Real,
            initial_covariance: c.ls_initial_covariance,
        },
        _ => CriticLaw::Gradient,
    }
}
