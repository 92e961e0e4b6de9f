//! What the tracker is assembled from: the tracking cost eq. (46), the channels' networks, the
//! run's own facts.

use super::*;

/// Per-channel weights of the tracking cost eq. (46), diagonal: channel i takes `e_i`, `e_i(k−T̂1)`,
/// `τ_e,i`, `τ_e,i(k−T̂2)` and `Δ̂_e,i`.
#[derive(Debug, Clone)]
pub struct TrackingCost {
    /// P1, P2, P3 diagonals.
    pub p: [Vec<Real>; 3],
    /// S1, S2, S3 diagonals.
    pub s: [Vec<Real>; 3],
    /// P0 diagonal.
    pub p0: Vec<Real>,
}

impl TrackingCost {
    /// r_e,i of eq. (46) for channel i.
    pub fn channel(&self, i: usize, e: Real, e_del: Real, u: Real, u_del: Real, d: Real) -> Real {
        self.p[0][i] * e * e
            + 2.0 * self.p[1][i] * e * e_del
            + self.p[2][i] * e_del * e_del
            + self.s[0][i] * u * u
            + 2.0 * self.s[1][i] * u * u_del
            + self.s[2][i] * u_del * u_del
            - self.p0[i] * d * d
    }
}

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
    /// The cost weights.
    pub cost: TrackingCost,
}
