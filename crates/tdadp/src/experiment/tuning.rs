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

use super::{ControllerSource, Progress, RunOptions, RunSummary};
use crate::Real;
use crate::config::NoSettings;
use crate::control::disturbance::ObserverConfig;
use crate::delay::{DelayConfig, DelayProfile};
use crate::error::ConfigError;
use crate::plant::wmr::WmrModelConfig;
use crate::scenario::{CheckedScenario, Scenario};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::Mutex;
use toml::Value;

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
    /// The `[controller]` table of parameters (a, ρ) per channel, with the nominal `model`
    /// table the scenario declares (if any). `input_gain` is b_i = ‖row i of Γ‖ of that model
    /// (the LQ servo's weights from bandwidths: q_e,i = (ω_p,i / b_i)², q_σ,i = (ω_I,i / b_i)²
    /// with r = 1, [`crate::control::lqi::LqiConfig::set_bandwidths`]).
    pub fn table(
        &self,
        a: [Real; 2],
        rho: [Real; 2],
        model: Option<&toml::Table>,
        input_gain: [Real; 2],
    ) -> Value {
        let second = [rho[0] * a[0], rho[1] * a[1]];
        let arr = |x: [Real; 2]| Value::Array(vec![Value::Float(x[0]), Value::Float(x[1])]);
        let mut t = toml::Table::new();
        match self {
            Family::Pid { preview_steps } => {
                t.insert("kind".into(), Value::String(self.kind().into()));
                t.insert("kp".into(), arr(a));
                t.insert("ki".into(), arr(second));
                t.insert(
                    "preview_steps".into(),
                    Value::Integer(*preview_steps as i64),
                );
            }
            Family::SmithPi {
                input_delay_estimate,
                ..
            } => {
                t.insert("kind".into(), Value::String("smith-pi".into()));
                t.insert("kp".into(), arr(a));
                t.insert("ki".into(), arr(second));
                t.insert(
                    "input_delay_estimate".into(),
                    Value::Integer(*input_delay_estimate as i64),
                );
            }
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
                t.insert("kind".into(), Value::String("lqi".into()));
                t.insert("q_e".into(), arr(q(a)));
                t.insert("q_sigma".into(), arr(q(second)));
                t.insert("r".into(), Value::Float(1.0));
                t.insert(
                    "input_delay_estimate".into(),
                    Value::Integer(*input_delay_estimate as i64),
                );
            }
        }
        if let Some(o) = self.observer() {
            let table = Value::try_from(o).expect("observer settings serialize to TOML");
            t.insert("disturbance_observer".into(), table);
        }
        if let Some(m) = model {
            t.insert("model".into(), Value::Table(m.clone()));
        }
        Value::Table(t)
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

/// One condition of the objective.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// E.g. `T1=16,T2=14` or `profile random-walk`.
    pub label: String,
    /// The delays of this condition.
    pub delay: DelayConfig,
}

/// A constant delay (T1, T2) on top of `declared` (its histories kept).
pub fn constant_delay(declared: &DelayConfig, t1: usize, t2: usize) -> DelayConfig {
    DelayConfig {
        state_nominal: declared.state_nominal.min(t1),
        state_min: t1,
        state_max: t1,
        input_nominal: declared.input_nominal.min(t2),
        input_min: t2,
        input_max: t2,
        profile: DelayProfile::Constant(NoSettings {}),
        ..declared.clone()
    }
}

/// The conditions of the declared uncertainty: the four corners and the profile, deduplicated.
pub fn conditions(declared: &DelayConfig) -> Vec<Condition> {
    let mut out: Vec<Condition> = Vec::new();
    for t1 in [declared.state_min, declared.state_max] {
        for t2 in [declared.input_min, declared.input_max] {
            let delay = constant_delay(declared, t1, t2);
            if !out.iter().any(|c| c.delay == delay) {
                out.push(Condition {
                    label: format!("T1={t1},T2={t2}"),
                    delay,
                });
            }
        }
    }
    let varying = !matches!(declared.profile, DelayProfile::Constant(_))
        && (declared.state_min != declared.state_max || declared.input_min != declared.input_max);
    if varying {
        out.push(Condition {
            label: format!("profile {}", declared.profile.kind()),
            delay: declared.clone(),
        });
    }
    out
}

/// Samples the square declared condition holds each corner (0.5 s at 1 kHz: after each jump
/// the loop has time to settle, and a 25 s tail sees 12 cycles).
pub const SQUARE_HOLD_STEPS: usize = 500;

/// Whether the true delays `truth` lie inside the declared bounds `declared` (both delays,
/// every value they can take).
pub fn inside(truth: &DelayConfig, declared: &DelayConfig) -> bool {
    truth.state_min >= declared.state_min
        && truth.state_max <= declared.state_max
        && truth.input_min >= declared.input_min
        && truth.input_max <= declared.input_max
}

/// Delay bounds in words: `T1 ∈ [16, 20], T2 ∈ [10, 14] samples, random-walk`.
pub fn describe(d: &DelayConfig) -> String {
    format!(
        "T1 ∈ [{}, {}], T2 ∈ [{}, {}] samples, {}",
        d.state_min,
        d.state_max,
        d.input_min,
        d.input_max,
        d.profile.kind()
    )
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
    model: Option<toml::Table>,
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
                let seeds: Vec<u64> =
                    if matches!(c.delay.profile, DelayProfile::Constant(_)) && !noisy {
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
            model: s.model.as_ref().map(|m| m.to_table()),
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
        ] {
            t.remove(k);
        }
        if let Some(Value::Table(plant)) = t.get_mut("plant") {
            plant.remove("delay");
        }
        let text = format!(
            "{}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            toml::to_string(&t).unwrap_or_default(),
            self.model
                .as_ref()
                .map(|m| toml::to_string(m).unwrap_or_default()),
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
            .filter(|c| matches!(c.delay.profile, DelayProfile::Constant(_)))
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

    /// The `[controller]` table of `family` at (a, ρ), with the scenario's nominal model.
    pub fn controller_table(&self, family: &Family, a: [Real; 2], rho: [Real; 2]) -> Value {
        family.table(a, rho, self.model.as_ref(), self.input_gain)
    }

    /// The scenario `s` with the controller of `family` at (a, ρ), checked.
    fn with_controller(
        &self,
        s: &Scenario,
        family: &Family,
        a: [Real; 2],
        rho: [Real; 2],
    ) -> Result<CheckedScenario, ConfigError> {
        let table = self.controller_table(family, a, rho);
        s.with_overrides(&[("controller".into(), table)])?.check()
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

/// The search space (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SearchSpace {
    /// Exponents of the first coarse grid a = 2^lo … 2^hi.
    pub exponents: (i32, i32),
    /// Hard limits of the extension.
    pub hard_limits: (i32, i32),
    /// ρ values of the coarse grid (1/s).
    pub ratios: Vec<Real>,
    /// Refinement half-width j = −n … n.
    pub refine: i32,
    /// Channels tuned in turn.
    pub passes: Vec<usize>,
}

impl Default for SearchSpace {
    fn default() -> Self {
        SearchSpace {
            exponents: (0, 14),
            hard_limits: (-6, 22),
            ratios: vec![0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            refine: 4,
            passes: vec![0, 1, 0],
        }
    }
}

impl SearchSpace {
    /// A small space for quick looks and tests: a = 2^4 … 2^7, ρ ∈ {0, 30}, no refinement,
    /// each channel once (17 candidates with the start). Not what the tables use.
    pub fn quick() -> Self {
        SearchSpace {
            exponents: (4, 7),
            hard_limits: (4, 7),
            ratios: vec![0.0, 30.0],
            refine: 0,
            passes: vec![0, 1],
        }
    }

    /// The candidates a search scores if no grid is extended and none repeats (for a
    /// progress estimate): the start, then per pass the coarse grid and the refinement.
    pub fn planned_candidates(&self) -> usize {
        let coarse = (self.exponents.1 - self.exponents.0 + 1).max(0) as usize * self.ratios.len();
        let refine = if self.refine > 0 {
            (2 * self.refine as usize + 1).pow(2)
        } else {
            0
        };
        1 + self.passes.len() * (coarse + refine)
    }
}

/// The result of a tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tuned {
    /// The variant's name (`pid`, `pid-preview`, `smith-pi`, `lqi`).
    pub name: String,
    /// The scenario it was tuned on (for the reader; not part of the fingerprint).
    pub scenario: String,
    /// [`Bench::fingerprint`] of the tuning (a record is reused only where it matches).
    pub fingerprint: String,
    /// The family tuned.
    pub family: Family,
    /// a per channel.
    pub a: [Real; 2],
    /// ρ per channel.
    pub rho: [Real; 2],
    /// Its score.
    pub score: Score,
    /// The conditions of the objective.
    pub conditions: Vec<String>,
    /// The tuning seeds.
    pub seeds: Vec<u64>,
    /// The protocol.
    pub protocol: Protocol,
    /// Candidates scored (distinct).
    pub candidates: usize,
    /// Simulation runs executed.
    pub runs: usize,
    /// Whether a channel's coarse search ended at a hard limit.
    pub at_search_limit: [bool; 2],
}

impl Tuned {
    /// The two tuned parameters per channel, in words (`Kp = [76.1, 64.0] 1/s, Ki = …`).
    pub fn gains_text(&self) -> String {
        self.family.parameters_text(self.a, self.rho)
    }
}

fn key(a: [Real; 2], rho: [Real; 2]) -> [u64; 4] {
    [
        a[0].to_bits(),
        a[1].to_bits(),
        rho[0].to_bits(),
        rho[1].to_bits(),
    ]
}

/// Scores the candidates in parallel, reusing scores already known; returns the index of the
/// best (first on ties) and its score.
fn best_of(
    bench: &Bench,
    family: &Family,
    cands: &[([Real; 2], [Real; 2])],
    memo: &Mutex<HashMap<[u64; 4], Score>>,
    progress: &dyn Progress,
) -> (usize, Score) {
    let todo: Vec<([Real; 2], [Real; 2])> = {
        let m = memo.lock().unwrap_or_else(|e| e.into_inner());
        let mut seen = std::collections::HashSet::new();
        cands
            .iter()
            .filter(|(a, r)| !m.contains_key(&key(*a, *r)) && seen.insert(key(*a, *r)))
            .copied()
            .collect()
    };
    progress.start((todo.len() * bench.runs_per_score()) as u64);
    let scores: Vec<Score> = todo
        .par_iter()
        .map(|(a, r)| {
            let s = bench.score(family, *a, *r);
            progress.advance(s.runs as u64);
            s
        })
        .collect();
    let mut m = memo.lock().unwrap_or_else(|e| e.into_inner());
    for ((a, r), s) in todo.iter().zip(scores) {
        m.insert(key(*a, *r), s);
    }
    let mut best = (0, m[&key(cands[0].0, cands[0].1)].clone());
    for (i, c) in cands.iter().enumerate().skip(1) {
        let s = &m[&key(c.0, c.1)];
        if s.objective < best.1.objective {
            best = (i, s.clone());
        }
    }
    best
}

/// The grid of one coarse pass over channel `ch`.
fn coarse_grid(
    space: &SearchSpace,
    (a, rho): ([Real; 2], [Real; 2]),
    ch: usize,
    (lo, hi): (i32, i32),
) -> Vec<([Real; 2], [Real; 2])> {
    let mut cands = Vec::new();
    for e in lo..=hi {
        for r in &space.ratios {
            let (mut a2, mut r2) = (a, rho);
            a2[ch] = 2f64.powi(e);
            r2[ch] = *r;
            cands.push((a2, r2));
        }
    }
    cands
}

/// The refinement grid around the incumbent on channel `ch`.
fn refined_grid(
    space: &SearchSpace,
    (a, rho): ([Real; 2], [Real; 2]),
    ch: usize,
) -> Vec<([Real; 2], [Real; 2])> {
    let (a0, r0) = (a[ch], rho[ch]);
    let mut cands = Vec::new();
    for i in -space.refine..=space.refine {
        for j in -space.refine..=space.refine {
            let (mut a2, mut r2) = (a, rho);
            a2[ch] = a0 * 2f64.powf(i as Real / 4.0);
            r2[ch] = if r0 > 0.0 {
                r0 * 3f64.powf(j as Real / 4.0)
            } else {
                j.max(0) as Real * 0.25
            };
            cands.push((a2, r2));
        }
    }
    cands
}

/// Tunes `family` (called `name`) on `bench` from the start point (a, ρ) by the search of
/// the module docs.
pub fn tune(
    bench: &Bench,
    name: &str,
    family: &Family,
    start: ([Real; 2], [Real; 2]),
    space: &SearchSpace,
    progress: &dyn Progress,
) -> Tuned {
    let memo = Mutex::new(HashMap::new());
    let mut point = start;
    let (_, mut incumbent) = best_of(bench, family, &[point], &memo, progress);
    let mut limit = [false; 2];
    for &ch in &space.passes {
        let (mut lo, mut hi) = space.exponents;
        loop {
            let cands = coarse_grid(space, point, ch, (lo, hi));
            let (i, s) = best_of(bench, family, &cands, &memo, progress);
            if s.objective < incumbent.objective {
                point = cands[i];
                incumbent = s;
            }
            let e = cands[i].0[ch].log2().round() as i32;
            if e == lo && lo > space.hard_limits.0 {
                lo = (lo - 4).max(space.hard_limits.0);
            } else if e == hi && hi < space.hard_limits.1 {
                hi = (hi + 4).min(space.hard_limits.1);
            } else {
                limit[ch] = e == space.hard_limits.0 || e == space.hard_limits.1;
                break;
            }
        }
        if space.refine > 0 {
            let cands = refined_grid(space, point, ch);
            let (i, s) = best_of(bench, family, &cands, &memo, progress);
            if s.objective < incumbent.objective {
                point = cands[i];
                incumbent = s;
            }
        }
    }
    let memo = memo.into_inner().unwrap_or_else(|e| e.into_inner());
    Tuned {
        name: name.into(),
        scenario: bench.base.name.clone(),
        fingerprint: bench.fingerprint(family, start, space),
        family: family.clone(),
        a: point.0,
        rho: point.1,
        runs: memo.values().map(|s| s.runs).sum(),
        candidates: memo.len(),
        score: incumbent,
        conditions: bench.conditions().iter().map(|c| c.label.clone()).collect(),
        seeds: bench.base.tuning.seeds.clone(),
        protocol: bench.protocol.clone(),
        at_search_limit: limit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_declaration_gives_four_corners_and_the_profile() {
        let s = crate::scenario::presets::load("paper").unwrap();
        let c = conditions(&s.delay);
        let labels: Vec<&str> = c.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "T1=16,T2=10",
                "T1=16,T2=14",
                "T1=20,T2=10",
                "T1=20,T2=14",
                "profile random-walk"
            ]
        );
        // A constant declaration collapses to one condition.
        assert_eq!(conditions(&constant_delay(&s.delay, 20, 13)).len(), 1);
    }

    #[test]
    fn a_diverged_run_scores_finite_and_worse_the_earlier_it_diverged() {
        let p = Protocol::default();
        let diverged_at = |step: usize| RunSummary {
            termination: crate::sim::Termination::Diverged {
                step,
                signal: "state v".into(),
                value: "NaN".into(),
                bound: 1e3,
            },
            channels: vec!["v".into(), "omega".into()],
            tail_rms: vec![None, None],
            tail_max: vec![None, None],
            rms: vec![0.0; 2],
            iae: vec![0.0; 2],
            peak_input: 0.0,
            rms_input: 0.0,
        };
        let (late, early) = (
            score(&diverged_at(9000), &p, 10_000),
            score(&diverged_at(1000), &p, 10_000),
        );
        assert!(late[0].is_finite() && early[0] > late[0] && late[0] > 1e6);
    }
}

#[cfg(test)]
mod search_tests {
    use super::*;
    use crate::experiment::NoProgress;

    fn paper(overrides: &[(&str, &str)]) -> Scenario {
        let mut o: Vec<(String, Value)> = vec![("steps".into(), Value::Integer(4000))];
        o.extend(
            overrides
                .iter()
                .map(|(k, v)| (k.to_string(), crate::config::parse_override_value(v))),
        );
        crate::scenario::presets::load("paper")
            .unwrap()
            .with_overrides(&o)
            .unwrap()
    }

    #[test]
    fn the_fingerprint_follows_what_the_bench_runs_and_nothing_else() {
        let p = Protocol::default();
        let f = Family::Pid { preview_steps: 0 };
        let space = SearchSpace::quick();
        let of = |s: &Scenario| Bench::new(&p, s).fingerprint(&f, START, &space);
        let base = of(&paper(&[]));
        // With the delays declared, the true delays are not run by the bench (undeclared,
        // the truth is the declaration); nor are the seed and the name.
        let declared = "{ state_min = 16, state_max = 20, input_min = 10, input_max = 14, profile = { kind = \"random-walk\", hold_steps = 500 } }";
        assert_eq!(base, of(&paper(&[("tuning.declared_delay", declared)])));
        assert_eq!(
            base,
            of(&paper(&[
                ("tuning.declared_delay", declared),
                ("plant.delay.input_max", "13"),
                ("seed", "7")
            ]))
        );
        assert_ne!(base, of(&paper(&[("plant.delay.input_max", "13")])));
        assert_eq!(base, of(&paper(&[("name", "\"other\"")])));
        // The plant, the declared delays, the tuning seeds and the search are.
        assert_ne!(base, of(&paper(&[("plant.mass_kg", "30.0")])));
        assert_ne!(base, of(&paper(&[("tuning.seeds", "[1001, 1002]")])));
        let declared = paper(&[(
            "tuning.declared_delay",
            "{ state_min = 16, state_max = 20, input_min = 10, input_max = 13 }",
        )]);
        assert_ne!(base, of(&declared));
        let s = paper(&[]);
        assert_ne!(
            base,
            Bench::new(&p, &s).fingerprint(&f, START, &SearchSpace::default())
        );
    }

    #[test]
    fn a_family_without_an_observer_keeps_its_stored_fingerprint() {
        // The text the fingerprints of docs/results/tunings were made from (the derived
        // `Debug` of the families before they had an observer).
        let plain = Family::SmithPi {
            input_delay_estimate: 12,
            observer: None,
        };
        assert_eq!(
            plain.fingerprint_text(),
            "SmithPi { input_delay_estimate: 12 }"
        );
        let lqi = Family::Lqi {
            input_delay_estimate: 12,
            observer: None,
        };
        assert_eq!(lqi.fingerprint_text(), "Lqi { input_delay_estimate: 12 }");
        // The observer is part of what a `-dob` tuning depends on.
        let observed = Family::Lqi {
            input_delay_estimate: 12,
            observer: Some(ObserverConfig::default()),
        };
        let s = paper(&[]);
        let bench = Bench::new(&Protocol::default(), &s);
        let space = SearchSpace::quick();
        assert_ne!(
            bench.fingerprint(&lqi, START, &space),
            bench.fingerprint(&observed, START, &space)
        );
    }

    #[test]
    fn a_tuning_is_the_same_whatever_the_thread_count() {
        let s = paper(&[]);
        let bench = Bench::new(&Protocol::default(), &s);
        let f = Family::Pid { preview_steps: 0 };
        let tune_on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| tune(&bench, "pid", &f, START, &SearchSpace::quick(), &NoProgress))
        };
        let (one, two) = (tune_on(1), tune_on(2));
        assert_eq!(one, two);
        // Every candidate of the quick space is scored once: the start and 2 passes of
        // 4 exponents × 2 ratios; each costs the 4 corners once (constant delays, no noise,
        // deterministic) plus the profile on the 5 tuning seeds.
        assert_eq!(one.candidates, SearchSpace::quick().planned_candidates());
        assert_eq!(one.runs, one.candidates * (4 + 5));
        assert!(one.score.objective.is_finite() && one.score.objective < 1.0);
    }
}
