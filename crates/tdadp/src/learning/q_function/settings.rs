//! The Q-function critic's settings and their check.

use crate::Real;
use crate::config::{count, non_negative, positive};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// The largest augmented dimension `dim z = n (1 + H) + m (D̄ + 1)` accepted: the LSTD-Q
/// system has `dim z (dim z + 1) / 2 + 1` unknowns (2 081 at 64, a 35 MB matrix).
pub const MAX_AUGMENTED_DIM: usize = 64;

/// The settings of a [`super::QCritic`]: a plain typed struct, read from TOML like every
/// section of the project (unknown keys rejected, every key optional). The sizes of the
/// problem follow from the weights: `n = state_weights.len()` measured signals and
/// `m = input_weights.len()` inputs. The defaults are the WMR servo's size: the 4-dim
/// tracking error and its integral, 2 wheel torques, D̄ = 14 (the servo's T̂2 = 12 plus its
/// declared ±2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QCriticSettings {
    /// Diagonal of the stage cost's weight on the measured signal, `yᵀ diag(q) y` (each ≥ 0,
    /// not all 0; default `[1, 1, 1, 1]`).
    pub state_weights: Vec<Real>,
    /// Diagonal of the stage cost's weight on the command, `uᵀ diag(r) u` (each > 0, so that
    /// `Q_uu ≥ diag(r)` is invertible; default `[1, 1]`).
    pub input_weights: Vec<Real>,
    /// D̄, samples: the declared upper bound of the input delay; the augmented state holds
    /// the commands of the last D̄ steps (default 14). The true delay may be anything in
    /// `0 ..= D̄` and is never told to the critic.
    pub input_delay_bound: usize,
    /// H, samples: the measured signals of the last H steps kept in the augmented state, for
    /// a plant with a state delay of H steps (default 0: no state delay). It must equal the
    /// plant's state delay: a longer history makes the current signal a fixed linear
    /// combination of the rest, and the data cannot identify Q (docs/q_learning.md).
    pub state_history: usize,
    /// N, transitions per policy evaluation (default: twice the number of unknowns, see
    /// [`QCriticSettings::window_len`]); at least the number of unknowns.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window: Option<usize>,
    /// σ_e, input units: the standard deviation of the Gaussian probing added to every
    /// command (default 0.1). 0 switches probing off; the critic then learns only where the
    /// loop's own data excite it, and a window without excitation is reported as such.
    pub probing_std: Real,
    /// Apply the policy improvement `K = Q_uu⁻¹ Q_us` after each evaluation (default true;
    /// false: evaluate the initial policy only).
    pub improve: bool,
    /// The trust region of an improvement: a new gain whose relative change
    /// ‖K_new − K‖_F / ‖K‖_F exceeds this is rejected and the gain kept (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_gain_change: Option<Real>,
    /// The measured-cost guard: when the window run under a newly improved gain measured a
    /// mean stage cost above (1 + this) times the window before it (the old gain's), the old
    /// gain is restored and improvement stops for the rest of the run (default: none). Under
    /// a white probe the window's mean cost estimates the policy's average cost, which an
    /// exact policy improvement can only lower (docs/q_learning.md §4b).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_guard: Option<Real>,
    /// A measured signal or command beyond this magnitude is divergence (default 1e8, at
    /// most 1e12: the regression squares the quadratic features).
    pub divergence_bound: Real,
}

impl Default for QCriticSettings {
    fn default() -> Self {
        QCriticSettings {
            state_weights: vec![1.0; 4],
            input_weights: vec![1.0; 2],
            input_delay_bound: 14,
            state_history: 0,
            window: None,
            probing_std: 0.1,
            improve: true,
            max_gain_change: None,
            cost_guard: None,
            divergence_bound: 1e8,
        }
    }
}

impl QCriticSettings {
    /// n: measured signals.
    pub fn signals(&self) -> usize {
        self.state_weights.len()
    }

    /// m: inputs.
    pub fn inputs(&self) -> usize {
        self.input_weights.len()
    }

    /// dim s = n (1 + H) + m D̄: the augmented state.
    pub fn state_dim(&self) -> usize {
        self.signals() * (1 + self.state_history) + self.inputs() * self.input_delay_bound
    }

    /// dim z = dim s + m: the state and the action.
    pub fn augmented_dim(&self) -> usize {
        self.state_dim() + self.inputs()
    }

    /// p = dim z (dim z + 1) / 2 + 1: the unknowns of a policy evaluation (the upper
    /// triangle of H and the average cost λ).
    pub fn unknowns(&self) -> usize {
        let d = self.augmented_dim();
        d * (d + 1) / 2 + 1
    }

    /// N: the window, or 2 p by default (twice the minimum, for a well-conditioned system).
    pub fn window_len(&self) -> usize {
        self.window.unwrap_or(2 * self.unknowns())
    }

    /// Checks every value; errors name the key as `{prefix}.{key}`.
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        if self.state_weights.is_empty() {
            return Err(ConfigError::invalid(
                key("state_weights"),
                "[]",
                "at least one weight (one per measured signal)",
            ));
        }
        for (i, q) in self.state_weights.iter().enumerate() {
            non_negative(&key(&format!("state_weights[{i}]")), *q)?;
        }
        if self.state_weights.iter().all(|q| *q == 0.0) {
            return Err(ConfigError::invalid(
                key("state_weights"),
                format!("{:?}", self.state_weights),
                "at least one weight > 0 (a cost that weighs nothing learns nothing)",
            ));
        }
        if self.input_weights.is_empty() {
            return Err(ConfigError::invalid(
                key("input_weights"),
                "[]",
                "at least one weight (one per input)",
            ));
        }
        for (i, r) in self.input_weights.iter().enumerate() {
            positive(&key(&format!("input_weights[{i}]")), *r)?;
        }
        for (k, v) in [
            ("input_delay_bound", self.input_delay_bound),
            ("state_history", self.state_history),
        ] {
            if v > MAX_AUGMENTED_DIM {
                return Err(ConfigError::invalid(
                    key(k),
                    v,
                    format!("≤ {MAX_AUGMENTED_DIM} samples"),
                ));
            }
        }
        let d = self.augmented_dim();
        if d > MAX_AUGMENTED_DIM {
            return Err(ConfigError::invalid(
                key("input_delay_bound"),
                self.input_delay_bound,
                format!(
                    "an augmented dimension n (1 + state_history) + m (input_delay_bound + 1) \
                     ≤ {MAX_AUGMENTED_DIM} (here {d})"
                ),
            ));
        }
        if let Some(w) = self.window {
            let p = self.unknowns();
            count(&key("window"), w, 100_000_000)?;
            if w < p {
                return Err(ConfigError::invalid(
                    key("window"),
                    w,
                    format!("at least the {p} unknowns of a policy evaluation"),
                ));
            }
        }
        non_negative(&key("probing_std"), self.probing_std)?;
        if let Some(m) = self.max_gain_change {
            positive(&key("max_gain_change"), m)?;
        }
        if let Some(g) = self.cost_guard {
            non_negative(&key("cost_guard"), g)?;
        }
        positive(&key("divergence_bound"), self.divergence_bound)?;
        if self.divergence_bound > 1e12 {
            // Features are products of two signals; the factor's rotations square them.
            return Err(ConfigError::invalid(
                key("divergence_bound"),
                self.divergence_bound,
                "≤ 1e12 (the least squares squares the quadratic features)",
            ));
        }
        Ok(())
    }
}
