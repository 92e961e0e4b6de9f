//! `[controller.disturbance_observer]` (and the servo's keys of the same names): the observer's
//! settings, its ripple basis (told N, or the wheel-angle Fourier basis that is not), their checks.

use super::*;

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
