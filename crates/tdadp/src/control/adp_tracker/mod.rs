//! The near-optimal tracker of Section IV, eq. (42)–(69): critic-e, action-e and
//! resistance-e networks on the tracking error, an online identifier of the internal dynamics
//! on the delay-augmented state, and the feedforward it feeds, combined in eq. (67).
//!
//! Per step k, with ξ(k) measured and ξ_d known (docs/method.md §5, the paper's per-step
//! algorithm with the lagged timing of RESOLVED-7.12):
//!
//! 1. `e(k) = ξ(k) − ξ_d(k)` eq. (44); identifier error `ξ̃(k) = ξ(k) − ξ̂(k)`;
//! 2. identifier update eq. (65) on `φ_d(z(k−1))` with `ξ̃(k) − K_d ξ̃(k−1)`;
//! 3. per channel i the stage cost `r_e,i(k−1)` of eq. (46), split additively over channels;
//! 4. critic-e update eq. (53) per channel on the column `(φ_ce,i(e(k)) − φ_ce,i(e(k−1)), r_e,i)`;
//! 5. `∇Ĵ_e(e(k)) = Σ_i J_φce,i(e(k))ᵀ ŵ_ce,i`;
//! 6. action-e update eq. (56) on the sample k−1 toward `−½ Ĥ2⁻¹ ĝ0ᵀ ∇Ĵ_e(e(k))`;
//! 7. resistance-e update eq. (59) on the sample k−1 toward `+½ P0⁻¹ ∇Ĵ_e(e(k))`;
//! 8. feedback `τ̂_e(k)` eq. (55), feedforward `τ̂_d(k)` eq. (66) evaluated on the desired trajectory
//!    (optionally previewed by T̂2, RESOLVED-7.15), total `τ(k) = τ̂_d + τ̂_e (+ n(k))` eq. (67) and
//!    `Δ̂(k) = Δ̂_e(e(k))` eq. (68), with Δ̂_d = 0 (RESOLVED-7.14);
//! 9. prediction `ξ̂(k+1) = ξ(k) + ĝ0 τ̂(k − T̂2) + ŵ_dᵀφ_d(z(k)) + Δ̂(k) − K_d ξ̃(k)` eq. (63).
//!
//! `z(k) = [ξ(k); ξ(k − T̂1)]`, `ĝ0 = g` and `Ĥ2 = S1 + S2 + S2ᵀ + S3` (RESOLVED-7.6, 7.9, 7.11).

mod config;
mod parts;

pub use config::{
    CriticLawConfig, CriticStart, InitialPolicy, KIND, LeastSquaresCritic, LqrStart, MAX_NODES,
    NominalModel, P0, PaperStart, TrackerConfig,
};
pub use parts::{TrackerChannel, TrackerParts, TrackerRun};

use super::diagnostics as names;
use super::{Controller, Observation, Weights, mat_vec};
use crate::Real;
use crate::approx::Basis;
use crate::delay::DelayLine;
use crate::error::ConfigError;
use crate::learning::cost::StageCost;
use crate::learning::critic::Critic;
use crate::learning::identifier::IdentifierChannel;
use crate::learning::regression::TargetRegression;
use crate::reference::RecentDesired;
use nalgebra::DMatrix;

/// The seed of the excitation resets of a tracker seeded with `seed`.
fn resets_seed(seed: u64) -> u64 {
    crate::seed::stream_seed(seed, 12)
}

/// The adp-tracker controller (eq. (67)).
pub struct AdpTracker {
    config: TrackerConfig,
    run: TrackerRun,
    cost: StageCost,
    channels: Vec<TrackerChannel>,
    n: usize,
    g: DMatrix<Real>,
    g_inv: DMatrix<Real>,
    /// −½ Ĥ2⁻¹ ĝ0ᵀ: action target = this · ∇Ĵ_e.
    action_map: DMatrix<Real>,
    noise_phases: [Real; 4],
    states: DelayLine,
    errors: DelayLine,
    feedbacks: DelayLine,
    commands: DelayLine,
    have_previous: bool,
    prediction: Vec<Real>,
    ident_error: Vec<Real>,
    ident_error_prev: Vec<Real>,
    dhat_prev: Vec<Real>,
    // Scratch, one per channel where the bases differ.
    phi_c: Vec<Vec<Real>>,
    phi_c_prev: Vec<Vec<Real>>,
    phi_a: Vec<Vec<Real>>,
    phi_a_hist: Vec<DelayLine>,
    phi_r: Vec<Vec<Real>>,
    phi_r_hist: Vec<DelayLine>,
    phi_d: Vec<Vec<Real>>,
    phi_d_prev: Vec<Vec<Real>>,
    jac: Vec<Vec<Real>>,
    grad: Vec<Real>,
    target: Vec<Real>,
    z: Vec<Real>,
    /// ξ_d at the steps read: now, previewed, previewed and delayed.
    desired: RecentDesired,
    xd: Vec<Real>,
    xd_next: Vec<Real>,
    xd_del: Vec<Real>,
    e: Vec<Real>,
    tau_e: Vec<Real>,
    tau: Vec<Real>,
    dhat: Vec<Real>,
    work: Vec<Real>,
    updates: usize,
    residual: Vec<Real>,
    residual_initial: Vec<Real>,
    excitation: Vec<Real>,
    initial_critic: Vec<Vec<Real>>,
}

impl AdpTracker {
    /// Assembles the tracker from its checked settings; g and Ĥ2 = S1 + S2 + S2ᵀ + S3 must be
    /// invertible.
    pub fn new(
        config: TrackerConfig,
        run: TrackerRun,
        parts: TrackerParts,
    ) -> Result<Self, ConfigError> {
        let n = parts.g.nrows();
        let h2 = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                parts.cost.held_input_curvature(i)
            } else {
                0.0
            }
        });
        let h2_inv = h2.try_inverse().ok_or_else(|| {
            ConfigError::invalid("controller.s1", "H2 singular", "S1 + 2 S2 + S3 > 0")
        })?;
        let action_map = -0.5 * h2_inv * parts.g.transpose();
        let g_inv = parts.g.clone().try_inverse().ok_or_else(|| {
            ConfigError::invalid(
                "controller.model",
                "g singular",
                "a model whose input gain g is invertible",
            )
        })?;
        let (t1, t2) = config.delay_estimates();
        let vecs = |f: &dyn Fn(&TrackerChannel) -> usize| {
            parts
                .channels
                .iter()
                .map(|c| vec![0.0; f(c)])
                .collect::<Vec<_>>()
        };
        let phi_c = vecs(&|c| c.critic_basis.len());
        let phi_a = vecs(&|c| c.action_basis.len());
        let phi_r = vecs(&|c| c.resistance_basis.len());
        let phi_d = vecs(&|c| c.identifier.basis.len());
        let mut rng_phase = crate::seed::stream_seed(run.seed, 11);
        let mut noise_phases = [0.0; 4];
        for p in &mut noise_phases {
            rng_phase = crate::seed::stream_seed(rng_phase, 1);
            *p = (rng_phase >> 11) as Real / (1u64 << 53) as Real * 2.0 * std::f64::consts::PI;
        }
        Ok(AdpTracker {
            noise_phases,
            states: DelayLine::new(n, t1 + 1, &vec![0.0; n]),
            errors: DelayLine::new(n, t1 + 1, &vec![0.0; n]),
            feedbacks: DelayLine::new(n, t2 + 1, &vec![0.0; n]),
            commands: DelayLine::new(n, t2 + 1, &vec![0.0; n]),
            have_previous: false,
            prediction: vec![0.0; n],
            ident_error: vec![0.0; n],
            ident_error_prev: vec![0.0; n],
            dhat_prev: vec![0.0; n],
            phi_c_prev: phi_c.clone(),
            phi_c,
            phi_a_hist: phi_a
                .iter()
                .map(|p| DelayLine::new(p.len(), t2 + 1, p))
                .collect(),
            phi_a,
            phi_r_hist: phi_r
                .iter()
                .map(|p| DelayLine::new(p.len(), t2 + 1, p))
                .collect(),
            phi_r,
            phi_d_prev: phi_d.clone(),
            phi_d,
            jac: parts
                .channels
                .iter()
                .map(|c| vec![0.0; c.critic_basis.len() * n])
                .collect(),
            grad: vec![0.0; n],
            target: vec![0.0; n],
            z: vec![0.0; 2 * n],
            // Steps k … k + p + 1 and k + p − T̂1 are read; older ones are not needed again.
            desired: RecentDesired::new(n, config.preview_steps() + t1 + 2),
            xd: vec![0.0; n],
            xd_next: vec![0.0; n],
            xd_del: vec![0.0; n],
            e: vec![0.0; n],
            tau_e: vec![0.0; n],
            tau: vec![0.0; n],
            dhat: vec![0.0; n],
            work: vec![0.0; n],
            updates: 0,
            residual: vec![0.0; n],
            residual_initial: vec![0.0; n],
            excitation: vec![0.0; n],
            initial_critic: parts
                .channels
                .iter()
                .map(|c| c.critic.weights().to_vec())
                .collect(),
            action_map,
            g_inv,
            g: parts.g,
            cost: parts.cost,
            channels: parts.channels,
            n,
            config,
            run,
        })
    }

    /// The per-channel networks.
    pub fn channels(&self) -> &[TrackerChannel] {
        &self.channels
    }

    /// The networks of every channel in the fixed order of [`Controller::visit_weights`].
    const NETWORKS: [&'static str; 4] = ["critic", "action", "resistance", "identifier"];

    fn network(ch: &TrackerChannel, net: usize) -> &[Real] {
        match net {
            0 => ch.critic.weights(),
            1 => ch.action.weights(),
            2 => ch.resistance.weights(),
            _ => &ch.identifier.weights,
        }
    }

    /// Steps 2–7 of the per-step algorithm: learning from the sample k − 1.
    fn learn(&mut self, k: usize) {
        let n = self.n;
        let (t1, t2) = self.config.delay_estimates();
        let s = &self.config;
        // 2. Identifier, eq. (65).
        if s.learn_identifier {
            for i in 0..n {
                let innovation = self.ident_error[i] - s.identifier_gain * self.ident_error_prev[i];
                self.channels[i].identifier.update(
                    &self.phi_d_prev[i],
                    innovation,
                    s.identifier_normalized,
                );
            }
        }
        if !k.is_multiple_of(s.learning_period) {
            return;
        }
        // 3.–4. Critic-e per channel, eq. (53), on the lagged column.
        let e_prev = self.errors.delayed(0);
        let e_prev_del = self.errors.delayed(t1);
        let u_prev = self.feedbacks.delayed(0);
        let u_prev_del = self.feedbacks.delayed(t2);
        for i in 0..n {
            let cost = self.cost.channel(
                i,
                e_prev[i],
                e_prev_del[i],
                u_prev[i],
                u_prev_del[i],
                self.dhat_prev[i],
            );
            // Δφ = φ_ce,i(e(k)) − φ_ce,i(e(k−1)), written over the stored φ(e(k−1)) (the
            // buffers swap at the end of the step, so nothing else needs it).
            for (prev, now) in self.phi_c_prev[i].iter_mut().zip(&self.phi_c[i]) {
                *prev = now - *prev;
            }
            let critic = &mut self.channels[i].critic;
            critic.push(&self.phi_c_prev[i], cost);
            if s.learn_critic {
                critic.update();
            }
        }
        self.updates += 1;
        // 5. ∇Ĵ_e(e(k)) = Σ_i J_φce,i(e(k))ᵀ ŵ_ce,i.
        self.grad.fill(0.0);
        for i in 0..n {
            let ch = &self.channels[i];
            ch.critic.gradient(&self.jac[i], &mut self.work);
            for j in 0..n {
                self.grad[j] += self.work[j];
            }
        }
        if k < s.actor_start_step {
            return;
        }
        // The sample whose command the measured e(k) answers: k − 1 (lagged, RESOLVED-7.12), or
        // k − 1 − T̂2 when the input delay is accounted for (TDADP-7).
        let lag = if s.delay_aligned_actor { t2 } else { 0 };
        // 6. Action-e, eq. (56), toward −½ Ĥ2⁻¹ ĝ0ᵀ ∇Ĵ_e.
        if s.learn_action {
            mat_vec(&self.action_map, &self.grad, &mut self.target);
            for i in 0..n {
                self.channels[i]
                    .action
                    .update(self.phi_a_hist[i].delayed(lag), &self.target[i..=i]);
            }
        }
        // 7. Resistance-e, eq. (59), toward +½ P0⁻¹ ∇Ĵ_e.
        if s.learn_resistance {
            for i in 0..n {
                let t = 0.5 * self.grad[i] / self.cost.resistance_weight(i);
                let ch = &mut self.channels[i];
                let hist = if ch.resistance_shares_action_basis {
                    &self.phi_a_hist[i]
                } else {
                    &self.phi_r_hist[i]
                };
                ch.resistance.update(hist.delayed(lag), &[t]);
            }
        }
    }

    /// A fresh episode: the histories restart from the current sample.
    fn restart_histories(&mut self, x: &[Real]) {
        for _ in 0..=self.states.max_delay() {
            self.states.push(x);
            self.errors.push(&self.e);
        }
        self.tau.fill(0.0);
        for _ in 0..=self.commands.max_delay() {
            self.commands.push(&self.tau);
            self.feedbacks.push(&self.tau);
        }
        self.prediction.copy_from_slice(x);
        self.ident_error_prev.fill(0.0);
    }

    /// The bases at e(k), needed by learning and control alike.
    fn evaluate_bases(&mut self) {
        for i in 0..self.n {
            let ch = &self.channels[i];
            // φ_ce and its Jacobian share their exponentials; a resistance basis identical to
            // the action's is not evaluated (nor stored) at all: φ_a and its history serve both.
            ch.critic_basis
                .eval_with_jacobian(&self.e, &mut self.phi_c[i], &mut self.jac[i]);
            ch.action_basis.eval(&self.e, &mut self.phi_a[i]);
            let own_resistance = !ch.resistance_shares_action_basis;
            if own_resistance {
                ch.resistance_basis.eval(&self.e, &mut self.phi_r[i]);
            }
            if !self.have_previous {
                self.phi_a_hist[i].fill(&self.phi_a[i]);
                if own_resistance {
                    self.phi_r_hist[i].fill(&self.phi_r[i]);
                }
            }
        }
    }

    /// Step 8: τ̂_e(k) eq. (55), Δ̂(k) = Δ̂_e(e(k)) eq. (68), the feedforward eq. (66) on the desired
    /// trajectory previewed by p samples, and the total τ(k) of eq. (67) (with probing noise).
    fn command(&mut self, obs: &Observation<'_>) {
        let (n, k) = (self.n, obs.step);
        let t1 = self.config.state_delay_estimate;
        for i in 0..n {
            let ch = &self.channels[i];
            ch.action.predict(&self.phi_a[i], &mut self.tau_e[i..=i]);
            let phi_r = if ch.resistance_shares_action_basis {
                &self.phi_a[i]
            } else {
                &self.phi_r[i]
            };
            ch.resistance.predict(phi_r, &mut self.dhat[i..=i]);
        }
        let p = self.config.preview_steps();
        self.work
            .copy_from_slice(self.desired.get(obs.reference, k + p));
        self.xd_next
            .copy_from_slice(self.desired.get(obs.reference, k + p + 1));
        self.xd_del
            .copy_from_slice(self.desired.get(obs.reference, (k + p).saturating_sub(t1)));
        self.z[..n].copy_from_slice(&self.work);
        self.z[n..].copy_from_slice(&self.xd_del);
        for i in 0..n {
            let ch = &self.channels[i];
            ch.identifier.basis.eval(&self.z, &mut self.phi_d[i]);
            let f_hat = ch.identifier.output(&self.phi_d[i]);
            let base = if self.config.identifier_increment {
                self.work[i]
            } else {
                0.0
            };
            self.target[i] = self.xd_next[i] - base - f_hat;
        }
        mat_vec(&self.g_inv, &self.target, &mut self.tau);
        let noisy = self.config.noise_amplitude > 0.0 && k < self.run.noise_until_step;
        for i in 0..n {
            self.tau[i] += self.tau_e[i];
            if noisy {
                let t = k as Real * self.run.dt_s;
                const FREQS: [Real; 4] = [1.3, 3.7, 7.1, 13.9];
                let mut s = 0.0;
                for (l, f) in FREQS.iter().enumerate() {
                    s += (f * t + self.noise_phases[l] + i as Real).sin();
                }
                self.tau[i] += self.config.noise_amplitude * s;
            }
        }
    }

    /// Step 9: the prediction ξ̂(k+1), eq. (63), with the command the plant is believed to
    /// receive (τ(k − T̂2), saturated to the known limit).
    fn predict(&mut self, x: &[Real]) {
        let n = self.n;
        let (t1, t2) = self.config.delay_estimates();
        self.states.push(x);
        self.commands.push(&self.tau);
        let x_del = self.states.delayed(t1);
        self.z[..n].copy_from_slice(x);
        self.z[n..].copy_from_slice(x_del);
        let applied = self.commands.delayed(t2);
        for i in 0..n {
            self.work[i] = match self.run.torque_limit {
                Some(limit) => applied[i].clamp(-limit, limit),
                None => applied[i],
            };
        }
        // ĝ0 τ̂_applied into `target` (free after the feedforward).
        mat_vec(&self.g, &self.work, &mut self.target);
        for i in 0..n {
            let ch = &self.channels[i];
            ch.identifier.basis.eval(&self.z, &mut self.phi_d_prev[i]);
            let f_hat = ch.identifier.output(&self.phi_d_prev[i]);
            let base = if self.config.identifier_increment {
                x[i]
            } else {
                0.0
            };
            self.prediction[i] = base + self.target[i] + f_hat + self.dhat[i]
                - self.config.identifier_gain * self.ident_error[i];
        }
    }

    /// Step 10: the histories of the sample k (the learners' "k − 1" at the next step).
    fn push_sample(&mut self) {
        self.errors.push(&self.e);
        self.feedbacks.push(&self.tau_e);
        self.dhat_prev.copy_from_slice(&self.dhat);
        self.ident_error_prev.copy_from_slice(&self.ident_error);
        for i in 0..self.n {
            std::mem::swap(&mut self.phi_c[i], &mut self.phi_c_prev[i]);
            self.phi_a_hist[i].push(&self.phi_a[i]);
            if !self.channels[i].resistance_shares_action_basis {
                self.phi_r_hist[i].push(&self.phi_r[i]);
            }
        }
    }

    /// The costlier diagnostics, on a fixed schedule: the excitation measure needs an
    /// eigen-decomposition (O(L³)), every 5000 steps; the Bellman residual over the window
    /// (O(L · window)), with the learned and with the initial weights on the same window (their
    /// ratio is what learning bought), every 10 critic updates. Between, the last values hold.
    fn refresh_diagnostics(&mut self, k: usize) {
        if k.is_multiple_of(5000) {
            for (ch, x) in self.channels.iter_mut().zip(&mut self.excitation) {
                *x = ch.critic.excitation();
            }
        }
        if self.updates % 10 == 1 {
            for i in 0..self.n {
                let critic = &self.channels[i].critic;
                self.residual[i] = critic.residual_rms();
                self.residual_initial[i] = critic.residual_rms_with(&self.initial_critic[i]);
            }
        }
    }
}

impl Controller for AdpTracker {
    fn name(&self) -> &str {
        "adp-tracker"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let k = obs.step;
        if obs.new_episode {
            // An excitation reset: the histories restart from the new state.
            self.have_previous = false;
        }
        self.xd.copy_from_slice(self.desired.get(obs.reference, k));
        for i in 0..self.n {
            self.e[i] = obs.state[i] - self.xd[i];
        }
        if !self.have_previous {
            self.restart_histories(obs.state);
        }
        // 1. Identifier error ξ̃(k) = ξ(k) − ξ̂(k).
        for i in 0..self.n {
            self.ident_error[i] = obs.state[i] - self.prediction[i];
        }
        self.evaluate_bases();
        if self.have_previous {
            self.learn(k);
        }
        self.command(obs);
        command[..self.n].copy_from_slice(&self.tau);
        self.predict(obs.state);
        self.push_sample();
        self.have_previous = true;
        self.refresh_diagnostics(k);
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let channels = 0..self.n;
        let mut v: Vec<String> = Vec::new();
        for net in Self::NETWORKS {
            v.extend(channels.clone().map(|i| names::weight_norm(net, Some(i))));
        }
        v.extend(channels.clone().map(|i| names::bellman_residual(Some(i))));
        v.extend(
            channels
                .clone()
                .map(|i| names::bellman_residual_initial(Some(i))),
        );
        v.extend(channels.clone().map(|i| names::excitation(Some(i))));
        v.extend(channels.map(|i| names::identifier_error(Some(i))));
        v
    }

    fn diagnostics(&self, out: &mut [Real]) {
        let n = self.n;
        for (i, ch) in self.channels.iter().enumerate() {
            out[i] = ch.critic.norm();
            out[n + i] = ch.action.norm();
            out[2 * n + i] = ch.resistance.norm();
            out[3 * n + i] = ch.identifier.norm();
            out[4 * n + i] = self.residual[i];
            out[5 * n + i] = self.residual_initial[i];
            out[6 * n + i] = self.excitation[i];
            out[7 * n + i] = self.ident_error[i].abs();
        }
    }

    fn visit_weights(&self, f: &mut dyn FnMut(&str, usize, &[Real])) {
        for (net, name) in Self::NETWORKS.iter().enumerate() {
            for (i, ch) in self.channels.iter().enumerate() {
                f(name, i, Self::network(ch, net));
            }
        }
    }

    /// Replaces the weights (an earlier run's `weights.json`); checks every length.
    fn load_weights(&mut self, w: &Weights) -> Result<(), String> {
        let n = self.n;
        for (net, name) in Self::NETWORKS.iter().enumerate() {
            let given = w.0.get(*name).ok_or_else(|| format!("`{name}`: missing"))?;
            if given.len() != n {
                return Err(format!(
                    "`{name}`: {} channels, the controller has {n}",
                    given.len()
                ));
            }
            for (i, ch) in self.channels.iter().enumerate() {
                let want = Self::network(ch, net).len();
                if given[i].len() != want {
                    return Err(format!(
                        "`{name}` channel {}: {} weights, the controller's basis has {want}",
                        i + 1,
                        given[i].len()
                    ));
                }
            }
        }
        for (i, ch) in self.channels.iter_mut().enumerate() {
            ch.critic.set_weights(&w.0["critic"][i]);
            ch.action.set_weights(&w.0["action"][i]);
            ch.resistance.set_weights(&w.0["resistance"][i]);
            ch.identifier.weights.copy_from_slice(&w.0["identifier"][i]);
        }
        Ok(())
    }
}
