//! The tracker's rules across keys (each key's own range is checked by its declaration): the
//! identifier box, the cost weights of eq. (46) together, the memory, the excitation, and the
//! warnings of Theorem 2.

use super::*;

impl TrackerConfig {
    /// The identifier box's corners (each key's own range is checked by its declaration).
    pub(super) fn check_channels(&self) -> Result<(), ConfigError> {
        for (i, (lo, hi)) in self
            .identifier_box_lo
            .iter()
            .zip(&self.identifier_box_hi)
            .enumerate()
        {
            if hi <= lo {
                return Err(ConfigError::invalid(
                    format!("controller.identifier_box_hi[{i}]"),
                    hi,
                    format!("> identifier_box_lo[{i}] = {lo}"),
                ));
            }
        }
        Ok(())
    }

    /// The weights of the tracking cost eq. (46) together (each key's own range is checked by
    /// its declaration).
    pub(super) fn check_cost(&self, n: usize) -> Result<(), ConfigError> {
        // Ĥ2 = S1 + 2 S2 + S3 (diagonal) is inverted by the build: its diagonal and its
        // determinant must be positive normal numbers (S1 = 5e-324 passed `> 0` and made the
        // determinant underflow to 0, a build refused after `check` accepted).
        let h2: Vec<Real> = (0..n)
            .map(|i| self.s1[i] + 2.0 * self.s2[i] + self.s3[i])
            .collect();
        let det: Real = h2.iter().product();
        if let Some(i) = (0..n)
            .find(|&i| !(h2[i].is_normal() && h2[i] > 0.0))
            .or((!(det.is_normal() && det > 0.0)).then_some(0))
        {
            return Err(ConfigError::invalid(
                format!("controller.s1[{i}]"),
                self.s1[i],
                "S1 + 2 S2 + S3 positive with a determinant that is a normal number (≥ 2.2e-308)",
            ));
        }
        for i in 0..n {
            if self.p2[i] * self.p2[i] > self.p1[i] * self.p3[i] {
                return Err(ConfigError::invalid(
                    format!("controller.p2[{i}]"),
                    self.p2[i],
                    "p2² ≤ p1·p3 (a non-negative cost)",
                ));
            }
            if self.s2[i] * self.s2[i] > self.s1[i] * self.s3[i] {
                return Err(ConfigError::invalid(
                    format!("controller.s2[{i}]"),
                    self.s2[i],
                    "s2² ≤ s1·s3 (a non-negative cost)",
                ));
            }
        }
        Ok(())
    }

    /// The memory the networks will take (the critics' windows and matrices, the LQR start's
    /// normal equations), against [`crate::budget::CONTROLLER_BYTES`], before any is allocated.
    pub(super) fn check_memory(&self, n: usize) -> Result<(), ConfigError> {
        let least_squares = matches!(self.critic_law, CriticLawConfig::LeastSquares(_));
        let fit = matches!(self.initial_policy, InitialPolicy::Lqr(_));
        let mut bytes = 0usize;
        for i in 0..n {
            let l = self
                .error_basis(
                    self.critic_terms,
                    self.critic_nodes[i],
                    self.critic_flat_at_zero,
                )
                .len();
            let window = self.window.unwrap_or(l);
            bytes = bytes
                .saturating_add(crate::learning::critic::Critic::memory_bytes(
                    l,
                    window,
                    least_squares,
                ))
                .saturating_add(if fit {
                    l.saturating_mul(l).saturating_mul(8)
                } else {
                    0
                });
        }
        let (key, value) = match self.window {
            Some(w) => ("controller.window", w.to_string()),
            None => (
                "controller.critic_nodes",
                format!("{:?}", self.critic_nodes),
            ),
        };
        crate::budget::check_bytes(
            key,
            value,
            "critic networks",
            bytes,
            crate::budget::CONTROLLER_BYTES,
            "fewer critic nodes or a shorter controller.window",
        )
    }

    /// The excitation settings together and the bases' terms (each key's own range is checked
    /// by its declaration).
    pub(super) fn check_learning(&self) -> Result<(), ConfigError> {
        if self.reset_every > 0 {
            half_width("controller.reset_amplitude", self.reset_amplitude)?;
        }
        if matches!(
            self.critic_terms,
            BasisChoice::Linear | BasisChoice::LinearRbf
        ) {
            return Err(ConfigError::invalid(
                "controller.critic_terms",
                format!("{:?}", self.critic_terms),
                "\"rbf\", \"quadratic+rbf\" or \"quadratic\"",
            ));
        }
        for (key, b) in [
            ("controller.action_terms", self.action_terms),
            ("controller.resistance_terms", self.resistance_terms),
            ("controller.identifier_terms", self.identifier_terms),
        ] {
            if matches!(b, BasisChoice::Quadratic | BasisChoice::QuadraticRbf) {
                return Err(ConfigError::invalid(
                    key,
                    format!("{b:?}"),
                    "\"rbf\", \"linear+rbf\" or \"linear\"",
                ));
            }
        }
        Ok(())
    }

    /// The sufficient conditions of Theorem 2 that these settings violate (warnings only:
    /// only undefined maths is an error).
    pub(super) fn theorem_warnings(
        &self,
        n: usize,
        model: &NominalModel,
    ) -> Result<Vec<Warning>, ConfigError> {
        let mut warnings = Vec::new();
        let mut warn = |key: &str, message: String| {
            warnings.push(Warning {
                key: key.into(),
                message,
            })
        };
        if self.identifier_gain >= 1.0 / 3f64.sqrt() {
            warn(
                "controller.identifier_gain",
                format!(
                    "K_d = {} ≥ 1/√3: Theorem 2's condition 1 − 3K_d² > 0 fails",
                    self.identifier_gain
                ),
            );
        }
        if !self.identifier_normalized {
            let basis = self.identifier_basis(n, 0);
            let (lo, hi) = self.identifier_box();
            let max_phi2 = max_square_norm(basis.as_ref(), &lo, &hi);
            for (i, rate) in self.identifier_rate.iter().enumerate() {
                if rate * max_phi2 >= 0.4 {
                    warn(
                        &format!("controller.identifier_rate[{i}]"),
                        format!(
                            "α_d·max‖φ_d‖² ≈ {:.2} ≥ 0.4: Theorem 2's identifier condition fails (identifier_normalized = true restores it)",
                            rate * max_phi2
                        ),
                    );
                }
            }
        }
        match self.p0 {
            P0::Value(p0) => {
                let (q, r) = self.design_weights();
                let e = DMatrix::identity(n, n);
                if lq::game_dare(&model.a, &model.g, &e, &q, &r, p0).is_err() {
                    warn(
                        "controller.p0",
                        format!(
                            "P0 = {p0:e}·I: the game Riccati equation of the linearized error model has no solution (no saddle point)"
                        ),
                    );
                }
            }
            P0::Auto => {
                if self.auto_p0(model).is_none() {
                    return Err(ConfigError::invalid(
                        "controller.p0",
                        "\"auto\"",
                        "a model for which some P0 ≤ 1e13 gives a game solution",
                    ));
                }
            }
        }
        if matches!(self.initial_policy, InitialPolicy::Paper(_)) {
            warn(
                "controller.initial_policy",
                "the paper's constant initial weights are not known to be an admissible policy (Theorem 2 assumes one)".into(),
            );
        }
        Ok(warnings)
    }
}
