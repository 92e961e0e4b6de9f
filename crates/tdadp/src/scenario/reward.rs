//! `[reward]`: the weights of the stage cost an environment's reward is the negative of
//! ([`crate::experiment::env`]: eq. (20) on the tracking error, without the resistance term),
//! and the reward of a step that diverges.
//!
//! Every weight is a diagonal, one entry per state channel (`error_*`) or input channel
//! (`torque_*`). A weight left out is the scenario's ADP tracker's (`controller.p1` … `s3`: the
//! cost that controller minimizes) when its controller is the tracker, and otherwise the
//! constant of the table (the same as the tracker's defaults) on every channel. The section is
//! written in a resolved scenario only when a key is given.

use crate::Real;
use crate::config::{Rule, Setting, check_vector};
use crate::error::ConfigError;

settings! {
    /// `[reward]` (docs/scenario.md).
    pub struct RewardConfig {
        /// p1: weight of e_i² per state channel (absent: the tracker's `p1`, else 1 on every
        /// channel).
        #[serde(skip_serializing_if = "Option::is_none")]
        error_weight: Option<Vec<Real>> = None; shown "tracker's `p1`, else 1"; "–"; Rule::NON_NEGATIVE,
        /// p2: weight of 2 e_i e_i(k − T̂1) (absent: the tracker's `p2`, else 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        error_cross_weight: Option<Vec<Real>> = None; shown "tracker's `p2`, else 0"; "–"; Rule::FINITE,
        /// p3: weight of e_i(k − T̂1)² (absent: the tracker's `p3`, else 0.1).
        #[serde(skip_serializing_if = "Option::is_none")]
        delayed_error_weight: Option<Vec<Real>> = None; shown "tracker's `p3`, else 0.1"; "–"; Rule::NON_NEGATIVE,
        /// s1: weight of τ_j² per input channel (absent: the tracker's `s1`, else 0.01).
        #[serde(skip_serializing_if = "Option::is_none")]
        torque_weight: Option<Vec<Real>> = None; shown "tracker's `s1`, else 0.01"; "–"; Rule::NON_NEGATIVE,
        /// s2: weight of 2 τ_j τ_j(k − T̂2) (absent: the tracker's `s2`, else 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        torque_cross_weight: Option<Vec<Real>> = None; shown "tracker's `s2`, else 0"; "–"; Rule::FINITE,
        /// s3: weight of τ_j(k − T̂2)² (absent: the tracker's `s3`, else 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        delayed_torque_weight: Option<Vec<Real>> = None; shown "tracker's `s3`, else 0"; "–"; Rule::NON_NEGATIVE,
        /// The reward of a step that diverges is minus this (absent: the stage cost with every
        /// error and command at its divergence bound).
        #[serde(skip_serializing_if = "Option::is_none")]
        divergence_cost: Option<Real> = None; shown "cost at the bounds"; "–"; Rule::NON_NEGATIVE,
    }
}

/// Three weights of a block as given ([p1, p2, p3] or [s1, s2, s3]; None: left out).
pub type GivenWeights<'a> = [Option<&'a Vec<Real>>; 3];

impl RewardConfig {
    /// The constants of a weight left out on a scenario whose controller is not the tracker:
    /// [p1, p2, p3], [s1, s2, s3].
    pub const CONSTANTS: ([Real; 3], [Real; 3]) = ([1.0, 0.0, 0.1], [0.01, 0.0, 0.0]);

    /// The given weights, [p1, p2, p3] then [s1, s2, s3].
    pub fn weights(&self) -> (GivenWeights<'_>, GivenWeights<'_>) {
        (
            [
                self.error_weight.as_ref(),
                self.error_cross_weight.as_ref(),
                self.delayed_error_weight.as_ref(),
            ],
            [
                self.torque_weight.as_ref(),
                self.torque_cross_weight.as_ref(),
                self.delayed_torque_weight.as_ref(),
            ],
        )
    }

    /// Checks every key (errors name `reward.KEY[i]`): its range, and one entry per state
    /// channel (n) or input channel (m).
    pub fn check(&self, n: usize, m: usize) -> Result<(), ConfigError> {
        self.check_value("reward", Rule::ANY)?;
        let (error, torque) = self.weights();
        let keys = [
            ("error_weight", error[0], n),
            ("error_cross_weight", error[1], n),
            ("delayed_error_weight", error[2], n),
            ("torque_weight", torque[0], m),
            ("torque_cross_weight", torque[1], m),
            ("delayed_torque_weight", torque[2], m),
        ];
        for (key, given, len) in keys {
            if let Some(w) = given {
                check_vector(&format!("reward.{key}"), w, len)?;
            }
        }
        Ok(())
    }
}
