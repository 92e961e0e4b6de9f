//! `[controller]` with `kind = "adp-regulator"`: the settings of the Section III regulator,
//! each key declared once with [`settings!`](crate::settings), the rules that span several
//! keys (the shapes and definiteness of the weights of eq. (20), the resistance's inputs, the
//! basis choices, the admissible initial gain of Theorem 1), and the assembly of the
//! [`AdpRegulator`] from the checked settings.

use super::{AdpRegulator, RegulatorParts, StageCost};
use crate::Real;
use crate::approx::{Basis, BasisChoice};
use crate::config::{
    Rule, Setting, check_definite, check_matrix, check_vector, half_width, matrix,
};
use crate::control::{
    Built, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge, Weights,
    read_settings,
};
use crate::delay::MAX_DELAY_STEPS;
use crate::error::{ConfigError, Warning};
use crate::learning::curvature::ActorNormalization;
use nalgebra::DMatrix;

/// The regulator's critic law (`controller.critic_law`, docs/method.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RegulatorCriticLaw {
    /// The step of eq. (22) as printed: the step normalized by ‖G + I‖_F.
    #[serde(rename = "gradient")]
    Gradient,
    /// The step of eq. (22) normalized by (G + I)⁻¹ ([`NewtonCritic`]).
    #[serde(rename = "newton")]
    Newton,
}

settings! {
    /// The resistance network of the regulator and its weight in the zero-sum cost
    /// (`[controller.resistance]`; absent: no resistance network).
    pub struct ResistanceNetwork {
        /// `resistance`: Q0, the weight of Δ̂ in the zero-sum cost eq. (20) (q × q, symmetric > 0).
        q0: Vec<Vec<Real>> = Vec::new(); shown "required"; "–"; Rule::ANY,
        /// `resistance`: φ_Δ of eq. (34), `"linear"`, `"rbf"` or `"linear+rbf"`.
        basis: BasisChoice = BasisChoice::Linear; shown "`\"linear\"`"; "–"; Rule::ANY,
        /// `resistance`: α_Δ of eq. (37), the resistance's rate.
        rate: Real = 0.05; "–"; Rule::RATE,
        /// `resistance`: trailing plant inputs driven by Δ̂ (a simulated worst-case adversary,
        /// the LQ game of docs/method.md §3; 0: Δ̂ only enters the cost, q = n).
        disturbance_inputs: usize = 0; "–"; Rule::ANY,
    }
}

settings! {
    /// `[controller]` with `kind = "adp-regulator"` (docs/scenario.md).
    pub struct AdpRegulatorConfig {
        /// Critic basis φ_c: `"quadratic"`, `"rbf"` or `"quadratic+rbf"`.
        critic_basis: BasisChoice = BasisChoice::Quadratic; shown "`\"quadratic\"`"; "–"; Rule::ANY,
        /// Action basis φ_τ: `"linear"` or `"linear+rbf"` (it must hold the initial gain).
        action_basis: BasisChoice = BasisChoice::Linear; shown "`\"linear\"`"; "–"; Rule::ANY,
        /// Q1 of eq. (20), n × n, symmetric ≥ 0.
        q: Vec<Vec<Real>> = Vec::new(); shown "required"; "–"; Rule::ANY,
        /// R1, m × m, symmetric > 0.
        r: Vec<Vec<Real>> = Vec::new(); shown "required"; "–"; Rule::ANY,
        /// Q2, the cross weight of ξ(k) and ξ(k − T̂1) ([[Q1, Q2], [Q2ᵀ, Q3]] ≥ 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        q2: Option<Vec<Vec<Real>>> = None; shown "0"; "–"; Rule::ANY,
        /// Q3, the weight of ξ(k − T̂1) (symmetric ≥ 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        q3: Option<Vec<Vec<Real>>> = None; shown "0"; "–"; Rule::ANY,
        /// R2, the cross weight of τ(k) and τ(k − T̂2) ([[R1, R2], [R2ᵀ, R3]] ≥ 0 and
        /// H1 = R1 + R2 + R2ᵀ + R3 > 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        r2: Option<Vec<Vec<Real>>> = None; shown "0"; "–"; Rule::ANY,
        /// R3, the weight of τ(k − T̂2) (symmetric ≥ 0).
        #[serde(skip_serializing_if = "Option::is_none")]
        r3: Option<Vec<Vec<Real>>> = None; shown "0"; "–"; Rule::ANY,
        /// The resistance network, `{ q0, basis, rate, disturbance_inputs }` (absent: none);
        /// its keys:
        #[serde(
            skip_serializing_if = "Option::is_none",
            deserialize_with = "crate::config::optional_table"
        )]
        resistance: Option<ResistanceNetwork> = None; "–"; Rule::ANY,
        /// K0 with τ = −K0 ξ at the start (m × n); A − B K0 must be Schur stable.
        initial_gain: Vec<Vec<Real>> = Vec::new(); shown "required"; "–"; Rule::ANY,
        /// Initial critic weights (one per term of the critic basis).
        #[serde(skip_serializing_if = "Option::is_none")]
        initial_critic: Option<Vec<Real>> = None; shown "0"; "–"; Rule::ANY,
        /// α_J of eq. (22), the critic's rate.
        critic_rate: Real = 0.9; "–"; Rule::RATE,
        /// `"newton"`: eq. (22) with the step normalized by (G + I)⁻¹ instead of ‖G + I‖_F
        /// (docs/method.md §3, "the critic's step"); `"gradient"`: eq. (22) as printed.
        critic_law: RegulatorCriticLaw = RegulatorCriticLaw::Newton; shown "`\"newton\"`"; "–"; Rule::ANY,
        /// α_τ of eq. (28), the action's rate (the default: an actor slower than the critic).
        action_rate: Real = 0.05; "–"; Rule::RATE,
        /// The actor's step normalized by the critic's curvature along ĝ0 (docs/method.md §3,
        /// "the actor's step"): `"newton"` (the error premultiplied by
        /// (I + Ĥ1⁻¹ ½ ĝ0ᵀ∇²Ĵ ĝ0)⁻¹, negative curvature clipped), `"curvature"` (α_τ divided by
        /// 1 + λ⁺_max) or `"none"` (eq. (28) as printed).
        actor_normalization: ActorNormalization = ActorNormalization::Newton; shown "`\"newton\"`"; "–"; Rule::ANY,
        /// The actor and resistance learn only while the critic's Bellman residual over the
        /// window, relative to the costs, is at most this; leaving it freezes the policy for a
        /// window (0 = no gate).
        actor_residual_gate: Real = 1e-2; shown "0.01"; "–"; Rule::NON_NEGATIVE,
        /// With the gate: the actor also needs ∇²Ĵ ≻ 0 (a Lyapunov certificate of the evaluated
        /// policy for a quadratic critic); a frozen policy not certified within three windows
        /// is replaced by the last certified one.
        actor_certificate: bool = true; "–"; Rule::ANY,
        /// j + 1 of eq. (21), the critic's window (the bound keeps set-up memory sane).
        window: usize = 100; "columns"; Rule::count(100_000),
        /// n_L of RESOLVED-7.16 (1 = every sample, the literal paper).
        learning_period: usize = 1; "samples"; Rule::count(100_000),
        /// The action and resistance networks learn from this step on (the default: the
        /// critic first).
        actor_start_step: usize = 1000; "steps"; Rule::ANY,
        /// Start a fresh episode from a random state every this many steps (0 = never).
        reset_every: usize = 25; "steps"; Rule::ANY,
        /// a: reset states are drawn from U(−a, a) per component (> 0 and its double finite
        /// when `reset_every` > 0).
        reset_amplitude: Real = 3.0; "state units"; Rule::ANY,
        /// Probing noise, uniform in ±a.
        noise_amplitude: Real = 0.0; "input units"; Rule::NON_NEGATIVE,
        /// Time constant of the probing noise's decay (none: constant).
        #[serde(skip_serializing_if = "Option::is_none")]
        noise_decay_s: Option<Real> = None; "s"; Rule::POSITIVE,
        /// T̂1 (for the delayed cost terms of eq. (20)).
        state_delay_estimate: usize = 0; "samples"; Rule::samples(MAX_DELAY_STEPS),
        /// T̂2.
        input_delay_estimate: usize = 0; "samples"; Rule::samples(MAX_DELAY_STEPS),
        /// Number of Gaussians in an `rbf` basis (Halton centres).
        rbf_count: usize = 25; "–"; Rule::count(10_000),
        /// Their width w.
        rbf_width: Real = 1.0; "state units"; Rule::POSITIVE,
        /// Their centres fill [−a, a]ⁿ.
        rbf_box: Real = 3.0; "state units"; Rule::POSITIVE,
    }
}

plain_setting!(RegulatorCriticLaw, ActorNormalization);

/// The `adp-regulator` controller kind.
pub const KIND: ControllerKind = ControllerKind {
    name: "adp-regulator",
    summary: "the Section III learners (critic, action, resistance) regulating a linear plant",
    read: read_settings::<AdpRegulatorConfig>,
};

/// `[[Q1, Q2], [Q2ᵀ, Q3]]`.
fn block(a: &DMatrix<Real>, b: &DMatrix<Real>, c: &DMatrix<Real>) -> DMatrix<Real> {
    let n = a.nrows();
    let mut m = DMatrix::zeros(2 * n, 2 * n);
    m.view_mut((0, 0), (n, n)).copy_from(a);
    m.view_mut((0, n), (n, n)).copy_from(b);
    m.view_mut((n, 0), (n, n)).copy_from(&b.transpose());
    m.view_mut((n, n), (n, n)).copy_from(c);
    m
}

fn zeros_or(m: &Option<Vec<Vec<Real>>>, r: usize) -> DMatrix<Real> {
    m.as_ref()
        .map_or_else(|| DMatrix::zeros(r, r), |m| matrix(m))
}

impl AdpRegulatorConfig {
    /// Number of controlled inputs m_u of a plant with m inputs.
    fn controlled_inputs(&self, m: usize) -> usize {
        m - self.resistance.as_ref().map_or(0, |r| r.disturbance_inputs)
    }

    /// The weights of eq. (20): Q1 … Q3 and R1 … R3 (checked shapes).
    fn weights(&self, n: usize, m_u: usize) -> ([DMatrix<Real>; 3], [DMatrix<Real>; 3]) {
        (
            [
                matrix(&self.q),
                zeros_or(&self.q2, n),
                zeros_or(&self.q3, n),
            ],
            [
                matrix(&self.r),
                zeros_or(&self.r2, m_u),
                zeros_or(&self.r3, m_u),
            ],
        )
    }

    fn check_weights(&self, n: usize, m_u: usize) -> Result<(), ConfigError> {
        for (key, v, dim, what) in [
            ("controller.q", &self.q, n, "Q1"),
            ("controller.r", &self.r, m_u, "R1"),
        ] {
            if v.is_empty() {
                return Err(ConfigError::invalid(
                    key,
                    "missing",
                    format!("{what}, a {dim} × {dim} matrix"),
                ));
            }
            check_matrix(key, v, dim, Some(dim))?;
        }
        for (key, v, dim) in [
            ("controller.q2", &self.q2, n),
            ("controller.q3", &self.q3, n),
            ("controller.r2", &self.r2, m_u),
            ("controller.r3", &self.r3, m_u),
        ] {
            if let Some(v) = v {
                check_matrix(key, v, dim, Some(dim))?;
            }
        }
        let (qs, rs) = self.weights(n, m_u);
        check_definite("controller.q", &qs[0], false)?;
        check_definite("controller.r", &rs[0], true)?;
        check_definite("controller.q3", &qs[2], false)?;
        check_definite("controller.r3", &rs[2], false)?;
        check_definite("controller.q2", &block(&qs[0], &qs[1], &qs[2]), false).map_err(|_| {
            ConfigError::invalid(
                "controller.q2",
                "[[Q1, Q2], [Q2ᵀ, Q3]] indefinite",
                "Q2 with [[Q1, Q2], [Q2ᵀ, Q3]] ≥ 0",
            )
        })?;
        check_definite("controller.r2", &block(&rs[0], &rs[1], &rs[2]), false).map_err(|_| {
            ConfigError::invalid(
                "controller.r2",
                "[[R1, R2], [R2ᵀ, R3]] indefinite",
                "R2 with [[R1, R2], [R2ᵀ, R3]] ≥ 0",
            )
        })?;
        let h1 = &rs[0] + &rs[1] + rs[1].transpose() + &rs[2];
        check_definite("controller.r", &h1, true).map_err(|_| {
            ConfigError::invalid(
                "controller.r",
                "H1 = R1 + R2 + R2ᵀ + R3 singular",
                "weights with H1 positive definite",
            )
        })
    }

    pub(super) fn check_resistance(&self, n: usize, m: usize) -> Result<(), ConfigError> {
        let Some(r) = &self.resistance else {
            return Ok(());
        };
        if r.disturbance_inputs >= m {
            return Err(ConfigError::invalid(
                "controller.resistance.disturbance_inputs",
                r.disturbance_inputs,
                format!("fewer than the plant's {m} inputs (the rest are controlled)"),
            ));
        }
        let q = if r.disturbance_inputs > 0 {
            r.disturbance_inputs
        } else {
            n
        };
        if r.q0.is_empty() {
            return Err(ConfigError::invalid(
                "controller.resistance.q0",
                "missing",
                format!("Q0, a {q} × {q} matrix"),
            ));
        }
        check_matrix("controller.resistance.q0", &r.q0, q, Some(q))?;
        check_definite("controller.resistance.q0", &matrix(&r.q0), true)?;
        if matches!(r.basis, BasisChoice::Quadratic | BasisChoice::QuadraticRbf) {
            return Err(ConfigError::invalid(
                "controller.resistance.basis",
                format!("{:?}", r.basis),
                "\"linear\", \"rbf\" or \"linear+rbf\"",
            ));
        }
        Ok(())
    }

    /// The excitation settings together, the bases' choices and the initial critic's length
    /// (each key's own range is checked by its declaration).
    pub(super) fn check_learning(&self, n: usize) -> Result<(), ConfigError> {
        use BasisChoice as B;
        if self.reset_every > 0 {
            half_width("controller.reset_amplitude", self.reset_amplitude)?;
        }
        if matches!(self.critic_basis, B::Linear | B::LinearRbf) {
            return Err(ConfigError::invalid(
                "controller.critic_basis",
                "\"linear\"",
                "\"quadratic\", \"rbf\" or \"quadratic+rbf\" (a cost is not linear)",
            ));
        }
        if !matches!(self.action_basis, B::Linear | B::LinearRbf) {
            return Err(ConfigError::invalid(
                "controller.action_basis",
                format!("{:?}", self.action_basis),
                "\"linear\" or \"linear+rbf\" (the initial gain must be representable)",
            ));
        }
        if let Some(w) = &self.initial_critic {
            let len = make_basis(self.critic_basis, n, self).len();
            check_vector("controller.initial_critic", w, len)?;
        }
        Ok(())
    }
}

impl ControllerSettings for AdpRegulatorConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        Some(4 + usize::from(self.resistance.is_some()))
    }
    /// It uses g (the model's B) in its action target; the model's A only to check that the
    /// initial gain is admissible.
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::InputGain
    }
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        if ctx.plant_kind != "linear" {
            return Err(ConfigError::invalid(
                "controller.kind",
                "\"adp-regulator\"",
                "\"adp-regulator\" needs plant.kind = \"linear\" (use adp-tracker for the wmr)",
            ));
        }
        self.check_value("controller", Rule::ANY)?;
        let (n, m) = (ctx.state_dim, ctx.input_dim);
        self.check_resistance(n, m)?;
        let m_u = self.controlled_inputs(m);
        self.check_weights(n, m_u)?;
        self.check_learning(n)?;
        let l = make_basis(self.critic_basis, n, self).len();
        crate::budget::check_bytes(
            "controller.window",
            self.window,
            "the critic's window",
            crate::learning::critic::Critic::memory_bytes(l, self.window, false),
            crate::budget::CONTROLLER_BYTES,
            "a shorter window or a smaller critic basis",
        )?;
        if self.initial_gain.is_empty() {
            return Err(ConfigError::invalid(
                "controller.initial_gain",
                "missing",
                format!("K0, a {m_u} × {n} matrix with τ = −K0 ξ"),
            ));
        }
        check_matrix("controller.initial_gain", &self.initial_gain, m_u, Some(n))?;
        // The initial policy must be admissible (Theorem 1): A − B_u K0 Schur.
        let model = ctx.model()?;
        let a = model.linearize(&vec![0.0; n]);
        let b_u = model.input_gain().columns(0, m_u).into_owned();
        let closed = &a - &b_u * matrix(&self.initial_gain);
        let rho = crate::lq::spectral_radius(&closed);
        if rho >= 1.0 {
            return Err(ConfigError::invalid(
                "controller.initial_gain",
                format!("spectral radius of A − B K0 = {rho:.4}"),
                "a gain that stabilizes the plant (spectral radius < 1)",
            ));
        }
        let mut warnings = Vec::new();
        if ctx.plant_has_delays {
            warnings.push(Warning {
                key: "controller.initial_gain".into(),
                message: "the stability check of K0 ignores the plant's delays".into(),
            });
        }
        Ok(warnings)
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        let seed = crate::seed::stream_seed(ctx.seed, crate::seed::REGULATOR);
        let b = ctx.model()?.input_gain();
        Ok(Built {
            controller: Box::new(build_regulator(self, &b, ctx.dt_s, seed)?),
            resets: AdpRegulator::resets(self, seed),
        })
    }
}

/// Assembles the Section III regulator from its (checked) settings and the input matrix B of
/// the linear plant (its controlled columns, then the disturbance columns).
fn build_regulator(
    c: &AdpRegulatorConfig,
    b: &DMatrix<Real>,
    dt_s: Real,
    seed: u64,
) -> Result<AdpRegulator, ConfigError> {
    let n = b.nrows();
    let q_dist = c.resistance.as_ref().map_or(0, |r| r.disturbance_inputs);
    let m_u = b.ncols() - q_dist;
    let g = b.columns(0, m_u).into_owned();
    let e = if q_dist > 0 {
        b.columns(m_u, q_dist).into_owned()
    } else {
        DMatrix::identity(n, n)
    };
    let critic_basis = make_basis(c.critic_basis, n, c);
    let action_basis = make_basis(c.action_basis, n, c);
    let resistance_basis = c.resistance.as_ref().map(|r| make_basis(r.basis, n, c));
    // τ = −K0 ξ: the linear block of the action weights is −K0ᵀ (row-major L × m), the rest 0.
    let k0 = matrix(&c.initial_gain);
    let mut action_initial = vec![0.0; action_basis.len() * m_u];
    for j in 0..n {
        for col in 0..m_u {
            action_initial[j * m_u + col] = -k0[(col, j)];
        }
    }
    let critic_initial = c
        .initial_critic
        .clone()
        .unwrap_or_else(|| vec![0.0; critic_basis.len()]);
    let (q, r) = c.weights(n, m_u);
    let cost = StageCost {
        q,
        r,
        q0: c.resistance.as_ref().map(|r| matrix(&r.q0)),
    };
    AdpRegulator::new(
        c,
        dt_s,
        seed,
        RegulatorParts {
            critic_basis,
            action_basis,
            resistance_basis,
            critic_initial,
            action_initial,
            g,
            e,
            drives_disturbance: q_dist > 0,
            cost,
        },
    )
}

/// Builds a basis on ℝⁿ from a choice, its Gaussians on the regulator's box.
pub fn make_basis(choice: BasisChoice, n: usize, cfg: &AdpRegulatorConfig) -> Box<dyn Basis> {
    choice.build(n, || {
        let lo = vec![-cfg.rbf_box; n];
        let hi = vec![cfg.rbf_box; n];
        Box::new(crate::approx::GaussianRbf::on_halton(
            cfg.rbf_count,
            &lo,
            &hi,
            cfg.rbf_width,
            true,
        ))
    })
}
