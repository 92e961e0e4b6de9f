//! The disturbance observer of the WMR controllers: what the nominal model misses in the
//! one-step increment (a bias and the lug ripple on the measured lug phases), learned online
//! by a Kalman filter on the weights, and its preview at the lug phase D steps ahead, for the
//! feedforward. The ADP servo holds one as its identifier and resistance networks
//! (docs/servo.md §6, eq. (S8), (S8a), (S11)); the `-dob` baselines (`pid`, `smith-pi`, `lqi`
//! with `[controller.disturbance_observer]`) hold the same one with the same settings, so that a
//! comparison can give every controller the same disturbance knowledge.
//!
//! Per state channel c (v, ω) the one-step model residual of step k − 1 (lagged: ξ(k) is the
//! newest measurement),
//!
//! ```text
//! w_c(k−1) = ξ_c(k) − ξ_c(k−1) − T f̂_c(ξ(k−1), ξ(k−1−T̂1)) − (g sat τ(k−1−T̂2))_c        (S8)
//! w_c ≈ h(k−1)ᵀ θ_c,   h = [ 1 ;  cos(jNϑ_i), sin(jNϑ_i) (j = 1..H, i = 1, 2) ;  extras ]
//! ```
//!
//! or, with the wheel-angle Fourier basis (`ripple_basis = "wheel-fourier"`: not told N), the
//! ripple block `cos(mϑ_i), sin(mϑ_i)` for every order m of the declared set
//! ∪_{j=1..J} j·{m_min, …, m_max}: a ripple of any lug count N in [m_min, m_max] and its
//! harmonics up to the J-th is periodic in ϑ_i with period 2π/N, so it lies in that span and
//! the same filter learns it without knowing which N it is.
//!
//! updates the filter of θ_c ([`WeightFilter`]); the measurement variance of the update carries
//! the spread the unknown input delay puts in the residual, eq. (S8a). The preview is
//! `ŵ(k+D|k) = h(ϑ̂(k+D))ᵀ θ` with the encoder-rate extrapolation `ϑ̂(k+D) = 2ϑ(k) − ϑ(k−D)`,
//! and a controller that subtracts `g⁻¹ ŵ(k+D|k)` from its command cancels the bias and the
//! ripple with preview. Model knowledge: the nominal model (f̂, g), the lug count N and the
//! lug-phase measurements (the wheel encoders), the input-delay estimate.
//!
//! The step allocates nothing: the histories are [`DelayLine`]s sized at build.

mod config;
mod filter;
mod observed;
#[cfg(test)]
mod tests;

pub use config::*;
pub use observed::*;

use crate::Real;
use crate::config::{NoSettings, Rule};
use crate::control::servo::design::NominalWmr;
use crate::control::{Controller, ControllerReport, Observation, Weights};
use crate::delay::DelayLine;
use crate::error::ConfigError;
pub use filter::{
    MAX_FEATURES, MAX_RIPPLE_ORDERS, WeightFilter, floor_for_gain, fourier_features,
    random_walk_gain, ripple_features,
};

/// The names of the lug-phase measurements the observer reads (the WMR declares them).
pub const LUG_PHASES: [&str; 2] = ["lug_phase_1_rad", "lug_phase_2_rad"];

/// The optional identifier terms beyond the bias (the servo's; the baselines use none).
#[derive(Debug, Clone, Copy, Default)]
pub struct ExtraTerms {
    /// The bias weight (false: the identifier network is off).
    pub bias: bool,
    /// The linear terms ξ − ξ_op, with their prior and drift standard deviations.
    pub linear: Option<(Real, Real)>,
    /// The relative input-gain error, with its prior and drift standard deviations (its
    /// regressor per channel is passed to [`DisturbanceObserver::observe`]).
    pub gain: Option<(Real, Real)>,
    /// The ripple block (false: the resistance network is off).
    pub ripple: bool,
}

/// Where the blocks of the regressor sit: the identifier network (bias, linear terms, gain
/// error) first, then the resistance network (the ripple).
#[derive(Debug, Clone, Copy)]
pub struct Layout {
    /// Index of the bias.
    pub bias: Option<usize>,
    /// First index of the two linear terms.
    pub linear: Option<usize>,
    /// Index of the gain error.
    pub gain: Option<usize>,
    /// The ripple's range.
    pub ripple: Option<(usize, usize)>,
    /// All features.
    pub len: usize,
}

impl Layout {
    /// The identifier network's weights: θ[..start of the ripple].
    pub fn identifier_len(&self) -> usize {
        self.ripple.map_or(self.len, |(lo, _)| lo)
    }
}

/// The ripple block's features at a lug phase: the lug model's harmonics of Nϑ, or the
/// Fourier orders of ϑ (fixed at build; nothing allocated per step).
#[derive(Debug, Clone, Copy)]
enum RippleRegressor {
    /// cos(jNϑ_i), sin(jNϑ_i), j = 1 … harmonics.
    LugModel { lug_count: Real, harmonics: usize },
    /// cos(mϑ_i), sin(mϑ_i), m = orders[..count].
    WheelFourier {
        orders: [u32; MAX_RIPPLE_ORDERS],
        count: usize,
    },
}

impl RippleRegressor {
    fn of(config: &ObserverConfig) -> Self {
        match &config.ripple_basis {
            RippleBasis::LugModel(_) => RippleRegressor::LugModel {
                lug_count: Real::from(config.lug_count),
                harmonics: config.ripple_harmonics,
            },
            RippleBasis::WheelFourier(b) => {
                let (orders, n) = b.orders();
                RippleRegressor::WheelFourier {
                    orders,
                    count: n.min(MAX_RIPPLE_ORDERS),
                }
            }
        }
    }

    /// Features: 4 per harmonic or order (2 sides × cos, sin).
    fn len(&self) -> usize {
        match self {
            RippleRegressor::LugModel { harmonics, .. } => 4 * harmonics,
            RippleRegressor::WheelFourier { count, .. } => 4 * count,
        }
    }

    fn write(&self, phase: [Real; 2], out: &mut [Real]) {
        match self {
            RippleRegressor::LugModel {
                lug_count,
                harmonics,
            } => ripple_features(phase, *lug_count, *harmonics, out),
            RippleRegressor::WheelFourier { orders, count } => {
                fourier_features(phase, &orders[..*count], out)
            }
        }
    }
}

/// The observer: settings, the two filters and the histories it needs.
#[derive(Debug, Clone)]
pub struct DisturbanceObserver {
    /// The regressor's layout.
    pub layout: Layout,
    /// One filter of the weights per channel.
    pub filters: [WeightFilter; 2],
    model: NominalWmr,
    d: usize,
    t1: usize,
    delay_uncertainty: usize,
    holdoff: usize,
    ripple: RippleRegressor,
    ripple_preview: bool,
    operating_point: [Real; 2],
    /// Positions of ϑ_1, ϑ_2 in the observation's measurements (None: the plant has none).
    phases: Option<[usize; 2]>,
    xi_hist: DelayLine,
    tau_applied: DelayLine,
    phase_hist: DelayLine,
    have_prev: bool,
    x_prev: [Real; 2],
    drift_prev: [Real; 2],
    h_prev: [Real; MAX_FEATURES],
    since_saturation: usize,
    /// The updated estimate of the residual w(k−1).
    w_now: [Real; 2],
    learn_updates: usize,
}

impl DisturbanceObserver {
    /// The observer of `config` on the nominal `model`, with the regressor blocks `terms`,
    /// the linear terms about `operating_point`, the lug phases at `phases` in the
    /// measurements.
    pub fn new(
        config: &ObserverConfig,
        terms: ExtraTerms,
        model: NominalWmr,
        operating_point: [Real; 2],
        phases: Option<[usize; 2]>,
    ) -> Self {
        let ripple_regressor = RippleRegressor::of(config);
        let ripple_len = ripple_regressor.len();
        let mut len = 0;
        let mut take = |on: bool, n: usize| {
            on.then(|| {
                len += n;
                len - n
            })
        };
        let bias = take(terms.bias, 1);
        let linear = take(terms.bias && terms.linear.is_some(), 2);
        let gain = take(terms.bias && terms.gain.is_some(), 1);
        let ripple =
            take(terms.ripple && ripple_len > 0, ripple_len).map(|lo| (lo, lo + ripple_len));
        let layout = Layout {
            bias,
            linear,
            gain,
            ripple,
            len,
        };
        let d = config.input_delay_estimate;
        let delta = config.delay_uncertainty();
        let filters = filters(config, &terms, &layout);
        let mut h_prev = [0.0; MAX_FEATURES];
        if let Some(b) = layout.bias {
            h_prev[b] = 1.0;
        }
        DisturbanceObserver {
            layout,
            filters,
            model,
            d,
            t1: config.state_delay_estimate,
            delay_uncertainty: delta,
            holdoff: config.holdoff(),
            ripple: ripple_regressor,
            ripple_preview: config.ripple_preview,
            operating_point,
            phases,
            xi_hist: DelayLine::new(2, config.state_delay_estimate, &[0.0; 2]),
            tau_applied: DelayLine::new(2, d + 1 + delta, &[0.0; 2]),
            phase_hist: DelayLine::new(2, d, &[0.0; 2]),
            have_prev: false,
            x_prev: [0.0; 2],
            drift_prev: [0.0; 2],
            h_prev,
            since_saturation: 0,
            w_now: [0.0; 2],
            learn_updates: 0,
        }
    }

    /// The positions of the lug phases in `measurement_names`; an error naming `key` when the
    /// observer needs them (`needed`) and the plant declares none.
    pub fn phase_indices(
        measurement_names: &[String],
        needed: bool,
        key: &str,
    ) -> Result<Option<[usize; 2]>, ConfigError> {
        let find = |name: &str| measurement_names.iter().position(|m| m == name);
        match (find(LUG_PHASES[0]), find(LUG_PHASES[1])) {
            (Some(a), Some(b)) => Ok(Some([a, b])),
            _ if needed => Err(ConfigError::invalid(
                key,
                "true",
                format!(
                    "a plant that declares the measurements {} and {} (the resistance network's lug phases)",
                    LUG_PHASES[0], LUG_PHASES[1]
                ),
            )),
            _ => Ok(None),
        }
    }

    /// ϑ_1, ϑ_2 of the observation (zeros if the plant declares none).
    pub fn phase_of(&self, obs: &Observation<'_>) -> [Real; 2] {
        match self.phases {
            Some([a, b]) => [obs.measurements[a], obs.measurements[b]],
            None => [0.0; 2],
        }
    }

    /// The regressor at lug phase `phase` and state `xi` (the gain slot zero).
    pub fn regressor(&self, phase: [Real; 2], xi: [Real; 2], out: &mut [Real; MAX_FEATURES]) {
        if let Some(b) = self.layout.bias {
            out[b] = 1.0;
        }
        if let Some((lo, hi)) = self.layout.ripple {
            self.ripple.write(phase, &mut out[lo..hi]);
        }
        if let Some(l) = self.layout.linear {
            out[l] = xi[0] - self.operating_point[0];
            out[l + 1] = xi[1] - self.operating_point[1];
        }
        if let Some(gi) = self.layout.gain {
            out[gi] = 0.0;
        }
    }

    /// An excitation reset: the histories restart from the next state.
    pub fn start_episode(&mut self) {
        self.have_prev = false;
    }

    /// Whether the previous step was recorded (the residual of k − 1 exists).
    pub fn has_previous(&self) -> bool {
        self.have_prev
    }

    /// Steps since the last saturated command.
    pub fn since_saturation(&self) -> usize {
        self.since_saturation
    }

    /// Learning updates so far (the innovation statistics' sample count).
    pub fn learn_updates(&self) -> usize {
        self.learn_updates
    }

    /// The updated estimate of the residual w(k−1), per channel.
    pub fn residual_estimate(&self) -> [Real; 2] {
        self.w_now
    }

    /// The command applied D samples ago, as recorded.
    pub fn applied(&self, back: usize) -> [Real; 2] {
        self.tau_applied.delayed_array::<2>(back)
    }

    /// ϑ(k − 1 − back) as recorded.
    pub fn phase_back(&self, back: usize) -> [Real; 2] {
        self.phase_hist.delayed_array::<2>(back)
    }

    /// The measured state ξ(k − back) (back ≥ 1 after [`Self::record`] of step k − 1).
    pub fn state_back(&self, back: usize) -> [Real; 2] {
        self.xi_hist.delayed_array::<2>(back)
    }

    /// Step 1 of a control step at ξ(k) = `x`, ϑ(k) = `phase`: the filters learn from the
    /// residual of k − 1, eq. (S8), (S8a). `gain_regressor` is the gain block's regressor per
    /// channel (the servo's; None without the block). Returns whether the weights learned.
    pub fn observe(
        &mut self,
        x: [Real; 2],
        phase: [Real; 2],
        gain_regressor: Option<[Real; 2]>,
    ) -> bool {
        if !self.have_prev {
            self.xi_hist.fill(&x);
            self.phase_hist.fill(&phase);
            return false;
        }
        if self.layout.len == 0 {
            return false;
        }
        let applied = self.tau_applied.delayed_array::<2>(self.d);
        let g_tau = self.model.g_times(applied);
        let spread = self.delay_spread(g_tau);
        let learn = self.since_saturation > self.holdoff;
        let dt = self.model.dt_s;
        let mut h = self.h_prev;
        for c in 0..2 {
            if let (Some(gi), Some(gu)) = (self.layout.gain, gain_regressor) {
                h[gi] = gu[c];
            }
            let w = x[c] - self.x_prev[c] - dt * self.drift_prev[c] - g_tau[c];
            self.filters[c].update(&h, w, learn, spread[c] * spread[c]);
            self.w_now[c] = self.filters[c].predict(&h);
        }
        if learn {
            self.learn_updates += 1;
        }
        learn
    }

    /// The residual's spread from the unknown input delay, eq. (S8a): per channel
    /// max over |j| ≤ δ of |(g τ(k−1−D−j))_c − (g τ(k−1−D))_c|, the commands from the register.
    /// Zero while the commands in that window are equal (a settled loop), large in a transient.
    fn delay_spread(&self, g_tau: [Real; 2]) -> [Real; 2] {
        let (d, delta) = (self.d, self.delay_uncertainty);
        let mut out = [0.0; 2];
        for j in d.saturating_sub(delta)..=d + delta {
            let g = self.model.g_times(self.tau_applied.delayed_array::<2>(j));
            for c in 0..2 {
                out[c] = Real::max(out[c], (g[c] - g_tau[c]).abs());
            }
        }
        out
    }

    /// ŵ(k+D|k): the residual the command sent now will meet, at the lug phase extrapolated by
    /// the encoder rate, ϑ̂(k+D) = 2ϑ(k) − ϑ(k−D) (exact for ϑ = kT; ϑ(k) itself without the
    /// preview), and the state `xi` (for the linear terms), eq. (S11).
    pub fn preview(&self, phase: [Real; 2], xi: [Real; 2]) -> [Real; 2] {
        if self.layout.len == 0 {
            return [0.0; 2];
        }
        let d = self.d;
        let phase_ff = if self.ripple_preview && d > 0 {
            // ϑ(k) + D (ϑ(k) − ϑ(k−D)) / D; the ring holds ϑ(k−1) …, so ϑ(k−D) is get(D−1).
            let old = self.phase_hist.delayed_array::<2>(d.max(1) - 1);
            [2.0 * phase[0] - old[0], 2.0 * phase[1] - old[1]]
        } else {
            phase
        };
        let mut h = [0.0; MAX_FEATURES];
        self.regressor(phase_ff, xi, &mut h);
        [self.filters[0].predict(&h), self.filters[1].predict(&h)]
    }

    /// The last step of a control step: the command the plant gets (`applied`, saturated),
    /// whether it saturated, and the step's measurements, for the next residual.
    pub fn record(&mut self, applied: [Real; 2], saturated: bool, phase: [Real; 2], x: [Real; 2]) {
        if saturated {
            self.since_saturation = 0;
        } else {
            self.since_saturation = self.since_saturation.saturating_add(1);
        }
        self.tau_applied.push(&applied);
        self.phase_hist.push(&phase);
        self.xi_hist.push(&x);
        self.drift_prev = self
            .model
            .drift(x, self.xi_hist.delayed_array::<2>(self.t1));
        let mut h = self.h_prev;
        self.regressor(phase, x, &mut h);
        self.h_prev = h;
        self.x_prev = x;
        self.have_prev = true;
    }

    /// The bias weights [v, ω] (zero without the bias).
    pub fn bias(&self) -> [Real; 2] {
        match self.layout.bias {
            Some(b) => [self.filters[0].theta[b], self.filters[1].theta[b]],
            None => [0.0; 2],
        }
    }

    /// The identified relative input-gain errors δ = [δ_v, δ_ω] (zero without the block).
    pub fn gain_errors(&self) -> [Real; 2] {
        match self.layout.gain {
            Some(gi) => [self.filters[0].theta[gi], self.filters[1].theta[gi]],
            None => [0.0; 2],
        }
    }

    /// The orders of the wheel-angle Fourier basis (None: the lug model).
    pub fn fourier_orders(&self) -> Option<&[u32]> {
        match &self.ripple {
            RippleRegressor::WheelFourier { orders, count } => Some(&orders[..*count]),
            RippleRegressor::LugModel { .. } => None,
        }
    }

    /// The nominal model the observer predicts with.
    pub fn model(&self) -> &NominalWmr {
        &self.model
    }
}

/// One Kalman filter of the weights per channel (docs/servo.md §6).
fn filters(config: &ObserverConfig, terms: &ExtraTerms, layout: &Layout) -> [WeightFilter; 2] {
    let d = config.input_delay_estimate;
    let k_max = if d > 0 {
        (config.bias_gain_delay_product / d as Real).min(0.5)
    } else {
        0.5
    };
    [0, 1].map(|c| {
        let mut prior = [0.0; MAX_FEATURES];
        let mut drift = [0.0; MAX_FEATURES];
        if let Some(b) = layout.bias {
            prior[b] = config.bias_prior_std;
            drift[b] = config.bias_drift_std[c];
        }
        if let Some((lo, hi)) = layout.ripple {
            for i in lo..hi {
                prior[i] = config.ripple_prior_std;
                drift[i] = config.ripple_drift_std;
            }
        }
        if let (Some(l), Some((p, q))) = (layout.linear, terms.linear) {
            for i in l..l + 2 {
                prior[i] = p;
                drift[i] = q;
            }
        }
        if let (Some(gi), Some((p, q))) = (layout.gain, terms.gain) {
            prior[gi] = p;
            drift[gi] = q;
        }
        let q_b = config.bias_drift_std[c].powi(2).max(1e-30);
        let floor = floor_for_gain(q_b, k_max);
        let f = WeightFilter::new(layout.len, &prior, &drift, floor, config.noise_smoothing)
            .with_calibration(config.identifier_calibration_steps);
        match layout.bias {
            Some(b) => f.with_jumps(b, config.bias_jump_sigmas),
            None => f,
        }
    })
}
