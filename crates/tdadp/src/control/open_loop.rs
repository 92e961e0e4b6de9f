//! An open-loop, piecewise-constant torque schedule (for model validation).

use super::{Controller, Observation};
use crate::Real;

/// τ(k) = `torques[i]` for `times_s[i] ≤ kT < times_s[i+1]`; zero before the first time.
#[derive(Debug, Clone)]
pub struct OpenLoop {
    /// Sampling period, s.
    pub dt_s: Real,
    /// Switching times, s, increasing.
    pub times_s: Vec<Real>,
    /// Torque vector from each switching time on, N·m.
    pub torques: Vec<Vec<Real>>,
}

impl Controller for OpenLoop {
    fn name(&self) -> &str {
        "open-loop"
    }
    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let t = obs.step as Real * self.dt_s;
        // Tolerate the rounding of kT: a switch at t0 happens at the step nearest t0.
        let idx = self
            .times_s
            .iter()
            .rposition(|&ts| t + 0.5 * self.dt_s >= ts);
        match idx {
            Some(i) => command.copy_from_slice(&self.torques[i]),
            None => command.fill(0.0),
        }
    }
}
