//! A data-driven, action-dependent critic: the quadratic Q-function of a linear policy over
//! a model-free augmented state, evaluated from measured transitions only (least squares on
//! the Bellman equation, the estimator of Bradtke, Ydstie & Barto 1994, here over a window in
//! a numerically stable QR form) and improved from the learned Q (policy iteration).
//!
//! The augmented state at step k is
//!
//! ```text
//! s(k) = [ y(k); y(k−1); …; y(k−H); u(k−1); …; u(k−D̄) ],   z(k) = [ s(k); u(k) ]
//! ```
//!
//! with y the measured signal (a tracking error and its integral, or a state), H the state
//! history (the plant's state delay) and D̄ the declared bound of the input delay. For a
//! linear plant `x(k+1) = A x(k) + A_d x(k−H) + B u(k−T2)` with any `T2 ≤ D̄`, s(k+1) is a
//! linear function of z(k) (the delayed command is in the register or is u(k) itself), so
//! the Q-function of `u = −K s` is exactly `Q(z) = zᵀ H z`. The critic estimates H and the
//! average cost λ from the measured Bellman equation
//!
//! ```text
//! zᵀ(k) H z(k) − z'ᵀ(k) H z'(k) + λ = c(k),   z'(k) = [ s(k+1); −K s(k+1) ],
//! c(k) = yᵀ(k) diag(q) y(k) + uᵀ(k) diag(r) u(k)
//! ```
//!
//! in the least-squares sense over a window of N transitions (φ the quadratic features; the
//! triangular factor of the regression is updated by Givens rotations each step), then sets
//! `K ← H_uu⁻¹ H_us`. The command sent is `u(k) = −K s(k) + e(k)`, e the declared Gaussian
//! probing. docs/q_learning.md states the maths, the choice of estimator and what probing
//! costs.
//!
//! After [`QCritic::new`] nothing allocates: the per-step accumulation and the window's solve
//! (run inside [`QCritic::step`] on the step that closes a window) work on buffers sized at
//! construction (`tests/q_no_alloc.rs`).

mod settings;
mod solve;

pub use settings::{MAX_AUGMENTED_DIM, QCriticSettings};

use crate::Real;
use crate::error::ConfigError;
use crate::learning::curvature::dense::{cholesky_in_place, cholesky_solve};
use nalgebra::{DMatrix, DVector};
use solve::{SolveFailure, back_substitute, givens_add_row};

/// Which signal of the loop left its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QSignal {
    /// The measured signal y(k) given to [`QCritic::step`].
    Measurement,
    /// The command u(k) the critic computed.
    Command,
}

impl std::fmt::Display for QSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            QSignal::Measurement => "measurement",
            QSignal::Command => "command",
        })
    }
}

/// Divergence of the loop: a signal not finite or beyond
/// [`QCriticSettings::divergence_bound`]. The step is abandoned; the loop should stop.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("diverged at step {step}: {signal}[{index}] = {value}")]
pub struct QDivergence {
    /// The step (0 at the first call of [`QCritic::step`]).
    pub step: usize,
    /// The signal.
    pub signal: QSignal,
    /// Its component.
    pub index: usize,
    /// Its value.
    pub value: Real,
}

/// Why a window's evaluation or improvement was not applied (the gain is kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// The LSTD-Q system was singular: the window's data did not excite every feature.
    NotExcited,
    /// The learned `H_uu` was not positive definite: no minimizing action.
    IndefiniteActionBlock,
    /// The solve gave a non-finite H or gain.
    NotFinite,
    /// The improved gain moved further than [`QCriticSettings::max_gain_change`].
    StepTooLarge,
    /// The window under a newly improved gain cost more than the guard allows
    /// ([`QCriticSettings::cost_guard`]): the old gain was restored, improvement stopped.
    CostIncreased,
}

/// The Q-function critic and its policy (see the module documentation).
#[derive(Debug, Clone)]
pub struct QCritic {
    settings: QCriticSettings,
    /// n, m, dim s, dim z, p.
    n: usize,
    m: usize,
    ds: usize,
    dz: usize,
    p: usize,
    window: usize,
    /// diag(q), diag(r).
    q: Vec<Real>,
    r: Vec<Real>,
    /// The current gain K (m × dim s): u = −K s.
    gain: DMatrix<Real>,
    /// The gain whose Q-function `h` holds (the one evaluated by the last window).
    evaluated_gain: DMatrix<Real>,
    /// The learned H (dim z × dim z, symmetric), zero until the first window closes.
    h: DMatrix<Real>,
    /// λ: the learned average cost per step (0 for a noise-free plant).
    average_cost: Real,
    /// The window's least squares `min Σ (ψᵀθ − c)²` as its triangular factor R (p × p,
    /// row-major upper triangle) and `Qᵀc`, updated by one Givens sweep per transition.
    factor_r: Vec<Real>,
    factor_rhs: DVector<Real>,
    /// φ(z(k−1)) with its constant 1, and the regressor ψ = [φ(z) − φ(z'); 1].
    phi_prev: DVector<Real>,
    psi: DVector<Real>,
    /// s(k) under construction, s(k−1), z' and z(k−1).
    s_now: DVector<Real>,
    s_prev: DVector<Real>,
    z_next: DVector<Real>,
    /// The measured y(k), the command u(k) and the stage cost c(k) of the step, for the
    /// next transition.
    y_now: Vec<Real>,
    u_now: DVector<Real>,
    cost_prev: Real,
    have_prev: bool,
    /// H_uu and H_us being solved for the improvement.
    h_uu: DMatrix<Real>,
    h_us: DMatrix<Real>,
    samples: usize,
    step: usize,
    evaluations: usize,
    rejections: usize,
    last_rejection: Option<Rejection>,
    /// The last solve's smallest pivot over its largest.
    pivot_ratio: Real,
    /// Whether the critic learns and probes (see [`QCritic::set_learning`]).
    learning: bool,
    /// The window's summed stage cost; the mean of the window before the last
    /// improvement; the gain before it; whether the last window closed with an improvement;
    /// whether the cost guard stopped improvement.
    window_cost: Real,
    cost_before_improvement: Real,
    previous_gain: DMatrix<Real>,
    just_improved: bool,
    guard_stopped: bool,
    rng: rand_chacha::ChaCha8Rng,
}

/// The quadratic features of `z` into `out[..dim z (dim z + 1) / 2]`: `z_i z_j`, i ≤ j,
/// row by row of the upper triangle (the order in which θ is unpacked into H).
fn quadratic_features(z: &[Real], out: &mut [Real]) {
    let mut f = 0;
    for i in 0..z.len() {
        let zi = z[i];
        for zj in &z[i..] {
            out[f] = zi * zj;
            f += 1;
        }
    }
}

impl QCritic {
    /// A critic with its settings (checked here; errors name the keys as `q_critic.KEY`,
    /// [`ConfigError::for_key`] renames them), the stabilizing initial gain `K₀`
    /// (`m × dim s`, in the layout of the module documentation) and the seed of its probing.
    pub fn new(
        settings: &QCriticSettings,
        initial_gain: &DMatrix<Real>,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        use rand::SeedableRng;
        settings.check("q_critic")?;
        let (n, m) = (settings.signals(), settings.inputs());
        let (ds, dz, p) = (
            settings.state_dim(),
            settings.augmented_dim(),
            settings.unknowns(),
        );
        if initial_gain.shape() != (m, ds) {
            return Err(ConfigError::invalid(
                "q_critic.initial_gain",
                format!("{} × {}", initial_gain.nrows(), initial_gain.ncols()),
                format!("m × dim s = {m} × {ds}"),
            ));
        }
        if let Some(v) = initial_gain.iter().find(|v| !v.is_finite()) {
            return Err(ConfigError::invalid(
                "q_critic.initial_gain",
                v,
                "finite entries",
            ));
        }
        Ok(QCritic {
            settings: settings.clone(),
            n,
            m,
            ds,
            dz,
            p,
            window: settings.window_len(),
            q: settings.state_weights.clone(),
            r: settings.input_weights.clone(),
            gain: initial_gain.clone(),
            evaluated_gain: initial_gain.clone(),
            h: DMatrix::zeros(dz, dz),
            average_cost: 0.0,
            factor_r: vec![0.0; p * p],
            factor_rhs: DVector::zeros(p),
            phi_prev: DVector::zeros(p),
            psi: DVector::zeros(p),
            s_now: DVector::zeros(ds),
            s_prev: DVector::zeros(ds),
            z_next: DVector::zeros(dz),
            y_now: vec![0.0; n],
            u_now: DVector::zeros(m),
            cost_prev: 0.0,
            have_prev: false,
            h_uu: DMatrix::zeros(m, m),
            h_us: DMatrix::zeros(m, ds),
            samples: 0,
            step: 0,
            evaluations: 0,
            rejections: 0,
            last_rejection: None,
            pivot_ratio: 0.0,
            learning: true,
            window_cost: 0.0,
            cost_before_improvement: 0.0,
            previous_gain: initial_gain.clone(),
            just_improved: false,
            guard_stopped: false,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// One control step: takes the measured y(k) (length n), learns from the transition
    /// that ended in it, closes the window if it is full (evaluation and improvement), and
    /// writes the command `u(k) = −K s(k) + e(k)` into `command` (length m). The command is
    /// to be applied now; the critic keeps it in its register. Allocation-free.
    ///
    /// # Panics
    ///
    /// If `measured` is not n long or `command` not m long (a caller's bug, not data).
    pub fn step(&mut self, measured: &[Real], command: &mut [Real]) -> Result<(), QDivergence> {
        assert_eq!(measured.len(), self.n, "measured signal length");
        assert_eq!(command.len(), self.m, "command length");
        let (bound, step) = (self.settings.divergence_bound, self.step);
        let diverged = |signal, index, value: Real| QDivergence {
            step,
            signal,
            index,
            value,
        };
        for (i, v) in measured.iter().enumerate() {
            if !v.is_finite() || v.abs() > bound {
                return Err(diverged(QSignal::Measurement, i, *v));
            }
        }
        self.build_state(measured);
        if self.have_prev && self.learning {
            self.accumulate_transition();
            if self.samples == self.window {
                self.close_window();
            }
        }
        // u(k) = −K s(k) + e(k).
        for i in 0..self.m {
            let mut u = 0.0;
            for j in 0..self.ds {
                u -= self.gain[(i, j)] * self.s_now[j];
            }
            if self.learning && self.settings.probing_std > 0.0 {
                u += self.settings.probing_std * self.gaussian();
            }
            if !u.is_finite() || u.abs() > bound {
                return Err(diverged(QSignal::Command, i, u));
            }
            self.u_now[i] = u;
        }
        command.copy_from_slice(self.u_now.as_slice());
        self.y_now.copy_from_slice(measured);
        self.start_transition();
        self.s_prev.copy_from(&self.s_now);
        self.have_prev = true;
        self.step += 1;
        Ok(())
    }

    /// z(k) = [s(k); u(k)] becomes the next transition's start: its features, its cost.
    fn start_transition(&mut self) {
        self.z_next.rows_mut(0, self.ds).copy_from(&self.s_now);
        self.z_next.rows_mut(self.ds, self.m).copy_from(&self.u_now);
        let f = self.p - 1;
        quadratic_features(
            self.z_next.as_slice(),
            &mut self.phi_prev.as_mut_slice()[..f],
        );
        self.phi_prev[f] = 1.0;
        self.cost_prev = self.stage_cost();
    }

    /// Replaces the command of the last [`QCritic::step`] by the one the plant really got
    /// (a saturated command, or one with something added downstream): the register, the
    /// transition's action and its stage cost then hold what was applied, so that the
    /// Bellman equation stays that of the measured loop. Allocation-free; without a call the
    /// critic assumes its command was applied as computed.
    ///
    /// # Panics
    ///
    /// Before the first step, or if `applied` is not m long (a caller's bug, not data).
    pub fn record_applied(&mut self, applied: &[Real]) {
        assert!(self.have_prev, "record_applied before the first step");
        assert_eq!(applied.len(), self.m, "applied command length");
        if applied == self.u_now.as_slice() {
            return;
        }
        self.u_now.copy_from_slice(applied);
        self.start_transition();
    }

    /// Switches learning (the transitions' accumulation, the window's evaluation and
    /// improvement) and the probing on or off; the gain is kept and the command is still
    /// `−K s(k)`. Switching off drops the window under way; switching on starts a fresh one.
    /// Allocation-free.
    pub fn set_learning(&mut self, on: bool) {
        if on != self.learning {
            self.factor_r.fill(0.0);
            self.factor_rhs.fill(0.0);
            self.samples = 0;
            self.window_cost = 0.0;
            self.just_improved = false;
        }
        self.learning = on;
    }

    /// Whether the cost guard stopped improvement ([`QCriticSettings::cost_guard`]).
    pub fn guard_stopped(&self) -> bool {
        self.guard_stopped
    }

    /// Whether the critic learns and probes ([`QCritic::set_learning`]).
    pub fn is_learning(&self) -> bool {
        self.learning
    }

    /// s(k) from y(k), the previous state's history and the command register.
    fn build_state(&mut self, measured: &[Real]) {
        let (n, m, h) = (self.n, self.m, self.settings.state_history);
        let d_bar = self.settings.input_delay_bound;
        let s = self.s_now.as_mut_slice();
        let prev = self.s_prev.as_slice();
        s[..n].copy_from_slice(measured);
        // y(k−1 … k−H) ← y(k−1), …, y(k−H) of s(k−1) shifted by one.
        s[n..n * (1 + h)].copy_from_slice(&prev[..n * h]);
        let u0 = n * (1 + h);
        if d_bar > 0 {
            // u(k−1) is the command of the last step; u(k−2 …) shift down the register.
            if self.have_prev {
                s[u0..u0 + m].copy_from_slice(self.u_now.as_slice());
            } else {
                s[u0..u0 + m].fill(0.0);
            }
            s[u0 + m..].copy_from_slice(&prev[u0..u0 + m * (d_bar - 1)]);
        }
    }

    /// The transition z(k−1) → s(k): the row (ψ, c(k−1)) joins the window's least squares.
    fn accumulate_transition(&mut self) {
        let (ds, m, f) = (self.ds, self.m, self.p - 1);
        // z' = [s(k); −K s(k)]: the evaluated policy's action, no probing.
        self.z_next.rows_mut(0, ds).copy_from(&self.s_now);
        for i in 0..m {
            let mut u = 0.0;
            for j in 0..ds {
                u -= self.gain[(i, j)] * self.s_now[j];
            }
            self.z_next[ds + i] = u;
        }
        quadratic_features(self.z_next.as_slice(), &mut self.psi.as_mut_slice()[..f]);
        for (psi, phi) in self.psi.iter_mut().zip(self.phi_prev.iter()).take(f) {
            *psi = phi - *psi;
        }
        self.psi[f] = 1.0;
        givens_add_row(
            &mut self.factor_r,
            self.factor_rhs.as_mut_slice(),
            self.psi.as_mut_slice(),
            self.cost_prev,
            self.p,
        );
        self.window_cost += self.cost_prev;
        self.samples += 1;
    }

    /// Policy evaluation (solve for H and λ) and improvement (K = H_uu⁻¹ H_us); then a
    /// fresh window. A failed solve keeps the gain and is counted.
    fn close_window(&mut self) {
        let mean_cost = self.window_cost / self.samples.max(1) as Real;
        let guard_tripped = match self.settings.cost_guard {
            Some(g) => self.just_improved && mean_cost > (1.0 + g) * self.cost_before_improvement,
            None => false,
        };
        let outcome = if guard_tripped {
            // The new gain measured worse than the old: restore it, improve no more.
            self.gain.copy_from(&self.previous_gain);
            self.guard_stopped = true;
            Err(Rejection::CostIncreased)
        } else {
            self.evaluate().and_then(|()| {
                if self.settings.improve && !self.guard_stopped {
                    self.improve(mean_cost)
                } else {
                    Ok(())
                }
            })
        };
        self.just_improved = outcome.is_ok() && self.settings.improve && !self.guard_stopped;
        if let Err(reason) = outcome {
            self.rejections += 1;
            self.last_rejection = Some(reason);
        }
        self.factor_r.fill(0.0);
        self.factor_rhs.fill(0.0);
        self.samples = 0;
        self.window_cost = 0.0;
    }

    /// Solves the window's least squares into H, λ and the evaluated gain.
    fn evaluate(&mut self) -> Result<(), Rejection> {
        self.pivot_ratio = back_substitute(&self.factor_r, self.factor_rhs.as_mut_slice(), self.p)
            .map_err(|SolveFailure::Singular| Rejection::NotExcited)?;
        let theta = &self.factor_rhs;
        if theta.iter().any(|v| !v.is_finite()) {
            return Err(Rejection::NotFinite);
        }
        // θ's cross terms carry 2 H_ij (z_i z_j appears once in φ, twice in zᵀHz).
        let mut f = 0;
        for i in 0..self.dz {
            for j in i..self.dz {
                let v = if i == j { theta[f] } else { 0.5 * theta[f] };
                self.h[(i, j)] = v;
                self.h[(j, i)] = v;
                f += 1;
            }
        }
        self.average_cost = theta[f];
        self.evaluated_gain.copy_from(&self.gain);
        self.evaluations += 1;
        Ok(())
    }

    /// K ← H_uu⁻¹ H_us from the learned H (within the trust region, if any); `mean_cost`
    /// is the closing window's mean stage cost, the old gain's, for the cost guard.
    fn improve(&mut self, mean_cost: Real) -> Result<(), Rejection> {
        let ds = self.ds;
        self.h_uu
            .copy_from(&self.h.view((ds, ds), (self.m, self.m)));
        self.h_us.copy_from(&self.h.view((ds, 0), (self.m, ds)));
        if !cholesky_in_place(&mut self.h_uu) {
            return Err(Rejection::IndefiniteActionBlock);
        }
        cholesky_solve(&self.h_uu, &mut self.h_us);
        if self.h_us.iter().any(|v| !v.is_finite()) {
            return Err(Rejection::NotFinite);
        }
        if let Some(limit) = self.settings.max_gain_change {
            let (mut diff, mut norm) = (0.0, 0.0);
            for (new, old) in self.h_us.iter().zip(self.gain.iter()) {
                diff += (new - old) * (new - old);
                norm += old * old;
            }
            if diff > limit * limit * norm {
                return Err(Rejection::StepTooLarge);
            }
        }
        self.previous_gain.copy_from(&self.gain);
        self.cost_before_improvement = mean_cost;
        self.gain.copy_from(&self.h_us);
        Ok(())
    }

    /// c(k) = yᵀ diag(q) y + uᵀ diag(r) u, with the command as sent (probing included).
    fn stage_cost(&self) -> Real {
        let cy: Real = self.q.iter().zip(&self.y_now).map(|(q, y)| q * y * y).sum();
        let cu: Real = self
            .r
            .iter()
            .zip(self.u_now.iter())
            .map(|(r, u)| r * u * u)
            .sum();
        cy + cu
    }

    /// A standard normal draw (Box–Muller, one of the pair).
    fn gaussian(&mut self) -> Real {
        use rand::RngExt;
        let u1: Real = 1.0 - self.rng.random::<Real>();
        let u2: Real = self.rng.random::<Real>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// The current gain K (m × dim s): the policy u = −K s.
    pub fn gain(&self) -> &DMatrix<Real> {
        &self.gain
    }

    /// The gain whose Q-function [`QCritic::q_matrix`] is (the one the last window
    /// evaluated; before the first improvement, K₀).
    pub fn evaluated_gain(&self) -> &DMatrix<Real> {
        &self.evaluated_gain
    }

    /// The learned H of `Q(z) = zᵀ H z` (dim z × dim z; zero before the first evaluation).
    pub fn q_matrix(&self) -> &DMatrix<Real> {
        &self.h
    }

    /// The learned value of the evaluated policy, `P = [I; −K]ᵀ H [I; −K]` with
    /// `V(s) = sᵀ P s` (K the evaluated gain). Allocates: for reports and checks, not for the
    /// control step.
    pub fn value_matrix(&self) -> DMatrix<Real> {
        let mut t = DMatrix::zeros(self.dz, self.ds);
        t.view_mut((0, 0), (self.ds, self.ds))
            .copy_from(&DMatrix::identity(self.ds, self.ds));
        t.view_mut((self.ds, 0), (self.m, self.ds))
            .copy_from(&(-&self.evaluated_gain));
        t.transpose() * &self.h * t
    }

    /// λ: the learned average cost per step of the evaluated policy (0 for a noise-free
    /// plant; `tr(P W)` under additive process noise of covariance W).
    pub fn average_cost(&self) -> Real {
        self.average_cost
    }

    /// What the probing costs per step, as learned: `σ_e² tr(H_uu)` = σ_e² tr(R + Gᵀ P G).
    /// For a noise-free plant under a stabilizing gain this is the stationary average stage
    /// cost of the probed loop: the probe's own σ_e² tr R, plus σ_e² tr(Gᵀ P G) for the state
    /// it drives (docs/q_learning.md §4). 0 before the first evaluation.
    pub fn probing_cost(&self) -> Real {
        let sigma2 = self.settings.probing_std * self.settings.probing_std;
        let trace: Real = (self.ds..self.dz).map(|i| self.h[(i, i)]).sum();
        sigma2 * trace
    }

    /// Windows evaluated successfully.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Windows whose evaluation or improvement was rejected, and the last reason.
    pub fn rejections(&self) -> (usize, Option<Rejection>) {
        (self.rejections, self.last_rejection)
    }

    /// The last window's smallest diagonal entry of the triangular factor over its largest:
    /// a lower estimate of 1/κ(Ψ), how well the window's data excited the features (0 before
    /// the first evaluation).
    pub fn pivot_ratio(&self) -> Real {
        self.pivot_ratio
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.step
    }

    /// N: transitions per evaluation.
    pub fn window(&self) -> usize {
        self.window
    }

    /// The settings.
    pub fn settings(&self) -> &QCriticSettings {
        &self.settings
    }
}
