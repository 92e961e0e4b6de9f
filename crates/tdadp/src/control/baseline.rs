//! What the three model-based baselines (`pid`, `smith-pi`, `lqi`) share: the anti-windup
//! schemes of their integrators ([`AntiWindup`], [`IntegratorWindup`]) and the prologue of their
//! build (the WMR's nominal model, the optional disturbance observer around the controller).

use super::controller::Controller;
use super::nominal::wmr_model;
use super::registry::{Built, ControllerContext};
use crate::Real;
use crate::config::{NoSettings, Rule};
use crate::control::disturbance::{ObserverConfig, with_observer};
use crate::error::ConfigError;
use crate::plant::wmr::{WmrModel, WmrParams};

/// What a baseline needs of the plant: a WMR, for its nominal model.
const NEEDS: &str = "its nominal model";

settings! {
    /// Back-calculation settings.
    pub struct BackCalculation {
        /// Tracking time constant T_t.
        time_s: Real = 0.02; "s"; Rule::POSITIVE,
    }
}

kinded! {
    /// How the integrator is kept from winding up while the actuator saturates (`pid`,
    /// `smith-pi`).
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

/// The anti-windup law of a two-channel integrator, resolved from a controller's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum WindupLaw {
    /// z(k+1) = z + T Ki e whatever the saturation.
    None,
    /// z(k+1) = z + T (Ki e + Γ (sat τ − τ) / T_t): the excess torque, as an acceleration of
    /// the nominal model, drives the integrator back with time constant T_t.
    BackCalculation {
        /// T_t (s).
        time_s: Real,
    },
    /// z(k+1) = z while any channel saturates (|τ_i| > limit).
    Freeze,
}

impl From<&AntiWindup> for WindupLaw {
    fn from(a: &AntiWindup) -> Self {
        match a {
            AntiWindup::None(_) => WindupLaw::None,
            AntiWindup::BackCalculation(b) => WindupLaw::BackCalculation { time_s: b.time_s },
        }
    }
}

/// The integrator `z(k+1) = z + T (Ki e + correction)` of a baseline, per channel [v, ω], with
/// the anti-windup of [`WindupLaw`] against the actuator limit. A channel with `Ki = 0` has
/// nothing to wind up (and nothing that would bring a back-calculated integrator back once the
/// saturation ends): it stays at 0. No allocation.
#[derive(Debug, Clone)]
pub(crate) struct IntegratorWindup {
    law: WindupLaw,
    gain: [Real; 2],
    dt_s: Real,
    torque_limit_nm: Option<Real>,
    /// z, in the units of `gain · e · T`.
    pub(crate) state: [Real; 2],
}

impl IntegratorWindup {
    /// A zero integrator of gain `gain` (Ki per channel) sampled every `dt_s`, against the
    /// actuator limit `torque_limit_nm` (none: no saturation, no anti-windup action).
    pub(crate) fn new(
        law: WindupLaw,
        gain: [Real; 2],
        dt_s: Real,
        torque_limit_nm: Option<Real>,
    ) -> Self {
        IntegratorWindup {
            law,
            gain,
            dt_s,
            torque_limit_nm,
            state: [0.0; 2],
        }
    }

    /// One step on the error `error` after the controller asked for the torques `tau`
    /// (before saturation); `model` maps a torque excess to accelerations (back-calculation).
    #[inline]
    pub(crate) fn update(&mut self, error: [Real; 2], tau: [Real; 2], model: &WmrParams) {
        let mut correction = [0.0; 2];
        let mut time_s = 1.0;
        if let Some(limit) = self.torque_limit_nm {
            match self.law {
                WindupLaw::None => {}
                WindupLaw::BackCalculation { time_s: t } => {
                    time_s = t;
                    correction = model.input_accel([
                        tau[0].clamp(-limit, limit) - tau[0],
                        tau[1].clamp(-limit, limit) - tau[1],
                    ]);
                }
                WindupLaw::Freeze => {
                    if tau[0].abs() > limit || tau[1].abs() > limit {
                        return;
                    }
                }
            }
        }
        for i in 0..2 {
            if self.gain[i] > 0.0 {
                self.state[i] += self.dt_s * (self.gain[i] * error[i] + correction[i] / time_s);
            }
        }
    }
}

/// The build of a baseline of kind `kind`: the WMR's nominal model (an error naming
/// `controller.kind` on another plant) handed to `make`, the controller it makes wrapped in the
/// disturbance observer `observer` if there is one.
pub(crate) fn build_on_wmr(
    ctx: &ControllerContext<'_>,
    kind: &str,
    observer: Option<&ObserverConfig>,
    make: impl FnOnce(&WmrModel) -> Result<Box<dyn Controller>, ConfigError>,
) -> Result<Built, ConfigError> {
    let model = wmr_model(ctx, kind, NEEDS)?;
    let controller = Built::new(make(model)?);
    with_observer(observer, ctx, model, controller)
}

/// The WMR's nominal model a baseline of kind `kind` is designed on (an error naming
/// `controller.kind` on another plant).
pub(crate) fn baseline_model<'a>(
    ctx: &ControllerContext<'a>,
    kind: &str,
) -> Result<&'a WmrModel, ConfigError> {
    wmr_model(ctx, kind, NEEDS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::wmr::WmrModelConfig;

    const DT: Real = 0.001;
    const LIMIT: Real = 10.0;

    fn model() -> WmrParams {
        WmrModelConfig::default().params()
    }

    #[test]
    fn without_saturation_every_law_integrates_ki_e() {
        // |τ| below the limit: z(k+1) = z + T Ki e for all three laws (the correction is
        // Γ·0 = 0 and nothing freezes); the channel with Ki = 0 stays at 0.
        for law in [
            WindupLaw::None,
            WindupLaw::BackCalculation { time_s: 0.02 },
            WindupLaw::Freeze,
        ] {
            let mut z = IntegratorWindup::new(law, [400.0, 0.0], DT, Some(LIMIT));
            z.update([0.5, 0.5], [3.0, -3.0], &model());
            let want: [Real; 2] = [DT * 400.0 * 0.5, 0.0];
            assert_eq!(
                z.state.map(Real::to_bits),
                want.map(Real::to_bits),
                "{law:?}"
            );
        }
    }

    #[test]
    fn back_calculation_balances_the_error_at_the_saturation_excess() {
        // τ1 past the limit by Δ: the correction is c = Γ [−Δ, 0] (an acceleration). With
        // e_i = −c_i / (T_t Ki) the rate Ki e + c / T_t is 0 to rounding (|c| ~ 1e2 here:
        // 1e-12 absolute is a few ulps of the two terms), so z stays at 0; without
        // anti-windup it moves by T Ki e.
        let (ki, t_t, excess) = (400.0, 0.02, 5.0);
        let c = model().input_accel([-excess, 0.0]);
        let e = [-c[0] / (t_t * ki), -c[1] / (t_t * ki)];
        let tau = [LIMIT + excess, 0.0];
        let mut z = IntegratorWindup::new(
            WindupLaw::BackCalculation { time_s: t_t },
            [ki; 2],
            DT,
            Some(LIMIT),
        );
        z.update(e, tau, &model());
        assert!(z.state.iter().all(|s| s.abs() < 1e-12), "{:?}", z.state);
        let mut plain = IntegratorWindup::new(WindupLaw::None, [ki; 2], DT, Some(LIMIT));
        plain.update(e, tau, &model());
        assert!((plain.state[0] - DT * ki * e[0]).abs() < 1e-15);
        assert!(plain.state[0].abs() > 1e-6);
    }

    #[test]
    fn freeze_holds_the_integrator_while_a_channel_saturates() {
        let mut z = IntegratorWindup::new(WindupLaw::Freeze, [1.0; 2], DT, Some(LIMIT));
        z.update([1.0, 1.0], [0.0, -(LIMIT + 1.0)], &model());
        assert_eq!(
            z.state.map(Real::to_bits),
            [0.0 as Real; 2].map(Real::to_bits)
        );
        // No limit: nothing saturates, σ integrates.
        let mut free = IntegratorWindup::new(WindupLaw::Freeze, [1.0; 2], DT, None);
        free.update([1.0, 1.0], [0.0, -(LIMIT + 1.0)], &model());
        assert_eq!(free.state.map(Real::to_bits), [DT; 2].map(Real::to_bits));
    }
}
