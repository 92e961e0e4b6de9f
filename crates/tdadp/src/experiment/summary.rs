//! The metrics of one run in the shape of a table row, for any number of channels.

use crate::Real;
use crate::sim::{RunResult, Termination};
use serde::{Deserialize, Serialize};

/// One run's numbers: per state channel (in the plant's order) the tail and whole-run errors,
/// and the input effort. A diverged run keeps the numbers of the steps that ran, but its tail
/// values are `None` (a table shows it as diverged, never as a small error).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// How the run ended.
    pub termination: Termination,
    /// Names of the state channels.
    pub channels: Vec<String>,
    /// Tail RMS error per channel (the last 25 % of the steps), None if diverged.
    pub tail_rms: Vec<Option<Real>>,
    /// Tail max |error| per channel, None if diverged.
    pub tail_max: Vec<Option<Real>>,
    /// Whole-run RMS error per channel (over the steps that ran).
    pub rms: Vec<Real>,
    /// Whole-run IAE per channel.
    pub iae: Vec<Real>,
    /// Peak |applied input| over all inputs.
    pub peak_input: Real,
    /// RMS applied input, over all inputs.
    pub rms_input: Real,
}

impl RunSummary {
    /// The summary of a finished run.
    pub fn of(result: &RunResult) -> Self {
        let m = &result.metrics;
        let diverged = result.termination.diverged();
        let tail = |f: &dyn Fn(&crate::metrics::WindowMetrics) -> Real| {
            m.tracking
                .iter()
                .map(|c| c.tail.as_ref().filter(|_| !diverged).map(f))
                .collect::<Vec<_>>()
        };
        let effort = &m.effort;
        RunSummary {
            termination: result.termination.clone(),
            channels: m.tracking.iter().map(|c| c.channel.clone()).collect(),
            tail_rms: tail(&|w| w.rms),
            tail_max: tail(&|w| w.max_abs),
            rms: m.tracking.iter().map(|c| c.whole.rms).collect(),
            iae: m.tracking.iter().map(|c| c.whole.iae).collect(),
            peak_input: effort.iter().map(|e| e.peak).fold(0.0, Real::max),
            rms_input: (effort.iter().map(|e| e.rms * e.rms).sum::<Real>()
                / effort.len().max(1) as Real)
                .sqrt(),
        }
    }

    /// Whether the run diverged.
    pub fn diverged(&self) -> bool {
        self.termination.diverged()
    }
}
