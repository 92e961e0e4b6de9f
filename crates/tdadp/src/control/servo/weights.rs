//! The servo's networks as `weights.json` holds them: the fixed order, the raw-coordinate
//! views, and loading an earlier run's weights.

use super::*;

impl AdpServo {
    /// The networks in the fixed order of [`Controller::visit_weights`].
    pub(super) const NETWORKS: [&'static str; 4] = ["critic", "actor", "identifier", "resistance"];

    /// The weights of network `net` (an index into [`Self::NETWORKS`]) of channel `c`, None
    /// past the network's channels.
    pub(super) fn network(&self, net: usize, c: usize) -> Option<&[Real]> {
        let id = self.observer.layout.identifier_len();
        match (net, c) {
            (0, 0) => Some(&self.critic_raw),
            (1, 0 | 1) => Some(&self.actor_raw[c]),
            (2, 0 | 1) => Some(&self.observer.filters[c].theta[..id]),
            (3, 0 | 1) => Some(&self.observer.filters[c].theta[id..self.observer.layout.len]),
            _ => None,
        }
    }

    /// Loads critic, actor, identifier and resistance weights already checked for length.
    pub(super) fn set_weights(&mut self, w: &Weights) {
        let p = &w.0["critic"][0];
        let mut pt = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                pt[i][j] = p[4 * i + j] / (self.scale[i] * self.scale[j]);
            }
            for c in 0..2 {
                self.actor.k[c][i] = w.0["actor"][c][i] / self.scale[i];
            }
        }
        let start = learning::weights_of(&pt);
        self.lstd.reset_to(start);
        self.model_critic
            .reset_to(start, self.derived.critic_initial_covariance);
        self.critic_start = start;
        let id = self.observer.layout.identifier_len();
        for c in 0..2 {
            self.observer.filters[c].theta[..id].copy_from_slice(&w.0["identifier"][c]);
            self.observer.filters[c].theta[id..self.observer.layout.len]
                .copy_from_slice(&w.0["resistance"][c]);
        }
        self.refresh_exports();
    }
}
