//! `smith-pi`: a discrete Smith-predictor PI for the WMR with an estimated input delay.
//!
//! The plant is eq. (1) with the WMR of eq. (70)–(73): the command τ(k) reaches the wheels
//! T2(k) samples later, saturated. With D = T̂2 (`input_delay_estimate`), sat(·) the actuator
//! limit, u(j) = sat(τ(j)) the command the plant will get (the saturation acts after the delay,
//! on the same value, so the controller knows it now) and F(ξ, τ) = ξ + T (f_nom(ξ) + Γ τ) the
//! Euler step of eq. (72) on the controller's own nominal model (`[controller.model]`: flat
//! ground, nominal soil, no lug ripple; the state-delay term −d2 ω ω(k − T1) evaluated at the
//! undelayed ω), per step k:
//!
//! ```text
//! p(k)      = F(…F(F(ξ(k), u(k−D)), u(k−D+1))…, u(k−1))     prediction of ξ(k+D) from the
//!                                                           measurement and the D commands in flight
//! c(k)      = ξ(k) − p(k−D)                                  measured minus delayed prediction (0 for k < D)
//! c_f(k)    = c_f(k−1) + α (c(k) − c_f(k−1)),  α = T / (T_c + T)   (T_c = 0: c_f = c)
//! ξ̂(k+D)   = p(k) + c_f(k)
//! e(k)      = ξ_d(k+D) − ξ̂(k+D)                            the PI acts on the predicted error
//! a_fb      = Kp e + z                                      per channel, acceleration units
//! τ(k)      = τ_ff(k+D) + B⁻¹M a_fb                         τ_ff: none, B⁻¹M ξ̇_d, or the nominal
//!                                                           inverse dynamics at ξ_d(k+D)
//! z(k+1)    = z + T (Ki e + Γ (sat τ − τ) / T_t)            back-calculation anti-windup
//! ```
//!
//! With the model exact and the true delay equal to D, c = 0 and the PI sees the delay-free
//! plant; a constant unmodelled acceleration d (a slope, a soil change, a mass error) makes
//! c = D T d, exactly the drift the rollout missed, so ξ̂ stays unbiased and the integrator
//! removes the steady-state error. The controller keeps two rings of D entries (the commands in
//! flight and the predictions made), sized at build: `control` allocates nothing.
//!
//! Model knowledge: `nominal model` whatever the feedforward, since the predictor rolls the
//! nominal drift f_nom forward.

use super::baseline::{AntiWindup, IntegratorWindup, baseline_model, build_on_wmr};
use super::controller::{Controller, ControllerReport, Observation, Weights};
use super::nominal::{Feedforward, saturate};
use super::registry::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, read_settings,
};
use crate::Real;
use crate::config::{Rule, Setting};
use crate::control::disturbance::{ObserverConfig, check_observer};
use crate::delay::MAX_DELAY_STEPS;
use crate::error::{ConfigError, Warning};
use crate::plant::Model;
use crate::plant::wmr::WmrModel;

/// The `smith-pi` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "smith-pi",
    summary: "Smith-predictor PI on the nominal model, with feedforward and anti-windup (wmr plants)",
    read: read_settings::<SmithPiConfig>,
};

settings! {
    /// Settings of the Smith-predictor PI (`[controller]` with `kind = "smith-pi"`).
    pub struct SmithPiConfig {
        /// Proportional gain per channel [v, ω] on the predicted error.
        kp: [Real; 2] = [40.0, 40.0]; "1/s"; Rule::NON_NEGATIVE,
        /// Integral gain per channel (0 = no integrator).
        ki: [Real; 2] = [400.0, 400.0]; "1/s²"; Rule::NON_NEGATIVE,
        /// D = T̂2: the predictor rolls the nominal model over the D commands in flight (0 = no
        /// prediction).
        input_delay_estimate: usize = 12; "samples"; Rule::samples(MAX_DELAY_STEPS),
        /// Time constant T_c of the first-order filter on the correction ξ(k) − p(k−D) (0 =
        /// unfiltered).
        correction_filter_s: Real = 0.0; "s"; Rule::NON_NEGATIVE,
        /// Anti-windup scheme: `"none"` or `{ kind = "back-calculation", time_s }`, as for `pid`.
        anti_windup: AntiWindup = AntiWindup::default(); shown "back-calculation, 0.02 s"; "–"; Rule::ANY,
        /// `"none"`, `"reference"` (B⁻¹M ξ̇_d: the input gain only) or `"nominal"` (the nominal
        /// inverse dynamics), evaluated at ξ_d(k+D).
        feedforward: Feedforward = Feedforward::Nominal; shown "`\"nominal\"`"; "–"; Rule::ANY,
        /// The disturbance observer, `[controller.disturbance_observer]` (the `-dob` variants:
        /// the servo's bias and lug-ripple observer with preview, docs/servo.md §6; absent: none).
        #[serde(skip_serializing_if = "Option::is_none")]
        disturbance_observer: Option<ObserverConfig> = None; "–"; Rule::ANY,
    }
}

impl SmithPiConfig {
    /// Checks the settings alone (errors name the key under `controller.`).
    pub fn check_settings(&self) -> Result<(), ConfigError> {
        self.check_value("controller", Rule::ANY)
    }
}

impl ControllerSettings for SmithPiConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(4)
    }
    /// The predictor rolls the nominal model (drift and input gain) forward.
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::Nominal
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        baseline_model(ctx, KIND.name)?;
        self.check_settings()?;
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
                self.check_settings()?;
                Ok(Box::new(SmithPi::new(
                    self.clone(),
                    model.clone(),
                    ctx.input_limit,
                )))
            },
        )
    }
}

/// The Smith-predictor PI. See the module docs for the law.
#[derive(Debug, Clone)]
pub struct SmithPi {
    config: SmithPiConfig,
    model: WmrModel,
    torque_limit_nm: Option<Real>,
    alpha: Real,
    /// u(k−D) … u(k−1) (the oldest at `head`), flattened pairs.
    in_flight: Vec<Real>,
    /// p(k−D) … p(k−1) (the oldest at `head`), flattened pairs.
    predictions: Vec<Real>,
    head: usize,
    steps: usize,
    correction: [Real; 2],
    integral: IntegratorWindup,
    last_prediction: [Real; 2],
}

impl SmithPi {
    /// The controller for checked settings on the nominal `model` (sampled at the scenario's
    /// period), with the actuator limit it must respect.
    pub fn new(config: SmithPiConfig, model: WmrModel, torque_limit_nm: Option<Real>) -> Self {
        let slots = config.input_delay_estimate.max(1);
        let alpha = model.dt_s / (config.correction_filter_s + model.dt_s);
        let integral = IntegratorWindup::new(
            (&config.anti_windup).into(),
            config.ki,
            model.dt_s,
            torque_limit_nm,
        );
        SmithPi {
            config,
            model,
            torque_limit_nm,
            alpha,
            in_flight: vec![0.0; 2 * slots],
            predictions: vec![0.0; 2 * slots],
            head: 0,
            steps: 0,
            correction: [0.0; 2],
            integral,
            last_prediction: [0.0; 2],
        }
    }

    /// ξ̂(k+D) of the last step: the corrected prediction the PI acted on.
    pub fn last_prediction(&self) -> [Real; 2] {
        self.last_prediction
    }

    /// c_f(k) of the last step: the (filtered) measured-minus-predicted correction.
    pub fn correction(&self) -> [Real; 2] {
        self.correction
    }

    /// p(k): the nominal model rolled over the D commands in flight from `xi`, oldest first.
    fn rollout(&self, xi: [Real; 2]) -> [Real; 2] {
        let slots = self.in_flight.len() / 2;
        let mut p = xi;
        let mut next = [0.0; 2];
        for j in 0..self.config.input_delay_estimate {
            let s = (self.head + j) % slots;
            let u = [self.in_flight[2 * s], self.in_flight[2 * s + 1]];
            self.model.predict(&p, &u, &mut next);
            p = next;
        }
        p
    }
}

impl Controller for SmithPi {
    fn name(&self) -> &str {
        "smith-pi"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let d = self.config.input_delay_estimate;
        let xi = [obs.state[0], obs.state[1]];
        // 1. p(k) = ξ̂(k+D|k), then the correction by the prediction made D steps ago.
        let p = self.rollout(xi);
        if d > 0 && self.steps >= d {
            let h = self.head;
            let old = [self.predictions[2 * h], self.predictions[2 * h + 1]];
            for i in 0..2 {
                let raw = xi[i] - old[i];
                self.correction[i] += self.alpha * (raw - self.correction[i]);
            }
        }
        let predicted = [p[0] + self.correction[0], p[1] + self.correction[1]];
        self.last_prediction = predicted;
        // 2. PI on the predicted error, feedforward at k + D.
        let c = &self.config;
        let mut xd = [0.0; 2];
        obs.reference.desired(obs.step + d, &mut xd);
        let e = [xd[0] - predicted[0], xd[1] - predicted[1]];
        let a_fb = [
            c.kp[0] * e[0] + self.integral.state[0],
            c.kp[1] * e[1] + self.integral.state[1],
        ];
        let mut tau = self.model.params.accel_to_torque(a_fb);
        let ff = c
            .feedforward
            .torque(&self.model, obs.reference, obs.step + d);
        tau[0] += ff[0];
        tau[1] += ff[1];
        // 3. Anti-windup and the command the plant will get.
        let applied = saturate(tau, self.torque_limit_nm);
        self.integral.update(e, tau, &self.model.params);
        // 4. The rings: u(k) replaces u(k−D), p(k) replaces p(k−D).
        if d > 0 {
            let h = self.head;
            self.in_flight[2 * h] = applied[0];
            self.in_flight[2 * h + 1] = applied[1];
            self.predictions[2 * h] = p[0];
            self.predictions[2 * h + 1] = p[1];
            self.head = (h + 1) % (self.in_flight.len() / 2);
        }
        self.steps += 1;
        command[0] = tau[0];
        command[1] = tau[1];
    }

    fn diagnostic_names(&self) -> Vec<String> {
        [
            "predicted_v",
            "predicted_omega",
            "correction_v",
            "correction_omega",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    }

    fn diagnostics(&self, out: &mut [Real]) {
        out[0] = self.last_prediction[0];
        out[1] = self.last_prediction[1];
        out[2] = self.correction[0];
        out[3] = self.correction[1];
    }

    fn report(&self) -> ControllerReport {
        let c = &self.config;
        match serde_json::json!({
            "kp": c.kp,
            "ki": c.ki,
            "input_delay_estimate": c.input_delay_estimate,
            "correction_filter_s": c.correction_filter_s,
            "integral_end": self.integral.state,
            "correction_end": self.correction,
        }) {
            serde_json::Value::Object(map) => ControllerReport(map),
            _ => ControllerReport::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::wmr::WmrModelConfig;
    use crate::reference::ReferenceConfig;

    #[test]
    fn the_prediction_is_exact_on_the_nominal_model_with_the_true_delay() {
        // Drive the nominal model by hand with an input delay of D = 5 and the controller's
        // commands, saturated: once the rings are full the predictor must reproduce ξ(k+D) to
        // rounding, and the correction must stay at zero.
        let dt = 0.001;
        let model = WmrModel {
            params: WmrModelConfig::default().params(),
            dt_s: dt,
        };
        let config = SmithPiConfig {
            input_delay_estimate: 5,
            ..SmithPiConfig::default()
        };
        let mut ctl = SmithPi::new(config, model.clone(), Some(10.0));
        let reference = ReferenceConfig::Paper(Default::default()).build(dt, 2);
        let mut xi = [1.0, 0.1];
        let mut sent: Vec<[Real; 2]> = vec![[0.0; 2]; 5];
        let mut states = vec![xi];
        let mut predictions = Vec::new();
        for k in 0..200 {
            let mut cmd = [0.0; 2];
            ctl.control(
                &Observation {
                    step: k,
                    state: &xi,
                    measurements: &[],
                    reference: reference.as_ref(),
                    new_episode: false,
                },
                &mut cmd,
            );
            predictions.push(ctl.last_prediction());
            sent.push(saturate([cmd[0], cmd[1]], Some(10.0)));
            // ξ(k+1) = F(ξ(k), u(k − 5)).
            let mut next = [0.0; 2];
            model.predict(&xi, &sent[k], &mut next);
            xi = next;
            states.push(xi);
        }
        for k in 10..190 {
            for i in 0..2 {
                assert!(
                    (predictions[k][i] - states[k + 5][i]).abs() < 1e-12,
                    "k {k}: {:?} vs {:?}",
                    predictions[k],
                    states[k + 5]
                );
            }
        }
        let c = ctl.correction();
        assert!(c[0].abs() < 1e-12 && c[1].abs() < 1e-12, "{c:?}");
        // The test saturates: the rings must hold the saturated commands.
        assert!(
            sent.iter()
                .any(|u| u[0].abs() >= 10.0 || u[1].abs() >= 10.0)
        );
    }

    #[test]
    fn a_bad_setting_names_its_key() {
        for (config, key) in [
            (
                SmithPiConfig {
                    correction_filter_s: -1.0,
                    ..SmithPiConfig::default()
                },
                "controller.correction_filter_s",
            ),
            (
                SmithPiConfig {
                    ki: [1.0, Real::NAN],
                    ..SmithPiConfig::default()
                },
                "controller.ki[1]",
            ),
            (
                SmithPiConfig {
                    input_delay_estimate: MAX_DELAY_STEPS + 1,
                    ..SmithPiConfig::default()
                },
                "controller.input_delay_estimate",
            ),
            (
                SmithPiConfig {
                    anti_windup: AntiWindup::BackCalculation(
                        super::super::baseline::BackCalculation { time_s: 0.0 },
                    ),
                    ..SmithPiConfig::default()
                },
                "controller.anti_windup.time_s",
            ),
        ] {
            assert_eq!(config.check_settings().unwrap_err().key(), Some(key));
        }
    }
}
