//! Several controllers on one scenario, over several seeds: the catalogue of variants, the
//! tuning of the baselines by the protocol ([`crate::experiment::tuning`]), the evaluation on
//! held-out seeds and at the corners of the declared delays, and the table with a ranking and
//! a verdict (docs/method.md §8).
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
//! and for a `wmr` plant the ADP servo (docs/servo.md; figure family `adp-servo`: the
//! scenario's own servo, or the servo's defaults with T̂1, T̂2 the middles of the declared
//! bounds):
//! - `adp-servo` — the servo, every network learning;
//! - `adp-servo-frozen` — the same with `learning = false` (its LQI design and feedforward);
//!
//! and the baselines, each with the nominal model of the scenario's
//! `[controller.model]` and the delay estimate T̂2 = the middle of the declared input-delay
//! bounds, tuned by the protocol on the tuning seeds (never on the evaluation seeds):
//! - `pid` — the PID with nominal feedforward;
//! - `pid-preview` — the same with the feedforward previewing the reference by T̂2;
//! - `smith-pi` — the discrete Smith-predictor PI;
//! - `lqi` — the LQ servo with integral action on the delay-augmented nominal model;
//! - `feedforward-only` — the nominal-model feedforward with preview, no feedback (untuned).
//!
//! Variants that do not apply to the scenario are listed as skipped, with the reason; the
//! caller may add variants of its own ([`Variant::custom`]). Every variant runs on every
//! evaluation seed, and (unless switched off) at each constant-delay corner of the declared
//! uncertainty on every evaluation seed: the worst corner is a column of the table.

mod catalogue;
mod grid;
pub mod margin;
mod stat;
mod table;

pub use grid::OVERLAY_SEEDS;
pub(crate) use grid::seed_independent;
pub use stat::{Stat, student_t95};
pub use table::{Ranked, Verdict};

use grid::{evaluate, run_grid};

use super::tuning::{self, Bench, Family, Protocol, SearchSpace, Tuned};
use super::{ControllerSource, NoProgress, Progress, RunSummary};
use crate::Real;
use crate::control::{ControllerSettings, ModelKnowledge};
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, Scenario};
use crate::sim::RunResult;
use serde::Serialize;
use toml::Value;

/// How a variant is made from the scenario.
#[derive(Debug, Clone)]
pub enum VariantSource {
    /// The scenario with these controller settings in place of its own
    /// ([`crate::experiment::with_controller`]): every variant of the catalogue.
    Settings(Box<dyn ControllerSettings>),
    /// The scenario with these `(key, value)` overrides, as `--set` gives them (the scenario's
    /// own controller, or another given as a `controller` table).
    Overrides(Vec<(String, Value)>),
    /// A controller of the caller's on the scenario's plant, delays and reference.
    Controller(ControllerSource),
}

/// One controller variant of a comparison.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Name in the table.
    pub name: String,
    /// The family it belongs to in the figures (`adp`, `baseline`, `custom`, …).
    pub family: String,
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
            family: "custom".into(),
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

/// Finds a stored tuning by (name, fingerprint), e.g. one file of a tunings folder read on
/// demand.
pub type TuningLookup = std::sync::Arc<dyn Fn(&str, &str) -> Option<Tuned> + Send + Sync>;

/// Settings of a comparison.
#[derive(Clone)]
pub struct CompareOptions {
    /// Number of evaluation seeds: the scenario's seed and the next ones (disjoint from the
    /// scenario's `tuning.seeds`).
    pub seeds: usize,
    /// Variants of the caller's, added after the catalogue.
    pub extra: Vec<Variant>,
    /// Record every this many steps of every evaluation run (for the overlays).
    pub record_every: usize,
    /// The tuning's search space ([`SearchSpace::default`] for the published tables).
    pub search: SearchSpace,
    /// Tunings done before (e.g. read from files): one whose fingerprint matches is reused
    /// instead of tuning again.
    pub known: Vec<Tuned>,
    /// Tunings stored elsewhere, looked up by (name, fingerprint) when none of `known`
    /// matches (e.g. one file of a tunings folder read on demand): nothing is read but what
    /// this comparison would reuse.
    pub lookup: Option<TuningLookup>,
    /// Also run every variant at the constant-delay corners of the declared uncertainty.
    pub corners: bool,
    /// Run only the variants of these names (None: every variant).
    pub only: Option<Vec<String>>,
    /// Also run the delay-margin curves ([`margin`]).
    pub delay_margin: bool,
    /// Add the `-dob` baselines (`smith-pi-dob`, `lqi-dob`: the servo's disturbance observer
    /// and lug model) to a scenario whose controller is not the servo (on a servo scenario they
    /// are always in).
    pub observer_baselines: bool,
    /// Steps of every evaluation run (None: the scenario's); the tuning keeps the scenario's
    /// own length (its stored tunings stay valid), so longer evaluations score the same gains.
    pub steps: Option<usize>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            seeds: 1,
            extra: Vec::new(),
            record_every: 10,
            search: SearchSpace::default(),
            known: Vec::new(),
            lookup: None,
            corners: true,
            only: None,
            delay_margin: false,
            observer_baselines: false,
            steps: None,
        }
    }
}

/// A tuning of a comparison: the result, and whether it was reused from
/// [`CompareOptions::known`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningRecord {
    /// The result.
    pub tuned: Tuned,
    /// Reused (not run again).
    pub reused: bool,
}

/// One variant's runs.
#[derive(Debug, Clone, Serialize)]
pub struct VariantResult {
    /// Name.
    pub name: String,
    /// Its family in the figures.
    pub family: String,
    /// What learns.
    pub learning: String,
    /// What it knows of the plant.
    pub knowledge: ModelKnowledge,
    /// The lug count N it is told, if it models the lug ripple (wheel-design knowledge).
    pub lug_model: Option<u32>,
    /// One summary per evaluation seed, in seed order.
    pub runs: Vec<RunSummary>,
    /// Per corner of the declared delays (in [`Comparison::corners`] order), one summary per
    /// evaluation seed.
    pub corner_runs: Vec<Vec<RunSummary>>,
    /// The evaluation runs of the first [`OVERLAY_SEEDS`] seeds, recorded, in seed order (for
    /// the overlays; not serialized). The other runs keep only their row of metrics.
    #[serde(skip)]
    pub recorded: Vec<RunResult>,
}

impl VariantResult {
    /// What it knows, as the tables print it: `nominal model + lug model (N = 15)`.
    pub fn knowledge_label(&self) -> String {
        match self.lug_model {
            Some(n) => format!("{} + lug model (N = {n})", self.knowledge.label()),
            None => self.knowledge.label().to_string(),
        }
    }

    /// Runs that diverged (evaluation seeds).
    pub fn diverged(&self) -> usize {
        self.runs.iter().filter(|r| r.diverged()).count()
    }

    /// Tail RMS of channel `c` over the seeds.
    pub fn tail_rms(&self, c: usize) -> Stat {
        Stat::of(self.runs.iter().map(|r| r.tail_rms[c]))
    }

    /// The mean over the seeds of the tail RMS of channel `c`, only if no seed diverged.
    pub fn mean_tail_rms(&self, c: usize) -> Option<Real> {
        if self.diverged() > 0 {
            None
        } else {
            self.tail_rms(c).mean
        }
    }

    /// The worst corner for channel `c`: the largest, over the corners, of the mean over the
    /// seeds of the tail RMS; infinity if a run at a corner diverged, None without corners.
    pub fn worst_corner(&self, c: usize) -> Option<Real> {
        self.corner_runs
            .iter()
            .map(|runs| {
                if runs.iter().any(|r| r.diverged()) {
                    Real::INFINITY
                } else {
                    Stat::of(runs.iter().map(|r| r.tail_rms[c]))
                        .mean
                        .unwrap_or(Real::INFINITY)
                }
            })
            .reduce(Real::max)
    }

    /// The worst declared condition for channel `c`: the largest of the worst corner (the
    /// declared conditions) and the mean tail RMS under the scenario's own delays; infinity if
    /// a run diverged, None without declared conditions.
    pub fn worst_declared(&self, c: usize) -> Option<Real> {
        let own = if self.diverged() > 0 {
            Real::INFINITY
        } else {
            self.tail_rms(c).mean.unwrap_or(Real::INFINITY)
        };
        self.worst_corner(c).map(|w| w.max(own))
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
    /// The evaluation seeds every variant ran with.
    pub seeds: Vec<u64>,
    /// The seeds the baselines were tuned on (the scenario's `tuning.seeds`).
    pub tuning_seeds: Vec<u64>,
    /// The declared delay uncertainty, in words.
    pub declared: String,
    /// The declared conditions every variant also ran at: the constant-delay corners of the
    /// declared uncertainty (`T1=16,T2=10`, …) and the square profile between them (empty if
    /// switched off, or when the true delays lie outside the declared set).
    pub corners: Vec<String>,
    /// Whether the scenario's true delays lie outside the declared set (a wrong delay
    /// estimate): then no worst declared condition is printed.
    pub outside_declared: bool,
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
    /// The tuned baselines' tunings.
    pub tuning: Vec<TuningRecord>,
    /// The delay-margin curves, if asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay_margin: Option<margin::DelayMargin>,
}

impl Comparison {
    /// Every run, in the order of `compare.csv`: per variant, the scenario's own delays
    /// (`"scenario"`) then each corner, then each evaluation seed; a condition whose runs do not
    /// depend on the seed holds one run (zipped with the first seed).
    pub fn run_rows(&self) -> impl Iterator<Item = (&VariantResult, &str, &RunSummary, u64)> {
        self.variants.iter().flat_map(move |v| {
            std::iter::once(("scenario", &v.runs))
                .chain(self.corners.iter().map(String::as_str).zip(&v.corner_runs))
                .flat_map(move |(condition, runs)| {
                    runs.iter()
                        .zip(&self.seeds)
                        .map(move |(run, seed)| (v, condition, run, *seed))
                })
        })
    }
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

/// Forwards the units done to `inner`, but not the totals (the comparison announces its
/// own estimate of the tuning's runs).
struct Units<'a>(&'a dyn Progress);

impl Progress for Units<'_> {
    fn advance(&self, n: u64) {
        self.0.advance(n);
    }
}

/// Compares the catalogue's variants and `options.extra` on `checked` over
/// `options.seeds` seeds.
pub fn compare(
    checked: &CheckedScenario,
    options: &CompareOptions,
) -> Result<Comparison, ConfigError> {
    compare_with_progress(checked, options, &NoProgress)
}

/// The evaluation seeds, refused if they meet the tuning seeds.
pub(crate) fn evaluation_seeds(scenario: &Scenario, n: usize) -> Result<Vec<u64>, ConfigError> {
    crate::budget::check_seeds("seeds", n, scenario.seed)?;
    let seeds: Vec<u64> = (0..n as u64).map(|s| scenario.seed + s).collect();
    if let Some(s) = seeds.iter().find(|s| scenario.tuning.seeds.contains(s)) {
        return Err(ConfigError::invalid(
            "seed",
            s,
            format!(
                "evaluation seeds disjoint from tuning.seeds = {:?} (the baselines are tuned on those)",
                scenario.tuning.seeds
            ),
        ));
    }
    Ok(seeds)
}

/// Keeps the variants named in `only` (every name must exist).
fn select(variants: Vec<Variant>, only: &Option<Vec<String>>) -> Result<Vec<Variant>, ConfigError> {
    let Some(only) = only else {
        return Ok(variants);
    };
    if let Some(unknown) = only
        .iter()
        .find(|n| !variants.iter().any(|v| &v.name == *n))
    {
        let names: Vec<&str> = variants.iter().map(|v| v.name.as_str()).collect();
        return Err(ConfigError::invalid(
            "variants",
            unknown,
            format!("one of {}", names.join(", ")),
        ));
    }
    Ok(variants
        .into_iter()
        .filter(|v| only.contains(&v.name))
        .collect())
}

/// Tunes the baselines of `families` (or reuses a known tuning), reporting runs to `progress`.
fn tune_baselines(
    bench: &Bench,
    families: &[(String, Family)],
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Vec<TuningRecord> {
    let planned = (options.search.planned_candidates() * bench.runs_per_score()) as u64;
    let found = |name: &String, family: &Family| {
        let fingerprint = bench.fingerprint(family, tuning::START, &options.search);
        // A stored tuning is trusted only as far as its fingerprint goes: its name and
        // family must be the ones tuned here, and its gains finite.
        let fits = |t: &Tuned| {
            t.fingerprint == fingerprint
                && &t.name == name
                && &t.family == family
                && t.a.iter().chain(&t.rho).all(|x| x.is_finite())
        };
        options.known.iter().find(|t| fits(t)).cloned().or_else(|| {
            let lookup = options.lookup.as_ref()?;
            lookup(name, &fingerprint).filter(|t| fits(t))
        })
    };
    let todo = families
        .iter()
        .filter(|(n, f)| found(n, f).is_none())
        .count();
    progress.start(todo as u64 * planned);
    families
        .iter()
        .map(|(name, family)| match found(name, family) {
            Some(tuned) => TuningRecord {
                tuned,
                reused: true,
            },
            None => {
                let tuned = tuning::tune(
                    bench,
                    name,
                    family,
                    tuning::START,
                    &options.search,
                    &Units(progress),
                );
                // Settle the estimate: count what was planned but not run as done, or
                // announce what ran beyond it.
                let ran = tuned.runs as u64;
                if ran < planned {
                    progress.advance(planned - ran);
                } else {
                    progress.start(ran - planned);
                }
                TuningRecord {
                    tuned,
                    reused: false,
                }
            }
        })
        .collect()
}

/// [`compare`], reporting finished runs (tuning and evaluation) to `progress`.
pub fn compare_with_progress(
    checked: &CheckedScenario,
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<Comparison, ConfigError> {
    let scenario = checked.scenario();
    checked.cold_start_only("a comparison")?;
    let seeds = evaluation_seeds(scenario, options.seeds)?;
    let cat = catalogue::catalogue(scenario, options.observer_baselines);
    let bench = Bench::new(&Protocol::default(), scenario);
    let families: Vec<(String, Family)> = cat
        .tuned
        .iter()
        .filter(|(n, _)| options.only.as_ref().is_none_or(|o| o.contains(n)))
        .cloned()
        .collect();
    // Names are checked before any tuning runs.
    let mut names: Vec<Variant> = cat.adp.clone();
    names.extend(cat.tuned.iter().map(|(n, _)| placeholder(n)));
    names.extend(cat.fixed.iter().cloned());
    names.extend(options.extra.iter().cloned());
    select(names, &options.only)?;
    let tuning = tune_baselines(&bench, &families, options, progress);
    let mut variants = cat.adp;
    for record in &tuning {
        let t = &record.tuned;
        variants.push(Variant {
            name: t.name.clone(),
            family: "baseline".into(),
            learning: "–".into(),
            knowledge: ModelKnowledge::Nominal,
            source: VariantSource::Settings(bench.controller_settings(&t.family, t.a, t.rho)),
        });
    }
    variants.extend(cat.fixed);
    variants.extend(options.extra.iter().cloned());
    let variants = select(variants, &options.only)?;
    // The worst declared condition is a number only for a scenario whose true delays lie
    // inside the declared set; otherwise the table says so and the declared conditions are
    // not run.
    let outside_declared = !tuning::inside(&scenario.delay, bench.declared());
    let corners: Vec<tuning::Condition> = if options.corners && !outside_declared {
        bench.corners()
    } else {
        Vec::new()
    };
    let rows = evaluate(scenario, &variants, &seeds, &corners, options, progress)?;
    let delay_margin = if options.delay_margin {
        Some(margin::delay_margin(
            scenario, &variants, &seeds, options, progress,
        )?)
    } else {
        None
    };
    let plant = scenario.plant.build(scenario.dt_s);
    Ok(Comparison {
        scenario: scenario.name.clone(),
        steps: options.steps.unwrap_or(scenario.steps),
        outside_declared,
        seeds,
        tuning_seeds: scenario.tuning.seeds.clone(),
        declared: tuning::describe(bench.declared()),
        corners: corners.iter().map(|c| c.label.clone()).collect(),
        channels: plant.state_names(),
        units: plant.state_units(),
        input_unit: plant.input_unit(),
        variants: rows,
        skipped: cat.skipped,
        tuning,
        delay_margin,
    })
}

/// A stand-in for a baseline not tuned yet (its name only).
fn placeholder(name: &str) -> Variant {
    Variant {
        name: name.into(),
        family: "baseline".into(),
        learning: "–".into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Overrides(Vec::new()),
    }
}
