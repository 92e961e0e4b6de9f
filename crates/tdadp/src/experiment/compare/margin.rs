//! The delay-margin curve of a comparison: each variant's tail RMS at constant delays
//! T2 = T̂2 + δ (T1 at its estimate) and T1 = T̂1 + δ (T2 at its estimate), δ = −4 … +4
//! samples, where T̂1, T̂2 are the middles of the declared bounds (the estimates the
//! catalogue's controllers are given). It shows how far from its estimate each design keeps
//! working: the offsets where a variant stays within 2× of its own tail at δ = 0.

use super::{CompareOptions, Variant, run_grid};
use crate::Real;
use crate::error::ConfigError;
use crate::experiment::summary::RunSummary;
use crate::experiment::{Progress, tuning};
use crate::scenario::Scenario;
use serde::Serialize;

/// The offsets δ of the curve, samples.
pub const OFFSETS: std::ops::RangeInclusive<i64> = -4..=4;

/// A variant stays "within its margin" where its tail RMS is at most this factor of its own
/// at δ = 0.
pub const WITHIN_FACTOR: Real = 2.0;

/// One variant's curve over one delay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginCurve {
    /// The variant.
    pub name: String,
    /// Per offset (in [`DelayMargin::offsets`] order) and channel: the mean tail RMS over the
    /// seeds (None: a run diverged).
    pub tail_rms: Vec<Vec<Option<Real>>>,
}

impl MarginCurve {
    /// Per offset: whether every channel stays within [`WITHIN_FACTOR`] of its tail at δ = 0.
    pub fn within(&self, offsets: &[i64]) -> Vec<bool> {
        let zero = offsets.iter().position(|&d| d == 0);
        self.tail_rms
            .iter()
            .map(|row| {
                let Some(z) = zero else { return false };
                row.iter()
                    .zip(&self.tail_rms[z])
                    .all(|(x, x0)| match (x, x0) {
                        (Some(x), Some(x0)) => *x <= WITHIN_FACTOR * x0,
                        _ => false,
                    })
            })
            .collect()
    }
}

/// The delay-margin curves of every variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DelayMargin {
    /// The offsets δ that were run (those with T̂ + δ ≥ 0).
    pub input_offsets: Vec<i64>,
    /// The offsets of the state delay.
    pub state_offsets: Vec<i64>,
    /// T̂1, T̂2, samples.
    pub estimates: (usize, usize),
    /// The curves at T2 = T̂2 + δ, T1 = T̂1, per variant.
    pub input: Vec<MarginCurve>,
    /// The curves at T1 = T̂1 + δ, T2 = T̂2, per variant.
    pub state: Vec<MarginCurve>,
}

/// Runs the curves for `variants` (already made, the tuned baselines included).
pub(super) fn delay_margin(
    scenario: &Scenario,
    variants: &[Variant],
    seeds: &[u64],
    options: &CompareOptions,
    progress: &dyn Progress,
) -> Result<DelayMargin, ConfigError> {
    let declared = scenario.tuning.declared(&scenario.delay);
    let t1 = (declared.state_min + declared.state_max) / 2;
    let t2 = (declared.input_min + declared.input_max) / 2;
    let offsets = |base: usize| -> Vec<i64> { OFFSETS.filter(|d| base as i64 + d >= 0).collect() };
    let (input_offsets, state_offsets) = (offsets(t2), offsets(t1));
    let shifted = |base: usize, d: i64| (base as i64 + d) as usize;
    let mut conditions: Vec<tuning::Condition> = input_offsets
        .iter()
        .map(|&d| {
            let t2d = shifted(t2, d);
            tuning::Condition {
                label: format!("T1={t1},T2={t2d}"),
                delay: tuning::constant_delay(&declared, t1, t2d),
            }
        })
        .collect();
    conditions.extend(state_offsets.iter().map(|&d| {
        let t1d = shifted(t1, d);
        tuning::Condition {
            label: format!("T1={t1d},T2={t2}"),
            delay: tuning::constant_delay(&declared, t1d, t2),
        }
    }));
    let results = run_grid(
        scenario,
        variants,
        seeds,
        &conditions,
        false,
        options,
        progress,
    )?;
    let channels = scenario.plant.dims().0;
    // Per variant and condition: the summaries over the seeds.
    let mut runs: Vec<Vec<Vec<RunSummary>>> =
        vec![vec![Vec::new(); conditions.len()]; variants.len()];
    for (i, c, _, summary, _) in results {
        runs[i][c - 1].push(summary);
    }
    let mean = |summaries: &[RunSummary]| -> Vec<Option<Real>> {
        (0..channels)
            .map(|ch| {
                if summaries.iter().any(RunSummary::diverged) {
                    None
                } else {
                    super::Stat::of(summaries.iter().map(|r| r.tail_rms[ch])).mean
                }
            })
            .collect()
    };
    let n_in = input_offsets.len();
    let curves = |range: std::ops::Range<usize>| -> Vec<MarginCurve> {
        variants
            .iter()
            .zip(&runs)
            .map(|(v, per)| MarginCurve {
                name: v.name.clone(),
                tail_rms: per[range.clone()].iter().map(|s| mean(s)).collect(),
            })
            .collect()
    };
    Ok(DelayMargin {
        input: curves(0..n_in),
        state: curves(n_in..conditions.len()),
        input_offsets,
        state_offsets,
        estimates: (t1, t2),
    })
}
