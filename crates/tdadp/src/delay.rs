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
use crate::config::NoSettings;
use crate::error::ConfigError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A ring buffer of the last `max_delay + 1` vectors of a signal.
///
/// After [`push`](DelayLine::push) of the value of step `k`, [`delayed(d)`](DelayLine::delayed)
/// returns the value of step `k − d`. Values from before the first push are the history given
/// at construction (the signal's value for all `k < 0`).
///
/// ```
/// use tdadp::delay::DelayLine;
/// let mut line = DelayLine::new(1, 2, &[0.0]);
/// line.push(&[1.0]);
/// line.push(&[2.0]);
/// assert_eq!(line.delayed(0), &[2.0]);
/// assert_eq!(line.delayed(1), &[1.0]);
/// assert_eq!(line.delayed(2), &[0.0]); // from the history
/// ```
#[derive(Debug, Clone)]
pub struct DelayLine {
    dim: usize,
    slots: usize,
    newest: usize,
    buf: Vec<Real>,
}

impl DelayLine {
    /// A line of `dim`-vectors able to return values up to `max_delay` steps old, every slot
    /// filled with `history` (length `dim`).
    ///
    /// # Panics
    /// If `history.len() != dim`: a programming error, not a user error.
    pub fn new(dim: usize, max_delay: usize, history: &[Real]) -> Self {
        assert_eq!(history.len(), dim, "history has the wrong length");
        let slots = max_delay + 1;
        let mut buf = Vec::with_capacity(slots * dim);
        for _ in 0..slots {
            buf.extend_from_slice(history);
        }
        DelayLine {
            dim,
            slots,
            newest: 0,
            buf,
        }
    }

    /// The longest delay this line can return.
    pub fn max_delay(&self) -> usize {
        self.slots - 1
    }

    /// Appends the value of the current step (the oldest value is dropped).
    pub fn push(&mut self, value: &[Real]) {
        self.newest = (self.newest + 1) % self.slots;
        let start = self.newest * self.dim;
        self.buf[start..start + self.dim].copy_from_slice(value);
    }

    /// Sets every slot to `value`, as if the signal had always had it.
    pub fn fill(&mut self, value: &[Real]) {
        for slot in self.buf.chunks_exact_mut(self.dim) {
            slot.copy_from_slice(value);
        }
    }

    /// The value pushed `d` pushes ago (`d = 0`: the newest).
    ///
    /// # Panics
    /// If `d > max_delay()`: the line was sized too short, a programming error.
    pub fn delayed(&self, d: usize) -> &[Real] {
        assert!(
            d < self.slots,
            "delay {d} exceeds the line's maximum {}",
            self.slots - 1
        );
        let slot = (self.newest + self.slots - d) % self.slots;
        &self.buf[slot * self.dim..(slot + 1) * self.dim]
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
    fn at_max_mask(&self, state: bool) -> u16 {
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

/// The longest delay a scenario may ask for, samples (a delay line holds that many vectors).
pub const MAX_DELAY_STEPS: usize = 100_000;

/// The true delays of the plant (`[plant.delay]`), in samples. Each total delay is a nominal
/// part plus an uncertain part: `T = T_0 + T_k` with the total kept in `[min, max]`, so
/// `T_k ∈ [min − T_0, max − T_0]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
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
    pub profile: DelayProfile,
    /// ξ(k) for k < 0 (default: the initial state).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_history: Option<Vec<Real>>,
    /// τ(k) for k < 0 (default: zero).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_history: Option<Vec<Real>>,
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
            if matches!(self.profile, DelayProfile::Constant(_)) && min != max {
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
        if let DelayProfile::Square(q) = &self.profile {
            let len = q.order.len().clamp(1, MAX_SQUARE_CORNERS);
            return (
                DelaySchedule::square(
                    self.state_min,
                    self.state_max,
                    q.hold_steps,
                    q.at_max_mask(true),
                    len,
                ),
                DelaySchedule::square(
                    self.input_min,
                    self.input_max,
                    q.hold_steps,
                    q.at_max_mask(false),
                    len,
                ),
            );
        }
        let (shape, hold) = self.profile.shape();
        (
            DelaySchedule::new(self.state_min, self.state_max, shape, hold, state_seed),
            DelaySchedule::new(self.input_min, self.input_max, shape, hold, input_seed),
        )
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
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_returns_history_then_pushed_values_at_every_delay() {
        for max_delay in [0usize, 1, 12, 18, 40] {
            let mut line = DelayLine::new(2, max_delay, &[-1.0, -2.0]);
            for k in 0..100usize {
                line.push(&[k as Real, 10.0 * k as Real]);
                for d in 0..=max_delay {
                    let got = line.delayed(d);
                    if d <= k {
                        assert_eq!(got, &[(k - d) as Real, 10.0 * (k - d) as Real]);
                    } else {
                        assert_eq!(got, &[-1.0, -2.0]);
                    }
                }
            }
        }
    }

    #[test]
    fn time_varying_delays_never_leave_their_bounds() {
        for profile in [DelayShape::RandomWalk, DelayShape::Jump, DelayShape::Sine] {
            for (min, max, hold) in [(10, 14, 1), (16, 20, 3), (0, 40, 7), (12, 12, 5)] {
                let mut s = DelaySchedule::new(min, max, profile, hold, 42);
                let mut seen = std::collections::BTreeSet::new();
                for _ in 0..20_000 {
                    let d = s.next_delay();
                    assert!(
                        (min..=max).contains(&d),
                        "{profile:?} gave {d} outside [{min}, {max}]"
                    );
                    seen.insert(d);
                }
                // Over 20,000 steps a varying profile must actually vary (when it can: a sine
                // sampled once per period, hold = 1, is constant by construction).
                if max > min && !(profile == DelayShape::Sine && hold < 4) {
                    assert!(seen.len() > 1, "{profile:?} never varied");
                }
            }
        }
    }

    #[test]
    fn fast_jumps_change_no_more_often_than_their_hold() {
        let mut s = DelaySchedule::new(0, 4, DelayShape::Jump, 5, 3);
        let v: Vec<usize> = (0..1000).map(|_| s.next_delay()).collect();
        for (k, w) in v.windows(2).enumerate() {
            if (k + 1) % 5 != 0 {
                assert_eq!(w[0], w[1], "changed inside a hold period at {k}");
            }
        }
    }

    fn square(hold_steps: usize, order: &[Corner]) -> DelayConfig {
        DelayConfig {
            state_nominal: 15,
            state_min: 16,
            state_max: 20,
            input_nominal: 10,
            input_min: 10,
            input_max: 14,
            profile: DelayProfile::Square(Square {
                hold_steps,
                order: order.to_vec(),
            }),
            ..DelayConfig::default()
        }
    }

    fn pairs(config: &DelayConfig, seeds: (u64, u64), steps: usize) -> Vec<(usize, usize)> {
        let (mut t1, mut t2) = config.schedules(seeds.0, seeds.1);
        (0..steps)
            .map(|_| (t1.next_delay(), t2.next_delay()))
            .collect()
    }

    #[test]
    fn square_profile_holds_each_corner_of_its_order_for_hold_steps_samples() {
        use Corner::*;
        // (hold, order): the default cycle, a repeated corner, a single corner, odd holds.
        for (hold, order) in [
            (500, Corner::CYCLE.to_vec()),
            (1, Corner::CYCLE.to_vec()),
            (7, vec![MaxMax, MinMin, MaxMax, MinMax, MaxMin]),
            (3, vec![MaxMin]),
        ] {
            let config = square(hold, &order);
            config.check(2, 2).unwrap();
            let cycles = 3;
            let v = pairs(&config, (1, 2), hold * order.len() * cycles);
            // Expected: corner i of the order during samples [i·hold, (i + 1)·hold) of each
            // cycle, its bounds read off the declared box (T1 ∈ {16, 20}, T2 ∈ {10, 14}).
            for (k, &(t1, t2)) in v.iter().enumerate() {
                let c = order[(k / hold) % order.len()];
                let want = (
                    if c.state_at_max() { 20 } else { 16 },
                    if c.input_at_max() { 14 } else { 10 },
                );
                assert_eq!((t1, t2), want, "hold {hold}, order {order:?}, k = {k}");
            }
            // The runs: every run of equal pairs is a whole number of holds long (adjacent
            // equal corners merge), and over whole cycles each corner gets hold × its count.
            for c in Corner::CYCLE {
                let want = (
                    if c.state_at_max() { 20 } else { 16 },
                    if c.input_at_max() { 14 } else { 10 },
                );
                let samples = v.iter().filter(|&&p| p == want).count();
                let count = order.iter().filter(|&&o| o == c).count();
                assert_eq!(samples, hold * count * cycles, "{c:?} in {order:?}");
            }
        }
    }

    #[test]
    fn square_profile_is_the_same_for_every_seed_and_stays_in_its_bounds() {
        let config = square(5, &Corner::CYCLE);
        let reference = pairs(&config, (0, 0), 2000);
        for seeds in [(1, 2), (42, 43), (u64::MAX, 7), (1001, 1001)] {
            assert_eq!(pairs(&config, seeds, 2000), reference, "seeds {seeds:?}");
        }
        for &(t1, t2) in &reference {
            assert!((16..=20).contains(&t1) && (10..=14).contains(&t2));
        }
        // Only the bounds themselves are ever used (a square wave has no interior values).
        assert!(
            reference
                .iter()
                .all(|&(t1, t2)| (t1 == 16 || t1 == 20) && (t2 == 10 || t2 == 14))
        );
    }

    #[test]
    fn declared_corner_square_visits_the_four_corners_of_the_declared_box() {
        let declared = DelayConfig {
            state_min: 3,
            state_max: 9,
            input_min: 2,
            input_max: 4,
            profile: DelayProfile::RandomWalk(Hold { hold_steps: 50 }),
            state_history: Some(vec![1.0, 2.0]),
            ..DelayConfig::default()
        };
        let sq = declared_corner_square(&declared, 11);
        sq.check(2, 2).unwrap();
        assert_eq!(sq.state_history, declared.state_history);
        let v = pairs(&sq, (5, 6), 44);
        assert_eq!(
            [v[0], v[11], v[22], v[33]],
            [(3, 2), (3, 4), (9, 4), (9, 2)],
            "the order of Corner::CYCLE"
        );
        assert!(v.chunks(11).all(|c| c.iter().all(|&p| p == c[0])));
    }

    #[test]
    fn bad_square_settings_name_their_key() {
        let msg = |c: DelayConfig| c.check(2, 2).unwrap_err().to_string();
        let m = msg(square(0, &Corner::CYCLE));
        assert!(
            m.contains("plant.delay.profile.hold_steps") && m.contains("≥ 1"),
            "{m}"
        );
        let m = msg(square(5, &[]));
        assert!(
            m.contains("plant.delay.profile.order") && m.contains("1 ..= 16"),
            "{m}"
        );
        let m = msg(square(5, &[Corner::MinMax; MAX_SQUARE_CORNERS + 1]));
        assert!(
            m.contains("plant.delay.profile.order") && m.contains("17"),
            "{m}"
        );
    }

    #[test]
    fn same_seed_same_schedule() {
        let a: Vec<usize> = {
            let mut s = DelaySchedule::new(1, 5, DelayShape::RandomWalk, 2, 9);
            (0..500).map(|_| s.next_delay()).collect()
        };
        let b: Vec<usize> = {
            let mut s = DelaySchedule::new(1, 5, DelayShape::RandomWalk, 2, 9);
            (0..500).map(|_| s.next_delay()).collect()
        };
        assert_eq!(a, b);
    }
}

plain_setting!(Hold, Period, Square);
