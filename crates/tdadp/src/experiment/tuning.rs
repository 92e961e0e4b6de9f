//! The tuning protocol of the baselines: seeds disjoint from the scored ones, an objective over
//! the scenario's declared delay uncertainty, a documented grid search, every run counted
//! (docs/method.md §8).
//!
//! **Conditions.** A candidate is scored under the four corners of constant delays at the
//! declared bounds, (T1, T2) ∈ {state_min, state_max} × {input_min, input_max} of the scenario's
//! `plant.delay`, and under the declared time-varying profile itself (random walk, jump, …);
//! duplicates (a bound with min = max, a constant profile) are dropped.
//!
//! **Seeds.** Each condition runs on the tuning seeds (default 1001–1005, disjoint from the
//! evaluation seeds: the scenario's seed and the next ones). A condition whose run does not
//! depend on the seed (constant delays, no sensor noise: the baselines are deterministic) runs
//! once and counts for every seed.
//!
//! **Score.** Per run and channel, r_i = tail RMS e_i / target_i (targets 0.01 m/s, 0.01
//! rad/s). A diverged run scores P (2 − k_div / N) on both channels (P = 1e6, above any
//! finite tracking score: the state bound is 1000; k_div the step at which it diverged, N the
//! planned steps): finite, so that an unstable corner still ranks the candidates (one that
//! survives longer is better) instead of making every score infinite and the choice arbitrary.
//! Per channel, the worst condition of the seed-averaged score, W_i = max_c mean_s r_i(c, s);
//! the objective is the geometric mean J = √(W_v W_ω): both channels count with the same weight
//! per factor of improvement, whatever their targets (a target only scales J), so the tiny v
//! errors are not drowned by ω.
//!
//! **Search.** A coordinate search over two log parameters per channel, (a, ρ): Kp = a,
//! Ki = ρ a for the PID and the Smith PI; ω_p = a, ω_I = ρ a for the LQ servo
//! ([`crate::control::lqi::LqiConfig::set_bandwidths`]). Per pass, the tuned channel's grid
//! a = 2^0 … 2^14 (1/s) × ρ ∈ {0, 1, 3, 10, 30, 100, 300, 1000} (1/s) with the other channel
//! fixed, extended by four octaves while the best a lies on the edge (hard limits 2^−6, 2^22),
//! then refined (a × 2^(j/4), ρ × 3^(j/4), j = −4 … 4; ρ ∈ {0, 0.25, …, 1} when ρ = 0); channels
//! in turn v, ω, v; the incumbent is kept unless a candidate is strictly better. Candidates
//! already scored are not run again. Results do not depend on the number of threads: a score
//! is a function of its candidate alone and ties go to the first candidate in grid order.

use super::{ControllerSource, RunOptions, RunSummary};
use crate::Real;
use crate::control::ControllerSettings;
use crate::control::disturbance::ObserverConfig;
use crate::control::{lqi::LqiConfig, pid::PidConfig, smith_pi::SmithPiConfig};
use crate::delay::DelayConfig;
use crate::error::ConfigError;
use crate::plant::wmr::WmrModelConfig;
use crate::scenario::{CheckedScenario, Scenario};
use serde::{Deserialize, Serialize};
use toml::Value;
mod conditions;
mod search;
#[cfg(test)]
mod search_tests;
#[cfg(test)]
mod tests;

pub use conditions::{Condition, SQUARE_HOLD_STEPS, conditions, constant_delay, describe, inside};
pub use search::{SearchSpace, Tuned, tune};

/// The protocol's constants (the seeds and the declared delays are the scenario's `[tuning]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Protocol {
    /// Per-channel targets that normalize the tail RMS, [m/s, rad/s] (default [0.01, 0.01]).
    pub targets: [Real; 2],
    /// P: the score of a diverged run is P (2 − k_div / N) (default 1e6).
    pub divergence_penalty: Real,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            targets: [0.01, 0.01],
            divergence_penalty: 1e6,
        }
    }
}

/// Where every search starts: (a, ρ) = (40, 10) on both channels.
pub const START: ([Real; 2], [Real; 2]) = ([40.0, 40.0], [10.0, 10.0]);

/// A family of tuned baselines: how two parameters per channel, (a, ρ), make its controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
pub enum Family {
    /// The PID with nominal feedforward previewed by `preview_steps` (Kp = a, Ki = ρ a).
    Pid {
        /// Preview of the feedforward, samples.
        preview_steps: usize,
    },
    /// The Smith-predictor PI with the delay estimate `input_delay_estimate` (Kp = a, Ki = ρ a).
    SmithPi {
        /// D = T̂2, samples.
        input_delay_estimate: usize,
        /// The disturbance observer (`smith-pi-dob`; None: `smith-pi`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        observer: Option<ObserverConfig>,
    },
    /// The LQ servo with the delay estimate `input_delay_estimate` (ω_p = a, ω_I = ρ a).
    Lqi {
        /// D = T̂2, samples.
        input_delay_estimate: usize,
        /// The disturbance observer (`lqi-dob`; None: `lqi`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        observer: Option<ObserverConfig>,
    },
}

impl Family {
    /// The controller settings of parameters (a, ρ) per channel. `input_gain` is b_i = ‖row i
    /// of Γ‖ of the scenario's nominal model (the LQ servo's weights from bandwidths:
    /// q_e,i = (ω_p,i / b_i)², q_σ,i = (ω_I,i / b_i)² with r = 1,
    /// [`crate::control::lqi::LqiConfig::set_bandwidths`]); every other key at its default.
    pub fn settings(
        &self,
        a: [Real; 2],
        rho: [Real; 2],
        input_gain: [Real; 2],
    ) -> Box<dyn ControllerSettings> {
        let second = [rho[0] * a[0], rho[1] * a[1]];
        let disturbance_observer = self.observer().cloned();
        match self {
            Family::Pid { preview_steps } => Box::new(PidConfig {
                kp: a,
                ki: second,
                preview_steps: *preview_steps,
                disturbance_observer,
                ..PidConfig::default()
            }),
            Family::SmithPi {
                input_delay_estimate,
                ..
            } => Box::new(SmithPiConfig {
                kp: a,
                ki: second,
                input_delay_estimate: *input_delay_estimate,
                disturbance_observer,
                ..SmithPiConfig::default()
            }),
            Family::Lqi {
                input_delay_estimate,
                ..
            } => {
                let q = |w: [Real; 2]| {
                    [
                        (w[0] / input_gain[0]).powi(2),
                        (w[1] / input_gain[1]).powi(2),
                    ]
                };
                Box::new(LqiConfig {
                    q_e: q(a),
                    q_sigma: q(second),
                    r: 1.0,
                    input_delay_estimate: *input_delay_estimate,
                    disturbance_observer,
                    ..LqiConfig::default()
                })
            }
        }
    }

    /// The family as the fingerprint reads it: its `Debug` form from before the observer
    /// existed when it has none (the stored tunings of `pid`, `smith-pi` and `lqi` keep their
    /// fingerprints), with the observer's settings appended when it has one.
    pub fn fingerprint_text(&self) -> String {
        match self {
            Family::Pid { preview_steps } => format!("Pid {{ preview_steps: {preview_steps} }}"),
            Family::SmithPi {
                input_delay_estimate: d,
                observer,
            } => match observer {
                None => format!("SmithPi {{ input_delay_estimate: {d} }}"),
                Some(o) => {
                    format!("SmithPi {{ input_delay_estimate: {d}, observer: Some({o:?}) }}")
                }
            },
            Family::Lqi {
                input_delay_estimate: d,
                observer,
            } => match observer {
                None => format!("Lqi {{ input_delay_estimate: {d} }}"),
                Some(o) => format!("Lqi {{ input_delay_estimate: {d}, observer: Some({o:?}) }}"),
            },
        }
    }

    /// The disturbance observer of a `-dob` family.
    pub fn observer(&self) -> Option<&ObserverConfig> {
        match self {
            Family::Pid { .. } => None,
            Family::SmithPi { observer, .. } | Family::Lqi { observer, .. } => observer.as_ref(),
        }
    }

    /// The controller kind of the family.
    pub fn kind(&self) -> &'static str {
        match self {
            Family::Pid { .. } => "pid",
            Family::SmithPi { .. } => "smith-pi",
            Family::Lqi { .. } => "lqi",
        }
    }

    /// The parameters (a, ρ a) per channel in words, with their units.
    pub fn parameters_text(&self, a: [Real; 2], rho: [Real; 2]) -> String {
        let second = [rho[0] * a[0], rho[1] * a[1]];
        let (p, i) = match self {
            Family::Lqi { .. } => ("ω_p", "ω_I"),
            _ => ("Kp", "Ki"),
        };
        format!(
            "{p} = [{:.1}, {:.1}] 1/s, {i} = [{:.1}, {:.1}] 1/s²",
            a[0], a[1], second[0], second[1]
        )
    }
}

/// The protocol's normalized score of a run of `planned` steps, per channel.
pub fn score(summary: &RunSummary, protocol: &Protocol, planned: usize) -> [Real; 2] {
    let planned = planned.max(1) as Real;
    match (summary.tail_rms[0], summary.tail_rms[1]) {
        (Some(v), Some(w)) if !summary.diverged() && v.is_finite() && w.is_finite() => {
            [v / protocol.targets[0], w / protocol.targets[1]]
        }
        _ => {
            let fraction = match &summary.termination {
                crate::sim::Termination::Diverged { step, .. } => *step as Real / planned,
                crate::sim::Termination::Completed { .. } => 1.0,
            };
            let s = protocol.divergence_penalty * (2.0 - fraction.min(1.0));
            [s, s]
        }
    }
}

/// The score of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// J = √(W_v W_ω).
    pub objective: Real,
    /// W_i = max_c mean_s r_i(c, s).
    pub worst: [Real; 2],
    /// mean_s r_i(c, s) per condition, in [`conditions`] order.
    pub per_condition: Vec<[Real; 2]>,
    /// Runs this score cost.
    pub runs: usize,
}

/// The runs of the objective: per condition, the scenario variants that matter (one, or one per
/// tuning seed), with the candidate controller put in at scoring.
pub struct Bench {
    protocol: Protocol,
    base: Scenario,
    declared: DelayConfig,
    conditions: Vec<Condition>,
    /// Per condition: the scenarios (the declared plant, the condition's delays, a seed).
    runs: Vec<Vec<Scenario>>,
    input_gain: [Real; 2],
}

impl Bench {
    /// The objective's bench on scenario `s`: its plant, reference, actuator and sensor, the
    /// delay uncertainty and seeds of its `[tuning]`.
    pub fn new(protocol: &Protocol, s: &Scenario) -> Self {
        let declared = s.tuning.declared(&s.delay);
        let conditions = conditions(&declared);
        let noisy = s.sensor.noise_std.is_some();
        let runs = conditions
            .iter()
            .map(|c| {
                let seeds: Vec<u64> = if c.delay.profile.is_constant() && !noisy {
                    vec![s.tuning.seeds[0]]
                } else {
                    s.tuning.seeds.clone()
                };
                seeds
                    .iter()
                    .map(|seed| {
                        let mut v = s.clone();
                        v.seed = *seed;
                        v.delay = c.delay.clone();
                        v
                    })
                    .collect()
            })
            .collect();
        // b_i = ‖row i of Γ‖ of the scenario's nominal model (the default model if the
        // scenario's controller declares none).
        let input_gain = s
            .model
            .as_ref()
            .map(|m| m.build(s.dt_s))
            .unwrap_or_else(|| {
                crate::plant::ModelSettings::build(&WmrModelConfig::default(), s.dt_s)
            })
            .input_gain();
        let b = |i: usize| input_gain.row(i).norm() / s.dt_s;
        Bench {
            protocol: protocol.clone(),
            base: s.clone(),
            declared,
            conditions,
            runs,
            input_gain: [b(0), b(1)],
        }
    }

    /// The declared delays the conditions come from.
    pub fn declared(&self) -> &DelayConfig {
        &self.declared
    }

    /// A fingerprint of everything a tuning of `family` from `start` over `space` depends
    /// on: the scenario without its name, seed, controller settings and recording, the
    /// model, the conditions, the tuning seeds, the protocol, the family and the search.
    pub fn fingerprint(
        &self,
        family: &Family,
        start: ([Real; 2], [Real; 2]),
        space: &SearchSpace,
    ) -> String {
        let mut t = self.base.to_table();
        // The bench runs under the declared delays (in the conditions), never the true ones:
        // a scenario that differs from another only in its true delays shares its tunings.
        for k in [
            "name",
            "description",
            "seed",
            "output",
            "controller",
            "tuning",
            "reward",
        ] {
            t.remove(k);
        }
        if let Some(Value::Table(plant)) = t.get_mut("plant") {
            plant.remove("delay");
        }
        let text = format!(
            "{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            toml::to_string(&t).unwrap_or_default(),
            self.base
                .model
                .as_ref()
                .map(|m| toml::to_string(&m.to_table()).unwrap_or_default()),
            self.conditions,
            self.base.tuning.seeds,
            self.protocol,
            family.fingerprint_text(),
            start,
            space
        );
        format!("{:016x}", super::fnv1a(text.as_bytes()))
    }

    /// The conditions.
    pub fn conditions(&self) -> &[Condition] {
        &self.conditions
    }

    /// The runs one score costs.
    pub fn runs_per_score(&self) -> usize {
        self.runs.iter().map(Vec::len).sum()
    }

    /// The declared conditions a comparison evaluates beside the scenario's own delays: the
    /// constant-delay corners among the objective's conditions (the profile left out) and,
    /// where a bound varies, the square profile that switches between the four corners every
    /// [`SQUARE_HOLD_STEPS`] samples (a predictor's hardest member of the declared set: the
    /// largest delay jumps it allows). The tuning's objective keeps the corners and the profile.
    pub fn corners(&self) -> Vec<Condition> {
        let mut out: Vec<Condition> = self
            .conditions
            .iter()
            .filter(|c| c.delay.profile.is_constant())
            .cloned()
            .collect();
        let d = &self.declared;
        if d.state_min != d.state_max || d.input_min != d.input_max {
            out.push(Condition {
                label: format!("square every {SQUARE_HOLD_STEPS} samples"),
                delay: crate::delay::declared_corner_square(d, SQUARE_HOLD_STEPS),
            });
        }
        out
    }

    /// The controller settings of `family` at (a, ρ) on the scenario's nominal model.
    pub fn controller_settings(
        &self,
        family: &Family,
        a: [Real; 2],
        rho: [Real; 2],
    ) -> Box<dyn ControllerSettings> {
        family.settings(a, rho, self.input_gain)
    }

    /// The scenario `s` with the controller of `family` at (a, ρ), checked.
    fn with_controller(
        &self,
        s: &Scenario,
        family: &Family,
        a: [Real; 2],
        rho: [Real; 2],
    ) -> Result<CheckedScenario, ConfigError> {
        super::with_controller(s, self.controller_settings(family, a, rho))?.check()
    }

    /// Scores the candidate (a, ρ) of `family` (a candidate that cannot be built scores like
    /// a divergence at step 0).
    pub fn score(&self, family: &Family, a: [Real; 2], rho: [Real; 2]) -> Score {
        let p = &self.protocol;
        let mut runs = 0;
        let mut per_condition = Vec::with_capacity(self.runs.len());
        for scenarios in &self.runs {
            let mut sum = [0.0; 2];
            for s in scenarios {
                let r = super::cancel::check()
                    .and_then(|()| self.with_controller(s, family, a, rho))
                    .and_then(|c| {
                        super::run(&c, &ControllerSource::Scenario, &RunOptions::default())
                    })
                    .map(|out| score(&out.summary, p, s.steps));
                runs += 1;
                let r = r.unwrap_or([2.0 * p.divergence_penalty; 2]);
                sum[0] += r[0];
                sum[1] += r[1];
            }
            let n = scenarios.len() as Real;
            per_condition.push([sum[0] / n, sum[1] / n]);
        }
        let worst = per_condition
            .iter()
            .fold([0.0f64; 2], |w, c| [w[0].max(c[0]), w[1].max(c[1])]);
        Score {
            objective: (worst[0] * worst[1]).sqrt(),
            worst,
            per_condition,
            runs,
        }
    }

    /// The checked scenario of the tuned candidate on the base scenario (its own delays).
    pub fn tuned_scenario(
        &self,
        family: &Family,
        a: [Real; 2],
        rho: [Real; 2],
    ) -> Result<CheckedScenario, ConfigError> {
        self.with_controller(&self.base, family, a, rho)
    }
}
