//! The disturbance observer's filter (the servo's identifier and resistance networks): what
//! the nominal model misses in the one-step increment, learned online by a Kalman filter on
//! the weights.
//!
//! Per state channel c (v, ω) the one-step model residual of step k,
//!
//! ```text
//! w_c(k) = ξ_c(k+1) − ξ_c(k) − T f̂_c(ξ(k), ξ(k − T̂1)) − (g τ_app(k))_c,   τ_app(k) = sat τ(k − T̂2),
//! ```
//!
//! is modelled as `w_c(k) = h(k)ᵀ θ_c + ν`, with the regressor
//!
//! ```text
//! h(k) = [ 1 ;  cos(jN ϑ_i(k)), sin(jN ϑ_i(k))  (j = 1..H, i = 1, 2) ;  ξ(k) − ξ_op ]
//!          bias   resistance network: the lug ripple            optional linear terms
//! ```
//!
//! where ϑ_i are the measured lug phases (the wheel encoders) and N the lug count; or, with
//! the wheel-angle Fourier basis (not told N), `cos(m ϑ_i), sin(m ϑ_i)` for every order m of
//! a declared set ([`fourier_features`]). The weights
//! follow a random walk (`θ(k+1) = θ(k) + η`, `Cov η = diag(q)`): the bias drifts fastest (it is
//! the identifier's disturbance estimate: slopes, soil, model error), the ripple and linear
//! weights slowly (their memory is seconds). The measurement variance is estimated from the
//! innovations (floored so that the bias gain never exceeds its cap `k_max`), and innovations
//! beyond 4 standard deviations are clipped (a Huber-type guard against the transients of a
//! delay mismatch). The filter is the exact least-squares estimator of this model; it is the
//! paper's identifier (61)–(65) with a Kalman gain in place of the fixed rate α_d.

use crate::Real;

/// Most ripple orders a regressor holds (the wheel-angle Fourier basis's order set; the lug
/// model's H ≤ 3 harmonics are 3 orders).
pub const MAX_RIPPLE_ORDERS: usize = 32;

/// Largest regressor supported: 1 bias + 4 per ripple order (2 sides × cos, sin) + 2 linear
/// terms + 1 gain error (+ 1 spare).
pub const MAX_FEATURES: usize = 1 + 4 * MAX_RIPPLE_ORDERS + 4;

/// One channel's filter.
#[derive(Debug, Clone)]
pub struct WeightFilter {
    /// θ_c.
    pub theta: [Real; MAX_FEATURES],
    /// Cov(θ_c), row-major len × len (allocated at build, never in the step).
    cov: Vec<Real>,
    /// Random-walk variance per weight.
    drift: [Real; MAX_FEATURES],
    /// The prior covariance diagonal (for resets and warm starts).
    prior: [Real; MAX_FEATURES],
    /// Estimated measurement variance R_y and its floor.
    pub noise_var: Real,
    noise_floor: Real,
    /// Smoothing of the innovation-based R_y estimate.
    noise_smoothing: Real,
    len: usize,
    ph: [Real; MAX_FEATURES],
    /// The last innovation (for diagnostics).
    pub last_innovation: Real,
    /// Index of the weight that may jump (the bias) and the jump test's threshold in standard
    /// deviations (0: no jumps).
    jump: Option<(usize, Real)>,
    /// Jumps detected.
    pub jumps: usize,
    last_prev: Real,
    excess_var: Real,
    /// Learning updates so far (the variance estimate averages 1/n until 1/n < smoothing).
    updates: usize,
    /// Innovation autocovariances at lags 0 and 1 (running means, then exponential).
    pub c0: Real,
    /// Lag-1 autocovariance: −σ_n² for white measurement noise on the increments.
    pub c1: Real,
    /// Updates spent estimating the statistics before the weights learn.
    calibration: usize,
}

impl WeightFilter {
    /// A filter over `len` features with prior standard deviations `prior_std`, random-walk
    /// standard deviations `drift_std` (per step), measurement-noise floor `noise_floor_var`.
    pub fn new(
        len: usize,
        prior_std: &[Real],
        drift_std: &[Real],
        noise_floor_var: Real,
        noise_smoothing: Real,
    ) -> Self {
        assert!(len <= MAX_FEATURES);
        let mut f = WeightFilter {
            theta: [0.0; MAX_FEATURES],
            cov: vec![0.0; len * len],
            drift: [0.0; MAX_FEATURES],
            prior: [0.0; MAX_FEATURES],
            noise_var: noise_floor_var,
            noise_floor: noise_floor_var,
            noise_smoothing,
            len,
            ph: [0.0; MAX_FEATURES],
            last_innovation: 0.0,
            jump: None,
            jumps: 0,
            last_prev: 0.0,
            excess_var: 0.0,
            updates: 0,
            c0: 0.0,
            c1: 0.0,
            calibration: 0,
        };
        for i in 0..len {
            f.prior[i] = prior_std[i] * prior_std[i];
            f.drift[i] = drift_std[i] * drift_std[i];
            f.cov[i * len + i] = f.prior[i];
        }
        f
    }

    /// Lets weight `index` jump: an innovation beyond `threshold` standard deviations is a
    /// jump of that weight, whose variance grows by the innovation's excess energy ν² − S
    /// (a random walk with occasional jumps: steps of the disturbance go into the bias instead
    /// of leaking into the slow weights).
    /// A threshold below one standard deviation is not a jump test (the excess ν² − S would
    /// be negative and shrink the variance): only `threshold ≥ 1` switches it on.
    pub fn with_jumps(mut self, index: usize, threshold: Real) -> Self {
        if threshold >= 1.0 {
            self.jump = Some((index, threshold));
        }
        self
    }

    /// The first `n` learning steps only estimate the innovation statistics (the weights stay
    /// at their prior), so that the measurement variance is known before the weights move.
    pub fn with_calibration(mut self, n: usize) -> Self {
        self.calibration = n;
        self
    }

    /// Number of features.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the filter has no features.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// hᵀθ.
    pub fn predict(&self, h: &[Real]) -> Real {
        (0..self.len).map(|i| h[i] * self.theta[i]).sum()
    }

    /// hᵀθ over the features in `range` only.
    pub fn predict_part(&self, h: &[Real], range: std::ops::Range<usize>) -> Real {
        range.map(|i| h[i] * self.theta[i]).sum()
    }

    /// One Kalman step with regressor h and measurement y whose variance has, beside the
    /// estimated noise, the known part `extra_var` (the spread the unknown delay puts in the
    /// residual, docs/servo.md §6); `learn` = false only propagates the covariance's random
    /// walk (no information).
    pub fn update(&mut self, h: &[Real], y: Real, learn: bool, extra_var: Real) {
        let l = self.len;
        let stride = l;
        for i in 0..l {
            self.cov[i * stride + i] += self.drift[i];
        }
        if !learn {
            return;
        }
        // Ph and hᵀPh.
        let mut hph = self.covariance_times(h);
        let mut innovation = y - self.predict(h);
        self.last_innovation = innovation;
        if let Some((b, th)) = self.jump {
            let s0 = hph + self.noise_var;
            if innovation * innovation > th * th * s0 && h[b] != 0.0 {
                // Inflate Var(bias) by the excess, recompute Ph and hᵀPh.
                let extra = (innovation * innovation - s0) / (h[b] * h[b]);
                self.cov[b * stride + b] += extra;
                hph = self.covariance_times(h);
                self.jumps += 1;
                innovation = y - self.predict(h);
            }
        }
        // Measurement variance by covariance matching, floored: E[ν²] = hᵀPh + R_y, and white
        // noise n on the measured state makes the increments' residuals anticorrelated,
        // E[ν(k) ν(k−1)] = −σ_n² with R_y ≥ 2σ_n², an estimate that does not depend on P.
        // Running means (weight 1/n) until 1/n falls below the smoothing, then exponential.
        self.updates += 1;
        let weight = (1.0 / self.updates as Real).max(self.noise_smoothing);
        if self.updates > 1 {
            self.c1 += weight * (innovation * self.last_prev - self.c1);
        }
        self.c0 += weight * (innovation * innovation - self.c0);
        self.last_prev = innovation;
        let excess = innovation * innovation - hph - extra_var;
        self.excess_var += weight * (excess - self.excess_var);
        self.noise_var = self.excess_var.max(-2.0 * self.c1).max(self.noise_floor);
        if self.updates <= self.calibration {
            return;
        }
        let s = hph + self.noise_var + extra_var;
        if !(s.is_finite() && s > 0.0 && innovation.is_finite()) {
            // The covariance lost its meaning (overflow, or rounding made hᵀPh + R ≤ 0):
            // this step carries no information the filter can use. Skipped, the weights
            // stay as they are (and `clamp` never sees a NaN bound).
            return;
        }
        let bound = 4.0 * s.sqrt();
        let nu = innovation.clamp(-bound, bound);
        let inv = 1.0 / s;
        for i in 0..l {
            self.theta[i] += self.ph[i] * inv * nu;
        }
        // P ← P − (Ph)(Ph)ᵀ / s, row by row. It stays exactly symmetric: P is symmetric on
        // entry (it starts diagonal, and the drift and the jumps add to the diagonal only), and
        // entry (j, i) computes P_ji − (p_j p_i) / s with P_ji = P_ij and p_j p_i = p_i p_j
        // bit for bit (a product of two doubles does not depend on their order).
        let ph = &self.ph[..l];
        for (i, row) in self.cov.chunks_exact_mut(stride.max(1)).enumerate() {
            let p_i = ph[i];
            for (c, p_j) in row.iter_mut().zip(ph) {
                *c -= p_i * p_j * inv;
            }
        }
    }

    /// Writes Ph into `self.ph` and returns hᵀPh. Each (Ph)_i sums P_ij h_j in the order
    /// j = 0, 1, …, taken from row j of P (P is symmetric, so column i is row i): the sums
    /// run side by side over i, and each rounds exactly as the row-by-row dot product would.
    fn covariance_times(&mut self, h: &[Real]) -> Real {
        let l = self.len;
        let ph = &mut self.ph[..l];
        ph.fill(0.0);
        for (j, row) in self.cov.chunks_exact(l.max(1)).enumerate() {
            let h_j = h[j];
            for (p, c) in ph.iter_mut().zip(row) {
                *p += c * h_j;
            }
        }
        let mut hph = 0.0;
        for i in 0..l {
            hph += h[i] * ph[i];
        }
        hph
    }

    /// Replaces θ (a warm start); the covariance restarts from the prior.
    pub fn set_weights(&mut self, w: &[Real]) {
        self.theta[..self.len].copy_from_slice(&w[..self.len]);
    }

    /// θ.
    pub fn weights(&self) -> &[Real] {
        &self.theta[..self.len]
    }

    /// Cov(θ)_ii.
    pub fn variance(&self, i: usize) -> Real {
        self.cov[i * self.len + i]
    }
}

/// Steady-state Kalman gain k of a scalar random walk observed in white noise, from q/R:
/// `k² / (1 − k) = q / R`.
pub fn random_walk_gain(q_over_r: Real) -> Real {
    let x = q_over_r;
    0.5 * (-x + (x * x + 4.0 * x).sqrt())
}

/// The measurement-variance floor R that caps the steady-state bias gain at `k_max` for a
/// bias drift variance `q`: `R = q (1 − k) / k²`.
pub fn floor_for_gain(q: Real, k_max: Real) -> Real {
    q * (1.0 - k_max) / (k_max * k_max)
}

/// Writes the ripple features `cos(jN ϑ_i), sin(jN ϑ_i)`, j = 1..H, i = 1, 2, into `out`
/// (4H values: side 1 harmonic 1 cos, sin, side 2 harmonic 1 cos, sin, then harmonic 2 …).
pub fn ripple_features(phase: [Real; 2], lug_count: Real, harmonics: usize, out: &mut [Real]) {
    for side in 0..2 {
        let (s1, c1) = (lug_count * phase[side]).sin_cos();
        let (mut s, mut c) = (s1, c1);
        for j in 0..harmonics {
            out[4 * j + 2 * side] = c;
            out[4 * j + 2 * side + 1] = s;
            // angle addition: (j+1)x from jx and x
            let (cn, sn) = (c * c1 - s * s1, s * c1 + c * s1);
            c = cn;
            s = sn;
        }
    }
}

/// Writes the wheel-angle Fourier features `cos(m ϑ_i), sin(m ϑ_i)` for every order m of
/// `orders` (ascending, each ≥ 1), i = 1, 2, into `out` (4 per order, in the layout of
/// [`ripple_features`]: order q side 1 cos, sin, side 2 cos, sin). The multiples m ϑ come
/// from one `sin_cos` per side by angle addition (rounding grows by about one ulp per order:
/// below 1e-13 at order 60, far below any ripple the filter resolves).
pub fn fourier_features(phase: [Real; 2], orders: &[u32], out: &mut [Real]) {
    for side in 0..2 {
        let (s1, c1) = phase[side].sin_cos();
        let (mut s, mut c) = (s1, c1);
        let mut m = 1;
        for (q, &order) in orders.iter().enumerate() {
            while m < order {
                let (cn, sn) = (c * c1 - s * s1, s * c1 + c * s1);
                c = cn;
                s = sn;
                m += 1;
            }
            out[4 * q + 2 * side] = c;
            out[4 * q + 2 * side + 1] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_and_floor_are_inverse() {
        let q = 1e-12;
        let r = floor_for_gain(q, 0.1);
        assert!((random_walk_gain(q / r) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn fourier_features_are_the_cosines_and_sines_of_each_order() {
        // Each feature against a direct sin_cos of m ϑ: angle addition rounds by about one ulp
        // per order, so at m ≤ 40 and |ϑ| ≤ 300 rad (m ϑ ≤ 1.2e4 rad, whose own rounding is
        // 1.2e4 · 2.2e-16 ≈ 3e-12) the two agree to 1e-11.
        let orders = [10, 11, 17, 20, 22, 40];
        let mut out = [0.0; 24];
        for phase in [[0.0, 0.2], [1.3, -2.7], [123.4, 299.9]] {
            fourier_features(phase, &orders, &mut out);
            for (q, &m) in orders.iter().enumerate() {
                for side in 0..2 {
                    let (s, c) = (Real::from(m) * phase[side]).sin_cos();
                    assert!(
                        (out[4 * q + 2 * side] - c).abs() < 1e-11,
                        "cos {m} {phase:?}"
                    );
                    assert!(
                        (out[4 * q + 2 * side + 1] - s).abs() < 1e-11,
                        "sin {m} {phase:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_filter_learns_a_bias_and_a_ripple() {
        let mut f = WeightFilter::new(5, &[1e-3; 5], &[1e-7, 1e-9, 1e-9, 1e-9, 1e-9], 1e-12, 1e-3);
        let mut h = [0.0; 5];
        h[0] = 1.0;
        for k in 0..20000 {
            let t = k as Real * 0.001;
            ripple_features([t, t + 0.3], 15.0, 1, &mut h[1..]);
            let y = 2e-4 + 5e-4 * (15.0 * t - 0.4).cos();
            f.update(&h, y, true, 0.0);
        }
        // The two sides' features differ (phase offset 0.3 · 15), so the total is identifiable.
        let mut worst: Real = 0.0;
        for k in 0..100 {
            let t = 20.0 + k as Real * 0.0037;
            ripple_features([t, t + 0.3], 15.0, 1, &mut h[1..]);
            let y = 2e-4 + 5e-4 * (15.0 * t - 0.4).cos();
            worst = worst.max((f.predict(&h) - y).abs());
        }
        assert!(worst < 1e-7, "{worst}");
    }
}
