//! The servo's Q-function critic law (`critic_law = { kind = "q", … }`, docs/servo.md §5b):
//! the feedback `u = −K y_aug` of a [`QCritic`] over the model-free augmented state
//! `y_aug(k) = [e(k); σ(k); u(k−1); …; u(k−D̄)]` (the filtered error, its integral and the
//! register of the feedback torques the plant got), learned from measured transitions only,
//! started from the design policy's exact equivalent on that state.
//!
//! Coordinates: the critic sees `ỹ = y ⊙ scale / σ_e` and `ũ = u / σ_e` (scale = √P_ii of the
//! design, σ_e the probing standard deviation, 1 without probing), so that its probe has unit
//! variance and its features are of order one; the linear policy is unchanged by the joint
//! scaling (K̃ = K ⊘ scale on the y columns, K̃ = K on the register). The stage cost in these
//! coordinates is the servo's own divided by σ_e²: `Σ (q̄_i / scale_i²) ỹ_i² + r |ũ|²`.

use super::design::ServoDesign;
use crate::Real;
use crate::error::ConfigError;
use crate::learning::q_function::{QCritic, QCriticSettings, QDivergence};
use nalgebra::DMatrix;

/// The design gain's exact equivalent on the augmented state (raw units, 2 × (4 + 2 D̄)):
/// the servo's prediction (S3) `ê(i+1) = A ê(i) + G u(i−D)`, `σ̂(i+1) = σ̂(i) + T ê(i)` from
/// `(e(k), σ(k))` and the register is linear in them, `s(k) = M y_aug(k)`, so `u = −K s`
/// is `u = −(K M) y_aug`; the register's entries older than D = T̂2 get zeros. Without delay
/// compensation s = [e; σ] and M = [I 0].
pub(super) fn design_gain_on_register(
    design: &ServoDesign,
    g: &[[Real; 2]; 2],
    dt: Real,
    d: usize,
    d_bar: usize,
    delay_compensation: bool,
    k: &[[Real; 4]; 2],
) -> DMatrix<Real> {
    let ds = 4 + 2 * d_bar;
    let a = &design.a;
    let mut out = DMatrix::zeros(2, ds);
    for j in 0..ds {
        // The j-th unit vector of y_aug: e, σ, then u(k−r) at columns 4 + 2(r − 1) + c.
        let (mut e, mut sigma) = ([0.0; 2], [0.0; 2]);
        if j < 2 {
            e[j] = 1.0;
        } else if j < 4 {
            sigma[j - 2] = 1.0;
        }
        let register = |r: usize| -> [Real; 2] {
            let mut u = [0.0; 2];
            let base = 4 + 2 * (r - 1);
            if j >= base && j < base + 2 {
                u[j - base] = 1.0;
            }
            u
        };
        if delay_compensation {
            // Iteration i uses u(k − D + i), register entry r = D − i.
            for i in 0..d {
                let u = register(d - i);
                sigma[0] += dt * e[0];
                sigma[1] += dt * e[1];
                e = [
                    a[0][0] * e[0] + a[0][1] * e[1] + g[0][0] * u[0] + g[0][1] * u[1],
                    a[1][0] * e[0] + a[1][1] * e[1] + g[1][0] * u[0] + g[1][1] * u[1],
                ];
            }
        }
        let s = [e[0], e[1], sigma[0], sigma[1]];
        for c in 0..2 {
            out[(c, j)] = (0..4).map(|i| k[c][i] * s[i]).sum::<Real>();
        }
    }
    out
}

/// The q law at run time: the critic, its coordinates and what it logged.
#[derive(Debug, Clone)]
pub(super) struct QLaw {
    pub(super) critic: QCritic,
    /// scale / σ_e per component of y = [e; σ].
    pub(super) y_scale: [Real; 4],
    /// σ_e, N·m (1 without probing): the critic's command unit.
    pub(super) u_unit: Real,
    /// The design scale √P_ii (for the report's raw gains).
    pub(super) scale: [Real; 4],
    /// The critic learns over `learn_from .. learn_until` (and only if its switch is on).
    pub(super) learn: bool,
    pub(super) learn_from: usize,
    pub(super) learn_until: usize,
    /// The start gain K₀ (critic coordinates) and the gain at the tail's start.
    pub(super) initial_gain: DMatrix<Real>,
    pub(super) tail_gain: DMatrix<Real>,
    pub(super) tail_gain_taken: bool,
    /// The first divergence the critic reported (the law then sends no feedback).
    pub(super) divergence: Option<QDivergence>,
    y: [Real; 4],
    u: [Real; 2],
}

impl QLaw {
    /// The law from its critic settings (in critic coordinates, see the module docs), the
    /// design's raw equivalent gain, the design scale, σ_e, the learning window and a seed.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
        settings: &QCriticSettings,
        raw_gain: &DMatrix<Real>,
        scale: [Real; 4],
        probing_std_nm: Real,
        learn: bool,
        learn_window: (usize, usize),
        seed: u64,
    ) -> Result<Self, ConfigError> {
        let u_unit = if probing_std_nm > 0.0 {
            probing_std_nm
        } else {
            1.0
        };
        let mut gain = raw_gain.clone();
        for j in 0..4 {
            for c in 0..2 {
                gain[(c, j)] /= scale[j];
            }
        }
        let critic =
            QCritic::new(settings, &gain, seed).map_err(|e| e.for_key("controller.critic_law"))?;
        Ok(QLaw {
            critic,
            y_scale: scale.map(|s| s / u_unit),
            u_unit,
            scale,
            learn,
            learn_from: learn_window.0,
            learn_until: learn_window.1,
            tail_gain: gain.clone(),
            initial_gain: gain,
            tail_gain_taken: false,
            divergence: None,
            y: [0.0; 4],
            u: [0.0; 2],
        })
    }

    /// The feedback torque at step k (N·m, probing included) from the filtered error and the
    /// integral. Allocation-free. After a divergence: no feedback.
    pub(super) fn feedback(&mut self, k: usize, e: [Real; 2], sigma: [Real; 2]) -> [Real; 2] {
        if self.divergence.is_some() {
            return [0.0; 2];
        }
        let on = self.learn && k >= self.learn_from && k < self.learn_until;
        self.critic.set_learning(on);
        let y = [e[0], e[1], sigma[0], sigma[1]];
        for i in 0..4 {
            self.y[i] = y[i] * self.y_scale[i];
        }
        match self.critic.step(&self.y, &mut self.u) {
            Ok(()) => [self.u[0] * self.u_unit, self.u[1] * self.u_unit],
            Err(d) => {
                self.divergence = Some(d);
                [0.0; 2]
            }
        }
    }

    /// The feedback the plant really got (saturation, the servo's own probe): into the
    /// critic's register and transition.
    pub(super) fn record_applied(&mut self, applied: [Real; 2]) {
        if self.divergence.is_some() || self.critic.steps() == 0 {
            return;
        }
        self.u = [applied[0] / self.u_unit, applied[1] / self.u_unit];
        self.critic.record_applied(&self.u);
    }

    /// Keeps the gain at the tail's start (for the report's settling).
    pub(super) fn snapshot_tail(&mut self) {
        self.tail_gain.copy_from(self.critic.gain());
        self.tail_gain_taken = true;
    }

    /// A gain in critic coordinates back in raw units (N·m per unit of e, σ and N·m).
    pub(super) fn raw_gain(&self, gain: &DMatrix<Real>) -> DMatrix<Real> {
        let mut out = gain.clone();
        for j in 0..4 {
            for c in 0..2 {
                out[(c, j)] *= self.scale[j];
            }
        }
        out
    }
}
