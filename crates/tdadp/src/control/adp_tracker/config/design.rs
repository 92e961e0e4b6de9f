//! The tracker's design from its settings: the nominal error model, the game's P0, the LQR
//! start of TDADP-2, the bases and the channels' networks with their initial weights.

use super::*;

impl TrackerConfig {
    /// The nominal error model of the context: the model linearized at the mean desired state.
    pub fn nominal_model(&self, ctx: &ControllerContext<'_>) -> Result<NominalModel, ConfigError> {
        let model = ctx.model()?;
        let mean = mean_desired(ctx.reference, ctx.steps, ctx.state_dim);
        Ok(NominalModel {
            g: model.input_gain(),
            a: model.linearize(&mean),
        })
    }

    pub(super) fn design_weights(&self) -> (DMatrix<Real>, DMatrix<Real>) {
        let n = self.p1.len();
        let diag = |f: &dyn Fn(usize) -> Real| {
            DMatrix::from_fn(n, n, |i, j| if i == j { f(i) } else { 0.0 })
        };
        (
            diag(&|i| self.p1[i] + 2.0 * self.p2[i] + self.p3[i]),
            diag(&|i| self.s1[i] + 2.0 * self.s2[i] + self.s3[i]),
        )
    }

    /// TDADP-3: ten times the smallest power of ten (1 … 1e12) for which the game Riccati
    /// equation of the linearized error model has a solution; None if none does.
    pub fn auto_p0(&self, model: &NominalModel) -> Option<Real> {
        let (q, r) = self.design_weights();
        let e = DMatrix::identity(model.a.nrows(), model.a.nrows());
        (0..=12)
            .map(|j| 10f64.powi(j))
            .find(|&g2| lq::game_dare(&model.a, &model.g, &e, &q, &r, g2).is_ok())
            .map(|g2| 10.0 * g2)
    }

    /// The LQR design of TDADP-2: per-channel value matrices P_i (channel i's share of the cost
    /// under the LQR policy) and the gain K.
    pub fn lqr_design(
        &self,
        model: &NominalModel,
    ) -> Result<(Vec<DMatrix<Real>>, DMatrix<Real>), ConfigError> {
        let (q, r) = self.design_weights();
        let sol = lq::dare(&model.a, &model.g, &q, &r).map_err(|e| {
            ConfigError::invalid(
                "controller.initial_policy",
                "\"lqr\"",
                format!("a nominal model with an LQR solution ({e})"),
            )
        })?;
        let shares = value_shares(&model.a, &model.g, &q, &r, &sol.k).map_err(|e| {
            ConfigError::invalid(
                "controller.initial_policy",
                "\"lqr\"",
                format!("a stable LQR loop ({e})"),
            )
        })?;
        Ok((shares, sol.k))
    }

    pub(super) fn error_basis(
        &self,
        choice: BasisChoice,
        nodes: usize,
        flat: bool,
    ) -> Box<dyn Basis> {
        let n = self.error_box.len();
        let lo: Vec<Real> = self.error_box.iter().map(|b| -b).collect();
        let rbf = || {
            let g = GaussianRbf::on_halton(nodes, &lo, &self.error_box, self.error_width, true)
                .with_reference_loops(self.reference_arithmetic)
                .with_library_exp(self.libm_exp);
            Box::new(if flat { g.flat_at_zero() } else { g }) as Box<dyn Basis>
        };
        choice.build(n, rbf)
    }

    /// The identifier's box for z = [ξ(k); ξ(k − T̂1)]: the state box twice.
    pub(super) fn identifier_box(&self) -> (Vec<Real>, Vec<Real>) {
        let twice = |v: &[Real]| v.iter().chain(v).copied().collect::<Vec<Real>>();
        (
            twice(&self.identifier_box_lo),
            twice(&self.identifier_box_hi),
        )
    }

    pub(super) fn identifier_basis(&self, n: usize, channel: usize) -> Box<dyn Basis> {
        let (lo, hi) = self.identifier_box();
        let rbf = || {
            Box::new(
                GaussianRbf::on_halton(
                    self.identifier_nodes[channel],
                    &lo,
                    &hi,
                    self.identifier_width,
                    false,
                )
                .with_reference_loops(self.reference_arithmetic)
                .with_library_exp(self.libm_exp),
            ) as Box<dyn Basis>
        };
        // The identifier acts on z = [ξ(k); ξ(k − T̂1)] (its terms exclude the quadratic ones).
        self.identifier_terms.build(2 * n, rbf)
    }

    /// The critic law; the least-squares covariance trace is capped at its initial value (no
    /// wind-up beyond the prior when excitation fades).
    pub(super) fn critic_law(&self, len: usize) -> CriticLaw {
        match &self.critic_law {
            CriticLawConfig::LeastSquares(ls) => CriticLaw::LeastSquares {
                forgetting: ls.forgetting,
                max_trace: ls.initial_covariance * len as Real,
                initial_covariance: ls.initial_covariance,
            },
            CriticLawConfig::Gradient(_) => CriticLaw::Gradient,
        }
    }

    /// The channels' networks with their initial weights.
    pub(super) fn channels(
        &self,
        n: usize,
        design: Option<&(Vec<DMatrix<Real>>, DMatrix<Real>)>,
    ) -> Result<Vec<TrackerChannel>, ConfigError> {
        let lo: Vec<Real> = self.error_box.iter().map(|b| -b).collect();
        let points = 400 * n;
        let mut channels = Vec::with_capacity(n);
        for i in 0..n {
            let critic_basis = self.error_basis(
                self.critic_terms,
                self.critic_nodes[i],
                self.critic_flat_at_zero,
            );
            let action_basis = self.error_basis(self.action_terms, self.action_nodes[i], false);
            let resistance_basis =
                self.error_basis(self.resistance_terms, self.resistance_nodes[i], false);
            let identifier = self.identifier_basis(n, i);
            let constant = |c: &[Real], len: usize| vec![c[i]; len];
            let (critic_w, action_w) = match (&self.initial_policy, design) {
                (InitialPolicy::Lqr(start), Some((shares, k))) => {
                    let p = &shares[i];
                    let value = |e: &[Real]| {
                        let v = nalgebra::DVector::from_column_slice(e);
                        (v.transpose() * p * &v)[(0, 0)]
                    };
                    let gain = |e: &[Real]| -(0..n).map(|j| k[(i, j)] * e[j]).sum::<Real>();
                    let critic_w = match &start.critic {
                        CriticStart::Design => {
                            fit(critic_basis.as_ref(), &lo, &self.error_box, points, &value)
                        }
                        CriticStart::Constant(c) => constant(c, critic_basis.len()),
                    };
                    let action_w = fit(action_basis.as_ref(), &lo, &self.error_box, points, &gain);
                    (critic_w, action_w)
                }
                (InitialPolicy::Paper(p), _) => (
                    constant(&p.critic, critic_basis.len()),
                    constant(&p.action, action_basis.len()),
                ),
                (InitialPolicy::Lqr(_), None) => {
                    return Err(ConfigError::invalid(
                        "controller.initial_policy",
                        "\"lqr\"",
                        "a design (internal: none was computed)",
                    ));
                }
            };
            let window = self.window.unwrap_or(critic_basis.len());
            let critic = Critic::new(critic_w, self.critic_rate[i], window)
                .map_err(|e| e.for_key("controller.window"))?
                .with_law(self.critic_law(critic_basis.len()))
                .with_reference_arithmetic(self.reference_arithmetic);
            channels.push(TrackerChannel {
                critic,
                action: TargetRegression::new(action_w, 1, self.action_rate[i])
                    .map_err(|e| e.for_key("controller.action_nodes"))?,
                resistance: TargetRegression::new(
                    constant(&self.initial_resistance, resistance_basis.len()),
                    1,
                    self.resistance_rate[i],
                )
                .map_err(|e| e.for_key("controller.resistance_nodes"))?,
                identifier: IdentifierChannel {
                    weights: constant(&self.initial_identifier, identifier.len()),
                    rate: self.identifier_rate[i],
                    basis: identifier,
                },
                resistance_shares_action_basis: self.resistance_terms == self.action_terms
                    && self.resistance_nodes[i] == self.action_nodes[i],
                critic_basis,
                action_basis,
                resistance_basis,
            });
        }
        Ok(channels)
    }
}
