//! A built-in controller driving an [`Env`] from its observations, as [`crate::experiment::run`]
//! would drive it.

use super::{Env, External, ObservationLayout};
use crate::Real;
use crate::control::{Controller, Observation};
use crate::error::ConfigError;
use crate::reference::Reference;
use crate::scenario::CheckedScenario;
use toml::Value;

/// A built-in controller as a policy on an [`Env`]: the scenario's own `[controller]` (or
/// another given as a table), built from the same context and seed as in [`crate::experiment::run`], fed
/// from the observation. Driven step by step it gives the bits of [`crate::experiment::run`].
pub struct BuiltinPolicy {
    scenario: CheckedScenario,
    controller: Box<dyn Controller>,
    reference: Box<dyn Reference>,
    layout: ObservationLayout,
    dt_s: Real,
    last_step: Option<usize>,
    seed: u64,
}

impl BuiltinPolicy {
    /// The controller of `checked` (with its `[controller]` replaced by `controller`, a
    /// `[controller]` table, if given), seeded with `seed` (None: the scenario's), for the
    /// observations of `env`.
    pub fn new(
        env: &Env,
        controller: Option<Value>,
        seed: Option<u64>,
    ) -> Result<Self, ConfigError> {
        let base = env.scenario();
        let scenario = match controller {
            None => base.clone(),
            Some(table) => base
                .scenario()
                .with_overrides(&[("controller".to_string(), table)])?
                .check()?,
        };
        let seed = seed.unwrap_or(scenario.scenario().seed);
        let mut policy = BuiltinPolicy {
            controller: Box::new(External),
            reference: scenario
                .scenario()
                .reference
                .build(scenario.scenario().dt_s, env.spec().state_dim),
            scenario,
            layout: env.layout().clone(),
            dt_s: env.spec().dt_s,
            last_step: None,
            seed,
        };
        policy.reset(Some(seed))?;
        Ok(policy)
    }

    /// The controller's name.
    pub fn name(&self) -> &str {
        self.controller.name()
    }

    /// The controller (its weights, report).
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// A fresh controller for a new episode, seeded with `seed` (None: the last seed).
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(), ConfigError> {
        if let Some(s) = seed {
            self.seed = s;
        }
        let checked = self.scenario.with_seed(self.seed);
        let built = checked.with_context(|ctx| checked.scenario().controller.build(ctx, None))?;
        if built.resets.is_some() {
            return Err(ConfigError::invalid(
                "controller",
                built.controller.name().to_string(),
                "a controller without excitation resets (an environment's episode does not re-place the plant)",
            ));
        }
        self.controller = built.controller;
        self.last_step = None;
        Ok(())
    }

    /// The command τ(k) for the observation `obs` of step k. A step 0 after later steps starts
    /// a fresh controller (a new episode, same seed). Allocates nothing (except that fresh
    /// start).
    pub fn act(&mut self, obs: &[Real], command: &mut [Real]) -> Result<(), ConfigError> {
        let l = &self.layout;
        if obs.len() != l.len() || command.len() != l.input_dim {
            return Err(ConfigError::invalid(
                "observation",
                format!("{} components", obs.len()),
                format!("{} components, of this policy's environment", l.len()),
            ));
        }
        let step = (obs[0] / self.dt_s).round().max(0.0) as usize;
        if step == 0 && self.last_step.is_some_and(|s| s > 0) {
            self.reset(None)?;
        }
        self.last_step = Some(step);
        let l = &self.layout;
        let o = Observation {
            step,
            state: &obs[l.state_offset()..l.state_offset() + l.state_dim],
            measurements: &obs[l.measurement_offset()..l.measurement_offset() + l.measurement_dim],
            reference: self.reference.as_ref(),
            new_episode: false,
        };
        self.controller.control(&o, command);
        Ok(())
    }
}
