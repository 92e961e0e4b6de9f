//! Controllers behind the small [`Controller`] trait.
//!
//! - [`pid::Pid`]: PID with nominal-model feedforward and anti-windup, the baseline a control
//!   engineer would use on the WMR;
//! - [`open_loop::OpenLoop`]: a torque schedule, for model validation.

pub mod adp_regulator;
pub mod adp_tracker;
pub mod open_loop;
pub mod pid;

use crate::Real;
use crate::reference::Reference;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Periodic state resets for excitation: every `every` steps a fresh episode starts from
/// `U(−amplitude, amplitude)ⁿ` around the origin or around the current state (a lab operator
/// re-placing the system).
#[derive(Debug, Clone)]
pub struct EpisodeResets {
    every: usize,
    amplitude: Real,
    rng: ChaCha8Rng,
}

impl EpisodeResets {
    /// Resets every `every` steps (0: never), seeded.
    pub fn new(every: usize, amplitude: Real, seed: u64) -> Self {
        EpisodeResets {
            every,
            amplitude,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// At a reset step, writes the new state, around the current one if `around_current`,
    /// else around the origin, and returns true.
    pub fn draw(&mut self, step: usize, state: &mut [Real], around_current: bool) -> bool {
        if self.every == 0 || step == 0 || !step.is_multiple_of(self.every) {
            return false;
        }
        for s in state.iter_mut() {
            let centre = if around_current { *s } else { 0.0 };
            *s = centre + self.rng.random_range(-self.amplitude..=self.amplitude);
        }
        true
    }
}

/// What a controller sees at step k: its measurement ξ(k) and the known reference (which it may
/// evaluate at any step, e.g. ahead of k for preview). It remembers its own past commands
/// itself; it never sees the true delays.
#[derive(Clone, Copy)]
pub struct Observation<'a> {
    /// Step index k.
    pub step: usize,
    /// ξ(k).
    pub state: &'a [Real],
    /// The desired trajectory.
    pub reference: &'a dyn Reference,
}

/// A feedback law `τ(k) = κ(ξ(0..=k), ξ_d)`, possibly learning while it controls.
pub trait Controller: Send {
    /// Short name, e.g. `pid` or `adp-tracker`.
    fn name(&self) -> &str;
    /// Computes the command τ(k). The hot path: must not allocate, lock or do I/O.
    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]);
    /// Called at the start of step k, before [`Controller::control`]: a controller that runs
    /// an excitation protocol may start a fresh episode by writing a new state into `state`
    /// and returning true (the simulation then restarts its delay histories from it).
    fn episode_reset(&mut self, _step: usize, _state: &mut [Real]) -> bool {
        false
    }
    /// Names of the diagnostics (weight norms, residuals, …) this controller reports each step.
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Writes the current diagnostics, in [`Controller::diagnostic_names`] order.
    fn diagnostics(&self, _out: &mut [Real]) {}
    /// What the controller learned or wants recorded at the end of a run (for `summary.json`).
    fn report(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}
