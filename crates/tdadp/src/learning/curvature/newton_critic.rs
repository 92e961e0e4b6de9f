//! The critic's step of eq. (22) normalized by (G + I)⁻¹ instead of ‖G + I‖_F: a damped
//! Gauss–Newton step on the windowed Bellman residual.

use super::dense::{cholesky_in_place, cholesky_solve, column_view};
use crate::Real;
use nalgebra::DMatrixViewMut;

/// The critic's step of eq. (22) with its normalizer taken as the matrix instead of its norm
/// (docs/method.md §3, "the critic's step"): over the window of columns `(Δφ_i, r_i)`, with
/// `G = Σ Δφ_i Δφ_iᵀ` and `b = Σ Δφ_i r_i`,
///
/// ```text
/// ŵ ← ŵ − α_J (G + I)⁻¹ (G ŵ + b)
/// ```
///
/// a damped Gauss–Newton step on the windowed Bellman residual `½‖E_J‖²` (whose gradient is
/// `G ŵ + b` and whose curvature is G). Eigen-direction i of G contracts by
/// `1 − α_J λ_i / (1 + λ_i)` instead of eq. (22)'s `1 − α_J λ_i / ‖G + I‖_F`: the same fixed
/// point, never slower, and no longer limited by the condition number of G.
///
/// It keeps its own copy of the window (the columns the regulator also pushes to its
/// [`crate::learning::critic::Critic`], which keeps the diagnostics), G and b updated by rank-one
/// terms as a column enters and the oldest leaves and recomputed every
/// [`NewtonCritic::REFRESH`] pushes. O(L³) per step (a Cholesky factorization of G + I,
/// L ≤ 15 for a quadratic critic on ℝ⁵); no allocation after [`NewtonCritic::new`].
#[derive(Debug, Clone)]
pub struct NewtonCritic {
    len: usize,
    capacity: usize,
    columns: Vec<Real>,
    costs: Vec<Real>,
    next: usize,
    count: usize,
    pushes: usize,
    pub(super) gram: Vec<Real>,
    cross: Vec<Real>,
    factor: Vec<Real>,
    rhs: Vec<Real>,
}

impl NewtonCritic {
    /// Pushes between two recomputations of G and b from the stored columns.
    pub const REFRESH: usize = 4096;

    /// For `len` weights and a window of `window` (≥ 1) columns.
    pub fn new(len: usize, window: usize) -> Self {
        NewtonCritic {
            len,
            capacity: window.max(1),
            columns: vec![0.0; window.max(1) * len],
            costs: vec![0.0; window.max(1)],
            next: 0,
            count: 0,
            pushes: 0,
            gram: vec![0.0; len * len],
            cross: vec![0.0; len],
            factor: vec![0.0; len * len],
            rhs: vec![0.0; len],
        }
    }

    /// Adds the column `(Δφ, r)`, dropping the oldest when the window is full.
    pub fn push(&mut self, delta_phi: &[Real], cost: Real) {
        let l = self.len;
        let slot = self.next;
        // An unused slot holds zeros: replacing it removes nothing.
        let old = slot * l..(slot + 1) * l;
        let old_cost = self.costs[slot];
        for i in 0..l {
            let (d, o) = (delta_phi[i], self.columns[old.start + i]);
            self.cross[i] += d * cost - o * old_cost;
            for j in 0..l {
                self.gram[i * l + j] += d * delta_phi[j] - o * self.columns[old.start + j];
            }
        }
        self.columns[old].copy_from_slice(&delta_phi[..l]);
        self.costs[slot] = cost;
        self.next = (slot + 1) % self.capacity;
        self.count = (self.count + 1).min(self.capacity);
        self.pushes += 1;
        if self.pushes.is_multiple_of(Self::REFRESH) {
            self.recompute();
        }
    }

    fn recompute(&mut self) {
        let l = self.len;
        self.gram.fill(0.0);
        self.cross.fill(0.0);
        for s in 0..self.count {
            let col = &self.columns[s * l..(s + 1) * l];
            for i in 0..l {
                self.cross[i] += col[i] * self.costs[s];
                for j in 0..l {
                    self.gram[i * l + j] += col[i] * col[j];
                }
            }
        }
    }

    /// Columns in the window.
    pub fn window_len(&self) -> usize {
        self.count
    }

    /// One step `ŵ ← ŵ − α (G + I)⁻¹ (G ŵ + b)` on `weights` (length L). No-op on an empty
    /// window.
    pub fn step(&mut self, weights: &mut [Real], rate: Real) {
        let l = self.len;
        if self.count == 0 {
            return;
        }
        for i in 0..l {
            let row = &self.gram[i * l..(i + 1) * l];
            self.rhs[i] = self.cross[i]
                + row
                    .iter()
                    .zip(weights.iter())
                    .map(|(g, w)| g * w)
                    .sum::<Real>();
        }
        self.factor.copy_from_slice(&self.gram);
        for i in 0..l {
            self.factor[i * l + i] += 1.0;
        }
        // G + I ⪰ I: the factorization cannot fail.
        // G is symmetric to the bit (its (i, j) and (j, i) entries add the same products), so
        // its row-major buffer read column-major is G itself; a contiguous column-major view
        // keeps nalgebra's triangular solves on unit strides.
        let mut factor = DMatrixViewMut::from_slice(&mut self.factor, l, l);
        let factored = cholesky_in_place(&mut factor);
        debug_assert!(factored);
        cholesky_solve(&factor, &mut column_view(&mut self.rhs));
        for (w, d) in weights.iter_mut().zip(&self.rhs) {
            *w -= rate * d;
        }
    }

    /// The Bellman residual relative to the costs over the window, `‖ŵᵀΔΦ + Π‖ / ‖Π‖` (0 on an
    /// empty window or one without cost): 0 when ŵ evaluates exactly the policy that produced
    /// the window's transitions. O(L · window).
    pub fn relative_residual(&self, weights: &[Real]) -> Real {
        let l = self.len;
        let (mut res, mut costs) = (0.0, 0.0);
        for s in 0..self.count {
            let col = &self.columns[s * l..(s + 1) * l];
            let e = col.iter().zip(weights).map(|(c, w)| c * w).sum::<Real>() + self.costs[s];
            res += e * e;
            costs += self.costs[s] * self.costs[s];
        }
        if costs > 0.0 {
            (res / costs).sqrt()
        } else {
            0.0
        }
    }
}
