//! The `profile` of `[plant.delay]`: how the uncertain parts of the delays move inside their
//! bounds (constant, random walk, jump, sine, the square wave over the corners of the delay box).
//!
//! Like plants and controllers, profiles are an open list of kinds: [`DELAY_PROFILES`] holds
//! the built-in ones (whose settings share one type, [`DelayProfile`]), and a program adds its
//! own with `Registry::with_delay_profile` (a [`DelayProfileKind`] whose settings implement
//! [`DelayProfileSettings`] and build a [`DelaySchedule::custom`] over its own
//! [`super::DelayProcess`]).

use super::{DelayConfig, DelaySchedule};
use crate::config::NoSettings;
use crate::error::ConfigError;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A kind of delay profile: its name in a scenario (`profile = …` of `[plant.delay]` and
/// `[tuning.declared_delay]`), one line about it, and how its settings are read (from the
/// table without `kind`, at the dotted path given).
#[derive(Debug, Clone, Copy)]
pub struct DelayProfileKind {
    /// `kind` of the profile.
    pub name: &'static str,
    /// One line for the docs.
    pub summary: &'static str,
    /// Reads the settings.
    pub read: crate::config::ReadSettings<dyn DelayProfileSettings>,
}

/// Reads settings of type `T` from a table (the `read` of a [`DelayProfileKind`]).
pub fn read_settings<T>(
    value: toml::Value,
    path: &str,
) -> Result<Box<dyn DelayProfileSettings>, ConfigError>
where
    T: DelayProfileSettings + serde::de::DeserializeOwned + 'static,
{
    Ok(Box::new(crate::config::from_value::<T>(value, path)?))
}

/// The built-in kind `kind`'s settings from its table, read as [`DelayProfile`]
/// ([`crate::config::read_builtin`]).
fn read_builtin(
    value: toml::Value,
    path: &str,
    kind: &str,
) -> Result<Box<dyn DelayProfileSettings>, ConfigError> {
    let settings: DelayProfile = crate::config::read_builtin(value, path, kind)?;
    Ok(Box::new(settings))
}

/// Every built-in kind of delay profile, in the order an unknown kind's message lists them.
pub const DELAY_PROFILES: &[DelayProfileKind] = &[
    DelayProfileKind {
        name: "constant",
        summary: "the delays stay at their bounds (min = max)",
        read: |v, path| read_builtin(v, path, "constant"),
    },
    DelayProfileKind {
        name: "random-walk",
        summary: "every hold_steps samples a delay moves by −1, 0 or +1 sample",
        read: |v, path| read_builtin(v, path, "random-walk"),
    },
    DelayProfileKind {
        name: "jump",
        summary: "every hold_steps samples a delay is drawn uniformly from its bounds",
        read: |v, path| read_builtin(v, path, "jump"),
    },
    DelayProfileKind {
        name: "sine",
        summary: "a rounded sinusoid between the bounds",
        read: |v, path| read_builtin(v, path, "sine"),
    },
    DelayProfileKind {
        name: "square",
        summary: "deterministic switches between the corners of the delay box",
        read: |v, path| read_builtin(v, path, "square"),
    },
];

settings_object! {
    /// What every delay profile settings type gets for free from `Clone + Serialize`: its
    /// TOML keys (the resolved scenario), a boxed copy and `Any`.
    pub trait DelayProfileObject for dyn DelayProfileSettings
}

/// The settings of a delay profile, as a scenario gives them: checked, then built into the
/// schedule of each delay. A settings type derives `Clone` and `Serialize` and gets
/// [`DelayProfileObject`] from them.
pub trait DelayProfileSettings: DelayProfileObject + std::fmt::Debug + Send + Sync {
    /// The kind.
    fn kind(&self) -> &'static str;
    /// Whether the delays stay at their bounds (then each bound's `min` must equal its `max`;
    /// default: no).
    fn is_constant(&self) -> bool {
        false
    }
    /// Checks the profile's own settings; `section` is where it sits (`plant.delay` or
    /// `tuning.declared_delay`), so that an error names the full key.
    fn check(&self, section: &str) -> Result<(), ConfigError>;
    /// The schedule of one total delay bounded by `min ..= max` samples (checked: `min ≤ max`)
    /// seeded with `seed`; `state`: the state delay T1, otherwise the input delay T2.
    fn schedule(&self, min: usize, max: usize, state: bool, seed: u64) -> DelaySchedule;
}

/// The built-in constant profile (the default).
impl Default for Box<dyn DelayProfileSettings> {
    fn default() -> Self {
        Box::new(DelayProfile::default())
    }
}

/// The same kind with the same keys.
impl PartialEq for Box<dyn DelayProfileSettings> {
    fn eq(&self, other: &Self) -> bool {
        self.kind() == other.kind() && self.to_table() == other.to_table()
    }
}

/// As a kinded value: the kind's name alone, or a table with `kind` first.
impl Serialize for Box<dyn DelayProfileSettings> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        crate::config::serialize_kinded(self.kind(), &self.to_table(), s)
    }
}

/// A built-in kind (a scenario reads every kind of its registry, built-in or not, through
/// `Registry`).
impl<'de> Deserialize<'de> for Box<dyn DelayProfileSettings> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        DelayProfile::deserialize(d).map(|p| Box::new(p) as Box<dyn DelayProfileSettings>)
    }
}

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

/// The built-in kinds.
impl DelayProfileSettings for DelayProfile {
    fn kind(&self) -> &'static str {
        DelayProfile::kind(self)
    }
    fn is_constant(&self) -> bool {
        matches!(self, DelayProfile::Constant(_))
    }
    fn check(&self, section: &str) -> Result<(), ConfigError> {
        DelayProfile::check(self, section)
    }
    fn schedule(&self, min: usize, max: usize, state: bool, seed: u64) -> DelaySchedule {
        if let DelayProfile::Square(q) = self {
            let len = q.order.len().clamp(1, MAX_SQUARE_CORNERS);
            return DelaySchedule::square(min, max, q.hold_steps, q.at_max_mask(state), len);
        }
        let (shape, hold) = self.shape();
        DelaySchedule::new(min, max, shape, hold, seed)
    }
}

impl DelayProfile {
    /// The default profile as a settings object: the delays stay at their bounds.
    pub fn constant() -> Box<dyn DelayProfileSettings> {
        Box::new(DelayProfile::Constant(NoSettings {}))
    }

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
        profile: Box::new(DelayProfile::Square(Square {
            hold_steps,
            order: Corner::CYCLE.to_vec(),
        })),
        ..declared.clone()
    }
}

plain_setting!(Hold, Period, Square);
