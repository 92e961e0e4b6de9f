//! The servo's per-step state (histories, the integral, the error filter, the probe) and what
//! one step carries from its measurement to its command.

use super::*;
use crate::delay::DelayLine;

/// The per-step state: histories, the integral, the error filter, the probe.
#[derive(Debug, Clone)]
pub(super) struct State {
    pub(super) u_reg: DelayLine,
    /// The gain-error regressor ū: the feedback low-passed at 1/(T̂2 T) minus its slow mean.
    pub(super) u_slow: DelayLine,
    pub(super) u_fast_state: [Real; 2],
    pub(super) u_mean_state: [Real; 2],
    pub(super) bias_ff: DelayLine,
    /// The feedforward's disturbance estimate ŵ(k+D|k), per command.
    pub(super) w_ff: DelayLine,
    pub(super) sigma: [Real; 2],
    pub(super) s_prev: [Real; 4],
    pub(super) u_prev: [Real; 2],
    pub(super) u_applied_prev: [Real; 2],
    pub(super) prev_clean: bool,
    pub(super) col_start: [Real; CRITIC_LEN],
    pub(super) col_cost: Real,
    pub(super) col_steps: usize,
    pub(super) col_valid: bool,
    pub(super) s_now: [Real; 4],
    /// ê(k|k) of the error filter.
    pub(super) e_filt: [Real; 2],
    /// The innovation autocovariances at lags 0 and 1 per channel.
    pub(super) cov0: [Real; 2],
    pub(super) cov1: [Real; 2],
    pub(super) cov_n: usize,
    pub(super) filter_gain: [Real; 2],
    pub(super) probe: [Real; 2],
    pub(super) probe_prev: [Real; 2],
    pub(super) probe_rng: rand_chacha::ChaCha8Rng,
}

impl State {
    pub(super) fn new(d: usize, seed: u64) -> Self {
        use rand::SeedableRng;
        State {
            u_reg: DelayLine::new(2, d + 1, &[0.0; 2]),
            u_slow: DelayLine::new(2, d + 1, &[0.0; 2]),
            u_fast_state: [0.0; 2],
            u_mean_state: [0.0; 2],
            bias_ff: DelayLine::new(2, d + 1, &[0.0; 2]),
            w_ff: DelayLine::new(2, d + 1, &[0.0; 2]),
            sigma: [0.0; 2],
            s_prev: [0.0; 4],
            u_prev: [0.0; 2],
            u_applied_prev: [0.0; 2],
            prev_clean: false,
            col_start: [0.0; CRITIC_LEN],
            col_cost: 0.0,
            col_steps: 0,
            col_valid: false,
            s_now: [0.0; 4],
            e_filt: [0.0; 2],
            cov0: [0.0; 2],
            cov1: [0.0; 2],
            cov_n: 0,
            filter_gain: [1.0; 2],
            probe: [0.0; 2],
            probe_prev: [0.0; 2],
            probe_rng: rand_chacha::ChaCha8Rng::seed_from_u64(crate::seed::stream_seed(seed, 22)),
        }
    }
}

/// What a step measured and computed before its command.
#[derive(Debug, Clone, Copy)]
pub(super) struct Sample {
    pub(super) k: usize,
    pub(super) x: [Real; 2],
    pub(super) phase: [Real; 2],
    /// The filtered error ê(k|k).
    pub(super) e: [Real; 2],
    /// The measured error.
    pub(super) e_raw: [Real; 2],
    pub(super) s_tilde: [Real; 4],
    /// ŵ(k+D|k) of the feedforward.
    pub(super) w_ff: [Real; 2],
}

/// What the feedback part of a step produced.
pub(super) struct Command {
    pub(super) tau: [Real; 2],
    pub(super) u: [Real; 2],
    pub(super) u_reg: [Real; 2],
    pub(super) probe: [Real; 2],
    pub(super) saturated: bool,
}
