//! Exact, allocation-free delay lines and bounded time-varying delay profiles.
//!
//! The plant of eq. (1) sees its own state delayed by `T1 = T1,0 + T1,k` samples and the
//! controller's command delayed by `T2 = T2,0 + T2,k` samples. Each total is a known nominal
//! part plus an uncertain part that may vary with time inside known bounds (Section II of the
//! paper). [`DelayLine`] keeps the history in a ring buffer sized once at set-up;
//! [`DelaySchedule`] produces the delay to use at each step; [`DelayConfig`] is the
//! `[plant.delay]` section of a scenario that sets both up. [`declared_corner_square`] builds
//! the deterministic profile that switches between the corners of a declared delay box.

use crate::Real;
use crate::error::ConfigError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

mod line;
mod profile;
#[cfg(test)]
mod tests;

pub use line::DelayLine;

pub use profile::{
    Corner, DELAY_PROFILES, DelayProfile, DelayProfileKind, DelayProfileObject,
    DelayProfileSettings, DelayShape, Hold, MAX_SQUARE_CORNERS, Period, Square,
    declared_corner_square, read_settings,
};

/// The longest delay a scenario may ask for, samples (a delay line holds that many vectors).
pub const MAX_DELAY_STEPS: usize = 100_000;

/// The true delays of the plant (`[plant.delay]`), in samples. Each total delay is a nominal
/// part plus an uncertain part: `T = T_0 + T_k` with the total kept in `[min, max]`, so
/// `T_k ∈ [min − T_0, max − T_0]`.
#[derive(Debug, Clone, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct DelayConfig {
    /// T1,0: nominal state delay, samples (default 0).
    pub state_nominal: usize,
    /// Lower bound of the total state delay T1, samples (≥ `state_nominal`; default 0).
    pub state_min: usize,
    /// Upper bound of the total state delay T1, samples (default 0).
    pub state_max: usize,
    /// T2,0: nominal input delay, samples (default 0).
    pub input_nominal: usize,
    /// Lower bound of the total input delay T2, samples (≥ `input_nominal`; default 0).
    pub input_min: usize,
    /// Upper bound of the total input delay T2, samples (default 0).
    pub input_max: usize,
    /// How the uncertain parts move (default `constant`).
    pub profile: Box<dyn DelayProfileSettings>,
    /// ξ(k) for k < 0 (default: the initial state).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_history: Option<Vec<Real>>,
    /// τ(k) for k < 0 (default: zero).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_history: Option<Vec<Real>>,
}

/// Every key equal (written out: a derive cannot compare the profile object).
impl PartialEq for DelayConfig {
    fn eq(&self, other: &Self) -> bool {
        let bounds = |d: &Self| {
            [
                d.state_nominal,
                d.state_min,
                d.state_max,
                d.input_nominal,
                d.input_min,
                d.input_max,
            ]
        };
        bounds(self) == bounds(other)
            && self.profile.eq(&other.profile)
            && self.state_history == other.state_history
            && self.input_history == other.input_history
    }
}

impl DelayConfig {
    /// Checks the bounds and histories for a plant of `n` states and `m` inputs.
    pub fn check(&self, n: usize, m: usize) -> Result<(), ConfigError> {
        for (which, nominal, min, max) in [
            ("state", self.state_nominal, self.state_min, self.state_max),
            ("input", self.input_nominal, self.input_min, self.input_max),
        ] {
            if min < nominal {
                return Err(ConfigError::invalid(
                    format!("plant.delay.{which}_min"),
                    min,
                    format!(
                        "≥ plant.delay.{which}_nominal = {nominal} (the total delay bound cannot be below its nominal part)"
                    ),
                ));
            }
            if max < min {
                return Err(ConfigError::invalid(
                    format!("plant.delay.{which}_max"),
                    max,
                    format!("≥ plant.delay.{which}_min = {min}"),
                ));
            }
            if max > MAX_DELAY_STEPS {
                return Err(ConfigError::invalid(
                    format!("plant.delay.{which}_max"),
                    max,
                    format!("≤ {MAX_DELAY_STEPS} samples"),
                ));
            }
            if self.profile.is_constant() && min != max {
                return Err(ConfigError::invalid(
                    format!("plant.delay.{which}_max"),
                    max,
                    format!(
                        "= plant.delay.{which}_min = {min} when plant.delay.profile = \"constant\""
                    ),
                ));
            }
        }
        self.profile.check("plant.delay")?;
        for (key, history, len) in [
            ("plant.delay.state_history", &self.state_history, n),
            ("plant.delay.input_history", &self.input_history, m),
        ] {
            if let Some(h) = history {
                crate::config::check_vector(key, h, len)?;
            }
        }
        Ok(())
    }

    /// The schedules of the true state and input delays, seeded (a `square` profile ignores
    /// the seeds).
    pub fn schedules(&self, state_seed: u64, input_seed: u64) -> (DelaySchedule, DelaySchedule) {
        (
            self.profile
                .schedule(self.state_min, self.state_max, true, state_seed),
            self.profile
                .schedule(self.input_min, self.input_max, false, input_seed),
        )
    }
}

/// A delay that a profile of a program's own moves: called once per simulation step for the
/// next total delay, samples (kept in the schedule's bounds). Must not allocate.
pub trait DelayProcess: std::fmt::Debug + Send + Sync {
    /// The delay at the next step.
    fn next_delay(&mut self) -> usize;
    /// A boxed copy (in its current state).
    fn clone_box(&self) -> Box<dyn DelayProcess>;
}

impl Clone for Box<dyn DelayProcess> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The total delay (samples) at each step: `nominal + uncertain(k)`, with the total kept in
/// `[min, max]`.
#[derive(Debug, Clone)]
pub struct DelaySchedule {
    min: usize,
    max: usize,
    profile: DelayShape,
    hold_steps: usize,
    current: usize,
    step: usize,
    /// `Square`: bit `i` set when corner `i` of the order is at `max`.
    square_at_max: u16,
    /// `Square`: the number of corners in the order (≥ 1).
    square_len: usize,
    rng: ChaCha8Rng,
    /// A profile of a program's own ([`DelaySchedule::custom`]), which then gives every delay.
    custom: Option<Box<dyn DelayProcess>>,
}

impl DelaySchedule {
    /// A schedule for a total delay bounded by `min ..= max` samples (already validated:
    /// `min <= max`, `hold_steps >= 1`), seeded for reproducibility. `DelayShape::Square`
    /// needs its order of corners: build it with [`DelaySchedule::square`] (here it stays at
    /// `min`).
    pub fn new(min: usize, max: usize, profile: DelayShape, hold_steps: usize, seed: u64) -> Self {
        debug_assert!(min <= max && hold_steps >= 1);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let current = match profile {
            DelayShape::Constant | DelayShape::Square => min,
            DelayShape::RandomWalk | DelayShape::Sine => (min + max) / 2,
            DelayShape::Jump => rng.random_range(min..=max),
        };
        DelaySchedule {
            min,
            max,
            profile,
            hold_steps,
            current,
            step: 0,
            square_at_max: 0,
            square_len: 1,
            rng,
            custom: None,
        }
    }

    /// A schedule whose delays `process` gives, each kept in `min ..= max` (checked:
    /// `min ≤ max`): what a profile of a program's own builds.
    pub fn custom(min: usize, max: usize, process: Box<dyn DelayProcess>) -> Self {
        let mut s = Self::constant(min);
        s.max = max;
        s.custom = Some(process);
        s
    }

    /// A square wave over a cyclic order of `len` corners (1 ..= [`MAX_SQUARE_CORNERS`]): the
    /// delay is `max` during the `hold_steps` samples of corner `i` when bit `i` of `at_max` is
    /// set, `min` otherwise. Deterministic (no seed).
    pub fn square(min: usize, max: usize, hold_steps: usize, at_max: u16, len: usize) -> Self {
        debug_assert!((1..=MAX_SQUARE_CORNERS).contains(&len));
        let mut s = Self::new(min, max, DelayShape::Square, hold_steps, 0);
        s.square_at_max = at_max;
        s.square_len = len.clamp(1, MAX_SQUARE_CORNERS);
        s.current = if at_max & 1 == 1 { max } else { min };
        s
    }

    /// A constant delay of `d` samples.
    pub fn constant(d: usize) -> Self {
        Self::new(d, d, DelayShape::Constant, 1, 0)
    }

    /// The largest delay this schedule can produce.
    pub fn max(&self) -> usize {
        self.max
    }

    /// The delay at the next step (call exactly once per simulation step).
    pub fn next_delay(&mut self) -> usize {
        if let Some(process) = &mut self.custom {
            // max/min, not clamp: min ≤ max is checked, but a panic here would be worse.
            self.current = process.next_delay().max(self.min).min(self.max);
            return self.current;
        }
        let k = self.step;
        self.step += 1;
        if k > 0 && k.is_multiple_of(self.hold_steps) {
            self.current = match self.profile {
                DelayShape::Constant => self.min,
                DelayShape::Jump => self.rng.random_range(self.min..=self.max),
                DelayShape::RandomWalk => {
                    let step: i64 = self.rng.random_range(-1..=1);
                    let mut next = self.current as i64 + step;
                    if next < self.min as i64 || next > self.max as i64 {
                        next = self.current as i64 - step; // reflect at the bound
                    }
                    next.clamp(self.min as i64, self.max as i64) as usize
                }
                DelayShape::Sine => self.current,
                DelayShape::Square => {
                    let corner = (k / self.hold_steps) % self.square_len;
                    if (self.square_at_max >> corner) & 1 == 1 {
                        self.max
                    } else {
                        self.min
                    }
                }
            };
        }
        if self.profile == DelayShape::Sine {
            let mid = 0.5 * (self.min + self.max) as Real;
            let amp = 0.5 * (self.max - self.min) as Real;
            let phase = 2.0 * std::f64::consts::PI * k as Real / self.hold_steps as Real;
            self.current = (mid + amp * phase.sin()).round() as usize;
        }
        self.current
    }
}
