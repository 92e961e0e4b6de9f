//! The ring buffer of a delayed signal: the last `max_delay + 1` vectors, sized once at
//! set-up, read at any delay without allocating.

use crate::Real;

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

    /// The value pushed `d` pushes ago, as an array of the line's dimension (a copy, no
    /// allocation: for the small fixed-size vectors of a controller's registers).
    ///
    /// # Panics
    /// If `N` is not the line's dimension, or as [`delayed`](DelayLine::delayed).
    pub fn delayed_array<const N: usize>(&self, d: usize) -> [Real; N] {
        let mut out = [0.0; N];
        out.copy_from_slice(self.delayed(d));
        out
    }
}
