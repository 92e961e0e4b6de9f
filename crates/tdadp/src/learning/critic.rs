//! The critic: `Ĵ(x) = ŵ_cᵀ φ_c(x)` (eq. (18)) tuned by the windowed Bellman residual, eq. (21)–(22).
//!
//! Over a window of j + 1 transitions with columns `Δφ_i = φ_c(x(i+1)) − φ_c(x(i))` and stage
//! costs `r(i)`, the Bellman residual of eq. (21) is `E_J = ŵ_cᵀ ΔΦ + Π`, and eq. (22) takes
//! the normalized gradient step
//!
//! ```text
//! ŵ_c ← ŵ_c − α_J ΔΦ E_Jᵀ / ‖ΔΦ ΔΦᵀ + I‖_F,        0 < α_J < 1.
//! ```
//!
//! With `G = ΔΦ ΔΦᵀ = Σ_i Δφ_i Δφ_iᵀ` and `b = Σ_i Δφ_i r_i` the step is
//! `ŵ_c ← ŵ_c − α_J (G ŵ_c + b) / ‖G + I‖_F`. G and b are window sums, updated incrementally
//! as a column enters and the oldest leaves (O(L²) per step, independent of the window length),
//! and recomputed from the stored window every [`Critic::REFRESH`] pushes so that rounding
//! cannot accumulate. The fast path keeps G row-major with rows padded to whole vector batches
//! (zeros beyond L) and runs the rank-two update and `G ŵ` with `‖G‖_F` through the vector
//! kernels; [`Critic::with_reference_arithmetic`] instead evaluates eq. (22) literally from
//! the stored columns every step (`E_J` column by column, `ΔΦ E_Jᵀ`, and `ΔΦ ΔΦᵀ` formed
//! afresh for the norm), the reference the fast path is tested against.

use crate::Real;
use crate::error::ConfigError;
use crate::kernels::{self, LANES, dot, sum_of_squares};

/// How the critic's weights are updated from the window.
#[derive(Debug, Clone, PartialEq)]
pub enum CriticLaw {
    /// eq. (22)/eq. (53): the normalized gradient step on the windowed Bellman residual.
    Gradient,
    /// Least-squares policy evaluation (TDADP-4 of docs/method.md): recursive least squares
    /// on the Bellman equation `ŵᵀΔφ = −r` with exponential forgetting λ, i.e. the weights
    /// minimize `Σ_i λ^{k−i} (ŵᵀΔφ_i + r_i)²`. Scale-invariant, so tiny Δφ (T = 1 ms) do not
    /// stall it. The covariance trace is capped at `max_trace` against wind-up when the
    /// excitation fades.
    LeastSquares {
        /// Forgetting factor λ in (0, 1].
        forgetting: Real,
        /// Cap on trace(P).
        max_trace: Real,
        /// Initial covariance P(0) = `initial_covariance` · I.
        initial_covariance: Real,
    },
}

/// The windowed critic of eq. (21)–(22) (and eq. (53) on the error coordinates).
#[derive(Debug, Clone)]
pub struct Critic {
    len: usize,
    /// ŵ_c, padded with zeros to `stride`.
    weights: Vec<Real>,
    rate: Real,
    law: CriticLaw,
    covariance: Vec<Real>,
    gain: Vec<Real>,
    eigen_scratch: Vec<Real>,
    reference_arithmetic: bool,
    /// L rounded up to whole vector batches: the length of every stored vector and G's row stride.
    stride: usize,
    capacity: usize,
    /// The window's columns Δφ (slot-major, each `stride` long, zero-padded).
    columns: Vec<Real>,
    costs: Vec<Real>,
    next: usize,
    count: usize,
    /// G = Σ Δφ Δφᵀ, row-major `L × stride`, zero beyond column L.
    gram: Vec<Real>,
    /// b = Σ Δφ r.
    cross: Vec<Real>,
    pushes: usize,
    /// The newest column and the one it replaced (padded), while their rank-two update of G is
    /// pending: it is applied in the same sweep of G as the weight update.
    incoming: Vec<Real>,
    outgoing: Vec<Real>,
    pending: bool,
    zeros: Vec<Real>,
    /// `G ŵ + b` (padded), and the Bellman residuals of the window (reference path).
    scratch: Vec<Real>,
    residuals: Vec<Real>,
}

impl Critic {
    /// Pushes between two recomputations of the window sums from scratch.
    pub const REFRESH: usize = 4096;

    /// The bytes [`Critic::new`] (and [`Critic::with_law`], for a least-squares law)
    /// allocate for `len` weights and a window of `window` columns: the window's columns,
    /// the Gram matrix and the scratch of the eigenvalue bound, and the covariance (saturating:
    /// an estimate to check against [`crate::budget::CONTROLLER_BYTES`] before allocating).
    pub fn memory_bytes(len: usize, window: usize, least_squares: bool) -> usize {
        let stride = kernels::padded(len.max(1), LANES);
        let square = len.saturating_mul(len);
        let words = window
            .saturating_mul(stride)
            .saturating_add(window.saturating_mul(2))
            .saturating_add(square)
            .saturating_add(len.saturating_mul(stride))
            .saturating_add(stride.saturating_mul(6))
            .saturating_add(if least_squares { square } else { 0 });
        words.saturating_mul(std::mem::size_of::<Real>())
    }

    /// A critic of `len` weights starting at `initial`, with rate α_J and a window of
    /// `window` (= j + 1, at least 1) columns.
    pub fn new(initial: Vec<Real>, rate: Real, window: usize) -> Result<Self, ConfigError> {
        let l = initial.len();
        if window == 0 {
            return Err(ConfigError::invalid("window", 0, "at least 1 column"));
        }
        let stride = kernels::padded(l.max(1), LANES);
        let mut weights = initial;
        weights.resize(stride, 0.0);
        Ok(Critic {
            len: l,
            weights,
            rate,
            law: CriticLaw::Gradient,
            covariance: Vec::new(),
            gain: Vec::new(),
            eigen_scratch: vec![0.0; l * l],
            reference_arithmetic: false,
            stride,
            capacity: window,
            columns: vec![0.0; window * stride],
            costs: vec![0.0; window],
            next: 0,
            count: 0,
            gram: vec![0.0; l * stride],
            cross: vec![0.0; l],
            pushes: 0,
            incoming: vec![0.0; stride],
            outgoing: vec![0.0; stride],
            pending: false,
            zeros: vec![0.0; stride],
            scratch: vec![0.0; stride],
            residuals: vec![0.0; window],
        })
    }

    /// Switches to `law` (resetting the least-squares covariance).
    pub fn with_law(mut self, law: CriticLaw) -> Self {
        let l = self.len();
        if let CriticLaw::LeastSquares {
            initial_covariance, ..
        } = law
        {
            self.covariance = vec![0.0; l * l];
            for i in 0..l {
                self.covariance[i * l + i] = initial_covariance;
            }
            self.gain = vec![0.0; l];
        }
        self.law = law;
        self
    }

    /// Evaluates eq. (22) literally from the stored columns every step instead of through the
    /// incremental window sums and the vector kernels. Results agree to rounding (a test checks
    /// 1e-12 on whole runs); this is the reference for the fast path, O(L² · window) per step.
    pub fn with_reference_arithmetic(mut self, on: bool) -> Self {
        self.reference_arithmetic = on;
        self
    }

    /// Number of weights L.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the critic has no weights.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// ŵ_c.
    pub fn weights(&self) -> &[Real] {
        &self.weights[..self.len]
    }

    /// Replaces ŵ_c (e.g. from a saved run).
    pub fn set_weights(&mut self, w: &[Real]) {
        self.weights[..self.len].copy_from_slice(w);
    }

    /// Columns currently in the window.
    pub fn window_len(&self) -> usize {
        self.count
    }

    /// Ĵ = ŵ_cᵀ φ.
    pub fn value(&self, phi: &[Real]) -> Real {
        dot(self.weights(), phi)
    }

    /// ∇Ĵ(x) = J_φ(x)ᵀ ŵ_c from the basis Jacobian (row-major L × n), into `out` (length n).
    pub fn gradient(&self, jacobian: &[Real], out: &mut [Real]) {
        let n = out.len();
        let w = self.weights();
        let whole = w.len() / 4 * 4;
        for (i, o) in out.iter_mut().enumerate() {
            // Four partial sums held in registers (not one running sum in `out`).
            let mut acc = [0.0; 4];
            for j in (0..whole).step_by(4) {
                for q in 0..4 {
                    acc[q] += jacobian[(j + q) * n + i] * w[j + q];
                }
            }
            for (q, j) in (whole..w.len()).enumerate() {
                acc[q] += jacobian[j * n + i] * w[j];
            }
            *o = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        }
    }

    /// The stored column of window slot `s` (length L).
    fn column(&self, s: usize) -> &[Real] {
        &self.columns[s * self.stride..s * self.stride + self.len]
    }

    /// Adds the column (Δφ, r) to the window, dropping the oldest when full.
    pub fn push(&mut self, delta_phi: &[Real], cost: Real) {
        let (l, p) = (self.len, self.stride);
        self.apply_pending();
        let slot = self.next;
        if self.count < self.capacity {
            self.count += 1;
        }
        // A slot not yet used holds zeros (column and cost): replacing it removes nothing.
        let old_cost = self.costs[slot];
        let old = &self.columns[slot * p..(slot + 1) * p];
        if !self.reference_arithmetic {
            for ((c, &d), &o) in self.cross.iter_mut().zip(delta_phi).zip(old) {
                *c += d * cost - o * old_cost;
            }
            self.outgoing.copy_from_slice(old);
            self.incoming[..l].copy_from_slice(&delta_phi[..l]);
            self.pending = true;
        }
        self.columns[slot * p..slot * p + l].copy_from_slice(&delta_phi[..l]);
        self.costs[slot] = cost;
        self.next = (self.next + 1) % self.capacity;
        self.pushes += 1;
        if !self.reference_arithmetic && self.pushes.is_multiple_of(Self::REFRESH) {
            self.recompute_sums();
        }
    }

    /// Applies a pending rank-two update of G on its own (when no weight update followed).
    fn apply_pending(&mut self) {
        if self.pending {
            kernels::rank_two_update(&mut self.gram, self.len, &self.incoming, &self.outgoing);
            self.pending = false;
        }
    }

    /// Empties the window (the weights stay).
    pub fn clear_window(&mut self) {
        self.pending = false;
        self.count = 0;
        self.next = 0;
        self.columns.fill(0.0);
        self.costs.fill(0.0);
        self.gram.fill(0.0);
        self.cross.fill(0.0);
    }

    /// G and b afresh from the stored columns, in place (no allocation: this runs in the loop).
    fn recompute_sums(&mut self) {
        let (l, p) = (self.len, self.stride);
        self.gram.fill(0.0);
        self.cross.fill(0.0);
        gram_from_columns(&self.columns[..self.count * p], (l, p), &mut self.gram, p);
        for (col, cost) in self
            .columns
            .chunks_exact(p)
            .zip(&self.costs)
            .take(self.count)
        {
            for (c, d) in self.cross.iter_mut().zip(col) {
                *c += d * cost;
            }
        }
        self.pending = false;
    }

    /// The window sums (G row-major L × L, b) as maintained incrementally by the fast path.
    pub fn window_sums(&self) -> (Vec<Real>, Vec<Real>) {
        let (l, p) = (self.len, self.stride);
        let mut current = self.gram.clone();
        if self.pending {
            kernels::rank_two_update(&mut current, l, &self.incoming, &self.outgoing);
        }
        let mut g = vec![0.0; l * l];
        for i in 0..l {
            g[i * l..(i + 1) * l].copy_from_slice(&current[i * p..i * p + l]);
        }
        (g, self.cross.clone())
    }

    /// The window sums (G, b) computed directly from the stored columns (for checks).
    pub fn window_sums_direct(&self) -> (Vec<Real>, Vec<Real>) {
        let mut copy = self.clone();
        copy.recompute_sums();
        copy.window_sums()
    }

    /// ‖G + I‖_F, the normalizer of eq. (22), with G formed from the stored columns.
    pub fn normalizer(&self) -> Real {
        let l = self.len;
        let mut s = 0.0;
        for i in 0..l {
            for j in 0..l {
                let mut g = if i == j { 1.0 } else { 0.0 };
                for slot in 0..self.count {
                    let col = self.column(slot);
                    g += col[i] * col[j];
                }
                s += g * g;
            }
        }
        s.sqrt()
    }

    /// The weight update on the current window: eq. (22) for [`CriticLaw::Gradient`], one
    /// recursive least-squares step on the newest column for [`CriticLaw::LeastSquares`].
    /// No-op on an empty window.
    pub fn update(&mut self) {
        if self.count == 0 {
            return;
        }
        if let CriticLaw::LeastSquares {
            forgetting,
            max_trace,
            ..
        } = self.law
        {
            self.least_squares_step(forgetting, max_trace);
            return;
        }
        let l = self.len;
        // scratch = ΔΦ E_Jᵀ = G ŵ + b.
        let norm = if self.reference_arithmetic {
            for s in 0..self.count {
                self.residuals[s] = dot_in_order(self.weights(), self.column(s)) + self.costs[s];
            }
            self.scratch.fill(0.0);
            for s in 0..self.count {
                let e = self.residuals[s];
                let col = &self.columns[s * self.stride..s * self.stride + l];
                for (y, c) in self.scratch.iter_mut().zip(col) {
                    *y += c * e;
                }
            }
            self.normalizer()
        } else {
            let columns = if self.pending {
                (&self.incoming[..], &self.outgoing[..])
            } else {
                (&self.zeros[..], &self.zeros[..])
            };
            let squares = kernels::window_pass(
                &mut self.gram,
                l,
                columns,
                &self.weights,
                &self.cross,
                &mut self.scratch,
            );
            self.pending = false;
            let mut diagonal = [0.0; 4];
            for i in 0..l {
                diagonal[i % 4] += self.gram[i * self.stride + i];
            }
            let trace = (diagonal[0] + diagonal[1]) + (diagonal[2] + diagonal[3]);
            // ‖G + I‖² = ‖G‖² + 2 tr G + L.
            (squares + 2.0 * trace + l as Real).sqrt()
        };
        let step = self.rate / norm;
        for (w, g) in self.weights.iter_mut().zip(&self.scratch) {
            *w -= step * g;
        }
    }

    fn least_squares_step(&mut self, forgetting: Real, max_trace: Real) {
        let l = self.len;
        let newest = (self.next + self.capacity - 1) % self.capacity;
        let col = &self.columns[newest * self.stride..newest * self.stride + l];
        let residual = dot(&self.weights[..l], col) + self.costs[newest];
        // k = P Δφ / (λ + Δφᵀ P Δφ);  ŵ ← ŵ − k e;  P ← (P − k Δφᵀ P) / λ.
        for i in 0..l {
            self.gain[i] = dot(&self.covariance[i * l..(i + 1) * l], col);
        }
        let denom = forgetting + dot(col, &self.gain);
        for g in &mut self.gain {
            *g /= denom;
        }
        for i in 0..l {
            self.weights[i] -= self.gain[i] * residual;
        }
        // P Δφ was gain · denom; P is symmetric so Δφᵀ P = (P Δφ)ᵀ.
        let mut trace = 0.0;
        for i in 0..l {
            for j in 0..l {
                let pd_j = self.gain[j] * denom;
                self.covariance[i * l + j] =
                    (self.covariance[i * l + j] - self.gain[i] * pd_j) / forgetting;
            }
            trace += self.covariance[i * l + i];
        }
        if trace > max_trace {
            let scale = max_trace / trace;
            for p in &mut self.covariance {
                *p *= scale;
            }
        }
    }

    /// RMS of the Bellman residual E_J over the window, column by column (O(L · window): exact
    /// even when the residual is far below the costs, where ŵᵀGŵ + 2ŵᵀb + c would cancel).
    pub fn residual_rms(&self) -> Real {
        self.residual_rms_with(self.weights())
    }

    /// RMS of the Bellman residual over the window for other weights (e.g. the initial ones:
    /// the ratio to [`Critic::residual_rms`] on the same data is what learning bought).
    pub fn residual_rms_with(&self, weights: &[Real]) -> Real {
        if self.count == 0 {
            return 0.0;
        }
        let sq: Real = (0..self.count)
            .map(|s| {
                let e = dot(weights, self.column(s)) + self.costs[s];
                e * e
            })
            .sum();
        (sq / self.count as Real).sqrt()
    }

    /// The excitation measure (docs/method.md §4), `λ_min(ΔΦΔΦᵀ) / ‖ΔΦΔΦᵀ + I‖_F`: learning is meaningful
    /// only while it is bounded away from 0. O(L³) (cyclic Jacobi in a preallocated buffer, no
    /// allocation): call it on a schedule, not every step.
    pub fn excitation(&mut self) -> Real {
        let (l, p) = (self.len, self.stride);
        if self.reference_arithmetic {
            // G formed from the stored columns.
            self.eigen_scratch.fill(0.0);
            gram_from_columns(
                &self.columns[..self.count * p],
                (l, p),
                &mut self.eigen_scratch,
                l,
            );
        } else {
            self.apply_pending();
            for i in 0..l {
                self.eigen_scratch[i * l..(i + 1) * l]
                    .copy_from_slice(&self.gram[i * p..i * p + l]);
            }
        }
        let g = &self.eigen_scratch;
        let frobenius = (0..l)
            .flat_map(|i| (0..l).map(move |j| (i, j)))
            .map(|(i, j)| {
                let e = g[i * l + j] + if i == j { 1.0 } else { 0.0 };
                e * e
            })
            .sum::<Real>()
            .sqrt();
        let lambda_min = symmetric_min_eigenvalue(&mut self.eigen_scratch, l);
        lambda_min.max(0.0) / frobenius
    }

    /// ‖ŵ_c‖.
    pub fn norm(&self) -> Real {
        sum_of_squares(self.weights()).sqrt()
    }
}

/// The smallest eigenvalue of the symmetric `l × l` matrix `a` (row-major, overwritten), by
/// cyclic Jacobi rotations until the off-diagonal mass is below 1e-14 of the total.
fn symmetric_min_eigenvalue(a: &mut [Real], l: usize) -> Real {
    super::jacobi_diagonalize(a, l, 1e-28, None);
    (0..l).map(|i| a[i * l + i]).fold(Real::INFINITY, Real::min)
}

/// `out += Σ_s Δφ_s Δφ_sᵀ` over the stored columns (each `p` long, the first `l` entries
/// used), into the row-major `out` of row stride `stride`.
fn gram_from_columns(columns: &[Real], (l, p): (usize, usize), out: &mut [Real], stride: usize) {
    for col in columns.chunks_exact(p) {
        for i in 0..l {
            for j in 0..l {
                out[i * stride + j] += col[i] * col[j];
            }
        }
    }
}

/// Σ a_i b_i, term by term in order (the literal sum of the reference path).
fn dot_in_order(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod least_squares_tests;
#[cfg(test)]
mod tests;
