//! The `profile` of `[plant.delay]`: how the uncertain parts of the delays move inside their
//! bounds (constant, random walk, jump, sine, the square wave over the corners of the delay box).

use super::DelayConfig;
use crate::config::NoSettings;
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// How a [`DelaySchedule`] moves the uncertain part of a delay inside its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DelayShape {
    /// The delay stays at its lower bound (which must equal the upper bound).
    Constant,
    /// A seeded bounded random walk: every `hold_steps` samples the delay moves by −1, 0 or +1
    /// sample, reflected at the bounds. Slowly varying for large `hold_steps`.
    RandomWalk,
    /// A seeded jump: every `hold_steps` samples the delay is drawn uniformly from its bounds.
    /// Fast varying for small `hold_steps`.
    Jump,
    /// A rounded sinusoid between the bounds with a period of `hold_steps` samples.
    Sine,
    /// A deterministic square wave: every `hold_steps` samples the delay switches to the bound
    /// (lower or upper) of the next corner of a fixed order ([`DelaySchedule::square`]).
    Square,
}

/// How long a profile holds a delay before it moves, samples (default 500).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hold {
    /// Samples between moves (≥ 1).
    pub hold_steps: usize,
}

impl Default for Hold {
    fn default() -> Self {
        Hold { hold_steps: 500 }
    }
}

/// The period of a sinusoidal profile, samples (default 500).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Period {
    /// Period of the sinusoid, samples (≥ 1).
    pub period_steps: usize,
}

impl Default for Period {
    fn default() -> Self {
        Period { period_steps: 500 }
    }
}

/// One corner of the box of total delays `[T1 min, T1 max] × [T2 min, T2 max]`, named
/// `"T1-T2"`: `"min-max"` holds the state delay T1 at its lower bound and the input delay T2
/// at its upper bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Corner {
    /// T1 = min, T2 = min.
    #[serde(rename = "min-min")]
    MinMin,
    /// T1 = min, T2 = max.
    #[serde(rename = "min-max")]
    MinMax,
    /// T1 = max, T2 = min.
    #[serde(rename = "max-min")]
    MaxMin,
    /// T1 = max, T2 = max.
    #[serde(rename = "max-max")]
    MaxMax,
}

impl Corner {
    /// The four corners in the default order of a square profile: one delay changes at each
    /// switch (min-min → min-max → max-max → max-min → min-min …).
    pub const CYCLE: [Corner; 4] = [
        Corner::MinMin,
        Corner::MinMax,
        Corner::MaxMax,
        Corner::MaxMin,
    ];

    /// Whether this corner holds the state delay T1 at its upper bound.
    pub fn state_at_max(self) -> bool {
        matches!(self, Corner::MaxMin | Corner::MaxMax)
    }

    /// Whether this corner holds the input delay T2 at its upper bound.
    pub fn input_at_max(self) -> bool {
        matches!(self, Corner::MinMax | Corner::MaxMax)
    }
}

/// The most corners a square profile's `order` may list (its schedule keeps the order as a
/// bit mask, so that a step allocates nothing).
pub const MAX_SQUARE_CORNERS: usize = 16;

/// The settings of a square profile: which corners, in which order, for how long.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Square {
    /// Samples spent at each corner before the switch to the next (≥ 1; default 500). One cycle
    /// through the order lasts `hold_steps × order.len()` samples.
    pub hold_steps: usize,
    /// The corners in the order they are visited, repeated cyclically (1 ..= 16 entries, a
    /// corner may appear more than once; default [`Corner::CYCLE`]).
    pub order: Vec<Corner>,
}

impl Default for Square {
    fn default() -> Self {
        Square {
            hold_steps: 500,
            order: Corner::CYCLE.to_vec(),
        }
    }
}

impl Square {
    /// The order as a bit mask for one delay: bit `i` is set when corner `i` holds that delay
    /// at its upper bound (`state`: T1, otherwise T2). Corners past [`MAX_SQUARE_CORNERS`]
    /// (refused by the check) are ignored.
    pub(super) fn at_max_mask(&self, state: bool) -> u16 {
        let order = self.order.iter().take(MAX_SQUARE_CORNERS);
        order.enumerate().fold(0, |mask, (i, c)| {
            let at_max = if state {
                c.state_at_max()
            } else {
                c.input_at_max()
            };
            mask | (u16::from(at_max) << i)
        })
    }
}

kinded! {
    /// `profile` of `[plant.delay]`: how the uncertain parts of the true delays move inside
    /// their bounds. Seeded from the scenario seed.
    pub enum DelayProfile {
        /// The delays stay at their bounds (`min` = `max`).
        "constant" => Constant(NoSettings),
        /// Every `hold_steps` samples a delay moves by −1, 0 or +1 sample, reflected at its
        /// bounds: slowly varying.
        "random-walk" => RandomWalk(Hold),
        /// Every `hold_steps` samples a delay is drawn uniformly from its bounds: fast varying
        /// for small `hold_steps`.
        "jump" => Jump(Hold),
        /// A rounded sinusoid between the bounds with a period of `period_steps` samples.
        "sine" => Sine(Period),
        /// Deterministic: the delays sit at one corner of their bounds for `hold_steps`
        /// samples, then switch to the next corner of `order` (the seed plays no part).
        "square" => Square(Square),
    }
}

impl Default for DelayProfile {
    fn default() -> Self {
        DelayProfile::Constant(NoSettings {})
    }
}

impl DelayProfile {
    /// The schedule's shape and its hold (or period), samples.
    pub fn shape(&self) -> (DelayShape, usize) {
        match self {
            DelayProfile::Constant(_) => (DelayShape::Constant, 1),
            DelayProfile::RandomWalk(h) => (DelayShape::RandomWalk, h.hold_steps),
            DelayProfile::Jump(h) => (DelayShape::Jump, h.hold_steps),
            DelayProfile::Sine(p) => (DelayShape::Sine, p.period_steps),
            DelayProfile::Square(q) => (DelayShape::Square, q.hold_steps),
        }
    }

    /// Checks the profile's own settings; `section` is where it sits (`plant.delay` or
    /// `tuning.declared_delay`), so that an error names the full key.
    pub fn check(&self, section: &str) -> Result<(), ConfigError> {
        let (shape, hold) = self.shape();
        if hold == 0 {
            let key = if shape == DelayShape::Sine {
                "period_steps"
            } else {
                "hold_steps"
            };
            return Err(ConfigError::invalid(
                format!("{section}.profile.{key}"),
                0,
                "≥ 1 sample",
            ));
        }
        if let DelayProfile::Square(q) = self
            && (q.order.is_empty() || q.order.len() > MAX_SQUARE_CORNERS)
        {
            return Err(ConfigError::invalid(
                format!("{section}.profile.order"),
                format!("{} corners", q.order.len()),
                format!("1 ..= {MAX_SQUARE_CORNERS} corners such as \"min-max\""),
            ));
        }
        Ok(())
    }
}

/// The square profile over the declared corners: `hold_steps` samples at each of the four
/// corners of `declared`'s bounds in the order of [`Corner::CYCLE`], and everything else of
/// `declared` (bounds, nominal parts, histories) kept. The worst case of a declared delay set
/// runs this beside the four constant corners: it adds the switches between them, which no
/// constant corner has. `hold_steps` must be ≥ 1 (as [`DelayConfig::check`] asks).
///
/// ```
/// use tdadp::delay::{DelayConfig, declared_corner_square};
/// let declared = DelayConfig { state_min: 16, state_max: 20, input_min: 10, input_max: 14,
///                              ..DelayConfig::default() };
/// let square = declared_corner_square(&declared, 250);
/// let (mut t1, mut t2) = square.schedules(1, 2);
/// let first: Vec<(usize, usize)> = (0..1000)
///     .map(|_| (t1.next_delay(), t2.next_delay()))
///     .step_by(250)
///     .collect();
/// assert_eq!(first, [(16, 10), (16, 14), (20, 14), (20, 10)]);
/// ```
pub fn declared_corner_square(declared: &DelayConfig, hold_steps: usize) -> DelayConfig {
    DelayConfig {
        profile: DelayProfile::Square(Square {
            hold_steps,
            order: Corner::CYCLE.to_vec(),
        }),
        ..declared.clone()
    }
}

plain_setting!(Hold, Period, Square);
