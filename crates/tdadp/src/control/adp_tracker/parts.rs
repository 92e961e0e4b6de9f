//! What the tracker is assembled from: the tracking cost eq. (46) (diagonal: one cost per
//! channel, [`StageCost::channel`]), the channels' networks, the run's own facts.

use super::*;

/// One channel's networks.
#[derive(Debug)]
pub struct TrackerChannel {
    /// φ_ce,i on e.
    pub critic_basis: Box<dyn Basis>,
    /// Critic-e channel i.
    pub critic: Critic,
    /// φ_tae,i on e.
    pub action_basis: Box<dyn Basis>,
    /// Action-e channel i (one output).
    pub action: TargetRegression,
    /// φ_De,i on e.
    pub resistance_basis: Box<dyn Basis>,
    /// Resistance-e channel i (one output).
    pub resistance: TargetRegression,
    /// φ_De,i is the same function as φ_tae,i (same terms and nodes): evaluate it once.
    pub resistance_shares_action_basis: bool,
    /// Identifier channel i on z.
    pub identifier: IdentifierChannel,
}

/// What a built tracker knows of its run besides its settings (from the controller's
/// context).
#[derive(Debug, Clone)]
pub struct TrackerRun {
    /// Last step with probing noise (`noise_fraction` of the run's steps).
    pub noise_until_step: usize,
    /// Actuator limit the controller knows (its identifier uses the saturated command).
    pub torque_limit: Option<Real>,
    /// Seed of the probing noise's phases.
    pub seed: u64,
    /// Sampling period, s.
    pub dt_s: Real,
}

/// What [`AdpTracker::new`] needs besides the settings.
pub struct TrackerParts {
    /// The per-channel networks with their initial weights.
    pub channels: Vec<TrackerChannel>,
    /// The known input gain g (n × n, invertible).
    pub g: DMatrix<Real>,
    /// The weights of the tracking cost eq. (46): P1–P3, S1–S3 and P0 diagonals.
    pub cost: StageCost,
}
