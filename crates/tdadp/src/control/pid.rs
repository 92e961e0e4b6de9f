//! PID with nominal-model feedforward, preview and anti-windup: the baseline for the WMR.
//!
//! Computed-torque form in the coordinates of ξ = [v, ω]:
//!
//! ```text
//! e(k)    = ξ_d(k) − ξ(k)
//! a_fb    = Kp e + z + Kd ė_f                  (per channel, acceleration units)
//! τ_ff    = nominal inverse dynamics at ξ_d(k+p) with ξ̇_d = (ξ_d(k+p+1) − ξ_d(k+p)) / T
//! τ(k)    = τ_ff + B⁻¹ M a_fb
//! z(k+1)  = z + T (Ki e + (a(τ_sat) − a(τ)) / T_t)      (back-calculation anti-windup)
//! ```
//!
//! The feedforward knows only the nominal model (flat ground, nominal soil, no lug ripple, no
//! delay); `p` is the preview in samples (0: none; T̂2 compensates the nominal input delay).

use super::nominal::wmr_model;
use super::{
    Built, Controller, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Observation, Weights, read_settings,
};
use crate::Real;
use crate::config::{NoSettings, Rule, Setting};
use crate::control::disturbance::{ObserverConfig, check_observer, with_observer};
use crate::error::{ConfigError, Warning};
use crate::plant::wmr::WmrParams;

/// What the controller needs of the plant: a WMR, for its nominal model.
const NEEDS: &str = "its nominal model";

/// The `pid` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "pid",
    summary: "PID with nominal-model feedforward, preview and anti-windup (wmr plants)",
    read: read_settings::<PidConfig>,
};

settings! {
    /// Back-calculation settings.
    pub struct BackCalculation {
        /// Tracking time constant T_t.
        time_s: Real = 0.02; "s"; Rule::POSITIVE,
    }
}

kinded! {
    /// How the integrator is kept from winding up while the actuator saturates.
    pub enum AntiWindup {
        /// No protection.
        "none" => None(NoSettings),
        /// Back-calculation: the integrator is driven back by the saturation excess with time
        /// constant `time_s`.
        "back-calculation" => BackCalculation(BackCalculation),
    }
}

impl Default for AntiWindup {
    fn default() -> Self {
        AntiWindup::BackCalculation(BackCalculation::default())
    }
}

settings! {
    /// Settings of the PID baseline (`[controller]` with `kind = "pid"`).
    pub struct PidConfig {
        /// Proportional gain per channel [v, ω].
        kp: [Real; 2] = [40.0, 40.0]; "1/s"; Rule::NON_NEGATIVE,
        /// Integral gain per channel (0 = no integrator).
        ki: [Real; 2] = [400.0, 400.0]; "1/s²"; Rule::NON_NEGATIVE,
        /// Derivative gain per channel.
        kd: [Real; 2] = [0.0, 0.0]; "–"; Rule::NON_NEGATIVE,
        /// Time constant of the first-order filter on the error derivative.
        derivative_filter_s: Real = 0.005; "s"; Rule::NON_NEGATIVE,
        /// Anti-windup scheme: `"none"` or `{ kind = "back-calculation", time_s }`.
        anti_windup: AntiWindup = AntiWindup::default(); shown "back-calculation, 0.02 s"; "–"; Rule::ANY,
        /// Whether to add the nominal-model feedforward.
        feedforward: bool = true; "–"; Rule::ANY,
        /// Evaluate the feedforward this far ahead (12 = T̂2).
        preview_steps: usize = 0; "samples"; Rule::samples(crate::delay::MAX_DELAY_STEPS),
        /// The disturbance observer, `[controller.disturbance_observer]` (the `-dob` variants:
        /// the servo's bias and lug-ripple observer with preview, docs/servo.md §6; absent: none).
        #[serde(skip_serializing_if = "Option::is_none")]
        disturbance_observer: Option<ObserverConfig> = None; "–"; Rule::ANY,
    }
}

impl ControllerSettings for PidConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(0)
    }
    /// The feedforward is the nominal model's inverse dynamics; the feedback maps accelerations
    /// to torques through the model's input gain.
    fn knowledge(&self) -> ModelKnowledge {
        if self.feedforward {
            ModelKnowledge::Nominal
        } else {
            ModelKnowledge::InputGain
        }
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        wmr_model(ctx, KIND.name, NEEDS)?;
        self.check_value("controller", Rule::ANY)?;
        check_observer(self.disturbance_observer.as_ref(), ctx)?;
        Ok(Vec::new())
    }
    fn lug_model(&self) -> Option<u32> {
        self.disturbance_observer
            .as_ref()
            .and_then(ObserverConfig::lug_model)
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        let model = wmr_model(ctx, KIND.name, NEEDS)?;
        let pid = Built::new(Box::new(Pid::new(
            self.clone(),
            model.params.clone(),
            ctx.dt_s,
            ctx.input_limit,
        )));
        with_observer(self.disturbance_observer.as_ref(), ctx, model, pid)
    }
}

/// The PID baseline. See the module docs for the law.
#[derive(Debug, Clone)]
pub struct Pid {
    config: PidConfig,
    model: WmrParams,
    dt_s: Real,
    torque_limit_nm: Option<Real>,
    integral: [Real; 2],
    last_error: Option<[Real; 2]>,
    error_rate: [Real; 2],
}

impl Pid {
    /// A PID on the nominal model `nominal` (its soil ripple, slope and soil change are
    /// ignored), with the actuator limit it must respect for anti-windup.
    pub fn new(
        config: PidConfig,
        nominal: WmrParams,
        dt_s: Real,
        torque_limit_nm: Option<Real>,
    ) -> Self {
        Pid {
            config,
            model: nominal,
            dt_s,
            torque_limit_nm,
            integral: [0.0; 2],
            last_error: None,
            error_rate: [0.0; 2],
        }
    }
}

impl Controller for Pid {
    fn name(&self) -> &str {
        "pid"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let c = &self.config;
        let mut xd = [0.0; 2];
        obs.reference.desired(obs.step, &mut xd);
        let e = [xd[0] - obs.state[0], xd[1] - obs.state[1]];
        // Filtered derivative of the error (backward difference through a first-order lag).
        if let Some(prev) = self.last_error {
            let blend = self.dt_s / (c.derivative_filter_s + self.dt_s);
            for i in 0..2 {
                let raw = (e[i] - prev[i]) / self.dt_s;
                self.error_rate[i] += blend * (raw - self.error_rate[i]);
            }
        }
        self.last_error = Some(e);
        let mut a_fb = [0.0; 2];
        for i in 0..2 {
            a_fb[i] = c.kp[i] * e[i] + self.integral[i] + c.kd[i] * self.error_rate[i];
        }
        let mut tau = self.model.accel_to_torque(a_fb);
        if c.feedforward {
            let k = obs.step + c.preview_steps;
            let (mut now, mut next) = ([0.0; 2], [0.0; 2]);
            obs.reference.desired(k, &mut now);
            obs.reference.desired(k + 1, &mut next);
            let rate = [
                (next[0] - now[0]) / self.dt_s,
                (next[1] - now[1]) / self.dt_s,
            ];
            let ff = self.model.nominal_inverse_dynamics(now, rate);
            tau[0] += ff[0];
            tau[1] += ff[1];
        }
        let mut excess_accel = [0.0; 2];
        let mut time_s = 1.0;
        if let (Some(limit), AntiWindup::BackCalculation(b)) =
            (self.torque_limit_nm, &c.anti_windup)
        {
            time_s = b.time_s;
            let clipped = [
                tau[0].clamp(-limit, limit) - tau[0],
                tau[1].clamp(-limit, limit) - tau[1],
            ];
            excess_accel = self.model.input_accel(clipped);
        }
        for i in 0..2 {
            // A channel without integral action has nothing to wind up (and nothing that
            // would bring a back-calculated integrator back once saturation ends).
            if c.ki[i] > 0.0 {
                self.integral[i] += self.dt_s * (c.ki[i] * e[i] + excess_accel[i] / time_s);
            }
        }
        command[0] = tau[0];
        command[1] = tau[1];
    }
}
