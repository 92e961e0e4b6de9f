//! What the model-based WMR baselines (`pid`, `smith-pi`, `lqi`) share: the nominal model they
//! get from `[controller.model]` (never the true plant) and the feedforward choices.
//!
//! The nominal model is the Euler step of eq. (72) on flat ground with the nominal soil, no lug
//! ripple and no delay ([`WmrModel`]): `F(ξ, τ) = ξ + T (f_nom(ξ) + Γ τ)` with `Γ = M⁻¹ B`
//! (eq. (71)). The feedforward of a baseline, evaluated at a reference sample `j` (the caller
//! previews it), with `ξ̇_d(j) = (ξ_d(j+1) − ξ_d(j)) / T`:
//!
//! ```text
//! none        τ_ff = 0                                   (the feedback carries everything)
//! reference   τ_ff = B⁻¹ M ξ̇_d(j)                        (uses the input gain only)
//! nominal     τ_ff = nominal inverse dynamics at (ξ_d(j), ξ̇_d(j)), i.e. F(ξ_d(j), τ_ff) = ξ_d(j+1)
//! ```

use super::ControllerContext;
use crate::Real;
use crate::error::ConfigError;
use crate::plant::Model;
use crate::plant::wmr::WmrModel;
use crate::reference::Reference;
use serde::{Deserialize, Serialize};

/// What a baseline adds to its feedback (previewed by the caller's input-delay estimate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feedforward {
    /// No feedforward: the feedback (and its integrator) carries everything.
    None,
    /// `B⁻¹ M ξ̇_d`: the torque of the reference's acceleration alone.
    Reference,
    /// The nominal model's inverse dynamics at the reference (its soil resistance and viscous
    /// losses too). Default.
    #[default]
    Nominal,
}

impl Feedforward {
    /// The feedforward torque at reference sample `j` (N·m per wheel side), on `model`.
    /// Does not allocate.
    pub fn torque(self, model: &WmrModel, reference: &dyn Reference, j: usize) -> [Real; 2] {
        if self == Feedforward::None {
            return [0.0; 2];
        }
        let (mut now, mut next) = ([0.0; 2], [0.0; 2]);
        reference.desired(j, &mut now);
        reference.desired(j + 1, &mut next);
        match self {
            Feedforward::None => [0.0; 2],
            Feedforward::Reference => model.params.accel_to_torque([
                (next[0] - now[0]) / model.dt_s,
                (next[1] - now[1]) / model.dt_s,
            ]),
            Feedforward::Nominal => {
                let mut tau = [0.0; 2];
                model.inverse(&now, &next, &mut tau);
                tau
            }
        }
    }
}

/// The WMR model a controller of kind `kind` needs (its feedback acts in the coordinates of
/// ξ = [v, ω]); on any other plant an error naming `controller.kind` and what the controller
/// needs of the WMR (`needs`, e.g. "its nominal model").
pub(crate) fn wmr_model<'a>(
    ctx: &ControllerContext<'a>,
    kind: &str,
    needs: &str,
) -> Result<&'a WmrModel, ConfigError> {
    ctx.model
        .and_then(|m| m.as_any().downcast_ref::<WmrModel>())
        .ok_or_else(|| {
            ConfigError::invalid(
                "controller.kind",
                format!("\"{kind}\""),
                format!(
                    "\"{kind}\" needs plant.kind = \"wmr\" ({needs}), not \"{}\"",
                    ctx.plant_kind
                ),
            )
        })
}

/// The actuator limit applied to a command, per channel (none: unchanged).
#[inline]
pub(crate) fn saturate(tau: [Real; 2], limit: Option<Real>) -> [Real; 2] {
    match limit {
        Some(l) => [tau[0].clamp(-l, l), tau[1].clamp(-l, l)],
        None => tau,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::wmr::WmrModelConfig;
    use crate::reference::ReferenceConfig;

    #[test]
    fn the_nominal_feedforward_takes_the_model_along_the_reference() {
        let dt = 0.001;
        let model = WmrModel {
            params: WmrModelConfig::default().params(),
            dt_s: dt,
        };
        let reference = ReferenceConfig::Paper(Default::default()).build(dt, 2);
        let (mut now, mut next, mut predicted) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        reference.desired(500, &mut now);
        reference.desired(501, &mut next);
        let tau = Feedforward::Nominal.torque(&model, reference.as_ref(), 500);
        model.predict(&now, &tau, &mut predicted);
        for i in 0..2 {
            assert!(
                (predicted[i] - next[i]).abs() < 1e-12,
                "{predicted:?} {next:?}"
            );
        }
        let none = Feedforward::None.torque(&model, reference.as_ref(), 500);
        assert_eq!(none.map(Real::to_bits), [0; 2]);
        // The reference feedforward is the nominal one without the drift.
        let plain = Feedforward::Reference.torque(&model, reference.as_ref(), 500);
        assert!((plain[0] - tau[0]).abs() > 0.1);
    }
}

plain_setting!(Feedforward);
