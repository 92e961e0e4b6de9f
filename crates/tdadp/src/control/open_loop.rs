//! An open-loop, piecewise-constant torque schedule (for model validation).

use super::{
    Built, Controller, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Observation, Weights, read_settings,
};
use crate::Real;
use crate::config::{check_vector, non_negative};
use crate::error::{ConfigError, Warning};
use serde::{Deserialize, Serialize};

/// The `open-loop` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "open-loop",
    summary: "a piecewise-constant input schedule, no feedback (model validation)",
    read: read_settings::<OpenLoopConfig>,
};

/// The longest schedule a scenario may give (switching times).
pub const MAX_SWITCHES: usize = 100_000;

/// `[controller]` with `kind = "open-loop"`: a piecewise-constant input schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopConfig {
    /// Switching times, s, strictly increasing, ≥ 0.
    pub times_s: Vec<Real>,
    /// The input from each switching time on, one vector of m values per time (N·m for the
    /// WMR).
    pub torques: Vec<Vec<Real>>,
}

impl ControllerSettings for OpenLoopConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(0)
    }
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::None
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        if self.times_s.is_empty() {
            return Err(ConfigError::invalid(
                "controller.times_s",
                "[]",
                "at least one switching time (an empty schedule is no schedule)",
            ));
        }
        if self.times_s.len() != self.torques.len() {
            return Err(ConfigError::invalid(
                "controller.torques",
                format!("{} entries", self.torques.len()),
                format!(
                    "one input vector per entry of controller.times_s ({})",
                    self.times_s.len()
                ),
            ));
        }
        if self.times_s.len() > MAX_SWITCHES {
            return Err(ConfigError::invalid(
                "controller.times_s",
                format!("{} entries", self.times_s.len()),
                format!("at most {MAX_SWITCHES} switching times"),
            ));
        }
        for (i, t) in self.times_s.iter().enumerate() {
            non_negative(&format!("controller.times_s[{i}]"), *t)?;
            if i > 0 && *t <= self.times_s[i - 1] {
                return Err(ConfigError::invalid(
                    format!("controller.times_s[{i}]"),
                    t,
                    "strictly increasing times",
                ));
            }
        }
        for (i, tau) in self.torques.iter().enumerate() {
            check_vector(&format!("controller.torques[{i}]"), tau, ctx.input_dim)?;
        }
        Ok(Vec::new())
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        Ok(Built::new(Box::new(OpenLoop {
            dt_s: ctx.dt_s,
            times_s: self.times_s.clone(),
            torques: self.torques.clone(),
        })))
    }
}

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
