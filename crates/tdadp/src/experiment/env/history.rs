//! The last few vectors of a signal, the most recent first: the commands in flight and the
//! delayed errors of the reward.

use crate::Real;

/// A fixed-size history of vectors, the most recent first (no allocation after `new`).
#[derive(Debug, Clone)]
pub(super) struct History {
    dim: usize,
    len: usize,
    head: usize,
    data: Vec<Real>,
}

impl History {
    pub(super) fn new(dim: usize, len: usize) -> Self {
        History {
            dim,
            len: len.max(1),
            head: 0,
            data: vec![0.0; dim * len.max(1)],
        }
    }

    pub(super) fn fill(&mut self, v: &[Real]) {
        for row in self.data.chunks_mut(self.dim.max(1)) {
            row[..self.dim].copy_from_slice(v);
        }
        self.head = 0;
    }

    pub(super) fn push(&mut self, v: &[Real]) {
        self.head = (self.head + self.len - 1) % self.len;
        let at = self.head * self.dim;
        self.data[at..at + self.dim].copy_from_slice(v);
    }

    /// The vector pushed `lag` pushes ago (0: the last one).
    pub(super) fn get(&self, lag: usize) -> &[Real] {
        let at = ((self.head + lag) % self.len) * self.dim;
        &self.data[at..at + self.dim]
    }
}
