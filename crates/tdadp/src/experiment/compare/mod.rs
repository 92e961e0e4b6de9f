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
pub mod margin;
mod table;

pub use table::{Ranked, Verdict};

use super::tuning::{self, Bench, Family, Protocol, SearchSpace, Tuned};
use super::{ControllerSource, NoProgress, Progress, RunOptions, RunSummary};
use crate::Real;
use crate::control::ModelKnowledge;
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

/// Mean, sample standard deviation and 95 % confidence interval of the finite values, and how
/// many there were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Mean (None if no value was finite).
    pub mean: Option<Real>,
    /// Sample standard deviation (0 for one value).
    pub std: Option<Real>,
    /// Half-width of the 95 % confidence interval of the mean, t_{0.975, n−1} · std / √n
    /// (Student's t; None for fewer than two values).
    pub ci95: Option<Real>,
    /// How many finite values.
    pub n: usize,
}

/// t_{0.975, df}: the two-sided 95 % quantile of Student's t with `df` degrees of freedom
/// (tabulated to df = 30, the Cornish–Fisher expansion beyond, within 1e-3 there).
pub fn student_t95(df: usize) -> Real {
    const TABLE: [Real; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => Real::INFINITY,
        1..=30 => TABLE[df - 1],
        _ => {
            let (z, n): (Real, Real) = (1.959_964, df as Real);
            z + (z.powi(3) + z) / (4.0 * n)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
        }
    }
}

impl Stat {
    /// Of the values given (diverged runs give None and are left out).
    pub fn of(values: impl Iterator<Item = Option<Real>>) -> Self {
        let finite: Vec<Real> = values.flatten().filter(|x| x.is_finite()).collect();
        if finite.is_empty() {
            return Stat {
                mean: None,
                std: None,
                ci95: None,
                n: 0,
            };
        }
        let n = finite.len() as Real;
        let mean = finite.iter().sum::<Real>() / n;
        let std = if finite.len() > 1 {
            (finite.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        let ci95 = (finite.len() > 1).then(|| student_t95(finite.len() - 1) * std / n.sqrt());
        Stat {
            mean: Some(mean),
            std: Some(std),
            ci95,
            n: finite.len(),
        }
    }

    /// The 95 % interval [mean − ci, mean + ci] (a point for one value).
    pub fn interval(&self) -> Option<(Real, Real)> {
        let m = self.mean?;
        let h = self.ci95.unwrap_or(0.0);
        Some((m - h, m + h))
    }

    /// As the table prints it: `mean ± ci95` over several seeds, the value alone for one run,
    /// `–` if none.
    pub fn text(&self) -> String {
        match (self.mean, self.ci95) {
            (Some(m), Some(h)) => format!("{m:.2e} ± {h:.1e}"),
            (Some(m), None) => format!("{m:.2e}"),
            _ => "–".into(),
        }
    }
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
            source: VariantSource::Overrides(vec![(
                "controller".into(),
                bench.controller_table(&t.family, t.a, t.rho),
            )]),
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

/// The evaluation seeds whose runs are recorded and kept for the overlay figures (the first
/// ones): what a comparison holds in memory is then these recordings, each within
/// [`crate::budget::RECORDING_BYTES`], and one row of metrics per other run, however many
/// seeds.
pub const OVERLAY_SEEDS: usize = 8;

/// One finished run of a grid: (variant, condition, seed), its row of metrics, and the run
/// itself if it is kept for the overlays.
type GridRun = (usize, usize, usize, RunSummary, Option<RunResult>);

/// Runs every variant on every seed under the scenario's own delays (condition 0, the first
/// [`OVERLAY_SEEDS`] recorded and kept, if `own`) and under each of `corners` (condition
/// c ≥ 1, not recorded); each run is reduced to its row as it finishes. Sorted by (variant,
/// condition, seed). A (variant, condition) whose first two seeds give bit-identical runs has
/// no randomness left: it runs once and is returned once.
fn run_grid(
    scenario: &Scenario,
    variants: &[Variant],
    seeds: &[u64],
    corners: &[tuning::Condition],
    own: bool,
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<Vec<GridRun>, ConfigError> {
    // Job (variant, condition, seed); condition 0 is the scenario itself, c > 0 corner c − 1.
    let from = usize::from(!own);
    let pairs: Vec<(usize, usize)> = (0..variants.len())
        .flat_map(|i| (from..=corners.len()).map(move |c| (i, c)))
        .collect();
    progress.start((pairs.len() * seeds.len()) as u64);
    let run = |&(i, c, s): &(usize, usize, usize)| {
        let keep = own && c == 0 && s < OVERLAY_SEEDS;
        let out = run_one(scenario, &variants[i], corners, c, seeds[s], options, keep);
        progress.advance(1);
        out.map(|r| (RunSummary::of(&r), keep.then_some(r)))
            .map_err(|e| e.in_variant(&variants[i].name))
    };
    let first = seeds.len().min(2);
    let jobs: Vec<(usize, usize, usize)> = pairs
        .iter()
        .flat_map(|&(i, c)| (0..first).map(move |s| (i, c, s)))
        .collect();
    let mut results: Vec<GridRun> = Vec::with_capacity(jobs.len());
    for (job, r) in jobs
        .iter()
        .zip(jobs.par_iter().map(run).collect::<Vec<_>>())
    {
        let (summary, kept) = r?;
        results.push((job.0, job.1, job.2, summary, kept));
    }
    // The rest of the seeds, where the first two differ.
    let mut rest = Vec::new();
    for (p, &(i, c)) in pairs.iter().enumerate() {
        let fixed = first == 2 && bit_identical(&results[2 * p].3, &results[2 * p + 1].3);
        if fixed {
            progress.advance((seeds.len() - first) as u64);
            // One run, not two: the second is the same run again.
            results[2 * p + 1].2 = usize::MAX;
        } else {
            rest.extend((first..seeds.len()).map(|s| (i, c, s)));
        }
    }
    for (job, r) in rest
        .iter()
        .zip(rest.par_iter().map(run).collect::<Vec<_>>())
    {
        let (summary, kept) = r?;
        results.push((job.0, job.1, job.2, summary, kept));
    }
    results.retain(|r| r.2 != usize::MAX);
    results.sort_by_key(|r| (r.0, r.1, r.2));
    Ok(results)
}

/// Whether two runs' summaries are bit-identical (every metric to the last bit).
fn bit_identical(a: &RunSummary, b: &RunSummary) -> bool {
    serde_json::to_string(a).ok() == serde_json::to_string(b).ok()
}

/// Whether `runs` (at least two) are all bit-identical: the runs of a condition that does not
/// depend on the seed, which a table counts as one run.
pub(crate) fn seed_independent(runs: &[RunSummary]) -> bool {
    runs.len() >= 2 && runs.iter().all(|r| bit_identical(&runs[0], r))
}

/// Runs every variant on every seed (recorded) and at every declared condition (not
/// recorded), [`run_grid`]: a run that does not depend on the seed counts as one run, not n.
fn evaluate(
    scenario: &Scenario,
    variants: &[Variant],
    seeds: &[u64],
    corners: &[tuning::Condition],
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<Vec<VariantResult>, ConfigError> {
    let results = run_grid(scenario, variants, seeds, corners, true, options, progress)?;
    let lug_models = variants
        .iter()
        .map(|v| lug_model(scenario, v, seeds[0]))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows: Vec<VariantResult> = variants
        .iter()
        .zip(lug_models)
        .map(|(v, lug_model)| VariantResult {
            name: v.name.clone(),
            family: v.family.clone(),
            learning: v.learning.clone(),
            knowledge: v.knowledge,
            lug_model,
            runs: Vec::with_capacity(seeds.len()),
            corner_runs: vec![Vec::with_capacity(seeds.len()); corners.len()],
            recorded: Vec::new(),
        })
        .collect();
    for (i, c, _, summary, kept) in results {
        if c == 0 {
            rows[i].runs.push(summary);
            rows[i].recorded.extend(kept);
        } else {
            rows[i].corner_runs[c - 1].push(summary);
        }
    }
    Ok(rows)
}

/// The lug count `variant`'s controller settings declare (a caller's controller: none).
fn lug_model(
    scenario: &Scenario,
    variant: &Variant,
    seed: u64,
) -> Result<Option<u32>, ConfigError> {
    match &variant.source {
        VariantSource::Overrides(o) => Ok(with(scenario, o, seed)
            .map_err(|e| e.in_variant(&variant.name))?
            .scenario()
            .controller
            .lug_model()),
        VariantSource::Controller(_) => Ok(None),
    }
}

/// One run of `variant`: under the scenario's delays (condition 0) or at corner
/// `condition − 1`; recorded if `record`.
fn run_one(
    scenario: &Scenario,
    variant: &Variant,
    corners: &[tuning::Condition],
    condition: usize,
    seed: u64,
    options: &CompareOptions,
    record: bool,
) -> Result<RunResult, ConfigError> {
    super::cancel::check()?;
    let mut o = match &variant.source {
        VariantSource::Overrides(o) => o.clone(),
        VariantSource::Controller(_) => Vec::new(),
    };
    let record_every = Value::Integer(options.record_every.max(1) as i64);
    o.push(("output.record_every".into(), record_every));
    if let Some(n) = options.steps {
        o.push(("steps".into(), Value::Integer(n as i64)));
    }
    if condition > 0 {
        let delay = Value::try_from(&corners[condition - 1].delay)
            .expect("a delay configuration serializes to TOML");
        o.push(("plant.delay".into(), delay));
    }
    let c = with(scenario, &o, seed)?;
    let source = match &variant.source {
        VariantSource::Overrides(_) => ControllerSource::Scenario,
        VariantSource::Controller(source) => source.clone(),
    };
    let run_options = RunOptions {
        record,
        weights: None,
    };
    super::run(&c, &source, &run_options).map(|r| r.result)
}
