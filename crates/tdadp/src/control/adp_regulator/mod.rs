//! The near-optimal regulator of Section III: critic (eq. (21)–(22)), action (eq. (26)–(28)) and
//! resistance (eq. (34)–(37)) networks learning online while they control.
//!
//! Per step k, once ξ(k) is measured (the causal, lagged scheme of RESOLVED-7.12):
//!
//! 1. the stage cost r(k−1) of eq. (20) is formed from ξ(k−1), ξ(k−1−T̂1), τ(k−1),
//!    τ(k−1−T̂2) and Δ̂(k−1), and the critic window gets the column
//!    `(φ_c(ξ(k)) − φ_c(ξ(k−1)), r(k−1))`;
//! 2. critic update, eq. (22), by default with its step normalized by `(G + I)⁻¹` instead of
//!    `‖G + I‖_F` (`critic_law`, [`crate::learning::curvature::NewtonCritic`]);
//! 3. `∇Ĵ(ξ(k)) = J_φc(ξ(k))ᵀ ŵ_c`;
//! 4. action update, eq. (28), on the sample k−1 toward `−½ Ĥ1⁻¹ ĝ0ᵀ ∇Ĵ(ξ(k))`, its step
//!    normalized by the critic's curvature `∇²Ĵ(ξ(k))` along ĝ0 (`actor_normalization`,
//!    [`crate::learning::curvature::ActorCurvature`]), and only while the critic evaluates the
//!    current policy and certifies it (`actor_residual_gate`, `actor_certificate`);
//! 5. resistance update, eq. (37), on the sample k−1 toward `+½ Q0⁻¹ Eᵀ ∇Ĵ(ξ(k))`;
//! 6. `τ(k) = Ŵ_τᵀ φ_τ(ξ(k)) + n(k)` and `Δ̂(k) = Ŵ_Δᵀ φ_Δ(ξ(k))`.
//!
//! `Ĥ1 = R1 + R2 + R2ᵀ + R3` and `ĝ0 = g` (the certainty-equivalent η̂ = 0, Λ̂ = I of
//! RESOLVED-7.6). With a learning period n_L > 1 (RESOLVED-7.16) the critic column spans n_L
//! samples, `(φ_c(ξ(k)) − φ_c(ξ(k−n_L)), Σ r)`, and the three networks update every n_L steps.
//!
//! Excitation: optional periodic state resets (a fresh episode from a random state; columns
//! and actor samples spanning a reset are skipped) and optional seeded, decaying probing noise.

mod config;
mod cost;
#[cfg(test)]
mod tests;

/// The basis choices (now in [`crate::approx`]; re-exported at their old path).
pub use crate::approx::BasisChoice;
pub use config::{AdpRegulatorConfig, KIND, RegulatorCriticLaw, ResistanceNetwork, make_basis};
pub use cost::StageCost;

use super::{Controller, ControllerReport, EpisodeResets, Observation, mat_vec};
use crate::Real;
use crate::approx::Basis;
use crate::delay::DelayLine;
use crate::error::ConfigError;
use crate::learning::critic::Critic;
use crate::learning::curvature::{
    ActorCurvature, ActorNormalization, CriticHessian, NewtonCritic, is_positive_definite,
};
use crate::learning::regression::TargetRegression;
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

/// The adp-regulator controller.
pub struct AdpRegulator {
    settings: AdpRegulatorConfig,
    dt_s: Real,
    cost: StageCost,
    critic_basis: Box<dyn Basis>,
    action_basis: Box<dyn Basis>,
    resistance_basis: Option<Box<dyn Basis>>,
    critic: Critic,
    action: TargetRegression,
    resistance: Option<TargetRegression>,
    /// −½ Ĥ1⁻¹ ĝ0ᵀ (m_u × n): action target = this · ∇Ĵ.
    action_map: DMatrix<Real>,
    /// The critic's window for the step normalized by (G + I)⁻¹ and the gate's residual, and
    /// a copy of ŵ_c for that step.
    newton: NewtonCritic,
    critic_w: Vec<Real>,
    /// ∇²Ĵ(ξ(k)) (n × n), how it is formed, a copy for the certificate's factorization, and
    /// the curvature of the action target `I + Ĥ1⁻¹ ½ ĝ0ᵀ ∇²Ĵ ĝ0`.
    hessian_of: CriticHessian,
    hessian: Vec<Real>,
    pd_scratch: Vec<Real>,
    curvature: ActorCurvature,
    /// The action's prediction on the regressor and the normalized target.
    predicted: Vec<Real>,
    normalized: Vec<Real>,
    /// λ⁺_max of the curvature at the last actor update and the last relative residual.
    curvature_last: Real,
    relative_residual: Real,
    /// Actor updates refused by the gate, in all and for want of a certificate; rollbacks to
    /// the last certified policy.
    gated: usize,
    uncertified: usize,
    rollbacks: usize,
    /// Whether the gate was open at the last update, the action weights when it last opened
    /// (a certified policy), the step at which the policy was last frozen, and the step until
    /// which it stays frozen at least.
    gate_open: bool,
    certified: Vec<Real>,
    frozen_since: usize,
    hold_until: usize,
    /// +½ Q0⁻¹ Eᵀ (q × n): resistance target = this · ∇Ĵ.
    resistance_map: Option<DMatrix<Real>>,
    /// Whether the resistance output drives trailing plant inputs (a simulated adversary).
    drives_disturbance: bool,
    rng: ChaCha8Rng,
    n: usize,
    m_u: usize,
    states: DelayLine,
    commands: DelayLine,
    disturbances: DelayLine,
    have_previous: bool,
    anchor_phi: Vec<Real>,
    column_cost: Real,
    column_steps: usize,
    phi_c: Vec<Real>,
    jac_c: Vec<Real>,
    grad: Vec<Real>,
    phi_a: Vec<Real>,
    phi_d: Vec<Real>,
    target_a: Vec<Real>,
    target_d: Vec<Real>,
    u: Vec<Real>,
    d: Vec<Real>,
    /// The Bellman residual RMS of the initial critic weights on the first full window (what
    /// learning started from: the Newton critic evaluates K0 within the first window, so the
    /// current weights' residual there is already at rounding).
    residual_first: Option<Real>,
    critic_start: Vec<Real>,
    residual_last: Real,
    excitation: Real,
    updates: usize,
}

/// What [`AdpRegulator::new`] needs besides the (checked) settings.
pub struct RegulatorParts {
    /// Critic basis φ_c on ξ.
    pub critic_basis: Box<dyn Basis>,
    /// Action basis φ_τ on ξ.
    pub action_basis: Box<dyn Basis>,
    /// Resistance basis φ_Δ on ξ (present iff the cost has Q0).
    pub resistance_basis: Option<Box<dyn Basis>>,
    /// Initial critic weights.
    pub critic_initial: Vec<Real>,
    /// Initial action weights, row-major L_τ × m_u.
    pub action_initial: Vec<Real>,
    /// The known input gain g (n × m_u) of the controlled inputs.
    pub g: DMatrix<Real>,
    /// E (n × q): how the resistance enters ξ(k+1) (I for the paper's Δ(k)).
    pub e: DMatrix<Real>,
    /// Whether Δ̂ is also sent to the plant as its trailing inputs.
    pub drives_disturbance: bool,
    /// The stage cost.
    pub cost: StageCost,
}

impl AdpRegulator {
    /// Assembles the regulator. The matrices must already be checked (Ĥ1 and Q0 invertible).
    /// `settings` must have passed the scenario checks; `seed` drives resets and noise.
    pub fn new(
        settings: &AdpRegulatorConfig,
        dt_s: Real,
        seed: u64,
        parts: RegulatorParts,
    ) -> Result<Self, ConfigError> {
        let settings = settings.clone();
        let n = parts.g.nrows();
        let m_u = parts.g.ncols();
        let h1 =
            &parts.cost.r[0] + &parts.cost.r[1] + parts.cost.r[1].transpose() + &parts.cost.r[2];
        let curvature = ActorCurvature::new(&h1, &parts.g, 1.0).ok_or_else(|| {
            ConfigError::invalid(
                "controller.r",
                "H1 not positive definite",
                "R1 + R2 + R2ᵀ + R3 > 0",
            )
        })?;
        let h1_inv = h1.try_inverse().ok_or_else(|| {
            ConfigError::invalid("controller.r", "H1 singular", "R1 + R2 + R2ᵀ + R3 > 0")
        })?;
        let action_map = -0.5 * h1_inv * parts.g.transpose();
        let resistance_map = match parts.cost.q0.as_ref() {
            Some(q0) => Some(
                0.5 * q0.clone().try_inverse().ok_or_else(|| {
                    ConfigError::invalid("controller.resistance.q0", "singular", "Q0 > 0")
                })? * parts.e.transpose(),
            ),
            None => None,
        };
        let q = parts.e.ncols();
        let resistance = parts
            .resistance_basis
            .as_ref()
            .zip(settings.resistance.as_ref())
            .map(|(b, r)| TargetRegression::new(vec![0.0; b.len() * q], q, r.rate))
            .transpose()?;
        let (t1, t2) = (settings.state_delay_estimate, settings.input_delay_estimate);
        let l_c = parts.critic_basis.len();
        let quadratic_critic = settings.critic_basis == BasisChoice::Quadratic;
        let certified = parts.action_initial.clone();
        Ok(AdpRegulator {
            newton: NewtonCritic::new(l_c, settings.window),
            critic_w: vec![0.0; l_c],
            hessian_of: CriticHessian::new(n, l_c, quadratic_critic),
            hessian: vec![0.0; n * n],
            pd_scratch: vec![0.0; n * n],
            curvature,
            predicted: vec![0.0; m_u],
            normalized: vec![0.0; m_u],
            curvature_last: 0.0,
            relative_residual: 0.0,
            gated: 0,
            uncertified: 0,
            rollbacks: 0,
            gate_open: false,
            certified,
            frozen_since: settings.actor_start_step,
            hold_until: 0,
            critic_start: parts.critic_initial.clone(),
            critic: Critic::new(parts.critic_initial, settings.critic_rate, settings.window)
                .map_err(|e| e.for_key("controller.window"))?,
            action: TargetRegression::new(parts.action_initial, m_u, settings.action_rate)
                .map_err(|e| e.for_key("controller.initial_gain"))?,
            rng: ChaCha8Rng::seed_from_u64(seed),
            states: DelayLine::new(n, t1 + 1, &vec![0.0; n]),
            commands: DelayLine::new(m_u, t2 + 1, &vec![0.0; m_u]),
            disturbances: DelayLine::new(q, 1, &vec![0.0; q]),
            have_previous: false,
            anchor_phi: vec![0.0; l_c],
            column_cost: 0.0,
            column_steps: 0,
            phi_c: vec![0.0; l_c],
            jac_c: vec![0.0; l_c * n],
            grad: vec![0.0; n],
            phi_a: vec![0.0; parts.action_basis.len()],
            phi_d: vec![0.0; parts.resistance_basis.as_ref().map_or(0, |b| b.len())],
            target_a: vec![0.0; m_u],
            target_d: vec![0.0; q],
            u: vec![0.0; m_u],
            d: vec![0.0; q],
            residual_first: None,
            residual_last: 0.0,
            excitation: 0.0,
            updates: 0,
            critic_basis: parts.critic_basis,
            action_basis: parts.action_basis,
            resistance_basis: parts.resistance_basis,
            resistance,
            action_map,
            resistance_map,
            drives_disturbance: parts.drives_disturbance,
            cost: parts.cost,
            settings,
            dt_s,
            n,
            m_u,
        })
    }

    /// The excitation resets of the settings: every `reset_every` steps a fresh episode from
    /// U(−a, a)ⁿ around the origin (seeded from the controller's seed).
    pub fn resets(settings: &AdpRegulatorConfig, seed: u64) -> Option<EpisodeResets> {
        (settings.reset_every > 0).then(|| {
            EpisodeResets::new(
                settings.reset_every,
                settings.reset_amplitude,
                false,
                seed ^ 0x5EED,
            )
        })
    }

    /// The critic.
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// The action network.
    pub fn action(&self) -> &TargetRegression {
        &self.action
    }

    /// The resistance network, if any.
    pub fn resistance(&self) -> Option<&TargetRegression> {
        self.resistance.as_ref()
    }

    fn learn(&mut self, k: usize, x: &[Real]) {
        let (t1, t2) = (
            self.settings.state_delay_estimate,
            self.settings.input_delay_estimate,
        );
        // r(k−1) from the stored sample k−1 (buffers hold it at delay 0).
        let cost = self.cost.eval(
            self.states.delayed(0),
            self.states.delayed(t1),
            self.commands.delayed(0),
            self.commands.delayed(t2),
            self.disturbances.delayed(0),
        );
        self.column_cost += cost;
        self.column_steps += 1;
        if self.column_steps < self.settings.learning_period {
            return;
        }
        self.critic_basis.eval(x, &mut self.phi_c);
        for (a, p) in self.anchor_phi.iter_mut().zip(&self.phi_c) {
            *a = p - *a; // Δφ = φ(ξ(k)) − φ(ξ(k − n_L))
        }
        self.critic.push(&self.anchor_phi, self.column_cost);
        self.newton.push(&self.anchor_phi, self.column_cost);
        self.anchor_phi.copy_from_slice(&self.phi_c);
        self.column_cost = 0.0;
        self.column_steps = 0;
        match self.settings.critic_law {
            RegulatorCriticLaw::Gradient => self.critic.update(),
            RegulatorCriticLaw::Newton => {
                self.critic_w.copy_from_slice(self.critic.weights());
                self.newton
                    .step(&mut self.critic_w, self.settings.critic_rate);
                self.critic.set_weights(&self.critic_w);
            }
        }
        self.updates += 1;
        // Diagnostics on a schedule (sample and hold): the exact residual is O(L·window),
        // the excitation measure O(L³).
        if self.updates % 10 == 1 {
            self.residual_last = self.critic.residual_rms();
            if self.residual_first.is_none() && self.critic.window_len() == self.settings.window {
                self.residual_first = Some(self.critic.residual_rms_with(&self.critic_start));
            }
        }
        if self.updates % 100 == 1 {
            self.excitation = self.critic.excitation();
        }
        if k < self.settings.actor_start_step {
            return;
        }
        let normalization = self.settings.actor_normalization;
        let gate = self.settings.actor_residual_gate > 0.0;
        if normalization != ActorNormalization::None || (gate && self.settings.actor_certificate) {
            self.hessian_of.eval(
                self.critic_basis.as_ref(),
                self.critic.weights(),
                x,
                &mut self.hessian,
            );
        }
        if gate && !self.actor_may_learn(k) {
            self.gated += 1;
            return;
        }
        self.critic_basis.jacobian(x, &mut self.jac_c);
        self.critic.gradient(&self.jac_c, &mut self.grad);
        mat_vec(&self.action_map, &self.grad, &mut self.target_a);
        self.action_basis
            .eval(self.states.delayed(0), &mut self.phi_a);
        self.update_action(normalization);
        if let (Some(net), Some(basis), Some(map)) = (
            &mut self.resistance,
            &self.resistance_basis,
            &self.resistance_map,
        ) {
            mat_vec(map, &self.grad, &mut self.target_d);
            basis.eval(self.states.delayed(0), &mut self.phi_d);
            net.update(&self.phi_d, &self.target_d);
        }
    }

    /// The step of eq. (28) toward `target_a`, normalized by the critic's curvature along ĝ0 (docs/method.md
    /// §3, "the actor's step"): `Curvature` regresses toward `ŷ + (y* − ŷ)/(1 + λ⁺_max)`, which
    /// is the plain step with the rate divided by `1 + λ⁺_max`; `Newton` toward
    /// `ŷ + M̂₊⁻¹ (y* − ŷ)`.
    fn update_action(&mut self, normalization: ActorNormalization) {
        if normalization == ActorNormalization::None {
            self.action.update(&self.phi_a, &self.target_a);
            return;
        }
        self.curvature.set_hessian(&self.hessian);
        self.curvature_last = self.curvature.lambda_max();
        self.action.predict(&self.phi_a, &mut self.predicted);
        if normalization == ActorNormalization::Newton {
            self.curvature
                .newton_target(&self.predicted, &self.target_a, &mut self.normalized);
        } else {
            let scale = self.curvature.step_scale();
            for ((o, &p), &t) in self
                .normalized
                .iter_mut()
                .zip(&self.predicted)
                .zip(&self.target_a)
            {
                *o = p + scale * (t - p);
            }
        }
        self.action.update(&self.phi_a, &self.normalized);
    }

    /// The critic-before-actor gate (`actor_residual_gate`) and the Lyapunov certificate
    /// (`actor_certificate`), docs/method.md §3; `self.hessian` holds ∇²Ĵ(ξ(k)).
    ///
    /// The actor learns only while the critic's relative Bellman residual over the window is at
    /// most the gate, i.e. while ŵ_c evaluates the policy that produced the window. When the
    /// residual leaves the gate the policy is frozen for a whole window, so that the critic
    /// evaluates it from its own transitions alone. With the certificate the actor also needs
    /// ∇²Ĵ ≻ 0 (for a quadratic critic P̂ ≻ 0: a positive-definite solution of the Bellman
    /// equation `xᵀP̂x = r + x⁺ᵀP̂x⁺`, r > 0, is a Lyapunov function, so the evaluated policy
    /// stabilizes). Each policy certified when the gate opens is remembered; a frozen policy
    /// that the critic has not certified within three windows (it is not stabilizing: its value
    /// is indefinite, or infinite and the residual cannot settle) is replaced by the last
    /// certified one, frozen for a window in its turn.
    fn actor_may_learn(&mut self, k: usize) -> bool {
        let hold = (self.settings.window + 1) * self.settings.learning_period;
        if k < self.hold_until {
            return false;
        }
        self.relative_residual = self.newton.relative_residual(self.critic.weights());
        let mut certified = self.relative_residual <= self.settings.actor_residual_gate;
        if certified && self.settings.actor_certificate {
            self.pd_scratch.copy_from_slice(&self.hessian);
            certified = is_positive_definite(&mut self.pd_scratch, self.n);
            if !certified {
                self.uncertified += 1;
            }
        }
        if !certified {
            if self.gate_open {
                self.gate_open = false;
                self.frozen_since = k;
                self.hold_until = k + hold;
            } else if self.settings.actor_certificate && k >= self.frozen_since + 3 * hold {
                self.action.set_weights(&self.certified);
                self.rollbacks += 1;
                self.frozen_since = k;
                self.hold_until = k + hold;
            }
            return false;
        }
        if !self.gate_open {
            self.certified.copy_from_slice(self.action.weights());
            self.gate_open = true;
        }
        true
    }

    fn start_episode(&mut self, x: &[Real]) {
        self.have_previous = false;
        self.critic_basis.eval(x, &mut self.anchor_phi);
        self.column_cost = 0.0;
        self.column_steps = 0;
        self.states.fill(x);
        self.u.fill(0.0);
        self.commands.fill(&self.u);
    }
}

impl Controller for AdpRegulator {
    fn name(&self) -> &str {
        "adp-regulator"
    }

    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        let k = obs.step;
        let x = obs.state;
        if self.have_previous && !obs.new_episode {
            self.learn(k, x);
        } else {
            self.start_episode(x);
        }
        // τ(k) = Ŵ_τᵀ φ_τ(ξ(k)) + n(k).
        self.action_basis.eval(x, &mut self.phi_a);
        self.action.predict(&self.phi_a, &mut self.u);
        if self.settings.noise_amplitude > 0.0 {
            let t = k as Real * self.dt_s;
            let scale = self.settings.noise_amplitude
                * self
                    .settings
                    .noise_decay_s
                    .map_or(1.0, |tau| (-t / tau).exp());
            for u in &mut self.u {
                *u += scale * self.rng.random_range(-1.0..=1.0);
            }
        }
        if let (Some(net), Some(basis)) = (&self.resistance, &self.resistance_basis) {
            basis.eval(x, &mut self.phi_d);
            net.predict(&self.phi_d, &mut self.d);
        }
        command[..self.m_u].copy_from_slice(&self.u);
        if self.drives_disturbance {
            command[self.m_u..].copy_from_slice(&self.d);
        }
        self.states.push(x);
        self.commands.push(&self.u);
        self.disturbances.push(&self.d);
        self.have_previous = true;
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v = vec!["norm_critic".to_string(), "norm_action".to_string()];
        if self.resistance.is_some() {
            v.push("norm_resistance".into());
        }
        v.push("residual_critic".into());
        v.push("excitation_critic".into());
        v
    }

    fn diagnostics(&self, out: &mut [Real]) {
        let mut i = 0;
        out[i] = self.critic.norm();
        i += 1;
        out[i] = self.action.norm();
        i += 1;
        if let Some(r) = &self.resistance {
            out[i] = r.norm();
            i += 1;
        }
        out[i] = self.residual_last;
        out[i + 1] = self.excitation;
    }

    fn visit_weights(&self, f: &mut dyn FnMut(&str, usize, &[Real])) {
        f("critic", 0, self.critic.weights());
        f("action", 0, self.action.weights());
        if let Some(r) = &self.resistance {
            f("resistance", 0, r.weights());
        }
    }

    fn report(&self) -> ControllerReport {
        let mut critic = json!({
            "weights": self.critic.weights(),
            "bellman_residual_rms_start": self.residual_first,
            "bellman_residual_rms_end": self.critic.residual_rms(),
            "excitation_end": self.excitation,
            "updates": self.updates,
        });
        if self.critic_basis.len() == self.n * (self.n + 1) / 2
            && self.critic_basis.input_dim() == self.n
        {
            let p = crate::approx::Quadratic::new(self.n).to_matrix(self.critic.weights());
            critic["value_matrix"] = json!(rows(&p, self.n, self.n));
        }
        let mut action = json!({
            "weights": self.action.weights(),
            "curvature_end": self.curvature_last,
            "relative_residual_end": self.relative_residual,
            "gated_updates": self.gated,
            "uncertified_updates": self.uncertified,
            "rollbacks": self.rollbacks,
        });
        if self.action_basis.len() == self.n {
            // u = Wᵀ x  ⇒  K = −Wᵀ (m × n).
            let w = self.action.weights();
            let k: Vec<Vec<Real>> = (0..self.m_u)
                .map(|c| (0..self.n).map(|j| -w[j * self.m_u + c]).collect())
                .collect();
            action["gain"] = json!(k);
        }
        let mut report = json!({ "critic": critic, "action": action });
        if let Some(r) = &self.resistance {
            let q = r.outputs();
            let mut res = json!({ "weights": r.weights() });
            if self
                .resistance_basis
                .as_ref()
                .is_some_and(|b| b.len() == self.n)
            {
                let w = r.weights();
                let kd: Vec<Vec<Real>> = (0..q)
                    .map(|c| (0..self.n).map(|j| -w[j * q + c]).collect())
                    .collect();
                res["gain"] = json!(kd);
            }
            report["resistance"] = res;
        }
        match report {
            serde_json::Value::Object(map) => ControllerReport(map),
            _ => ControllerReport::default(),
        }
    }
}

fn rows(m: &[Real], r: usize, c: usize) -> Vec<Vec<Real>> {
    (0..r).map(|i| m[i * c..(i + 1) * c].to_vec()).collect()
}
