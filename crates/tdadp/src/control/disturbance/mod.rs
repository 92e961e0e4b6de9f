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
//! The step allocates nothing: the histories are fixed rings sized at build.

mod filter;

use crate::Real;
use crate::config::NoSettings;
use crate::config::{count, non_negative, positive};
use crate::control::servo::design::NominalWmr;
use crate::control::{Controller, ControllerReport, Observation, Weights};
use crate::error::ConfigError;
pub use filter::{
    MAX_FEATURES, MAX_RIPPLE_ORDERS, WeightFilter, floor_for_gain, fourier_features,
    random_walk_gain, ripple_features,
};
use serde::{Deserialize, Serialize};

/// The names of the lug-phase measurements the observer reads (the WMR declares them).
pub const LUG_PHASES: [&str; 2] = ["lug_phase_1_rad", "lug_phase_2_rad"];

/// A fixed-capacity ring of 2-vectors: `get(d)` is the value pushed d pushes ago.
#[derive(Debug, Clone)]
pub(crate) struct Ring {
    buf: Vec<[Real; 2]>,
    newest: usize,
}

impl Ring {
    /// A ring that remembers `max_delay` pushes back, filled with `fill`.
    pub(crate) fn new(max_delay: usize, fill: [Real; 2]) -> Self {
        Ring {
            buf: vec![fill; max_delay + 1],
            newest: 0,
        }
    }
    pub(crate) fn push(&mut self, v: [Real; 2]) {
        self.newest = (self.newest + 1) % self.buf.len();
        self.buf[self.newest] = v;
    }
    pub(crate) fn get(&self, d: usize) -> [Real; 2] {
        let n = self.buf.len();
        self.buf[(self.newest + n - d % n) % n]
    }
    pub(crate) fn fill(&mut self, v: [Real; 2]) {
        self.buf.fill(v);
    }
}

/// The wheel-angle Fourier basis of the ripple block (`ripple_basis = { kind =
/// "wheel-fourier", … }`): not told the lug count, it covers every order of
/// ∪_{j=1..harmonics} j·{min_order, …, max_order} on each wheel's measured angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelFourierBasis {
    /// m_min, the smallest lug count covered (default 10).
    pub min_order: u32,
    /// m_max, the largest lug count covered (default 20).
    pub max_order: u32,
    /// J: the multiples j = 1 … J of every covered order (default 1: the lug-passing
    /// fundamental of any N in [m_min, m_max]; 2 also covers 2N, 3 also 3N).
    pub harmonics: u32,
}

impl Default for WheelFourierBasis {
    fn default() -> Self {
        WheelFourierBasis {
            min_order: 10,
            max_order: 20,
            harmonics: 1,
        }
    }
}

plain_setting!(WheelFourierBasis);

impl WheelFourierBasis {
    /// The covered orders, ascending and without repeats, and their number (at most
    /// [`MAX_RIPPLE_ORDERS`] are written; the count is the full one, for the check).
    pub fn orders(&self) -> ([u32; MAX_RIPPLE_ORDERS], usize) {
        let mut out = [0; MAX_RIPPLE_ORDERS];
        let mut n = 0;
        let (lo, hi, jmax) = (self.min_order.max(1), self.max_order, self.harmonics);
        for m in lo..=hi.saturating_mul(jmax) {
            if (1..=jmax).any(|j| m % j == 0 && (lo..=hi).contains(&(m / j))) {
                if n < MAX_RIPPLE_ORDERS {
                    out[n] = m;
                }
                n += 1;
            }
        }
        (out, n)
    }

    /// Checks the ranges; errors name `{prefix}.ripple_basis.KEY`.
    fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.ripple_basis.{k}");
        if self.min_order < 1 || self.min_order > 10_000 {
            return Err(ConfigError::invalid(
                key("min_order"),
                self.min_order,
                "a lug count in 1 ..= 10000",
            ));
        }
        if self.max_order < self.min_order
            || self.max_order - self.min_order >= MAX_RIPPLE_ORDERS as u32
        {
            return Err(ConfigError::invalid(
                key("max_order"),
                self.max_order,
                format!(
                    "min_order = {} ..= min_order + {} (at most {MAX_RIPPLE_ORDERS} orders)",
                    self.min_order,
                    MAX_RIPPLE_ORDERS - 1
                ),
            ));
        }
        if !(1..=3).contains(&self.harmonics) {
            return Err(ConfigError::invalid(
                key("harmonics"),
                self.harmonics,
                "1 ..= 3",
            ));
        }
        let (_, n) = self.orders();
        if n > MAX_RIPPLE_ORDERS {
            return Err(ConfigError::invalid(
                key("harmonics"),
                self.harmonics,
                format!(
                    "a basis of at most {MAX_RIPPLE_ORDERS} orders (min_order = {}, max_order = {} and {} multiples cover {n})",
                    self.min_order, self.max_order, self.harmonics
                ),
            ));
        }
        Ok(())
    }
}

kinded! {
    /// The basis of the observer's ripple block (`ripple_basis`).
    pub enum RippleBasis {
        /// cos(jNϑ_i), sin(jNϑ_i), j = 1 … `ripple_harmonics`, on the lug count N
        /// (`lug_count`, wheel-design knowledge).
        "lug-model" => LugModel(NoSettings),
        /// cos(mϑ_i), sin(mϑ_i) for every order m of a declared set: not told N.
        "wheel-fourier" => WheelFourier(WheelFourierBasis),
    }
}

impl Default for RippleBasis {
    fn default() -> Self {
        RippleBasis::LugModel(NoSettings {})
    }
}

impl RippleBasis {
    /// Whether this is the lug model (the default, left out of a resolved scenario).
    pub fn is_lug_model(&self) -> bool {
        matches!(self, RippleBasis::LugModel(_))
    }
}

/// The observer's settings: `[controller.disturbance_observer]` of a baseline, or the servo's
/// keys of the same names (its identifier and resistance networks). The defaults are the
/// servo's (docs/servo.md §6).
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverConfig {
    /// T̂1, samples: the state delay of the nominal drift f̂(ξ, ξ(k − T̂1)) (default 18).
    pub state_delay_estimate: usize,
    /// T̂2 = D, samples: the residual's command and the preview horizon (default 12).
    pub input_delay_estimate: usize,
    /// N, lugs per wheel, for the ripple basis (default 15): wheel-design knowledge.
    pub lug_count: u32,
    /// H, harmonics of the ripple basis, 0 ..= 3 (default 1; 0: a bias observer only).
    pub ripple_harmonics: usize,
    /// The ripple block's basis: `lug-model` (default: told N) or `wheel-fourier`.
    #[serde(skip_serializing_if = "RippleBasis::is_lug_model")]
    pub ripple_basis: RippleBasis,
    /// Cancel the ripple at the lug phase predicted D steps ahead (default true).
    pub ripple_preview: bool,
    /// Random-walk standard deviation per step of the bias weights [v, ω], state units
    /// (default [1e-6, 1e-6]).
    pub bias_drift_std: [Real; 2],
    /// Random-walk standard deviation per step of the ripple weights (default 1e-7).
    pub ripple_drift_std: Real,
    /// Prior standard deviation of the bias weights (default 1e-3).
    pub bias_prior_std: Real,
    /// Prior standard deviation of the ripple weights (default 1e-3).
    pub ripple_prior_std: Real,
    /// κ_b: the bias gain is capped at min(0.5, κ_b / T̂2) (default 1.2).
    pub bias_gain_delay_product: Real,
    /// An innovation beyond this many standard deviations is a bias jump (default 0: none).
    pub bias_jump_sigmas: Real,
    /// Forgetting of the innovation statistics, per step, (0, 1] (default 1e-3).
    pub noise_smoothing: Real,
    /// Learning steps that only estimate the innovation statistics (default 50).
    pub identifier_calibration_steps: usize,
    /// ±δ, samples: the input-delay uncertainty the residual's variance allows for, eq. (S8a)
    /// (default round(T̂2 / 6)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub identifier_delay_uncertainty: Option<usize>,
    /// Learning waits until the last saturated command is this many steps old (default
    /// 2 T̂2 + 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation_holdoff: Option<usize>,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        ObserverConfig {
            state_delay_estimate: 18,
            input_delay_estimate: 12,
            lug_count: 15,
            ripple_harmonics: 1,
            ripple_basis: RippleBasis::default(),
            ripple_preview: true,
            bias_drift_std: [1e-6, 1e-6],
            ripple_drift_std: 1e-7,
            bias_prior_std: 1e-3,
            ripple_prior_std: 1e-3,
            bias_gain_delay_product: 1.2,
            bias_jump_sigmas: 0.0,
            noise_smoothing: 1e-3,
            identifier_calibration_steps: 50,
            identifier_delay_uncertainty: None,
            saturation_holdoff: None,
        }
    }
}

/// The derived form's text, with the basis only when it is not the lug model: the
/// fingerprints of the stored `-dob` tunings read this text, and keep theirs.
impl std::fmt::Debug for ObserverConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("ObserverConfig");
        d.field("state_delay_estimate", &self.state_delay_estimate)
            .field("input_delay_estimate", &self.input_delay_estimate)
            .field("lug_count", &self.lug_count)
            .field("ripple_harmonics", &self.ripple_harmonics);
        if !self.ripple_basis.is_lug_model() {
            d.field("ripple_basis", &self.ripple_basis);
        }
        d.field("ripple_preview", &self.ripple_preview)
            .field("bias_drift_std", &self.bias_drift_std)
            .field("ripple_drift_std", &self.ripple_drift_std)
            .field("bias_prior_std", &self.bias_prior_std)
            .field("ripple_prior_std", &self.ripple_prior_std)
            .field("bias_gain_delay_product", &self.bias_gain_delay_product)
            .field("bias_jump_sigmas", &self.bias_jump_sigmas)
            .field("noise_smoothing", &self.noise_smoothing)
            .field(
                "identifier_calibration_steps",
                &self.identifier_calibration_steps,
            )
            .field(
                "identifier_delay_uncertainty",
                &self.identifier_delay_uncertainty,
            )
            .field("saturation_holdoff", &self.saturation_holdoff)
            .finish()
    }
}

impl ObserverConfig {
    /// Whether the ripple block has features: the lug model with H ≥ 1 harmonics, or the
    /// wheel-angle Fourier basis.
    pub fn has_ripple_block(&self) -> bool {
        match self.ripple_basis {
            RippleBasis::LugModel(_) => self.ripple_harmonics > 0,
            RippleBasis::WheelFourier(_) => true,
        }
    }

    /// The key a plant without lug phases is named by: the one that asks for the ripple.
    pub fn ripple_key(&self) -> &'static str {
        match self.ripple_basis {
            RippleBasis::LugModel(_) => "ripple_harmonics",
            RippleBasis::WheelFourier(_) => "ripple_basis",
        }
    }

    /// ±δ: the setting, or round(T̂2 / 6).
    pub fn delay_uncertainty(&self) -> usize {
        self.identifier_delay_uncertainty
            .unwrap_or((self.input_delay_estimate + 3) / 6)
    }

    /// The learning hold-off after a saturated command: the setting, or 2 T̂2 + 10.
    pub fn holdoff(&self) -> usize {
        self.saturation_holdoff
            .unwrap_or(2 * self.input_delay_estimate + 10)
    }

    /// Checks every range; errors name the key as `{prefix}.{key}` (the servo's keys sit
    /// directly under `controller`, a baseline's under `controller.disturbance_observer`).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        for (k, v) in [
            ("bias_gain_delay_product", self.bias_gain_delay_product),
            ("bias_prior_std", self.bias_prior_std),
            ("ripple_prior_std", self.ripple_prior_std),
        ] {
            positive(&key(k), v)?;
        }
        for (k, v) in [
            ("ripple_drift_std", self.ripple_drift_std),
            ("bias_drift_std[0]", self.bias_drift_std[0]),
            ("bias_drift_std[1]", self.bias_drift_std[1]),
            ("bias_jump_sigmas", self.bias_jump_sigmas),
        ] {
            non_negative(&key(k), v)?;
        }
        if !(self.noise_smoothing > 0.0 && self.noise_smoothing <= 1.0) {
            return Err(ConfigError::invalid(
                key("noise_smoothing"),
                self.noise_smoothing,
                "a rate in (0, 1]",
            ));
        }
        if self.ripple_harmonics > 3 {
            return Err(ConfigError::invalid(
                key("ripple_harmonics"),
                self.ripple_harmonics,
                "0 ..= 3",
            ));
        }
        count(&key("lug_count"), self.lug_count as usize, 10_000)?;
        if let RippleBasis::WheelFourier(b) = &self.ripple_basis {
            b.check(prefix)?;
        }
        for (k, v) in [
            ("state_delay_estimate", self.state_delay_estimate),
            ("input_delay_estimate", self.input_delay_estimate),
        ] {
            if v > crate::delay::MAX_DELAY_STEPS {
                return Err(ConfigError::invalid(
                    key(k),
                    v,
                    format!("≤ {} samples", crate::delay::MAX_DELAY_STEPS),
                ));
            }
        }
        if let Some(dl) = self.identifier_delay_uncertainty
            && dl > self.input_delay_estimate
        {
            return Err(ConfigError::invalid(
                key("identifier_delay_uncertainty"),
                dl,
                format!(
                    "≤ input_delay_estimate = {} samples",
                    self.input_delay_estimate
                ),
            ));
        }
        if let Some(h) = self.saturation_holdoff {
            count(&key("saturation_holdoff"), h, 1_000_000)?;
        }
        Ok(())
    }

    /// How a comparison table names this knowledge: the lug model, if the ripple is observed
    /// on it (the wheel-angle Fourier basis is not told N).
    pub fn lug_model(&self) -> Option<u32> {
        (self.ripple_basis.is_lug_model() && self.ripple_harmonics > 0).then_some(self.lug_count)
    }
}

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
    xi_hist: Ring,
    tau_applied: Ring,
    phase_hist: Ring,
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
            xi_hist: Ring::new(config.state_delay_estimate, [0.0; 2]),
            tau_applied: Ring::new(d + 1 + delta, [0.0; 2]),
            phase_hist: Ring::new(d, [0.0; 2]),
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
        self.tau_applied.get(back)
    }

    /// ϑ(k − 1 − back) as recorded.
    pub fn phase_back(&self, back: usize) -> [Real; 2] {
        self.phase_hist.get(back)
    }

    /// The measured state ξ(k − back) (back ≥ 1 after [`Self::record`] of step k − 1).
    pub fn state_back(&self, back: usize) -> [Real; 2] {
        self.xi_hist.get(back)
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
            self.xi_hist.fill(x);
            self.phase_hist.fill(phase);
            return false;
        }
        if self.layout.len == 0 {
            return false;
        }
        let applied = self.tau_applied.get(self.d);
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
            let g = self.model.g_times(self.tau_applied.get(j));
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
            let old = self.phase_hist.get(d.max(1) - 1);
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
        self.tau_applied.push(applied);
        self.phase_hist.push(phase);
        self.xi_hist.push(x);
        self.drift_prev = self.model.drift(x, self.xi_hist.get(self.t1));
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

/// A baseline with the disturbance observer (the `-dob` variants): the inner controller's
/// command minus `g⁻¹ ŵ(k+D|k)`, the observer's bias and ripple previewed by D. The inner
/// controller is unchanged; its register holds its own command (equal to what the plant gets
/// minus the observer's correction while nothing saturates).
pub struct Observed {
    inner: Box<dyn Controller>,
    observer: DisturbanceObserver,
    torque_limit: Option<Real>,
    name: String,
}

impl Observed {
    /// `inner` with `observer`, the plant's torque limit known.
    pub fn new(
        inner: Box<dyn Controller>,
        observer: DisturbanceObserver,
        torque_limit: Option<Real>,
    ) -> Self {
        let name = format!("{}+dob", inner.name());
        Observed {
            inner,
            observer,
            torque_limit,
            name,
        }
    }
}

impl Controller for Observed {
    fn name(&self) -> &str {
        &self.name
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        if obs.new_episode {
            self.observer.start_episode();
        }
        let x = [obs.state[0], obs.state[1]];
        let phase = self.observer.phase_of(obs);
        self.observer.observe(x, phase, None);
        self.inner.control(obs, command);
        let mut xd = [0.0; 2];
        obs.reference.desired(obs.step + self.observer.d, &mut xd);
        let w = self.observer.preview(phase, xd);
        let correction = self.observer.model.g_inv_times(w);
        let mut saturated = false;
        let mut applied = [0.0; 2];
        for c in 0..2 {
            command[c] -= correction[c];
            applied[c] = command[c];
            if let Some(l) = self.torque_limit
                && command[c].abs() > l
            {
                saturated = true;
                applied[c] = command[c].clamp(-l, l);
            }
        }
        self.observer.record(applied, saturated, phase, x);
    }

    fn diagnostic_names(&self) -> Vec<String> {
        self.inner.diagnostic_names()
    }

    fn diagnostics(&self, out: &mut [Real]) {
        self.inner.diagnostics(out);
    }

    fn visit_weights(&self, f: &mut dyn FnMut(&str, usize, &[Real])) {
        self.inner.visit_weights(f);
    }

    fn load_weights(&mut self, w: &Weights) -> Result<(), String> {
        self.inner.load_weights(w)
    }

    fn report(&self) -> ControllerReport {
        let mut report = self.inner.report();
        report.0.insert(
            "disturbance_observer".into(),
            serde_json::json!({
                "bias": self.observer.bias(),
                "learning_updates": self.observer.learn_updates,
            }),
        );
        report
    }
}

/// Checks a baseline's `[controller.disturbance_observer]` (if any) against the plant: its
/// ranges and, with a ripple block, the lug-phase measurements.
pub(crate) fn check_observer(
    config: Option<&ObserverConfig>,
    ctx: &crate::control::ControllerContext<'_>,
) -> Result<(), ConfigError> {
    if let Some(o) = config {
        o.check(OBSERVER_KEY)?;
        DisturbanceObserver::phase_indices(
            &ctx.measurement_names,
            o.has_ripple_block(),
            &format!("{OBSERVER_KEY}.{}", o.ripple_key()),
        )?;
    }
    Ok(())
}

/// Where a baseline declares its observer.
pub const OBSERVER_KEY: &str = "controller.disturbance_observer";

/// A baseline's controller with its observer (the `-dob` variants), or unchanged without
/// one. The observer predicts with the same nominal model as the baseline.
pub(crate) fn with_observer(
    config: Option<&ObserverConfig>,
    ctx: &crate::control::ControllerContext<'_>,
    model: &crate::plant::wmr::WmrModel,
    built: crate::control::Built,
) -> Result<crate::control::Built, ConfigError> {
    let Some(o) = config else {
        return Ok(built);
    };
    o.check(OBSERVER_KEY)?;
    let phases = DisturbanceObserver::phase_indices(
        &ctx.measurement_names,
        o.has_ripple_block(),
        &format!("{OBSERVER_KEY}.{}", o.ripple_key()),
    )?;
    let nominal = NominalWmr::new(
        model.params.clone(),
        model.dt_s,
        crate::control::servo::design::Knowledge::Nominal,
    );
    let terms = ExtraTerms {
        bias: true,
        ripple: true,
        ..ExtraTerms::default()
    };
    let observer = DisturbanceObserver::new(o, terms, nominal, [0.0; 2], phases);
    Ok(crate::control::Built {
        controller: Box::new(Observed::new(built.controller, observer, ctx.input_limit)),
        resets: built.resets,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_observers_text_is_the_derived_form_the_stored_tunings_read() {
        // The fingerprints of the stored `-dob` tunings hash this text (Family::fingerprint_text):
        // it must stay the derived `Debug` form of the fields the observer had before the
        // ripple basis existed, with the basis shown only when it is not the lug model.
        let old = "ObserverConfig { state_delay_estimate: 18, input_delay_estimate: 12, lug_count: 15, ripple_harmonics: 1, ripple_preview: true, bias_drift_std: [1e-6, 1e-6], ripple_drift_std: 1e-7, bias_prior_std: 0.001, ripple_prior_std: 0.001, bias_gain_delay_product: 1.2, bias_jump_sigmas: 0.0, noise_smoothing: 0.001, identifier_calibration_steps: 50, identifier_delay_uncertainty: None, saturation_holdoff: None }";
        assert_eq!(format!("{:?}", ObserverConfig::default()), old);
        let fourier = ObserverConfig {
            ripple_basis: RippleBasis::WheelFourier(WheelFourierBasis::default()),
            ..ObserverConfig::default()
        };
        assert!(
            format!("{fourier:?}").contains(
                "ripple_basis: WheelFourier(WheelFourierBasis { min_order: 10, max_order: 20, harmonics: 1 })"
            ),
            "{fourier:?}"
        );
    }

    #[test]
    fn the_fourier_orders_are_the_union_of_the_multiples() {
        // 10 ..= 20 (11 orders); doubled: + 22, 24, …, 40 (10 more; 20 is already in).
        let basis = |harmonics| WheelFourierBasis {
            harmonics,
            ..WheelFourierBasis::default()
        };
        let (orders, n) = basis(1).orders();
        assert_eq!(&orders[..n], &(10..=20).collect::<Vec<_>>()[..]);
        let (orders, n) = basis(2).orders();
        let mut want: Vec<u32> = (10..=20).chain((22..=40).step_by(2)).collect();
        want.sort_unstable();
        assert_eq!(&orders[..n], &want[..]);
        // Tripled: + the odd multiples of 3 in 33 … 39 and every multiple of 3 in 42 … 60.
        let (_, n) = basis(3).orders();
        assert_eq!(n, 21 + 2 + 7);
    }
}
