//! Run metrics, accumulated online (no trajectory needed): RMS, IAE and maximum absolute
//! tracking error per channel over the whole run and over its tail (the last 25 % of the
//! planned steps, [`tail_start`]), and control effort per input.

use crate::Real;
use serde::{Deserialize, Serialize};

/// The first step of the tail of a run of `steps` steps: the tail is the last 25 % of the
/// planned steps, where every "tail" number of the project is measured.
///
/// ```
/// assert_eq!(tdadp::metrics::tail_start(20_000), 15_000);
/// ```
pub fn tail_start(steps: usize) -> usize {
    steps - steps / 4
}

/// The end (exclusive) of the head of a run: its first 10 %, where learning diagnostics are
/// compared with the tail's.
pub fn head_end(steps: usize) -> usize {
    steps / 10
}

/// Error statistics of one channel over one window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WindowMetrics {
    /// Root mean square of the error, in the channel's unit.
    pub rms: Real,
    /// Integral of the absolute error Σ|e| T, channel unit · s.
    pub iae: Real,
    /// Maximum absolute error, channel unit.
    pub max_abs: Real,
    /// Number of samples in the window.
    pub samples: usize,
}

/// Tracking-error statistics of one state channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelMetrics {
    /// State name (e.g. `v`).
    pub channel: String,
    /// Over the whole run.
    pub whole: WindowMetrics,
    /// Over the tail (last 25 % of the planned run); absent if the run stopped before it.
    pub tail: Option<WindowMetrics>,
}

/// Control effort of one input, on the applied (delayed, saturated) torque.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffortMetrics {
    /// Input name (e.g. `tau1`).
    pub input: String,
    /// RMS of the applied input.
    pub rms: Real,
    /// Peak |applied input|.
    pub peak: Real,
    /// Peak |commanded input| (before delay and saturation).
    pub peak_commanded: Real,
    /// Σ τ² T, input unit² · s.
    pub energy: Real,
}

/// All metrics of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Per state channel.
    pub tracking: Vec<ChannelMetrics>,
    /// Per input.
    pub effort: Vec<EffortMetrics>,
    /// ‖e(0)‖, the initial tracking error norm.
    pub initial_error_norm: Real,
    /// Maximum ‖e(k)‖ over the tail.
    pub tail_max_error_norm: Option<Real>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    sum_sq: Real,
    sum_abs: Real,
    max_abs: Real,
    n: usize,
}

impl Acc {
    fn add(&mut self, e: Real) {
        self.sum_sq += e * e;
        self.sum_abs += e.abs();
        self.max_abs = self.max_abs.max(e.abs());
        self.n += 1;
    }
    fn finish(&self, dt: Real) -> WindowMetrics {
        WindowMetrics {
            rms: if self.n > 0 {
                (self.sum_sq / self.n as Real).sqrt()
            } else {
                0.0
            },
            iae: self.sum_abs * dt,
            max_abs: self.max_abs,
            samples: self.n,
        }
    }
}

/// Accumulates [`Metrics`] step by step without allocating.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    dt_s: Real,
    tail_start: usize,
    whole: Vec<Acc>,
    tail: Vec<Acc>,
    applied: Vec<Acc>,
    commanded_peak: Vec<Real>,
    initial_error_norm: Option<Real>,
    tail_max_norm: Real,
}

impl MetricsAccumulator {
    /// For `n` state channels and `m` inputs over a run of `steps` samples of `dt_s`.
    pub fn new(n: usize, m: usize, steps: usize, dt_s: Real) -> Self {
        MetricsAccumulator {
            dt_s,
            tail_start: tail_start(steps),
            whole: vec![Acc::default(); n],
            tail: vec![Acc::default(); n],
            applied: vec![Acc::default(); m],
            commanded_peak: vec![0.0; m],
            initial_error_norm: None,
            tail_max_norm: 0.0,
        }
    }

    /// First step of the tail window.
    pub fn tail_start(&self) -> usize {
        self.tail_start
    }

    /// Adds step k's error e(k), commanded and applied input.
    pub fn add(&mut self, step: usize, error: &[Real], commanded: &[Real], applied: &[Real]) {
        let norm = error.iter().map(|e| e * e).sum::<Real>().sqrt();
        if self.initial_error_norm.is_none() {
            self.initial_error_norm = Some(norm);
        }
        let in_tail = step >= self.tail_start;
        for (i, &e) in error.iter().enumerate() {
            self.whole[i].add(e);
            if in_tail {
                self.tail[i].add(e);
            }
        }
        if in_tail {
            self.tail_max_norm = self.tail_max_norm.max(norm);
        }
        for (i, &u) in applied.iter().enumerate() {
            self.applied[i].add(u);
            self.commanded_peak[i] = self.commanded_peak[i].max(commanded[i].abs());
        }
    }

    /// The metrics so far, with channel and input names.
    pub fn finish(&self, states: &[String], inputs: &[String]) -> Metrics {
        let has_tail = self.tail.first().is_some_and(|a| a.n > 0);
        Metrics {
            tracking: states
                .iter()
                .enumerate()
                .map(|(i, name)| ChannelMetrics {
                    channel: name.clone(),
                    whole: self.whole[i].finish(self.dt_s),
                    tail: has_tail.then(|| self.tail[i].finish(self.dt_s)),
                })
                .collect(),
            effort: inputs
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    let w = self.applied[i].finish(self.dt_s);
                    EffortMetrics {
                        input: name.clone(),
                        rms: w.rms,
                        peak: w.max_abs,
                        peak_commanded: self.commanded_peak[i],
                        energy: self.applied[i].sum_sq * self.dt_s,
                    }
                })
                .collect(),
            initial_error_norm: self.initial_error_norm.unwrap_or(0.0),
            tail_max_error_norm: has_tail.then_some(self.tail_max_norm),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rms_iae_and_max_of_a_known_sequence() {
        // Errors 1, -2, 3, -4 (tail = last 25 % = the last sample): RMS = sqrt(30/4).
        let mut acc = MetricsAccumulator::new(1, 1, 4, 0.5);
        for (k, e) in [1.0, -2.0, 3.0, -4.0].into_iter().enumerate() {
            acc.add(k, &[e], &[2.0 * e], &[e]);
        }
        let m = acc.finish(&["x".into()], &["u".into()]);
        let w = m.tracking[0].whole;
        assert_relative_eq!(w.rms, (30.0_f64 / 4.0).sqrt(), epsilon = 1e-15);
        assert_relative_eq!(w.iae, 10.0 * 0.5, epsilon = 1e-15);
        assert_relative_eq!(w.max_abs, 4.0, epsilon = 0.0);
        let t = m.tracking[0].tail.unwrap();
        assert_eq!(t.samples, 1);
        assert_relative_eq!(t.rms, 4.0, epsilon = 1e-15);
        assert_relative_eq!(m.effort[0].peak_commanded, 8.0, epsilon = 0.0);
        assert_relative_eq!(m.effort[0].energy, 30.0 * 0.5, epsilon = 1e-12);
        assert_relative_eq!(m.initial_error_norm, 1.0, epsilon = 0.0);
    }
}
