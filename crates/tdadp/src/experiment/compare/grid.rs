//! Running a comparison: every variant on every evaluation seed, under the scenario's own
//! delays and at each corner of the declared ones, each run reduced to its row of metrics as it
//! finishes.

use super::{CompareOptions, Variant, VariantResult, VariantSource, with};
use crate::error::ConfigError;
use crate::experiment::tuning;
use crate::experiment::{ControllerSource, Progress, RunOptions, RunSummary};
use crate::scenario::Scenario;
use crate::sim::RunResult;
use rayon::prelude::*;
use toml::Value;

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
pub(super) fn run_grid(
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
pub(super) fn bit_identical(a: &RunSummary, b: &RunSummary) -> bool {
    serde_json::to_string(a).ok() == serde_json::to_string(b).ok()
}

/// Whether `runs` (at least two) are all bit-identical: the runs of a condition that does not
/// depend on the seed, which a table counts as one run.
pub(crate) fn seed_independent(runs: &[RunSummary]) -> bool {
    runs.len() >= 2 && runs.iter().all(|r| bit_identical(&runs[0], r))
}

/// Runs every variant on every seed (recorded) and at every declared condition (not
/// recorded), [`run_grid`]: a run that does not depend on the seed counts as one run, not n.
pub(super) fn evaluate(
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
pub(super) fn lug_model(
    scenario: &Scenario,
    variant: &Variant,
    seed: u64,
) -> Result<Option<u32>, ConfigError> {
    let checked = match &variant.source {
        VariantSource::Settings(settings) => {
            crate::experiment::with_controller(scenario, settings.clone()).and_then(|mut s| {
                s.seed = seed;
                s.check()
            })
        }
        VariantSource::Overrides(o) => with(scenario, o, seed),
        VariantSource::Controller(_) => return Ok(None),
    };
    Ok(checked
        .map_err(|e| e.in_variant(&variant.name))?
        .scenario()
        .controller
        .lug_model())
}

/// One run of `variant`: under the scenario's delays (condition 0) or at corner
/// `condition − 1`; recorded if `record`.
pub(super) fn run_one(
    scenario: &Scenario,
    variant: &Variant,
    corners: &[tuning::Condition],
    condition: usize,
    seed: u64,
    options: &CompareOptions,
    record: bool,
) -> Result<RunResult, ConfigError> {
    crate::experiment::cancel::check()?;
    let delay = (condition > 0).then(|| &corners[condition - 1].delay);
    let c = match &variant.source {
        VariantSource::Overrides(o) => {
            let mut o = o.clone();
            let record_every = Value::Integer(options.record_every.max(1) as i64);
            o.push(("output.record_every".into(), record_every));
            if let Some(n) = options.steps {
                o.push(("steps".into(), Value::Integer(n as i64)));
            }
            if let Some(delay) = delay {
                let delay =
                    Value::try_from(delay).expect("a delay configuration serializes to TOML");
                o.push(("plant.delay".into(), delay));
            }
            with(scenario, &o, seed)?
        }
        VariantSource::Settings(_) | VariantSource::Controller(_) => {
            let mut s = match &variant.source {
                VariantSource::Settings(settings) => {
                    crate::experiment::with_controller(scenario, settings.clone())?
                }
                _ => scenario.clone(),
            };
            s.seed = seed;
            s.output.record_every = options.record_every.max(1);
            s.steps = options.steps.unwrap_or(s.steps);
            if let Some(delay) = delay {
                s.delay = delay.clone();
            }
            s.check()?
        }
    };
    let source = match &variant.source {
        VariantSource::Settings(_) | VariantSource::Overrides(_) => ControllerSource::Scenario,
        VariantSource::Controller(source) => source.clone(),
    };
    let run_options = RunOptions {
        record,
        weights: None,
    };
    crate::experiment::run(&c, &source, &run_options).map(|r| r.result)
}
