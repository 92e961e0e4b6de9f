//! Step 4 of the servo: the critic and actor updates, with the model critic (HDP on the
//! identified model, the default) or the LSTD critic on measured samples, and their gates.

use super::*;

impl AdpServo {
    /// Whether the critic and actor may learn at k: after their start, with a clean
    /// previous sample and no saturated command in the register.
    pub(super) fn clean(&self, k: usize) -> bool {
        k >= self.config.critic_start_step
            && self.state.prev_clean
            && self.observer.since_saturation() > self.derived.holdoff
    }

    /// Step 4 with the LSTD critic: the lagged measured sample closes a column.
    pub(super) fn learn_lstd(&mut self, k: usize, s_tilde: &[Real; 4]) {
        let s = &self.derived;
        let in_phase = !s.only_while_probing || k <= s.probe_until;
        if !(in_phase && self.clean(k)) {
            self.state.col_valid = false;
            return;
        }
        self.log.learning_steps += 1;
        self.log.first_learning_step.get_or_insert(k);
        let mut s_raw = [0.0; 4];
        for i in 0..4 {
            s_raw[i] = self.state.s_prev[i] / self.scale[i];
        }
        // The cost incurred: the torque the plant got (feedback plus probing).
        let cost = self.stage_cost(&s_raw, self.state.u_applied_prev);
        let mut phi_now = [0.0; CRITIC_LEN];
        quad_features(s_tilde, &mut phi_now);
        // Columns are the probe's blocks [jH, (j+1)H): they start at a block's first sample.
        let h = self.derived.hold;
        let st = &mut self.state;
        if (k - 1).is_multiple_of(h) {
            quad_features(&st.s_prev, &mut st.col_start);
            st.col_cost = 0.0;
            st.col_steps = 0;
            st.col_valid = true;
        }
        if st.col_valid {
            st.col_cost += cost;
            st.col_steps += 1;
            if st.col_steps == h {
                if self.derived.learn_critic {
                    let energy: Real = st.col_start.iter().map(|x| x * x).sum();
                    if energy > self.log.max_column_energy.0 {
                        self.log.max_column_energy = (energy, k);
                    }
                    self.lstd
                        .push(&st.col_start, &phi_now, st.col_cost, st.col_steps);
                    self.lstd.solve();
                }
                st.col_valid = false;
            }
        }
        self.learn_actor_lagged(k, s_tilde);
    }

    /// The actor on the lagged sample (s(k−1), u(k−1)) with the target at the successor the
    /// policy alone would have produced, s(k) − B̄ p(k−1) (the probe is known).
    pub(super) fn learn_actor_lagged(&mut self, k: usize, s_tilde: &[Real; 4]) {
        if !(self.derived.learn_actor && k >= self.config.actor_start_step) {
            return;
        }
        let p = learning::value_matrix(self.critic_weights());
        if !self.actor.positive_definite(&p) {
            return;
        }
        let mut s_pol = *s_tilde;
        let probe = self.state.probe_prev;
        for i in 0..4 {
            s_pol[i] -= self.b_tilde[i][0] * probe[0] + self.b_tilde[i][1] * probe[1];
        }
        let (target, curvature) = self.actor.target(&p, &self.b_tilde, self.design.r, &s_pol);
        let (s_prev, u_prev) = (self.state.s_prev, self.state.u_prev);
        self.actor.update(
            &s_prev,
            u_prev,
            target,
            curvature,
            &self.scale,
            &self.design.a_bar,
            &self.design.b_bar,
        );
    }

    /// B̄_id = [diag(1 + δ̂) G; 0] (raw) and diag(scale) B̄_id: the identified reduced model's
    /// input matrix.
    pub(super) fn identified_input(&self) -> ([[Real; 2]; 4], [[Real; 2]; 4]) {
        let dl = self.gain_errors();
        let mut b = self.design.b_bar;
        let mut bt = [[0.0; 2]; 4];
        for i in 0..4 {
            for c in 0..2 {
                if i < 2 {
                    b[i][c] *= 1.0 + dl[i].clamp(-0.5, 0.5);
                }
                bt[i][c] = self.scale[i] * b[i][c];
            }
        }
        (b, bt)
    }

    /// Step 4 with the model critic (HDP, the default): updates at the visited state s(k) and
    /// at the virtual states.
    pub(super) fn learn_model(&mut self, k: usize, s_tilde: &[Real; 4]) {
        if !self.clean(k) {
            return;
        }
        self.log.learning_steps += 1;
        self.log.first_learning_step.get_or_insert(k);
        let (b_id, bt_id) = self.identified_input();
        let actor_on = self.derived.learn_actor && k >= self.config.actor_start_step;
        self.model_update(s_tilde, &b_id, &bt_id, actor_on);
        for _ in 0..self.derived.virtual_states {
            let v = self.virtual_states[self.virtual_next];
            self.virtual_next = (self.virtual_next + 1) % self.virtual_states.len();
            self.model_update(&v, &b_id, &bt_id, actor_on);
        }
    }

    /// One critic (and actor) update at scaled state s̃ with the identified input matrix:
    /// eq. (S7) for the critic, eq. (S9) for the actor.
    pub(super) fn model_update(
        &mut self,
        s_tilde: &[Real; 4],
        b_id: &[[Real; 2]; 4],
        bt_id: &[[Real; 2]; 4],
        actor_on: bool,
    ) {
        let n2: Real = s_tilde.iter().map(|x| x * x).sum();
        if n2.is_nan() || n2 <= 1e-300 {
            return;
        }
        let a = &self.design.a_bar;
        // One model step of the policy from s (raw coordinates).
        let mut s_raw = [0.0; 4];
        for i in 0..4 {
            s_raw[i] = s_tilde[i] / self.scale[i];
        }
        let u = self.actor.act(s_tilde);
        let mut next_t = [0.0; 4];
        for i in 0..4 {
            let next = (0..4).map(|j| a[i][j] * s_raw[j]).sum::<Real>()
                + b_id[i][0] * u[0]
                + b_id[i][1] * u[1];
            next_t[i] = next * self.scale[i];
        }
        if self.derived.learn_critic {
            let cost = self.stage_cost(&s_raw, u);
            let (mut z0, mut z1) = ([0.0; CRITIC_LEN], [0.0; CRITIC_LEN]);
            quad_features(s_tilde, &mut z0);
            quad_features(&next_t, &mut z1);
            let mut psi = [0.0; CRITIC_LEN];
            for i in 0..CRITIC_LEN {
                psi[i] = (z0[i] - z1[i]) / n2;
            }
            self.model_critic.update(&psi, cost / n2);
        }
        if actor_on {
            let p = learning::value_matrix(&self.model_critic.w);
            if self.actor.positive_definite(&p) {
                let (target, curvature) = self.actor.target(&p, bt_id, self.design.r, &next_t);
                self.actor.update(
                    s_tilde,
                    u,
                    target,
                    curvature,
                    &self.scale,
                    &self.design.a_bar,
                    b_id,
                );
            }
        }
    }
}
