//! Several controllers on one scenario, over several seeds: the catalogue of variants, the
//! tuning of the baselines, and the table (docs/method.md §8).
//!
//! The catalogue, for a scenario whose controller is the ADP tracker:
//! - `adp` — the tracker as configured (critic law eq. (53) by default);
//! - `adp-ls` — the same with the least-squares critic (TDADP-4) started from zero, a 100-sample
//!   learning period and a slower actor;
//! - `adp-frozen` — no network learns (the initial design alone);
//! - `adp-identifier-only` — only the identifier learns;
//! - `adp-no-NET-learning` — everything learns but NET (critic, action, resistance,
//!   identifier): the ablation;
//! - `adp-no-delay-comp` — T̂1 = T̂2 = 0 and no preview (delay-unaware);
//!
//! and for a `wmr` plant the baselines:
//! - `pid` — the PID baseline with nominal feedforward, gains tuned for this scenario;
//! - `pid-preview` — the same, tuned again with the feedforward previewing the reference by T̂2;
//! - `feedforward-only` — the nominal-model feedforward with preview, no feedback.
//!
//! Variants that do not apply to the scenario are listed as skipped, with the reason; the
//! caller may add variants of its own ([`Variant::custom`]).
//!
//! PID tuning (a documented search): per channel, a log grid of Kp ∈ 2^0 … 2^14 (1/s) times
//! Ki/Kp ∈ {0, 1, 3, 10, 30, 100, 300, 1000} (1/s), extended while the best point lies on its
//! edge, then refined around the best point; the channels are tuned in turn (v, ω, v). The
//! objective is the tail RMS error of the tuned channel divided by its target 0.01, averaged
//! over the compared seeds; a diverged run scores infinity.

use super::{ControllerSource, NoProgress, Progress, RunOptions, RunSummary};
use crate::Real;
use crate::config::parse_override_value;
use crate::control::ModelKnowledge;
use crate::control::adp_tracker::TrackerConfig;
use crate::control::pid::PidConfig;
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, Scenario};
use crate::sim::RunResult;
use rayon::prelude::*;
use serde::Serialize;
use toml::Value;

/// How a variant is made from the scenario.
#[derive(Debug, Clone)]
pub enum VariantSource {
    /// The scenario with these `(key, value)` overrides (the scenario's own controller, or
    /// another given as a `controller` table).
    Overrides(Vec<(String, Value)>),
    /// A controller of the caller's on the scenario's plant, delays and reference.
    Controller(ControllerSource),
}

/// One controller variant of a comparison.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Name in the table.
    pub name: String,
    /// What learns, in words (`all`, `none`, `identifier`, …; `–` for a fixed law).
    pub learning: String,
    /// What it knows of the plant.
    pub knowledge: ModelKnowledge,
    /// How it is made.
    pub source: VariantSource,
}

impl Variant {
    /// A variant of the caller's controller (`learning`: what learns, in words).
    pub fn custom(
        name: impl Into<String>,
        learning: impl Into<String>,
        knowledge: ModelKnowledge,
        source: ControllerSource,
    ) -> Self {
        Variant {
            name: name.into(),
            learning: learning.into(),
            knowledge,
            source: VariantSource::Controller(source),
        }
    }
}

/// A variant of the catalogue that does not apply to the scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// The variant (or family of variants).
    pub name: String,
    /// Why.
    pub reason: String,
}

/// Settings of a comparison.
#[derive(Clone)]
pub struct CompareOptions {
    /// Number of seeds: the scenario's seed and the next ones.
    pub seeds: usize,
    /// Variants of the caller's, added after the catalogue.
    pub extra: Vec<Variant>,
    /// Record every this many steps of the first seed's runs (for the overlays).
    pub record_every: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            seeds: 1,
            extra: Vec::new(),
            record_every: 10,
        }
    }
}

/// The PID gains a search found, and whether it stopped at its hard limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TunedPid {
    /// The variant tuned.
    pub variant: String,
    /// Preview of the feedforward, samples.
    pub preview_steps: usize,
    /// Kp per channel, 1/s.
    pub kp: [Real; 2],
    /// Ki per channel, 1/s².
    pub ki: [Real; 2],
    /// The objective reached per channel.
    pub objective: [Real; 2],
    /// Runs the search took.
    pub runs: usize,
    /// Whether the best Kp sat at the search's hard limit.
    pub at_search_limit: [bool; 2],
}

/// One variant's runs.
#[derive(Debug, Clone, Serialize)]
pub struct VariantResult {
    /// Name.
    pub name: String,
    /// What learns.
    pub learning: String,
    /// What it knows of the plant.
    pub knowledge: ModelKnowledge,
    /// One summary per seed, in seed order.
    pub runs: Vec<RunSummary>,
    /// The first seed's run, recorded (for the overlays; not serialized).
    #[serde(skip)]
    pub first: Option<RunResult>,
}

/// Mean and sample standard deviation of the finite values, and how many there were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (None if no value was finite).
    pub mean: Option<Real>,
    /// Sample standard deviation (0 for one value).
    pub std: Option<Real>,
}

impl Stat {
    /// Of the values given (diverged runs give None and are left out).
    pub fn of(values: impl Iterator<Item = Option<Real>>) -> Self {
        let finite: Vec<Real> = values.flatten().filter(|x| x.is_finite()).collect();
        if finite.is_empty() {
            return Stat {
                mean: None,
                std: None,
            };
        }
        let n = finite.len() as Real;
        let mean = finite.iter().sum::<Real>() / n;
        let std = if finite.len() > 1 {
            (finite.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Stat {
            mean: Some(mean),
            std: Some(std),
        }
    }

    /// As the table prints it: `mean ± std` over several seeds, `–` if none.
    pub fn text(&self, seeds: usize) -> String {
        match (self.mean, self.std) {
            (Some(m), Some(sd)) if seeds > 1 => format!("{m:.2e} ± {sd:.1e}"),
            (Some(m), _) => format!("{m:.2e}"),
            _ => "–".into(),
        }
    }
}

impl VariantResult {
    /// Runs that diverged.
    pub fn diverged(&self) -> usize {
        self.runs.iter().filter(|r| r.diverged()).count()
    }

    /// Tail RMS of channel `c` over the seeds.
    pub fn tail_rms(&self, c: usize) -> Stat {
        Stat::of(self.runs.iter().map(|r| r.tail_rms[c]))
    }

    /// Tail max |e| of channel `c` over the seeds.
    pub fn tail_max(&self, c: usize) -> Stat {
        Stat::of(self.runs.iter().map(|r| r.tail_max[c]))
    }

    /// Peak applied input over the seeds.
    pub fn peak_input(&self) -> Stat {
        Stat::of(self.runs.iter().map(|r| Some(r.peak_input)))
    }

    /// RMS applied input over the seeds.
    pub fn rms_input(&self) -> Stat {
        Stat::of(self.runs.iter().map(|r| Some(r.rms_input)))
    }
}

/// A finished comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// The scenario's name.
    pub scenario: String,
    /// Steps per run.
    pub steps: usize,
    /// The seeds every variant ran with.
    pub seeds: Vec<u64>,
    /// The state channels.
    pub channels: Vec<String>,
    /// Their units.
    pub units: Vec<String>,
    /// The unit of the inputs.
    pub input_unit: String,
    /// The variants, in catalogue order.
    pub variants: Vec<VariantResult>,
    /// Variants of the catalogue that do not apply, with the reason.
    pub skipped: Vec<Skipped>,
    /// The tuned baselines' gains.
    pub tuning: Vec<TunedPid>,
}

impl Comparison {
    /// The table as markdown (what `tdadp compare` prints and writes to `compare.md`).
    pub fn markdown(&self) -> String {
        let seeds = self.seeds.len();
        let mut head = vec!["variant".to_string(), "learning".into(), "model".into()];
        for (c, u) in self.channels.iter().zip(&self.units) {
            head.push(format!("tail RMS e_{} ({u})", pretty(c)));
        }
        for c in &self.channels {
            head.push(format!("tail max e_{}", pretty(c)));
        }
        head.push(format!("peak τ ({})", self.input_unit));
        head.push(format!("RMS τ ({})", self.input_unit));
        head.push("diverged".into());
        let mut md = format!(
            "Comparison on `{}` ({} steps, seeds {}..{}); tail = last 25 % of the run.\n\n| {} |\n|{}\n",
            self.scenario,
            self.steps,
            self.seeds.first().copied().unwrap_or(0),
            self.seeds.last().copied().unwrap_or(0),
            head.join(" | "),
            "---|".repeat(head.len())
        );
        for v in &self.variants {
            let mut cells = vec![
                v.name.clone(),
                v.learning.clone(),
                v.knowledge.label().into(),
            ];
            cells.extend((0..self.channels.len()).map(|c| v.tail_rms(c).text(seeds)));
            cells.extend((0..self.channels.len()).map(|c| v.tail_max(c).text(seeds)));
            cells.push(v.peak_input().text(seeds));
            cells.push(v.rms_input().text(seeds));
            cells.push(format!("{}/{seeds}", v.diverged()));
            md.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        for t in &self.tuning {
            md.push_str(&format!(
                "\n{} gains (tuned, preview {}): Kp = [{:.1}, {:.1}] 1/s, Ki = [{:.1}, {:.1}] 1/s² ({} tuning runs; at the search limit: {:?}).\n",
                t.variant, t.preview_steps, t.kp[0], t.kp[1], t.ki[0], t.ki[1], t.runs, t.at_search_limit
            ));
        }
        for s in &self.skipped {
            md.push_str(&format!("\nSkipped `{}`: {}.\n", s.name, s.reason));
        }
        md
    }
}

/// `omega` → `ω` for table headers.
fn pretty(channel: &str) -> String {
    match channel {
        "omega" => "ω".into(),
        other => other.into(),
    }
}

fn v(text: &str) -> Value {
    parse_override_value(text)
}

/// `[c, c, …]` for n channels, as TOML.
fn per_channel(c: Real, n: usize) -> Value {
    Value::Array(vec![Value::Float(c); n])
}

fn pid_table(kp: [Real; 2], ki: [Real; 2], preview: usize, feedback: bool) -> Value {
    let mut t = toml::Table::new();
    t.insert("kind".into(), Value::String("pid".into()));
    let arr = |x: [Real; 2]| Value::Array(vec![Value::Float(x[0]), Value::Float(x[1])]);
    let (kp, ki) = if feedback {
        (kp, ki)
    } else {
        ([0.0; 2], [0.0; 2])
    };
    t.insert("kp".into(), arr(kp));
    t.insert("ki".into(), arr(ki));
    t.insert("preview_steps".into(), Value::Integer(preview as i64));
    Value::Table(t)
}

/// The ADP tracker's variants (for a scenario whose controller is the tracker).
fn tracker_variants(n: usize) -> Vec<Variant> {
    let off = |k: &str| (format!("controller.learn_{k}"), v("false"));
    let variant = |name: &str, learning: &str, overrides: Vec<(String, Value)>| Variant {
        name: name.into(),
        learning: learning.into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Overrides(overrides),
    };
    let mut out = vec![
        variant("adp", "all", vec![]),
        variant(
            "adp-ls",
            "all (least-squares critic)",
            vec![
                (
                    "controller.critic_law".into(),
                    v("{ kind = \"least-squares\", initial_covariance = 1e4 }"),
                ),
                ("controller.learning_period".into(), v("100")),
                (
                    "controller.initial_policy.critic".into(),
                    per_channel(0.0, n),
                ),
                ("controller.actor_start_step".into(), v("5000")),
            ],
        ),
        variant(
            "adp-frozen",
            "none",
            vec![
                off("critic"),
                off("action"),
                off("resistance"),
                off("identifier"),
            ],
        ),
        variant(
            "adp-identifier-only",
            "identifier",
            vec![off("critic"), off("action"), off("resistance")],
        ),
    ];
    for net in ["critic", "action", "resistance", "identifier"] {
        out.push(variant(
            &format!("adp-no-{net}-learning"),
            "all but one",
            vec![off(net)],
        ));
    }
    out.push(variant(
        "adp-no-delay-comp",
        "all",
        vec![
            ("controller.state_delay_estimate".into(), v("0")),
            ("controller.input_delay_estimate".into(), v("0")),
            ("controller.preview".into(), v("false")),
        ],
    ));
    out
}

/// The scenario with `overrides` and a seed, checked.
fn with(
    base: &Scenario,
    overrides: &[(String, Value)],
    seed: u64,
) -> Result<CheckedScenario, ConfigError> {
    let mut o = overrides.to_vec();
    o.push(("seed".into(), Value::Integer(seed as i64)));
    base.with_overrides(&o)?.check()
}

/// The tail RMS of channel `c`, infinity if the run diverged or failed.
fn tail_or_infinity(summary: &RunSummary, c: usize) -> Real {
    summary.tail_rms[c].unwrap_or(Real::INFINITY)
}

/// One run of the scenario with overrides, without recording.
fn quick_run(base: &Scenario, overrides: &[(String, Value)], seed: u64) -> Option<RunSummary> {
    let checked = with(base, overrides, seed).ok()?;
    super::run(
        &checked,
        &ControllerSource::Scenario,
        &RunOptions::default(),
    )
    .ok()
    .map(|r| r.summary)
}

/// The PID gain search of the module docs.
fn tune_pid(base: &Scenario, preview: usize, seeds: &[u64], name: &str) -> TunedPid {
    const RATIOS: [Real; 8] = [0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0];
    let (mut kp, mut ki) = ([40.0, 40.0], [400.0, 400.0]);
    let mut best_obj = [Real::INFINITY; 2];
    let mut runs = 0;
    let mut limit = [false; 2];
    // Mean over the seeds; any divergence scores infinity.
    let evaluate = |kp: [Real; 2], ki: [Real; 2], ch: usize| -> Real {
        let o = vec![("controller".to_string(), pid_table(kp, ki, preview, true))];
        let total: Real = seeds
            .iter()
            .map(|&seed| {
                quick_run(base, &o, seed)
                    .map_or(Real::INFINITY, |r| tail_or_infinity(&r, ch) / 0.01)
            })
            .sum();
        total / seeds.len() as Real
    };
    // Scores every (Kp, Ki/Kp) candidate for channel `ch` in parallel; the best index and score.
    let best = |cands: &[(Real, Real)], kp: [Real; 2], ki: [Real; 2], ch: usize| -> (usize, Real) {
        let scores: Vec<Real> = cands
            .par_iter()
            .map(|&(p, r)| {
                let (mut kp2, mut ki2) = (kp, ki);
                kp2[ch] = p;
                ki2[ch] = p * r;
                evaluate(kp2, ki2, ch)
            })
            .collect();
        scores.iter().enumerate().fold(
            (0, Real::INFINITY),
            |b, (i, s)| if *s < b.1 { (i, *s) } else { b },
        )
    };
    for ch in [0usize, 1, 0] {
        let (mut lo, mut hi) = (0i32, 14i32);
        loop {
            let cands: Vec<(Real, Real)> = (lo..=hi)
                .flat_map(|e| RATIOS.iter().map(move |r| (2f64.powi(e), *r)))
                .collect();
            runs += cands.len() * seeds.len();
            let (idx, score) = best(&cands, kp, ki, ch);
            let (p, r) = cands[idx];
            kp[ch] = p;
            ki[ch] = p * r;
            best_obj[ch] = score;
            let e = p.log2().round() as i32;
            if e == lo && lo > -6 {
                lo -= 4;
            } else if e == hi && hi < 22 {
                hi += 4;
            } else {
                limit[ch] = e == lo || e == hi;
                break;
            }
        }
        // Refine: Kp × 2^(j/4), Ki/Kp × 3^(j/4) (or small ratios when Ki = 0).
        let ratio0 = if kp[ch] > 0.0 { ki[ch] / kp[ch] } else { 0.0 };
        let cands: Vec<(Real, Real)> = (-4..=4)
            .flat_map(|a| {
                let p = kp[ch] * 2f64.powf(a as Real / 4.0);
                (-4..=4).map(move |b| {
                    (
                        p,
                        if ratio0 > 0.0 {
                            ratio0 * 3f64.powf(b as Real / 4.0)
                        } else {
                            (b.max(0) as Real) * 0.25
                        },
                    )
                })
            })
            .collect();
        runs += cands.len() * seeds.len();
        let (idx, score) = best(&cands, kp, ki, ch);
        if score < best_obj[ch] {
            kp[ch] = cands[idx].0;
            ki[ch] = cands[idx].0 * cands[idx].1;
            best_obj[ch] = score;
        }
    }
    TunedPid {
        variant: name.into(),
        preview_steps: preview,
        kp,
        ki,
        objective: best_obj,
        runs,
        at_search_limit: limit,
    }
}

/// The catalogue for `scenario` (tuning its baselines on `seeds`), the variants that do not
/// apply, and the tuning records.
fn catalogue(scenario: &Scenario, seeds: &[u64]) -> (Vec<Variant>, Vec<Skipped>, Vec<TunedPid>) {
    let (n, _) = scenario.plant.dims();
    let settings = scenario.controller.as_any();
    let tracker = settings.downcast_ref::<TrackerConfig>();
    let mut variants = Vec::new();
    let mut skipped = Vec::new();
    let mut tuning = Vec::new();
    match tracker {
        Some(_) => variants.extend(tracker_variants(n)),
        None => skipped.push(Skipped {
            name: "adp-*".into(),
            reason: format!(
                "the ADP variants vary the scenario's tracker, and its controller is `{}`",
                scenario.controller.kind()
            ),
        }),
    }
    if scenario.plant.kind() == "wmr" {
        let t2 = match (tracker, settings.downcast_ref::<PidConfig>()) {
            (Some(c), _) => c.input_delay_estimate,
            (_, Some(c)) => c.preview_steps.max(12),
            _ => 12,
        };
        let plain = tune_pid(scenario, 0, seeds, "pid");
        let preview = tune_pid(scenario, t2, seeds, "pid-preview");
        let pid = |t: &TunedPid, knowledge| Variant {
            name: t.variant.clone(),
            learning: "–".into(),
            knowledge,
            source: VariantSource::Overrides(vec![(
                "controller".into(),
                pid_table(t.kp, t.ki, t.preview_steps, true),
            )]),
        };
        variants.push(pid(&plain, ModelKnowledge::Nominal));
        variants.push(pid(&preview, ModelKnowledge::Nominal));
        variants.push(Variant {
            name: "feedforward-only".into(),
            learning: "–".into(),
            knowledge: ModelKnowledge::Nominal,
            source: VariantSource::Overrides(vec![(
                "controller".into(),
                pid_table([0.0; 2], [0.0; 2], t2, false),
            )]),
        });
        tuning.push(plain);
        tuning.push(preview);
    } else {
        for name in ["pid", "pid-preview", "feedforward-only"] {
            skipped.push(Skipped {
                name: name.into(),
                reason: format!(
                    "needs a wmr plant (its feedback acts in [v, ω] coordinates), and this one is `{}`",
                    scenario.plant.kind()
                ),
            });
        }
    }
    (variants, skipped, tuning)
}

/// Compares the catalogue's variants and `options.extra` on `checked` over
/// `options.seeds` seeds.
pub fn compare(
    checked: &CheckedScenario,
    options: &CompareOptions,
) -> Result<Comparison, ConfigError> {
    compare_with_progress(checked, options, &NoProgress)
}

/// [`compare`], reporting finished runs to `progress`.
pub fn compare_with_progress(
    checked: &CheckedScenario,
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<Comparison, ConfigError> {
    if options.seeds == 0 {
        return Err(ConfigError::invalid("seeds", 0, "at least one seed"));
    }
    let scenario = checked.scenario();
    let seeds: Vec<u64> = (0..options.seeds as u64)
        .map(|s| scenario.seed.wrapping_add(s))
        .collect();
    let (mut variants, skipped, tuning) = catalogue(scenario, &seeds);
    variants.extend(options.extra.iter().cloned());
    let jobs: Vec<(usize, usize)> = (0..variants.len())
        .flat_map(|i| (0..seeds.len()).map(move |s| (i, s)))
        .collect();
    progress.start(jobs.len() as u64);
    let record_every = Value::Integer(options.record_every.max(1) as i64);
    let results: Vec<Result<RunResult, ConfigError>> = jobs
        .par_iter()
        .map(|&(i, s)| {
            let record = s == 0;
            let out = match &variants[i].source {
                VariantSource::Overrides(o) => {
                    let mut o = o.clone();
                    o.push(("output.record_every".into(), record_every.clone()));
                    let c = with(scenario, &o, seeds[s])?;
                    super::run(
                        &c,
                        &ControllerSource::Scenario,
                        &RunOptions {
                            record,
                            weights: None,
                        },
                    )
                }
                VariantSource::Controller(source) => {
                    let o = [("output.record_every".to_string(), record_every.clone())];
                    let c = with(scenario, &o, seeds[s])?;
                    super::run(
                        &c,
                        source,
                        &RunOptions {
                            record,
                            weights: None,
                        },
                    )
                }
            };
            progress.advance(1);
            out.map(|r| r.result).map_err(|e| match e {
                ConfigError::Invalid {
                    key,
                    value,
                    allowed,
                } => ConfigError::Invalid {
                    key: format!("{}: {key}", variants[i].name),
                    value,
                    allowed,
                },
                other => other,
            })
        })
        .collect();
    let mut rows: Vec<VariantResult> = variants
        .iter()
        .map(|v| VariantResult {
            name: v.name.clone(),
            learning: v.learning.clone(),
            knowledge: v.knowledge,
            runs: Vec::with_capacity(seeds.len()),
            first: None,
        })
        .collect();
    for ((i, s), result) in jobs.iter().zip(results) {
        let result = result?;
        rows[*i].runs.push(RunSummary::of(&result));
        if *s == 0 {
            rows[*i].first = Some(result);
        }
    }
    let plant = scenario.plant.build(scenario.dt_s);
    Ok(Comparison {
        scenario: scenario.name.clone(),
        steps: scenario.steps,
        seeds,
        channels: plant.state_names(),
        units: plant.state_units(),
        input_unit: plant.input_unit(),
        variants: rows,
        skipped,
        tuning,
    })
}
