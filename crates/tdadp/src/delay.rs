//! Exact, allocation-free delay lines and bounded time-varying delay profiles.
//!
//! The plant of eq. (1) sees its own state delayed by `T1 = T1,0 + T1,k` samples and the
//! controller's command delayed by `T2 = T2,0 + T2,k` samples. Each total is a known nominal
//! part plus an uncertain part that may vary with time inside known bounds (Section II of the
//! paper). [`DelayLine`] keeps the history in a ring buffer sized once at set-up;
//! [`DelaySchedule`] produces the delay to use at each step.

use crate::Real;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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

/// How the uncertain part of a delay moves inside its bounds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DelayProfile {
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
}

/// The total delay (samples) at each step: `nominal + uncertain(k)`, with the total kept in
/// `[min, max]`.
#[derive(Debug, Clone)]
pub struct DelaySchedule {
    min: usize,
    max: usize,
    profile: DelayProfile,
    hold_steps: usize,
    current: usize,
    step: usize,
    rng: ChaCha8Rng,
}

impl DelaySchedule {
    /// A schedule for a total delay bounded by `min ..= max` samples (already validated:
    /// `min <= max`, `hold_steps >= 1`), seeded for reproducibility.
    pub fn new(
        min: usize,
        max: usize,
        profile: DelayProfile,
        hold_steps: usize,
        seed: u64,
    ) -> Self {
        debug_assert!(min <= max && hold_steps >= 1);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let current = match profile {
            DelayProfile::Constant => min,
            DelayProfile::RandomWalk | DelayProfile::Sine => (min + max) / 2,
            DelayProfile::Jump => rng.random_range(min..=max),
        };
        DelaySchedule {
            min,
            max,
            profile,
            hold_steps,
            current,
            step: 0,
            rng,
        }
    }

    /// A constant delay of `d` samples.
    pub fn constant(d: usize) -> Self {
        Self::new(d, d, DelayProfile::Constant, 1, 0)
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
                DelayProfile::Constant => self.min,
                DelayProfile::Jump => self.rng.random_range(self.min..=self.max),
                DelayProfile::RandomWalk => {
                    let step: i64 = self.rng.random_range(-1..=1);
                    let mut next = self.current as i64 + step;
                    if next < self.min as i64 || next > self.max as i64 {
                        next = self.current as i64 - step; // reflect at the bound
                    }
                    next.clamp(self.min as i64, self.max as i64) as usize
                }
                DelayProfile::Sine => self.current,
            };
        }
        if self.profile == DelayProfile::Sine {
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
        for profile in [
            DelayProfile::RandomWalk,
            DelayProfile::Jump,
            DelayProfile::Sine,
        ] {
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
                if max > min && !(profile == DelayProfile::Sine && hold < 4) {
                    assert!(seen.len() > 1, "{profile:?} never varied");
                }
            }
        }
    }

    #[test]
    fn fast_jumps_change_no_more_often_than_their_hold() {
        let mut s = DelaySchedule::new(0, 4, DelayProfile::Jump, 5, 3);
        let v: Vec<usize> = (0..1000).map(|_| s.next_delay()).collect();
        for (k, w) in v.windows(2).enumerate() {
            if (k + 1) % 5 != 0 {
                assert_eq!(w[0], w[1], "changed inside a hold period at {k}");
            }
        }
    }

    #[test]
    fn same_seed_same_schedule() {
        let a: Vec<usize> = {
            let mut s = DelaySchedule::new(1, 5, DelayProfile::RandomWalk, 2, 9);
            (0..500).map(|_| s.next_delay()).collect()
        };
        let b: Vec<usize> = {
            let mut s = DelaySchedule::new(1, 5, DelayProfile::RandomWalk, 2, 9);
            (0..500).map(|_| s.next_delay()).collect()
        };
        assert_eq!(a, b);
    }
}
