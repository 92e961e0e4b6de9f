//! `[controller.disturbance_observer]` (and the servo's keys of the same names): the observer's
//! settings, its ripple basis (told N, or the wheel-angle Fourier basis that is not), their checks.

use super::*;

settings! {
    /// The wheel-angle Fourier basis of the ripple block (`ripple_basis = { kind =
    /// "wheel-fourier", … }`): not told the lug count, it covers every order of
    /// ∪_{j=1..harmonics} j·{min_order, …, max_order} on each wheel's measured angle.
    pub struct WheelFourierBasis {
        /// m_min, the smallest lug count covered.
        min_order: u32 = 10; "–"; Rule::count(10_000).says("a lug count in 1 ..= 10000"),
        /// m_max, the largest (at most min_order + 31: 32 orders).
        max_order: u32 = 20; "–"; Rule::ANY,
        /// J: the multiples j = 1 … J of every covered order (1: the lug-passing fundamental of
        /// any N in [m_min, m_max]; 2 also covers 2N, 3 also 3N; at most 32 orders in all).
        harmonics: u32 = 1; "–"; Rule::count(3).says("1 ..= 3"),
    }
}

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

    /// Checks the rules that span its keys (the declared ranges are checked by the section
    /// holding it); errors name `{prefix}.ripple_basis.KEY`.
    fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.ripple_basis.{k}");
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

/// The observer's keys, declared once in six chunks: [`ObserverConfig`] holds them in this
/// order, and the servo's `[controller]` holds the same keys among its own, each chunk where
/// its key order puts it (`use observer_keys::CHUNK,` in a [`settings!`](crate::settings)
/// list). `observer_keys!(CHUNK, copy (SOURCE) [] NEXT …)` writes the [`ObserverConfig`] of a
/// section that holds every chunk. The defaults are the servo's (docs/servo.md §6).
macro_rules! observer_keys {
    (delays, $($next:tt)*) => { observer_keys! { @give [
        /// T̂1: the state delay of the nominal drift f̂(ξ, ξ(k − T̂1)) in the residual.
        state_delay_estimate: usize = 18; "samples"; Rule::samples(crate::delay::MAX_DELAY_STEPS),
        /// T̂2 = D: the residual's command, the preview horizon and the length of the
        /// prediction (S2).
        input_delay_estimate: usize = 12; "samples"; Rule::samples(crate::delay::MAX_DELAY_STEPS),
    ] $($next)* } };
    (ripple, $($next:tt)*) => { observer_keys! { @give [
        /// N, lugs per wheel, for the ripple basis (wheel-design knowledge).
        lug_count: u32 = 15; "lugs"; Rule::count(10_000),
        /// H, harmonics of the ripple basis (0: no ripple block, no lug phases needed).
        ripple_harmonics: usize = 1; "–"; Rule::samples(3).says("0 ..= 3"),
        /// The ripple block's basis: `"lug-model"` (cos, sin of jNϑ on `lug_count`: told N) or
        /// `{ kind = "wheel-fourier", … }` (cos, sin of mϑ for every order m of a declared set:
        /// not told N; `lug_count` and `ripple_harmonics` unused); its keys:
        #[serde(skip_serializing_if = "RippleBasis::is_lug_model")]
        ripple_basis: RippleBasis = RippleBasis::default(); shown "`\"lug-model\"`"; "–"; Rule::ANY,
        /// Cancel the ripple at the lug phase extrapolated D steps ahead (S11).
        ripple_preview: bool = true; "–"; Rule::ANY,
    ] $($next)* } };
    (drift, $($next:tt)*) => { observer_keys! { @give [
        /// Random-walk std per step of the bias weights [v, ω] (≤ 1 in the servo).
        bias_drift_std: [Real; 2] = [1e-6, 1e-6]; "state units/step"; Rule::NON_NEGATIVE,
        /// Random-walk std per step of the ripple weights (≤ 1 in the servo).
        ripple_drift_std: Real = 1e-7; "state units/step"; Rule::NON_NEGATIVE,
    ] $($next)* } };
    (priors, $($next:tt)*) => { observer_keys! { @give [
        /// Prior std of the bias weights (≤ 1 in the servo).
        bias_prior_std: Real = 1e-3; "state units"; Rule::POSITIVE,
        /// Prior std of the ripple weights (≤ 1 in the servo).
        ripple_prior_std: Real = 1e-3; "state units"; Rule::POSITIVE,
    ] $($next)* } };
    (innovations, $($next:tt)*) => { observer_keys! { @give [
        /// κ_b: the bias's Kalman gain is at most 0.5 and at most κ_b / T̂2.
        bias_gain_delay_product: Real = 1.2; "–"; Rule::POSITIVE,
        /// An innovation beyond this many std is a bias jump (0: none; the servo: 0 or
        /// 1 ..= 1000, docs/servo.md §10).
        bias_jump_sigmas: Real = 0.0; "–"; Rule::NON_NEGATIVE,
        /// Forgetting of the innovation statistics per step.
        noise_smoothing: Real = 1e-3; "1/step"; Rule::open_closed(0.0, 1.0).says("a rate in (0, 1]"),
        /// Learning steps that only estimate the innovation statistics.
        identifier_calibration_steps: usize = 50; "steps"; Rule::ANY,
        /// ±δ: the spread of the buffered commands over T̂2 ± δ enters the residual's
        /// variance, eq. (S8a) (0: none; ≤ T̂2).
        #[serde(skip_serializing_if = "Option::is_none")]
        identifier_delay_uncertainty: Option<usize> = None; shown "round(T̂2 / 6)"; "samples"; Rule::ANY,
    ] $($next)* } };
    (holdoff, $($next:tt)*) => { observer_keys! { @give [
        /// Learning waits until the last saturated command is this many steps old.
        #[serde(skip_serializing_if = "Option::is_none")]
        saturation_holdoff: Option<usize> = None; shown "2 T̂2 + 10"; "steps"; Rule::count(1_000_000),
    ] $($next)* } };
    // A chunk's keys: their names into a walk over every chunk (`copy`: the observer's settings of
    // a section holding every chunk; `debug`: the observer's `Debug`) ...
    (
        @give [$(
            $(#[$($attr:tt)*])*
            $field:ident : $ty:ty = $default:expr ; $(shown $shown:literal ;)? $unit:literal ; $rule:expr ,
        )*]
        $walk:ident ($($args:tt)*) [$($seen:ident)*] $($chunks:ident)*
    ) => {
        observer_keys! { @next $walk ($($args)*) [$($seen)* $($field)*] $($chunks)* }
    };
    // ... or a chunk's keys into a settings! list ...
    (@give [$($keys:tt)*] $mode:tt $head:tt [$($done:tt)*] $($rest:tt)*) => {
        $crate::settings!(@splice [$($keys)*] $mode $head [$($done)*] $($rest)*);
    };
    (@next $walk:ident ($($args:tt)*) [$($seen:ident)*] $chunk:ident $($chunks:ident)*) => {
        observer_keys! { $chunk, $walk ($($args)*) [$($seen)*] $($chunks)* }
    };
    // ... and, every chunk seen, what the walk makes.
    (@next copy ($source:expr) [$($seen:ident)*]) => {
        ObserverConfig { $( $seen: $source.$seen.clone() ),* }
    };
    (@next debug ($source:expr, $f:expr) [$($seen:ident)*]) => {{
        let mut d = $f.debug_struct("ObserverConfig");
        $( observer_keys!(@debug d $seen $source); )*
        d.finish()
    }};
    // The basis is shown only when it is not the lug model (the text the fingerprints of the
    // stored `-dob` tunings read predates it).
    (@debug $d:ident ripple_basis $source:expr) => {
        if !$source.ripple_basis.is_lug_model() {
            $d.field("ripple_basis", &$source.ripple_basis);
        }
    };
    (@debug $d:ident $field:ident $source:expr) => {
        $d.field(stringify!($field), &$source.$field);
    };
}
pub(crate) use observer_keys;

settings! {
    manual Debug, Setting;
    /// The observer's settings: `[controller.disturbance_observer]` of a baseline, or the
    /// servo's keys of the same names (its identifier and resistance networks).
    pub struct ObserverConfig {
        use observer_keys::delays,
        use observer_keys::ripple,
        use observer_keys::drift,
        use observer_keys::priors,
        use observer_keys::innovations,
        use observer_keys::holdoff,
    }
}

/// The derived form's text, with the basis only when it is not the lug model: the
/// fingerprints of the stored `-dob` tunings read this text, and keep theirs.
impl std::fmt::Debug for ObserverConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        observer_keys!(delays, debug (self, f) [] ripple drift priors innovations holdoff)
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

    /// Checks every key; errors name the key as `{prefix}.{key}` (the servo's keys sit
    /// directly under `controller`, a baseline's under `controller.disturbance_observer`).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        self.check_value(prefix, Rule::ANY)?;
        self.check_across(prefix)
    }

    /// The rules that span keys: the Fourier basis's order count, δ ≤ T̂2.
    pub fn check_across(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        if let RippleBasis::WheelFourier(b) = &self.ripple_basis {
            b.check(prefix)?;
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
        Ok(())
    }

    /// How a comparison table names this knowledge: the lug model, if the ripple is observed
    /// on it (the wheel-angle Fourier basis is not told N).
    pub fn lug_model(&self) -> Option<u32> {
        (self.ripple_basis.is_lug_model() && self.ripple_harmonics > 0).then_some(self.lug_count)
    }
}
