//! The ADP servo tracker (`adp-servo`): the paper's four networks (critic, actor, resistance,
//! identifier) on the delay-compensated, integral-augmented tracking error
//! `s = [ê(k+D|k); σ̂(k+D|k)]`, D = T̂2. docs/servo.md derives every element, eq. (S1)–(S12)
//! there; its settings are in [`config`].
//!
//! Per step k, with ξ(k) measured, the lug phases ϑ(k) measured (the wheel encoders, a
//! declared measurement of the plant) and the reference known:
//!
//! 1. **identifier and resistance networks** (lagged): the one-step residual of the nominal
//!    model at k − 1, `w(k−1) = ξ(k) − ξ(k−1) − T f̂(ξ(k−1), ξ(k−1−T̂1)) − g sat τ(k−1−T̂2)`,
//!    updates a Kalman filter of the weights θ_c of
//!    `w_c ≈ [1, (ξ − ξ_op), (g ū(k−1−D))_c, ψ(ϑ)] θ_c` — a bias, optional linear terms, the
//!    relative input-gain error on the low-passed feedback, and the lug ripple on the basis ψ
//!    of the lug phases ([`identifier`]);
//! 2. **error filter**: a Kalman filter on `e(k+1) = A e + G u(k−D) + (identified residual)`,
//!    whose measurement-noise level is the lag-1 autocovariance of the identifier's
//!    innovations (it passes e through unchanged without sensor noise);
//! 3. **reduced state** (finite-spectrum reduction): from e, σ and the buffered feedback
//!    commands u(k−D) … u(k−1) (what the plant really gets, minus the feedforward),
//!    `ê(i+1) = A ê(i) + G u(i−D)`, `σ̂(i+1) = σ̂(i) + T ê(i)` give `s(k)`;
//! 4. **critic and actor** (HDP with the identifier as model network): at the visited state
//!    and one virtual state, the normalized Bellman residual of the policy on the identified
//!    reduced model updates the quadratic critic by RLS; the linear actor moves toward the
//!    implicit stationarity target with the curvature-normalized, projected step
//!    ([`learning`]);
//! 5. **feedforward** on the reference previewed by D, refined by the identifier:
//!    `τ_ff = g⁻¹ [ξ_d(k+D+1) − ξ_d(k+D) − T f̂(ξ_d(k+D), ξ_d(k+D−T̂1)) − ŵ(k+D|k)]` with the lug
//!    phase extrapolated by the encoder rate, `ϑ̂(k+D) = 2ϑ(k) − ϑ(k−D)`: the ripple is
//!    cancelled with preview;
//! 6. **feedback** `u = −K s`, `τ = sat(τ_ff + u)`; the register keeps `sat(τ) − τ_ff`; σ
//!    integrates T e unless a command saturates (anti-windup); the critic, actor and
//!    identifier pause until the last saturated command is `holdoff` steps old.
//!
//! Model knowledge: the nominal model of `[controller.model]` (f̂ and g: flat ground, nominal
//! soil, no ripple), the lug count N, the torque limit, the delay estimates T̂1, T̂2.

pub mod config;
pub mod design;
pub mod learning;
mod q_law;
mod report;
mod state;
mod updates;
mod weights;

pub use config::{
    ErrorFilter, GaussianProbing, InitialPolicy, KIND, KalmanErrorFilter, LqiStart,
    LstdCriticSettings, ModelCriticSettings, Probing, QServoSettings, ServoConfig, ServoCriticLaw,
};

use super::diagnostics as names;
use super::{Controller, ControllerReport, Observation, Weights};
use crate::Real;
use crate::control::disturbance::{DisturbanceObserver, MAX_FEATURES};
use crate::reference::RecentDesired;
use design::{NominalWmr, ServoDesign};
use learning::{Actor, CRITIC_LEN, LstdCritic, ModelCritic, quad_features};
use state::{Command, Sample, State};

/// Which critic law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CriticChoice {
    /// HDP on the identified reduced model.
    Model,
    /// LSTD on measured transitions.
    Lstd,
    /// The Q-function critic over the register: its policy is the feedback.
    Q,
}

/// What the servo derives from its checked [`ServoConfig`] and the run: the sampling time,
/// the hold-off, the learning switches under the master switch and the choices the kinded
/// sections resolve to (no key is copied here; the step reads the others from the config).
#[derive(Debug, Clone)]
struct Derived {
    /// T, s.
    dt: Real,
    /// The learning hold-off after a saturated command: the setting, or 2 T̂2 + 10.
    holdoff: usize,
    /// The LSTD critic's column length (the probe's hold while probing).
    hold: usize,
    /// The critic learns (`learning` and `learn_critic`).
    learn_critic: bool,
    /// The actor learns (`learning` and `learn_actor`).
    learn_actor: bool,
    critic_law: CriticChoice,
    /// The model critic's virtual states per step (0 under the other laws).
    virtual_states: usize,
    /// The LSTD critic learns only while probing.
    only_while_probing: bool,
    /// p0 of the model critic's covariance (its default under the other laws).
    critic_initial_covariance: Real,
    /// λ of the model critic (its default under the other laws).
    critic_forgetting: Real,
    /// ρ of the LSTD critic (its default under the other laws).
    critic_ridge: Real,
    /// The probe's standard deviation, N·m (0: no probing).
    probing_std: Real,
    /// The probe stops at this step.
    probe_until: usize,
    /// The Kalman filter on the error is on.
    error_filter: bool,
    /// Its process-noise standard deviation.
    error_filter_process_std: Real,
    /// σ integrates the filtered error.
    integrate_filtered: bool,
    /// The plant's torque limit.
    torque_limit: Option<Real>,
}

/// What was learned and measured, for the report.
#[derive(Debug, Clone, Default)]
struct ServoLog {
    tail_start: usize,
    /// Both filters' weights at the start of the tail.
    tail_theta: Option<[[Real; MAX_FEATURES]; 2]>,
    tail_critic: Option<[Real; CRITIC_LEN]>,
    tail_actor: Option<[[Real; 4]; 2]>,
    innovation_sq: [Real; 2],
    innovation_n: usize,
    saturated_steps: usize,
    learning_steps: usize,
    first_learning_step: Option<usize>,
    max_column_energy: (Real, usize),
}

/// The number of diagnostics of the servo: the critic's and actor's weight norms, per channel
/// the identifier's and resistance network's, the Bellman residual and its initial-critic twin,
/// the identifier error per channel and, per channel, each of the report's extra diagnostics.
pub(crate) const DIAGNOSTIC_COUNT: usize = 2 + 2 * 2 + 2 + 2 + 2 * report::EXTRA_DIAGNOSTICS.len();

/// The ADP servo tracker. See the module docs; built from [`ServoConfig`].
pub struct AdpServo {
    /// The checked settings, read by the step.
    config: ServoConfig,
    derived: Derived,
    model: NominalWmr,
    design: ServoDesign,
    /// √P_ii of the design: s̃ = s ⊙ scale.
    scale: [Real; 4],
    /// B̃ = diag(scale) B̄.
    b_tilde: [[Real; 2]; 4],
    operating_point: [Real; 2],
    /// The identifier and resistance networks: the disturbance observer's bias and ripple
    /// (and the optional linear and gain terms), eq. (S8).
    observer: DisturbanceObserver,
    lstd: LstdCritic,
    model_critic: ModelCritic,
    /// The Q-function critic law (with `critic_law = { kind = "q" }`).
    q_law: Option<q_law::QLaw>,
    /// The critic's weights at the start (the design, or what a warm start loaded).
    critic_start: [Real; CRITIC_LEN],
    /// The Riccati value of the nominal reduced model, as critic weights.
    riccati: [Real; CRITIC_LEN],
    /// 64 Halton points of s̃ ∈ [−1, 1]⁴: the virtual states and the critic's test set.
    virtual_states: Vec<[Real; 4]>,
    virtual_next: usize,
    actor: Actor,
    desired: RecentDesired,
    state: State,
    log: ServoLog,
    /// The critic's value matrix P in raw coordinates, row-major (J = sᵀPs; `weights.json`).
    critic_raw: [Real; 16],
    /// The actor's gain K in raw coordinates (u = −K s).
    actor_raw: [[Real; 4]; 2],
}

impl AdpServo {
    /// The design (weights, reduced model, Riccati P, gain K).
    pub fn design(&self) -> &ServoDesign {
        &self.design
    }

    /// The active critic's weights (scaled coordinates).
    fn critic_weights(&self) -> &[Real; CRITIC_LEN] {
        match self.derived.critic_law {
            CriticChoice::Model | CriticChoice::Q => &self.model_critic.w,
            CriticChoice::Lstd => &self.lstd.w,
        }
    }

    /// Recomputes the raw-coordinate copies of the critic and the actor that the weights
    /// export (after learning or a load).
    fn refresh_exports(&mut self) {
        let pt = learning::value_matrix(self.critic_weights());
        for i in 0..4 {
            for j in 0..4 {
                self.critic_raw[4 * i + j] = pt[i][j] * self.scale[i] * self.scale[j];
            }
            for c in 0..2 {
                self.actor_raw[c][i] = self.actor.k[c][i] * self.scale[i];
            }
        }
    }

    /// The identified relative input-gain errors δ = [δ_v, δ_ω] (ĝ_c = (1 + δ_c) g_c).
    fn gain_errors(&self) -> [Real; 2] {
        self.observer.gain_errors()
    }

    fn bias(&self) -> [Real; 2] {
        self.observer.bias()
    }

    /// A standard normal draw (Box–Muller, one of the pair).
    fn gaussian(&mut self) -> Real {
        use rand::RngExt;
        let rng = &mut self.state.probe_rng;
        let u1: Real = 1.0 - rng.random::<Real>();
        let u2: Real = rng.random::<Real>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    fn stage_cost(&self, s: &[Real; 4], u: [Real; 2]) -> Real {
        let q = &self.design.q_bar;
        (0..4).map(|i| q[i] * s[i] * s[i]).sum::<Real>()
            + self.design.r * (u[0] * u[0] + u[1] * u[1])
    }

    /// Step 1: the identifier and resistance networks on the sample k − 1 (the disturbance
    /// observer, with the gain block's regressor u(k−1−D) low-passed).
    fn identify(&mut self, k: usize, x: [Real; 2], phase: [Real; 2]) {
        let gu = self.observer.layout.gain.map(|_| {
            self.model.g_times(
                self.state
                    .u_slow
                    .delayed_array::<2>(self.config.input_delay_estimate),
            )
        });
        let learn = self.observer.observe(x, phase, gu);
        let tail = k >= self.log.tail_start;
        if learn && tail {
            for c in 0..2 {
                self.log.innovation_sq[c] += self.observer.filters[c].last_innovation.powi(2);
            }
            self.log.innovation_n += 1;
        }
        if learn {
            self.state.cov_n += 1;
            for c in 0..2 {
                self.state.cov0[c] = self.observer.filters[c].c0;
                self.state.cov1[c] = self.observer.filters[c].c1;
            }
        }
    }

    /// Step 2: the error filter (measurement noise r = −c₁, process noise q by design).
    fn filter_error(&mut self, e: [Real; 2]) -> [Real; 2] {
        if !(self.derived.error_filter && self.observer.has_previous()) {
            return e;
        }
        let a = &self.design.a;
        let g = &self.model.g;
        let st = &self.state;
        let u = st
            .u_reg
            .delayed_array::<2>(self.config.input_delay_estimate);
        let ep = st.e_filt;
        // What the feedforward of the command acting at k − 1 missed, as the identifier now
        // sees it: the error model's residual.
        let assumed = st.w_ff.delayed_array::<2>(self.config.input_delay_estimate);
        let mut out = [0.0; 2];
        let mut gains = [0.0; 2];
        for c in 0..2 {
            let residual = if self.observer.layout.len > 0 {
                self.observer.residual_estimate()[c] - assumed[c]
            } else {
                0.0
            };
            let pred =
                a[c][0] * ep[0] + a[c][1] * ep[1] + g[c][0] * u[0] + g[c][1] * u[1] + residual;
            // r = −c₁ is robust; c₀ + 2c₁, the process part, is the small difference of two
            // large noisy estimates under noise, so q is the design value.
            let r = (-st.cov1[c]).max(0.0);
            let q = self.derived.error_filter_process_std.powi(2);
            let gain = if st.cov_n > 100 && r > 0.0 {
                crate::control::disturbance::random_walk_gain(q / r)
            } else {
                1.0
            };
            gains[c] = gain;
            out[c] = pred + gain * (e[c] - pred);
        }
        self.state.filter_gain = gains;
        out
    }

    /// Step 3: the reduced state s(k) = [ê(k+D|k); σ̂(k+D|k)], eq. (S3).
    fn reduced_state(&self, e: [Real; 2]) -> [Real; 4] {
        let (c, dt) = (&self.config, self.derived.dt);
        let sigma = self.state.sigma;
        if !c.delay_compensation {
            return [e[0], e[1], sigma[0], sigma[1]];
        }
        let a = &self.design.a;
        let g = &self.model.g;
        let b_now = if c.predict_bias_change {
            self.bias()
        } else {
            [0.0; 2]
        };
        let (mut ehat, mut shat) = (e, sigma);
        let d = c.input_delay_estimate;
        for i in 0..d {
            let back = d - 1 - i;
            let u = self.state.u_reg.delayed_array::<2>(back);
            let b = if c.predict_bias_change {
                self.state.bias_ff.delayed_array::<2>(back)
            } else {
                [0.0; 2]
            };
            shat[0] += dt * ehat[0];
            shat[1] += dt * ehat[1];
            let next = [
                a[0][0] * ehat[0] + a[0][1] * ehat[1] + g[0][0] * u[0] + g[0][1] * u[1] + b_now[0]
                    - b[0],
                a[1][0] * ehat[0] + a[1][1] * ehat[1] + g[1][0] * u[0] + g[1][1] * u[1] + b_now[1]
                    - b[1],
            ];
            ehat = next;
        }
        [ehat[0], ehat[1], shat[0], shat[1]]
    }

    /// Step 5: the feedforward on the previewed reference, refined by the identifier, eq.
    /// (S11); returns τ_ff and the disturbance estimate ŵ(k+D|k) it cancels.
    fn feedforward(&mut self, obs: &Observation<'_>, phase: [Real; 2]) -> ([Real; 2], [Real; 2]) {
        let c = &self.config;
        let (k, d, t1, dt) = (
            obs.step,
            c.input_delay_estimate,
            c.state_delay_estimate,
            self.derived.dt,
        );
        let p = if c.feedforward_preview { d } else { 0 };
        let mut get = |step: usize| {
            let v = self.desired.get(obs.reference, step);
            [v[0], v[1]]
        };
        let xf = get(k + p);
        let xf1 = get(k + p + 1);
        let xfd = get((k + p).saturating_sub(t1));
        let w_ff = self.observer.preview(phase, xf);
        let f_hat = self.model.drift(xf, xfd);
        let mut target = [0.0; 2];
        for c in 0..2 {
            target[c] = xf1[c] - xf[c] - dt * f_hat[c] - w_ff[c];
        }
        (self.model.g_inv_times(target), w_ff)
    }

    /// Step 6: feedback, probing, saturation; what the register keeps (anti-windup).
    fn feedback(&mut self, k: usize, s_tilde: &[Real; 4], tau_ff: [Real; 2]) -> Command {
        let u = match &mut self.q_law {
            Some(q) => q.feedback(k, self.state.e_filt, self.state.sigma),
            None => self.actor.act(s_tilde),
        };
        let s = &self.derived;
        if k < s.probe_until && s.probing_std > 0.0 {
            if k.is_multiple_of(s.hold) {
                let std = s.probing_std;
                let z = [self.gaussian(), self.gaussian()];
                self.state.probe = z.map(|z| std * z);
            }
        } else {
            self.state.probe = [0.0; 2];
        }
        let probe = self.state.probe;
        let mut tau = [tau_ff[0] + u[0] + probe[0], tau_ff[1] + u[1] + probe[1]];
        let mut saturated = false;
        if let Some(limit) = self.derived.torque_limit {
            for t in &mut tau {
                if t.abs() > limit {
                    saturated = true;
                    *t = t.clamp(-limit, limit);
                }
            }
        }
        let u_reg = if self.config.anti_windup {
            [tau[0] - tau_ff[0], tau[1] - tau_ff[1]]
        } else {
            [u[0] + probe[0], u[1] + probe[1]]
        };
        Command {
            tau,
            u,
            u_reg,
            probe,
            saturated,
        }
    }

    /// The gain-error regressor: under a delay error only the slow part of the feedback has
    /// a predictable effect, and its constant part cannot be told from a bias, so it is the
    /// feedback low-passed at 1/(T̂2 T) minus its mean over `gain_regressor_mean_steps`.
    fn push_gain_regressor(&mut self, u_reg: [Real; 2]) {
        let alpha = 1.0 / (self.config.input_delay_estimate.max(1) as Real);
        let mean_steps = self.config.gain_regressor_mean_steps;
        let st = &mut self.state;
        let mut band = [0.0; 2];
        for c in 0..2 {
            st.u_fast_state[c] += alpha * (u_reg[c] - st.u_fast_state[c]);
            if mean_steps > 0 {
                let beta = 1.0 / mean_steps as Real;
                st.u_mean_state[c] += beta * (u_reg[c] - st.u_mean_state[c]);
            }
            band[c] = st.u_fast_state[c] - st.u_mean_state[c];
        }
        st.u_slow.push(&band);
    }

    /// The bookkeeping for the next step: σ, the registers, the lagged regressor.
    fn bookkeep(&mut self, sample: &Sample, cmd: &Command) {
        let Sample {
            k,
            x,
            phase,
            e,
            e_raw,
            s_tilde,
            w_ff,
        } = *sample;
        if cmd.saturated {
            self.log.saturated_steps += 1;
        }
        self.observer.record(cmd.tau, cmd.saturated, phase, x);
        let st = &mut self.state;
        let (c, s) = (&self.config, &self.derived);
        if c.integral && !(cmd.saturated && c.anti_windup) {
            // The filtered error (its prediction carries the identified residual, so it is
            // unbiased; the raw error when the filter is off or passes everything).
            let ei = if s.integrate_filtered { e } else { e_raw };
            st.sigma[0] += s.dt * ei[0];
            st.sigma[1] += s.dt * ei[1];
        }
        st.u_reg.push(&cmd.u_reg);
        self.push_gain_regressor(cmd.u_reg);
        let bias = self.bias();
        let st = &mut self.state;
        st.bias_ff.push(&bias);
        st.w_ff.push(&w_ff);
        st.s_prev = s_tilde;
        st.u_prev = cmd.u;
        st.u_applied_prev = cmd.u_reg;
        st.probe_prev = cmd.probe;
        st.prev_clean = !cmd.saturated;
        if k == self.log.tail_start {
            self.log.tail_theta = Some([
                self.observer.filters[0].theta,
                self.observer.filters[1].theta,
            ]);
            self.log.tail_critic = Some(*self.critic_weights());
            self.log.tail_actor = Some(self.actor.k);
        }
    }
}

impl Controller for AdpServo {
    fn name(&self) -> &str {
        "adp-servo"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let k = obs.step;
        if obs.new_episode {
            // An excitation reset: the histories restart from the new state.
            self.observer.start_episode();
        }
        let x = [obs.state[0], obs.state[1]];
        let phase = self.observer.phase_of(obs);
        let xd = {
            let v = self.desired.get(obs.reference, k);
            [v[0], v[1]]
        };
        let e_raw = [x[0] - xd[0], x[1] - xd[1]];
        self.identify(k, x, phase);
        let e = self.filter_error(e_raw);
        self.state.e_filt = e;
        let s = self.reduced_state(e);
        let mut s_tilde = [0.0; 4];
        for i in 0..4 {
            s_tilde[i] = s[i] * self.scale[i];
        }
        self.state.s_now = s;
        match self.derived.critic_law {
            CriticChoice::Model => self.learn_model(k, &s_tilde),
            CriticChoice::Lstd if self.observer.has_previous() => self.learn_lstd(k, &s_tilde),
            CriticChoice::Lstd | CriticChoice::Q => {}
        }
        self.refresh_exports();
        let (tau_ff, w_ff) = self.feedforward(obs, phase);
        let cmd = self.feedback(k, &s_tilde, tau_ff);
        let sample = Sample {
            k,
            x,
            phase,
            e,
            e_raw,
            s_tilde,
            w_ff,
        };
        self.bookkeep(&sample, &cmd);
        if let Some(q) = &mut self.q_law {
            q.record_applied(cmd.u_reg);
            if k == self.log.tail_start {
                q.snapshot_tail();
            }
        }
        command[0] = cmd.tau[0];
        command[1] = cmd.tau[1];
    }

    fn diagnostic_names(&self) -> Vec<String> {
        // DIAGNOSTIC_COUNT counts these (the check sizes the recording with it).
        let mut v = vec![
            names::weight_norm("critic", None),
            names::weight_norm("actor", None),
        ];
        for net in ["identifier", "resistance"] {
            v.extend((0..2).map(|c| names::weight_norm(net, Some(c))));
        }
        v.push(names::bellman_residual(None));
        v.push(names::bellman_residual_initial(None));
        v.extend((0..2).map(|c| names::identifier_error(Some(c))));
        for extra in report::EXTRA_DIAGNOSTICS {
            v.extend((1..=2).map(|c| format!("{extra}_{c}")));
        }
        debug_assert_eq!(v.len(), DIAGNOSTIC_COUNT);
        v
    }

    fn diagnostics(&self, out: &mut [Real]) {
        let norm = |w: &[Real]| w.iter().map(|x| x * x).sum::<Real>().sqrt();
        match &self.q_law {
            Some(q) => {
                out[0] = norm(q.critic.q_matrix().as_slice());
                out[1] = norm(q.critic.gain().as_slice());
            }
            None => {
                out[0] = norm(self.critic_weights());
                out[1] = norm(self.actor.k.as_flattened());
            }
        }
        let id = self.observer.layout.identifier_len();
        for c in 0..2 {
            out[2 + c] = norm(&self.observer.filters[c].theta[..id]);
            out[4 + c] = norm(&self.observer.filters[c].theta[id..self.observer.layout.len]);
            out[8 + c] = self.observer.filters[c].last_innovation.abs();
        }
        out[6] = self.model_critic.residual_rms;
        out[7] = self.model_critic.residual_initial_rms;
        self.extra_diagnostics(&mut out[10..]);
    }

    fn visit_weights(&self, f: &mut dyn FnMut(&str, usize, &[Real])) {
        for (net, name) in Self::NETWORKS.iter().enumerate() {
            for c in 0..2 {
                if let Some(w) = self.network(net, c) {
                    f(name, c, w);
                }
            }
        }
    }

    /// Replaces the weights (an earlier run's `weights.json`): the critic's value matrix and
    /// the actor's gain in raw coordinates, the identifier's and the resistance network's
    /// weights per channel; checks every length.
    fn load_weights(&mut self, w: &Weights) -> Result<(), String> {
        for (net, name) in Self::NETWORKS.iter().enumerate() {
            let given = w.0.get(*name).ok_or_else(|| format!("`{name}`: missing"))?;
            let channels = if net == 0 { 1 } else { 2 };
            if given.len() != channels {
                return Err(format!(
                    "`{name}`: {} channels, the servo has {channels}",
                    given.len()
                ));
            }
            for (c, v) in given.iter().enumerate() {
                let want = self.network(net, c).map_or(0, <[Real]>::len);
                if v.len() != want {
                    return Err(format!(
                        "`{name}` channel {}: {} weights, this servo has {want}",
                        c + 1,
                        v.len()
                    ));
                }
            }
        }
        self.set_weights(w);
        Ok(())
    }

    fn report(&self) -> ControllerReport {
        self.report_map()
    }
}

#[cfg(test)]
mod tests;
