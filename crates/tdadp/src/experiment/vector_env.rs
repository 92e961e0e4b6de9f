//! N environments of one scenario stepped in one call, in parallel (rayon), each with its own
//! seed stream and scenario draws, autoresetting as Gymnasium 1.x does by default ("next
//! step"): the step after an episode ended resets that environment, ignores its action and
//! returns the first observation of the new episode with reward 0 and neither flag set.
//!
//! Environment i is exactly an [`Env`] reset with seed `s + i` after a vector reset with seed
//! s (or `scenario seed + i` without one), and reset without a seed at every autoreset: the
//! results are the same bytes whatever the number of threads.

use super::env::{Env, EnvOptions, StepOutcome};
use crate::Real;
use crate::error::ConfigError;
use crate::scenario::CheckedScenario;
use rayon::prelude::*;

/// The outputs of a vector step, one row per environment (the caller's buffers).
pub struct VectorOutputs<'a> {
    /// N × observation length.
    pub observations: &'a mut [Real],
    /// N rewards.
    pub rewards: &'a mut [Real],
    /// N flags: diverged at this step.
    pub terminated: &'a mut [bool],
    /// N flags: the scenario's steps done.
    pub truncated: &'a mut [bool],
    /// N × n tracking errors e(k + 1) (true state).
    pub errors: &'a mut [Real],
}

/// N environments of one scenario. See the module docs.
pub struct VectorEnv {
    envs: Vec<Env>,
    needs_reset: Vec<bool>,
    /// `reset` was called (a step before it is an error, as in Gymnasium).
    was_reset: bool,
    obs_len: usize,
    state_dim: usize,
    input_dim: usize,
}

/// Environments per rayon task (a step is a few hundred nanoseconds).
const CHUNK: usize = 16;

impl VectorEnv {
    /// `n` environments of `checked` (reset them before the first step).
    pub fn new(
        checked: &CheckedScenario,
        n: usize,
        options: &EnvOptions,
    ) -> Result<Self, ConfigError> {
        crate::budget::check_vector_envs("num_envs", n, 0)?;
        let first = Env::new(checked, options)?;
        crate::budget::check_vector_envs("num_envs", n, Self::bytes_per_env(checked, &first))?;
        let seed = checked.scenario().seed;
        let obs_len = first.layout().len();
        let (state_dim, input_dim) = (first.spec().state_dim, first.spec().input_dim);
        let mut envs = Vec::with_capacity(n);
        envs.push(first);
        for _ in 1..n {
            envs.push(envs[0].replica());
        }
        for (i, e) in envs.iter_mut().enumerate() {
            e.set_default_seed(seed.wrapping_add(i as u64));
        }
        Ok(VectorEnv {
            needs_reset: vec![true; n],
            was_reset: false,
            envs,
            obs_len,
            state_dim,
            input_dim,
        })
    }

    /// An upper estimate of what one environment holds: its observation and output rows,
    /// and the registers that the declared delay bounds size (the plant's input and state
    /// registers, the controller's and the observer's copies of them: four of each, of
    /// states and inputs), plus 64 kiB for everything of fixed size.
    fn bytes_per_env(checked: &CheckedScenario, first: &Env) -> usize {
        let d = &checked.scenario().delay;
        let width = first.spec().state_dim + first.spec().input_dim;
        let registers = (d.input_max + d.state_max + 2).saturating_mul(width);
        let values = first
            .layout()
            .len()
            .saturating_mul(4)
            .saturating_add(registers.saturating_mul(4));
        values.saturating_mul(8).saturating_add(64 << 10)
    }

    /// N.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Whether there are no environments (never).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Environment i.
    pub fn env(&self, i: usize) -> &Env {
        &self.envs[i]
    }

    /// Resets every environment: environment i with `seeds[i]` if seeds are given (one per
    /// environment), else unseeded. Writes N observations.
    pub fn reset(
        &mut self,
        seeds: Option<&[u64]>,
        observations: &mut [Real],
        errors: &mut [Real],
    ) -> Result<(), ConfigError> {
        let n = self.envs.len();
        if let Some(s) = seeds
            && s.len() != n
        {
            return Err(ConfigError::invalid(
                "seed",
                format!("{} seeds", s.len()),
                format!("one seed per environment ({n})"),
            ));
        }
        self.check(observations.len(), n * self.obs_len, "observations")?;
        self.check(errors.len(), n * self.state_dim, "errors")?;
        let (d, e) = (self.obs_len, self.state_dim);
        self.envs
            .par_iter_mut()
            .with_min_len(CHUNK)
            .zip(observations.par_chunks_mut(d))
            .zip(errors.par_chunks_mut(e.max(1)))
            .enumerate()
            .try_for_each(|(i, ((env, obs), err))| {
                env.reset(seeds.map(|s| s[i]), obs)?;
                err[..e].copy_from_slice(env.tracking_error());
                Ok::<(), ConfigError>(())
            })?;
        self.needs_reset.fill(false);
        self.was_reset = true;
        Ok(())
    }

    fn check(&self, got: usize, want: usize, what: &str) -> Result<(), ConfigError> {
        if got != want {
            return Err(ConfigError::invalid(
                what,
                format!("{got} values"),
                format!("{want} values"),
            ));
        }
        Ok(())
    }

    /// Steps every environment with its row of `actions` (N × m), autoresetting those whose
    /// episode ended at the previous step. Allocates nothing (except in autoresets).
    pub fn step(&mut self, actions: &[Real], out: VectorOutputs<'_>) -> Result<(), ConfigError> {
        if !self.was_reset {
            return Err(ConfigError::invalid(
                "reset",
                "step() before reset()",
                "reset() before the first step() (as Gymnasium requires)",
            ));
        }
        let n = self.envs.len();
        let (d, e, m) = (self.obs_len, self.state_dim, self.input_dim);
        self.check(actions.len(), n * m, "actions")?;
        self.check(out.observations.len(), n * d, "observations")?;
        self.check(out.rewards.len(), n, "rewards")?;
        self.check(out.terminated.len(), n, "terminated")?;
        self.check(out.truncated.len(), n, "truncated")?;
        self.check(out.errors.len(), n * e, "errors")?;
        self.envs
            .par_iter_mut()
            .with_min_len(CHUNK)
            .zip(self.needs_reset.par_iter_mut())
            .zip(actions.par_chunks(m.max(1)))
            .zip(out.observations.par_chunks_mut(d))
            .zip(out.rewards.par_iter_mut())
            .zip(out.terminated.par_iter_mut())
            .zip(out.truncated.par_iter_mut())
            .zip(out.errors.par_chunks_mut(e.max(1)))
            .try_for_each(
                |(((((((env, reset), action), obs), reward), term), trunc), err)| {
                    let outcome = if *reset {
                        env.reset(None, obs)?;
                        StepOutcome {
                            reward: 0.0,
                            terminated: false,
                            truncated: false,
                        }
                    } else {
                        env.step(&action[..m], obs)?
                    };
                    *reward = outcome.reward;
                    *term = outcome.terminated;
                    *trunc = outcome.truncated;
                    *reset = outcome.terminated || outcome.truncated;
                    err[..e].copy_from_slice(env.tracking_error());
                    Ok::<(), ConfigError>(())
                },
            )
    }
}
