//! The learning log: an observer that measures what a learning controller learned over a run,
//! from its diagnostics (named by the convention of [`crate::control::diagnostics`]) and its
//! weights: the Bellman residual and the identifier error over the head (first 10 %) and the
//! tail (last 25 %, [`crate::metrics::tail_start`]) of the run, the residual the initial
//! critic would have on the same data, and how much each network's weights still move over the
//! tail.

use super::{Observer, RunLayout, StepRecord};
use crate::Real;
use crate::control::Controller;
use crate::control::diagnostics::{DiagnosticKind, kind_of};
use crate::metrics::{head_end, tail_start};
use serde::Serialize;
use std::collections::BTreeMap;

/// A running mean.
#[derive(Debug, Clone, Copy, Default)]
struct Mean {
    sum: Real,
    count: usize,
}

impl Mean {
    fn add(&mut self, v: Real, when: bool) {
        if when {
            self.sum += v;
            self.count += 1;
        }
    }
    fn value(&self) -> Option<Real> {
        (self.count > 0).then(|| self.sum / self.count as Real)
    }
}

/// What the learning log found (the `learning` section of `summary.json`). Means are over the
/// steps of each window, of the sum over channels; `None` where the controller reports no such
/// measure or the window was not reached.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LearningSummary {
    /// Mean Bellman residual RMS (over the critic's window) in the first 10 % of the run.
    pub bellman_residual_mean_head: Option<Real>,
    /// The same over the tail.
    pub bellman_residual_mean_tail: Option<Real>,
    /// The tail mean with the initial critic weights on the same data.
    pub bellman_residual_mean_tail_initial_critic: Option<Real>,
    /// The mean over the whole run.
    pub bellman_residual_mean_run: Option<Real>,
    /// The whole-run mean with the initial critic weights on the same data.
    pub bellman_residual_mean_run_initial_critic: Option<Real>,
    /// RMS identifier error ‖ξ̃‖ in the first 10 % of the run.
    pub identifier_error_rms_head: Option<Real>,
    /// The same over the tail.
    pub identifier_error_rms_tail: Option<Real>,
    /// ‖W(end) − W(tail start)‖ / ‖W(tail start)‖ per network and channel (`critic_1`, …).
    pub relative_weight_change_tail: BTreeMap<String, Real>,
}

/// The observer. See the module docs.
#[derive(Debug, Clone, Default)]
pub struct LearningLog {
    head_end: usize,
    tail_start: usize,
    residual: Vec<usize>,
    residual_initial: Vec<usize>,
    identifier: Vec<usize>,
    head: Mean,
    tail: Mean,
    run: Mean,
    tail_initial: Mean,
    run_initial: Mean,
    ident_head: Mean,
    ident_tail: Mean,
    /// (network_channel, offset, length) of each weight vector in `snapshot`.
    slots: Vec<(String, usize, usize)>,
    snapshot: Vec<Real>,
    saved: bool,
}

impl LearningLog {
    /// A log for the run (sized at [`Observer::start`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// The summary, with the controller's final weights.
    pub fn finish(&self, controller: &dyn Controller) -> LearningSummary {
        let mut change = BTreeMap::new();
        if self.saved {
            let mut slot = 0;
            controller.visit_weights(&mut |_, _, w| {
                if let Some((name, at, len)) = self.slots.get(slot) {
                    let old = &self.snapshot[*at..at + len];
                    let diff = w
                        .iter()
                        .zip(old)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<Real>()
                        .sqrt();
                    let base = old.iter().map(|a| a * a).sum::<Real>().sqrt();
                    change.insert(name.clone(), if base > 0.0 { diff / base } else { diff });
                }
                slot += 1;
            });
        }
        let rms = |m: &Mean| m.value().map(Real::sqrt);
        let has_residual = !self.residual.is_empty();
        let has_initial = !self.residual_initial.is_empty();
        let has_ident = !self.identifier.is_empty();
        LearningSummary {
            bellman_residual_mean_head: self.head.value().filter(|_| has_residual),
            bellman_residual_mean_tail: self.tail.value().filter(|_| has_residual),
            bellman_residual_mean_tail_initial_critic: self
                .tail_initial
                .value()
                .filter(|_| has_initial),
            bellman_residual_mean_run: self.run.value().filter(|_| has_residual),
            bellman_residual_mean_run_initial_critic: self
                .run_initial
                .value()
                .filter(|_| has_initial),
            identifier_error_rms_head: rms(&self.ident_head).filter(|_| has_ident),
            identifier_error_rms_tail: rms(&self.ident_tail).filter(|_| has_ident),
            relative_weight_change_tail: change,
        }
    }
}

impl Observer for LearningLog {
    fn start(&mut self, layout: &RunLayout, controller: &dyn Controller) {
        *self = LearningLog {
            head_end: head_end(layout.steps),
            tail_start: tail_start(layout.steps),
            ..LearningLog::default()
        };
        for (i, name) in layout.diagnostic_names.iter().enumerate() {
            match kind_of(name) {
                DiagnosticKind::BellmanResidual => self.residual.push(i),
                DiagnosticKind::BellmanResidualInitial => self.residual_initial.push(i),
                DiagnosticKind::IdentifierError => self.identifier.push(i),
                _ => {}
            }
        }
        let mut at = 0;
        let slots = &mut self.slots;
        controller.visit_weights(&mut |network, channel, w| {
            slots.push((format!("{network}_{}", channel + 1), at, w.len()));
            at += w.len();
        });
        self.snapshot = vec![0.0; at];
    }

    fn observe(&mut self, r: &StepRecord<'_>, controller: &dyn Controller) {
        let k = r.step;
        let (head, tail) = (k < self.head_end, k >= self.tail_start);
        let sum = |idx: &[usize]| idx.iter().map(|&i| r.diagnostics[i]).sum::<Real>();
        if !self.residual.is_empty() {
            let v = sum(&self.residual);
            self.head.add(v, head);
            self.tail.add(v, tail);
            self.run.add(v, true);
        }
        if !self.residual_initial.is_empty() {
            let v = sum(&self.residual_initial);
            self.tail_initial.add(v, tail);
            self.run_initial.add(v, true);
        }
        if !self.identifier.is_empty() {
            let v = self
                .identifier
                .iter()
                .map(|&i| r.diagnostics[i] * r.diagnostics[i])
                .sum::<Real>();
            self.ident_head.add(v, head);
            self.ident_tail.add(v, tail);
        }
        if tail && !self.saved {
            let (slots, snapshot) = (&self.slots, &mut self.snapshot);
            let mut slot = 0;
            controller.visit_weights(&mut |_, _, w| {
                if let Some((_, at, len)) = slots.get(slot) {
                    snapshot[*at..at + len].copy_from_slice(&w[..*len]);
                }
                slot += 1;
            });
            self.saved = true;
        }
    }
}
