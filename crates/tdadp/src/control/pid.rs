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

pub use super::baseline::{AntiWindup, BackCalculation};
use super::baseline::{IntegratorWindup, baseline_model, build_on_wmr};
use super::controller::{Controller, Observation, Weights};
use super::registry::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, read_settings,
};
use crate::Real;
use crate::config::{Rule, Setting};
use crate::control::disturbance::{ObserverConfig, check_observer};
use crate::error::{ConfigError, Warning};
use crate::plant::wmr::WmrParams;

/// The `pid` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "pid",
    summary: "PID with nominal-model feedforward, preview and anti-windup (wmr plants)",
    read: read_settings::<PidConfig>,
};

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
        baseline_model(ctx, KIND.name)?;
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
        build_on_wmr(
            ctx,
            KIND.name,
            self.disturbance_observer.as_ref(),
            |model| {
                Ok(Box::new(Pid::new(
                    self.clone(),
                    model.params.clone(),
                    ctx.dt_s,
                    ctx.input_limit,
                )))
            },
        )
    }
}

/// The PID baseline. See the module docs for the law.
#[derive(Debug, Clone)]
pub struct Pid {
    config: PidConfig,
    model: WmrParams,
    dt_s: Real,
    integral: IntegratorWindup,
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
        let integral = IntegratorWindup::new(
            (&config.anti_windup).into(),
            config.ki,
            dt_s,
            torque_limit_nm,
        );
        Pid {
            config,
            model: nominal,
            dt_s,
            integral,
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
            a_fb[i] = c.kp[i] * e[i] + self.integral.state[i] + c.kd[i] * self.error_rate[i];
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
        self.integral.update(e, tau, &self.model);
        command[0] = tau[0];
        command[1] = tau[1];
    }
}
