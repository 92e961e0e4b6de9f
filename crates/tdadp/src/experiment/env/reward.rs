//! The reward's weights: the diagonals of P1–P3 and S1–S3 of the stage cost on the tracking
//! error (the module docs of [`super`] give the formula).

use crate::Real;
use crate::control::adp_tracker::TrackerConfig;
use crate::scenario::CheckedScenario;

/// The stage cost's weights (diagonals), per state and per input.
#[derive(Debug, Clone, PartialEq)]
pub struct StageWeights {
    /// p1, p2, p3 per state channel.
    pub state: [Vec<Real>; 3],
    /// s1, s2, s3 per input channel.
    pub input: [Vec<Real>; 3],
}

impl StageWeights {
    /// The scenario's tracker weights where they fit the plant, else the tracker's defaults
    /// for every channel.
    pub(super) fn of(checked: &CheckedScenario) -> Self {
        let s = checked.scenario();
        let (n, m) = s.plant.dims();
        let defaults = TrackerConfig::default();
        let tracker = s.controller.as_any().downcast_ref::<TrackerConfig>();
        let pick = |own: Option<&Vec<Real>>, default: &[Real], len: usize| -> Vec<Real> {
            match own {
                Some(v) if v.len() == len => v.clone(),
                _ => vec![default[0]; len],
            }
        };
        StageWeights {
            state: [
                pick(tracker.map(|t| &t.p1), &defaults.p1, n),
                pick(tracker.map(|t| &t.p2), &defaults.p2, n),
                pick(tracker.map(|t| &t.p3), &defaults.p3, n),
            ],
            input: [
                pick(tracker.map(|t| &t.s1), &defaults.s1, m),
                pick(tracker.map(|t| &t.s2), &defaults.s2, m),
                pick(tracker.map(|t| &t.s3), &defaults.s3, m),
            ],
        }
    }

    /// r(k) of eq. (20) without the resistance term.
    pub fn cost(&self, e: &[Real], e_del: &[Real], u: &[Real], u_del: &[Real]) -> Real {
        let [p1, p2, p3] = &self.state;
        let [s1, s2, s3] = &self.input;
        let mut r = 0.0;
        for i in 0..e.len() {
            r += p1[i] * e[i] * e[i] + 2.0 * p2[i] * e[i] * e_del[i] + p3[i] * e_del[i] * e_del[i];
        }
        for j in 0..u.len() {
            r += s1[j] * u[j] * u[j] + 2.0 * s2[j] * u[j] * u_del[j] + s3[j] * u_del[j] * u_del[j];
        }
        r
    }
}
