//! The reward's stage cost: the weights of the scenario's `[reward]`
//! ([`crate::scenario::RewardConfig`]), each left out taken from the scenario's ADP tracker
//! (the cost that controller minimizes) or else the section's constant (the module docs of
//! [`super`] give the formula).

use crate::Real;
use crate::control::adp_tracker::TrackerConfig;
use crate::learning::cost::{Diagonal, StageCost};
use crate::scenario::{CheckedScenario, RewardConfig};

/// The stage cost of the reward of `checked` (no resistance term: Δ is not measured).
pub(super) fn stage_cost(checked: &CheckedScenario) -> StageCost {
    let s = checked.scenario();
    let (n, m) = s.plant.dims();
    let tracker = s.controller.as_any().downcast_ref::<TrackerConfig>();
    let (given_error, given_torque) = s.reward.weights();
    let (error_constants, torque_constants) = RewardConfig::CONSTANTS;
    let own_error = tracker.map(|t| [&t.p1, &t.p2, &t.p3]);
    let own_torque = tracker.map(|t| [&t.s1, &t.s2, &t.s3]);
    // The given weight, else the tracker's where it fits the plant, else the constant.
    let pick = |given: Option<&Vec<Real>>, own: Option<&Vec<Real>>, constant: Real, len: usize| {
        Diagonal(match (given, own) {
            (Some(w), _) => w.clone(),
            (None, Some(w)) if w.len() == len => w.clone(),
            _ => vec![constant; len],
        })
    };
    let block =
        |given: [Option<&Vec<Real>>; 3], own: Option<[&Vec<Real>; 3]>, c: [Real; 3], len| {
            [0, 1, 2].map(|i| pick(given[i], own.map(|o| o[i]), c[i], len))
        };
    StageCost {
        q: block(given_error, own_error, error_constants, n),
        r: block(given_torque, own_torque, torque_constants, m),
        q0: None,
    }
}

/// The reward of a step that diverges is minus this: `reward.divergence_cost`, or the stage
/// cost with every error and command at its divergence bound (finite).
pub(super) fn divergence_cost(checked: &CheckedScenario, cost: &StageCost) -> Real {
    let s = checked.scenario();
    s.reward.divergence_cost.unwrap_or_else(|| {
        let (n, m) = s.plant.dims();
        let worst_e = vec![s.limits.state_abs_max; n];
        let worst_u = vec![s.limits.command_abs_max; m];
        cost.by_channel(&worst_e, &worst_e, &worst_u, &worst_u)
            .abs()
            .min(Real::MAX)
    })
}
