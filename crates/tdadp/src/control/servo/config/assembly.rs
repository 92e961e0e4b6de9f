//! Assembling the servo from its checked settings: the design, the q law, the observer, the
//! runtime settings and the controller (docs/servo.md §4).

use super::*;

impl ServoConfig {
    /// D̄ of the q law: its setting, or T̂2 + δ (δ the identifier's delay uncertainty).
    pub(in crate::control::servo) fn q_delay_bound(&self, q: &QServoSettings) -> usize {
        q.input_delay_bound.unwrap_or_else(|| {
            self.input_delay_estimate + self.observer_config().delay_uncertainty()
        })
    }

    /// The Q-function critic's settings of the q law, in its scaled coordinates: the stage
    /// weights `state_weights` on the scaled [e; σ] and `torque_weight` r on the command.
    pub(in crate::control::servo) fn q_critic_settings(
        &self,
        q: &QServoSettings,
        state_weights: &[Real; 4],
        torque_weight: Real,
    ) -> QCriticSettings {
        QCriticSettings {
            state_weights: state_weights.to_vec(),
            input_weights: vec![torque_weight; 2],
            input_delay_bound: self.q_delay_bound(q),
            state_history: 0,
            window: q.window,
            // The critic's commands are in units of σ_e (1 without probing).
            probing_std: if q.probing_std_nm > 0.0 { 1.0 } else { 0.0 },
            improve: q.improve,
            max_gain_change: q.max_gain_change.is_finite().then_some(q.max_gain_change),
            cost_guard: q.cost_guard.is_finite().then_some(q.cost_guard),
            divergence_bound: q.divergence_bound,
        }
    }

    /// The q law, started from the design gain's exact equivalent on the register (the
    /// actor's start, `actor_scale` included), its stage weights the servo's cost.
    #[allow(clippy::too_many_arguments)]
    pub(in crate::control::servo) fn q_law(
        &self,
        q: &QServoSettings,
        derived: &Derived,
        design: &ServoDesign,
        model: &NominalWmr,
        scale: &[Real; 4],
        ctx: &ControllerContext<'_>,
        seed: u64,
    ) -> Result<crate::control::servo::q_law::QLaw, ConfigError> {
        let d_bar = self.q_delay_bound(q);
        let l = self.lqi();
        let k = design.k.map(|row| row.map(|v| l.actor_scale * v));
        let raw = crate::control::servo::q_law::design_gain_on_register(
            design,
            &model.g,
            ctx.dt_s,
            self.input_delay_estimate,
            d_bar,
            self.delay_compensation,
            &k,
        );
        // q̄_i / scale_i² on the scaled [e; σ]: the servo's cost over σ_e² (module docs).
        let weights = [0, 1, 2, 3].map(|i| design.q_bar[i] / (scale[i] * scale[i]));
        let critic = self.q_critic_settings(q, &weights, design.r);
        let steps = ctx.steps as Real;
        crate::control::servo::q_law::QLaw::new(
            &critic,
            &raw,
            *scale,
            q.probing_std_nm,
            derived.learn_critic,
            // From the actor's start: the policy changes only after the start-up transient.
            (
                self.critic_start_step.max(self.actor_start_step),
                (q.learn_fraction * steps) as usize,
            ),
            crate::seed::stream_seed(seed, 23),
        )
    }

    /// The nominal model as the servo uses it (f̂ and g, or g alone).
    pub(in crate::control::servo) fn nominal(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<NominalWmr, ConfigError> {
        let model =
            crate::control::nominal::wmr_model(ctx, KIND.name, "its nominal model and lug phases")?;
        Ok(NominalWmr::new(
            model.params.clone(),
            ctx.dt_s,
            self.model_knowledge,
        ))
    }

    /// The LQI design of the reduced model at the operating point (the mean desired state).
    pub(in crate::control::servo) fn lqi_design(
        &self,
        model: &NominalWmr,
        operating_point: [Real; 2],
    ) -> Result<ServoDesign, ConfigError> {
        let l = self.lqi();
        let weights = design::weights_by_rule(
            model,
            self.input_delay_estimate,
            design::Bandwidth {
                kappa: l.bandwidth_delay_product,
                from_delay: l.bandwidth_from_delay,
                omega_max: l.bandwidth_max_rad_s,
                damping: l.damping,
            },
            self.torque_weight,
        );
        let a = model.linearize(operating_point);
        design::lqi_design(a, model.g, model.dt_s, weights, self.integral)
            .map_err(|e| ConfigError::invalid("controller.initial_policy", "\"lqi\"", e))
    }

    /// The disturbance observer's settings: the servo's keys of the same names (every chunk
    /// of [`observer_keys`]).
    pub fn observer_config(&self) -> ObserverConfig {
        observer_keys! { delays, copy (self) [] ripple drift priors innovations holdoff }
    }

    /// The observer's blocks: the identifier network (bias, linear terms, gain error) and the
    /// resistance network (the ripple), as the learning switches leave them.
    pub(in crate::control::servo) fn observer_terms(&self) -> ExtraTerms {
        let (_, _, identifier, resistance) = self.learns();
        ExtraTerms {
            bias: identifier,
            linear: self
                .identifier_linear_terms
                .then_some((self.linear_prior_std, self.linear_drift_std)),
            gain: self
                .identifier_gain_terms
                .then_some((self.gain_prior_fraction, self.gain_drift_fraction)),
            ripple: resistance,
        }
    }

    /// Whether the resistance network has a ripple block (it needs the lug phases).
    pub(in crate::control::servo) fn has_ripple(&self) -> bool {
        self.observer_terms().ripple && self.observer_config().has_ripple_block()
    }

    /// What the controller derives from its settings and the run.
    pub(in crate::control::servo) fn derived(&self, ctx: &ControllerContext<'_>) -> Derived {
        let d = self.input_delay_estimate;
        let (critic, actor, _, _) = self.learns();
        let (probing_std, probing_fraction, probe_hold) = match &self.probing {
            Probing::Gaussian(g) if g.std_nm > 0.0 => {
                (g.std_nm, g.fraction, Some(g.hold_steps.unwrap_or(d + 1)))
            }
            Probing::Gaussian(g) => (0.0, g.fraction, None),
            Probing::None(_) => (0.0, GaussianProbing::default().fraction, None),
        };
        let (critic_law, virtual_states, only_while_probing, period, p0, forgetting, ridge) =
            match &self.critic_law {
                ServoCriticLaw::Model(m) => (
                    CriticChoice::Model,
                    m.virtual_states,
                    false,
                    1,
                    m.initial_covariance,
                    m.forgetting,
                    LstdCriticSettings::default().ridge,
                ),
                ServoCriticLaw::Lstd(l) => {
                    let m = ModelCriticSettings::default();
                    let (p0, lam) = (m.initial_covariance, m.forgetting);
                    (
                        CriticChoice::Lstd,
                        0,
                        l.only_while_probing,
                        l.period,
                        p0,
                        lam,
                        l.ridge,
                    )
                }
                ServoCriticLaw::Q(_) => {
                    let m = ModelCriticSettings::default();
                    (
                        CriticChoice::Q,
                        0,
                        false,
                        1,
                        m.initial_covariance,
                        m.forgetting,
                        LstdCriticSettings::default().ridge,
                    )
                }
            };
        let (error_filter, process_std, integrate_filtered) = match &self.error_filter {
            ErrorFilter::Kalman(f) => (true, f.process_std, f.integrate_filtered),
            ErrorFilter::None(_) => (false, 0.0, true),
        };
        Derived {
            dt: ctx.dt_s,
            holdoff: self.observer_config().holdoff(),
            hold: probe_hold.unwrap_or(period),
            learn_critic: critic,
            learn_actor: actor,
            critic_law,
            virtual_states,
            only_while_probing,
            critic_initial_covariance: p0,
            critic_forgetting: forgetting,
            critic_ridge: ridge,
            probing_std,
            probe_until: (probing_fraction * ctx.steps as Real) as usize,
            error_filter,
            error_filter_process_std: process_std,
            integrate_filtered,
            torque_limit: ctx.input_limit,
        }
    }

    /// The lug-phase measurements' positions in [`crate::control::Observation::measurements`].
    pub(in crate::control::servo) fn phase_indices(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<Option<[usize; 2]>, ConfigError> {
        DisturbanceObserver::phase_indices(
            &ctx.measurement_names,
            self.has_ripple(),
            "controller.learn_resistance",
        )
    }

    /// The servo, assembled (docs/servo.md §4: scale, critic and actor from the design).
    pub(in crate::control::servo) fn assemble(
        &self,
        ctx: &ControllerContext<'_>,
    ) -> Result<AdpServo, ConfigError> {
        let model = self.nominal(ctx)?;
        let mean = crate::control::design::mean_desired(ctx.reference, ctx.steps, 2);
        let operating_point = [mean[0], mean[1]];
        let design = self.lqi_design(&model, operating_point)?;
        let l = self.lqi();
        let mut scale = [1.0; 4];
        for i in 0..4 {
            if design.p[i][i] > 0.0 {
                scale[i] = design.p[i][i].sqrt();
            }
        }
        let mut b_tilde = [[0.0; 2]; 4];
        let mut p_tilde = [[0.0; 4]; 4];
        let mut k_tilde = [[0.0; 4]; 2];
        for i in 0..4 {
            for c in 0..2 {
                b_tilde[i][c] = scale[i] * design.b_bar[i][c];
                k_tilde[c][i] = l.actor_scale * design.k[c][i] / scale[i];
            }
            for j in 0..4 {
                p_tilde[i][j] = design.p[i][j] / (scale[i] * scale[j]);
            }
        }
        let riccati = learning::weights_of(&p_tilde);
        let seed = crate::seed::stream_seed(ctx.seed, crate::seed::SERVO);
        let mut w0 = riccati;
        let mut rng = crate::seed::stream_seed(seed, 21);
        for w in &mut w0 {
            rng = crate::seed::stream_seed(rng, 1);
            let u = (rng >> 11) as Real / (1u64 << 53) as Real * 2.0 - 1.0;
            *w *= l.critic_scale * (1.0 + l.critic_perturbation * u);
        }
        let derived = self.derived(ctx);
        let observer = DisturbanceObserver::new(
            &self.observer_config(),
            self.observer_terms(),
            model.clone(),
            operating_point,
            self.phase_indices(ctx)?,
        );
        let actor = Actor {
            k: k_tilde,
            rate: self.actor_rate,
            floor: self.actor_floor,
            curvature_normalized: self.curvature_normalized,
            projected: self.stability_projection,
            reference_arithmetic: self.reference_arithmetic,
            applied: 0,
            rejected: 0,
            curvature: 0.0,
        };
        let p0 = derived.critic_initial_covariance;
        let (d, t1) = (self.input_delay_estimate, self.state_delay_estimate);
        let q_law = match &self.critic_law {
            ServoCriticLaw::Q(q) => {
                Some(self.q_law(q, &derived, &design, &model, &scale, ctx, seed)?)
            }
            _ => None,
        };
        let mut servo = AdpServo {
            q_law,
            lstd: LstdCritic::new(w0, derived.critic_ridge),
            model_critic: ModelCritic::new(
                w0,
                p0,
                derived.critic_forgetting,
                10.0 * p0 * CRITIC_LEN as Real,
            ),
            critic_start: w0,
            riccati,
            virtual_states: crate::approx::halton_points(64, &[-1.0; 4], &[1.0; 4])
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            virtual_next: 0,
            actor,
            desired: RecentDesired::new(2, d + t1 + 3),
            state: State::new(d, seed),
            observer,
            log: ServoLog {
                tail_start: crate::metrics::tail_start(ctx.steps),
                ..ServoLog::default()
            },
            critic_raw: [0.0; 16],
            actor_raw: [[0.0; 4]; 2],
            operating_point,
            b_tilde,
            scale,
            design,
            model,
            config: self.clone(),
            derived,
        };
        servo.refresh_exports();
        Ok(servo)
    }
}
