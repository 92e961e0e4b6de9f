//! The Q-function critic (`learning::q_function`) on known answers: 20 seeded linear plants
//! with input delays 0–8 (never told to the critic, whose bound is D̄ = 10), some with a
//! state delay, stable and unstable in open loop. From a stabilizing gain of a perturbed
//! model, the critic must learn, from measured transitions only, the optimal gain of the
//! true delay-augmented system (DARE, computed here for the check only) and the value of its
//! policy (Lyapunov), both within 1 % in relative Frobenius norm, within 100 000 steps.

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tdadp::Real;
use tdadp::learning::q_function::{QCritic, QCriticSettings, QSignal, Rejection};
use tdadp::lq::{dare, lyapunov, spectral_radius};

/// D̄: the critic's declared input-delay bound.
const D_BAR: usize = 10;

/// Policy evaluations per system: from a gain a few tens of percent off, exact policy
/// iteration (Hewer 1971) roughly squares the relative error each iteration, so 10
/// evaluations reach the rounding level with room to spare.
const EVALUATIONS: usize = 10;

/// The bound on the learned gain and value (relative Frobenius), and where the
/// test's errors come from. The plants are noise-free and measured exactly, so every
/// transition satisfies the Bellman equation of the evaluated policy exactly, whatever the
/// probing (the successor's action −K s(k+1) carries none: no exploration bias), and there is
/// no statistical error to budget: a window of N = 2p transitions (p unknowns; N ≥ p makes the
/// regression well posed once the probing excites every feature) determines H exactly. What
/// is left is rounding, amplified by the regression's conditioning: the direction the data
/// excite least is the part of x(k) not explained by the register, the plant's memory from
/// before the register's reach, which the stabilized loop damps like ρ_cl^(D̄ − T2). On these
/// 20 plants that costs up to about 5e-4 in the value (fast loops with a short delay, where
/// the register is much longer than needed) and 1e-8 in the gain (the improvement weighs
/// those directions little); policy iteration's truncation after 10 evaluations is below
/// that. So 1 % is the target with a margin of about 20× over the worst case
/// measured, not a tolerance fitted to pass.
const BOUND: Real = 0.01;

/// One linear plant x(k+1) = A x(k) + A_d x(k−H) + B u(k−T2).
struct Plant {
    a: DMatrix<Real>,
    /// A_d and H (H = 0: no state delay).
    a_d: DMatrix<Real>,
    h: usize,
    b: DMatrix<Real>,
    t2: usize,
    q: Vec<Real>,
    r: Vec<Real>,
}

impl Plant {
    fn n(&self) -> usize {
        self.a.nrows()
    }
    fn m(&self) -> usize {
        self.b.ncols()
    }

    /// The plant in the critic's coordinates s = [x(k); x(k−1..k−H); u(k−1..k−D̄)]: F, G of
    /// s(k+1) = F s(k) + G u(k), with the true delays. Written from the plant's equation,
    /// independently of the critic's code.
    fn augmented(
        &self,
        a: &DMatrix<Real>,
        a_d: &DMatrix<Real>,
        b: &DMatrix<Real>,
    ) -> (DMatrix<Real>, DMatrix<Real>) {
        let (n, m, h) = (self.n(), self.m(), self.h);
        let ds = n * (1 + h) + m * D_BAR;
        let u0 = n * (1 + h);
        let mut f = DMatrix::zeros(ds, ds);
        let mut g = DMatrix::zeros(ds, m);
        f.view_mut((0, 0), (n, n)).copy_from(a);
        if h > 0 {
            let mut blk = f.view_mut((0, n * h), (n, n));
            blk += a_d;
        }
        if self.t2 == 0 {
            g.view_mut((0, 0), (n, m)).copy_from(b);
        } else {
            f.view_mut((0, u0 + m * (self.t2 - 1)), (n, m)).copy_from(b);
        }
        for j in 1..=h {
            f.view_mut((n * j, n * (j - 1)), (n, n))
                .copy_from(&DMatrix::identity(n, n));
        }
        g.view_mut((u0, 0), (m, m))
            .copy_from(&DMatrix::identity(m, m));
        for j in 2..=D_BAR {
            f.view_mut((u0 + m * (j - 1), u0 + m * (j - 2)), (m, m))
                .copy_from(&DMatrix::identity(m, m));
        }
        (f, g)
    }

    fn true_augmented(&self) -> (DMatrix<Real>, DMatrix<Real>) {
        self.augmented(&self.a, &self.a_d, &self.b)
    }

    /// Q_s = diag(q) on the current state, 0 on the history and the register; R = diag(r).
    fn weights(&self) -> (DMatrix<Real>, DMatrix<Real>) {
        let ds = self.n() * (1 + self.h) + self.m() * D_BAR;
        let mut qs = DMatrix::zeros(ds, ds);
        for (i, q) in self.q.iter().enumerate() {
            qs[(i, i)] = *q;
        }
        (
            qs,
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(self.r.clone())),
        )
    }
}

/// Whether `m` is Schur stable: the Lyapunov doubling `Σ (mᵀ)^k m^k` converges (finite, within
/// its 64 doublings) exactly when ρ(m) < 1. (The eigenvalue routine is no use here: its
/// Schur iteration does not settle on the register's nilpotent shift block.)
fn schur_stable(m: &DMatrix<Real>) -> bool {
    lyapunov(m, &DMatrix::identity(m.nrows(), m.ncols())).is_ok()
}

/// The open loop's spectral radius: that of the state's own companion block
/// [x(k); x(k−1); …; x(k−H)] (the register is a nilpotent shift with eigenvalues 0).
fn open_loop_radius(p: &Plant) -> Real {
    let (n, h) = (p.n(), p.h);
    let mut c = DMatrix::zeros(n * (1 + h), n * (1 + h));
    c.view_mut((0, 0), (n, n)).copy_from(&p.a);
    if h > 0 {
        let mut blk = c.view_mut((0, n * h), (n, n));
        blk += &p.a_d;
    }
    for j in 1..=h {
        c.view_mut((n * j, n * (j - 1)), (n, n))
            .copy_from(&DMatrix::identity(n, n));
    }
    spectral_radius(&c)
}

fn normal(rng: &mut ChaCha8Rng) -> Real {
    let u1: Real = 1.0 - rng.random::<Real>();
    let u2: Real = rng.random::<Real>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

fn random_matrix(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<Real> {
    DMatrix::from_fn(r, c, |_, _| normal(rng))
}

fn rel(a: &DMatrix<Real>, b: &DMatrix<Real>) -> Real {
    (a - b).norm() / b.norm()
}

/// System `i` of the 20: sizes, delays and open-loop stability cycle through the cases.
fn plant(i: usize) -> Plant {
    let mut rng = ChaCha8Rng::seed_from_u64(19_000 + i as u64);
    let n = 2 + i % 3;
    let m = if n > 2 && i % 2 == 1 { 2 } else { 1 };
    let t2 = (i * 5) % 9;
    // A state delay on every fourth system (sizes kept small: dim z grows with n (1 + H)).
    let h = if i % 4 == 3 && n <= 3 {
        1 + (i / 4) % 2
    } else {
        0
    };
    // Open-loop spectral radius of A alone: alternately inside and outside the unit circle.
    let rho = if i.is_multiple_of(2) {
        0.7 + 0.25 * rng.random::<Real>()
    } else {
        1.02 + 0.08 * rng.random::<Real>()
    };
    let a0 = random_matrix(&mut rng, n, n);
    // A state-delay term of a weight comparable to A's (half of it): a weak one would leave
    // x(k) nearly a fixed combination of the rest of s(k), the data nearly degenerate.
    let ad0 = if h > 0 {
        let d = random_matrix(&mut rng, n, n);
        &d * (0.5 * a0.norm() / d.norm())
    } else {
        DMatrix::zeros(n, n)
    };
    let b = random_matrix(&mut rng, n, m) * 0.5;
    let q = (0..n).map(|_| 0.5 + 1.5 * rng.random::<Real>()).collect();
    let r = (0..m).map(|_| 0.5 + 1.5 * rng.random::<Real>()).collect();
    let mut plant = Plant {
        a: a0.clone(),
        a_d: ad0.clone(),
        h,
        b,
        t2,
        q,
        r,
    };
    // Scale A and A_d together to the target radius of the companion block (bisection: the
    // radius grows monotonically with the common scale).
    let (mut lo, mut hi) = (0.0, 10.0 / a0.norm().max(1e-3));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        plant.a = &a0 * mid;
        plant.a_d = &ad0 * mid;
        if open_loop_radius(&plant) < rho {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    plant
}

/// A stabilizing initial gain: the DARE gain of a model with every entry of A, A_d and B
/// perturbed (relative, Gaussian) and a 3× input weight; the perturbation is halved until the
/// gain stabilizes the true augmented system.
fn initial_gain(p: &Plant, seed: u64) -> DMatrix<Real> {
    let (f, g) = p.true_augmented();
    let (qs, r) = p.weights();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut eps = 0.3;
    loop {
        let mut perturb = |x: &DMatrix<Real>| x.map(|v| v * (1.0 + eps * normal(&mut rng)));
        let (a, a_d, b) = (perturb(&p.a), perturb(&p.a_d), perturb(&p.b));
        let (fm, gm) = p.augmented(&a, &a_d, &b);
        if let Ok(sol) = dare(&fm, &gm, &qs, &(&r * 3.0))
            && schur_stable(&(&f - &g * &sol.k))
        {
            return sol.k;
        }
        eps *= 0.5;
        assert!(eps > 1e-3, "no stabilizing perturbed gain");
    }
}

/// Runs the critic on plant `p` until it has evaluated [`EVALUATIONS`] windows; returns it
/// and the steps taken. The plant is simulated from its own equation with its own delay
/// lines; the critic sees only x(k) and the commands it sent.
fn learn(p: &Plant, k0: &DMatrix<Real>, seed: u64) -> (QCritic, usize) {
    let settings = QCriticSettings {
        state_weights: p.q.clone(),
        input_weights: p.r.clone(),
        input_delay_bound: D_BAR,
        state_history: p.h,
        probing_std: 1.0,
        ..QCriticSettings::default()
    };
    let mut critic = QCritic::new(&settings, k0, seed).unwrap();
    let (n, m) = (p.n(), p.m());
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xABCD);
    // Histories of x and u, newest last (indices are steps).
    let mut xs: Vec<Vec<Real>> = vec![(0..n).map(|_| normal(&mut rng)).collect()];
    let mut us: Vec<Vec<Real>> = Vec::new();
    let mut u = vec![0.0; m];
    let zero_u = vec![0.0; m];
    let zero_x = vec![0.0; n];
    let mut k = 0;
    while critic.evaluations() + critic.rejections().0 < EVALUATIONS {
        assert!(k < 100_000, "not converged within 100 000 steps");
        critic.step(&xs[k], &mut u).unwrap();
        us.push(u.clone());
        let x = &xs[k];
        let x_del = if k >= p.h { &xs[k - p.h] } else { &zero_x };
        let u_del = if k >= p.t2 { &us[k - p.t2] } else { &zero_u };
        let next: Vec<Real> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| p.a[(i, j)] * x[j] + p.a_d[(i, j)] * x_del[j])
                    .sum::<Real>()
                    + (0..m).map(|j| p.b[(i, j)] * u_del[j]).sum::<Real>()
            })
            .collect();
        xs.push(next);
        k += 1;
    }
    (critic, k)
}

#[test]
fn the_critic_learns_the_optimal_gain_and_its_value_from_data_on_20_delayed_plants() {
    let mut unstable = 0;
    let mut delayed_state = 0;
    let mut worst = (0.0, 0.0);
    for i in 0..20 {
        let p = plant(i);
        let (f, g) = p.true_augmented();
        let (qs, r) = p.weights();
        // The check's answers (never given to the critic).
        let opt = dare(&f, &g, &qs, &r).unwrap();
        let open_loop = open_loop_radius(&p);
        unstable += usize::from(open_loop > 1.0);
        delayed_state += usize::from(p.h > 0);
        let k0 = initial_gain(&p, 7 + i as u64);
        let start = rel(&k0, &opt.k);
        // The initial gain is far enough off that the test measures learning.
        assert!(start > 0.02, "system {i}: K₀ only {start:.3} from K*");
        let (critic, steps) = learn(&p, &k0, 100 + i as u64);
        let gain_error = rel(critic.gain(), &opt.k);
        // The true value of the evaluated policy: P = (F − GK)ᵀ P (F − GK) + Q_s + Kᵀ R K.
        let ke = critic.evaluated_gain();
        let closed = &f - &g * ke;
        let true_value = lyapunov(&closed, &(&qs + ke.transpose() * &r * ke)).unwrap();
        let value_error = rel(&critic.value_matrix(), &true_value);
        eprintln!(
            "system {i:2}: n {} m {} T2 {} H {} ρ_open {open_loop:.3} K₀ off {start:.3}; \
             {steps} steps; pivots {:.1e}; gain error {gain_error:.2e}, value error {value_error:.2e}",
            p.n(),
            p.m(),
            p.t2,
            p.h,
            critic.pivot_ratio(),
        );
        assert!(steps <= 100_000);
        assert!(
            gain_error <= BOUND,
            "system {i}: learned gain {gain_error:.3e} from the optimum (bound {BOUND})"
        );
        assert!(
            value_error <= BOUND,
            "system {i}: learned value {value_error:.3e} from the true value (bound {BOUND})"
        );
        assert_eq!(critic.rejections(), (0, None), "system {i}");
        worst = (
            Real::max(worst.0, gain_error),
            Real::max(worst.1, value_error),
        );
    }
    eprintln!("worst: gain {:.2e}, value {:.2e}", worst.0, worst.1);
    // The cases the issue asks for are all there.
    assert!((5..=15).contains(&unstable), "{unstable} unstable plants");
    assert!(
        delayed_state >= 3,
        "{delayed_state} plants with a state delay"
    );
}

#[test]
fn settings_errors_name_the_key() {
    let base = QCriticSettings::default();
    let key = |s: QCriticSettings| {
        s.check("controller.q")
            .unwrap_err()
            .key()
            .unwrap()
            .to_string()
    };
    assert_eq!(
        key(QCriticSettings {
            input_weights: vec![1.0, 0.0],
            ..base.clone()
        }),
        "controller.q.input_weights[1]"
    );
    assert_eq!(
        key(QCriticSettings {
            state_weights: vec![0.0; 3],
            ..base.clone()
        }),
        "controller.q.state_weights"
    );
    assert_eq!(
        key(QCriticSettings {
            window: Some(10),
            ..base.clone()
        }),
        "controller.q.window"
    );
    assert_eq!(
        key(QCriticSettings {
            input_delay_bound: 40,
            ..base.clone()
        }),
        "controller.q.input_delay_bound"
    );
    assert_eq!(
        key(QCriticSettings {
            probing_std: Real::NAN,
            ..base.clone()
        }),
        "controller.q.probing_std"
    );
    assert!(base.check("q").is_ok());
    // A gain of the wrong shape is refused at construction, naming it.
    let err = QCritic::new(&base, &DMatrix::zeros(2, 3), 1).unwrap_err();
    assert_eq!(err.key(), Some("q_critic.initial_gain"));
    // Unknown keys are refused when read from TOML.
    assert!(toml::from_str::<QCriticSettings>("windw = 3").is_err());
}

#[test]
fn divergence_is_reported_with_its_step_and_signal() {
    // x(k+1) = 2 x(k) + u(k) under the gain 0: |x| doubles every step and passes the bound
    // 1e3 at step ⌈log2(1e3)⌉ = 10 (x(0) = 1, no probing).
    let settings = QCriticSettings {
        state_weights: vec![1.0],
        input_weights: vec![1.0],
        input_delay_bound: 0,
        probing_std: 0.0,
        divergence_bound: 1e3,
        ..QCriticSettings::default()
    };
    let mut critic = QCritic::new(&settings, &DMatrix::zeros(1, 1), 1).unwrap();
    let (mut x, mut u) = (1.0, [0.0]);
    let err = loop {
        match critic.step(&[x], &mut u) {
            Ok(()) => x = 2.0 * x + u[0],
            Err(e) => break e,
        }
    };
    assert_eq!(
        (err.step, err.signal, err.index),
        (10, QSignal::Measurement, 0)
    );
    assert!(err.to_string().contains("measurement[0]"), "{err}");
}

#[test]
fn a_window_without_excitation_is_rejected_and_keeps_the_gain() {
    // No probing: u = −K s exactly, so every z lies in the graph of −K and the features
    // cannot separate H_us from H_uu: the LSTD-Q system is singular.
    let settings = QCriticSettings {
        state_weights: vec![1.0, 1.0],
        input_weights: vec![1.0],
        input_delay_bound: 2,
        probing_std: 0.0,
        ..QCriticSettings::default()
    };
    let k0 = DMatrix::from_row_slice(1, 4, &[0.3, 0.1, 0.0, 0.0]);
    let mut critic = QCritic::new(&settings, &k0, 1).unwrap();
    let (mut x, mut u) = ([1.0, -0.5], [0.0]);
    let mut reg = [0.0; 2];
    for _ in 0..critic.window() + 2 {
        critic.step(&x, &mut u).unwrap();
        let applied = reg[1];
        reg = [u[0], reg[0]];
        x = [0.9 * x[0] + 0.1 * x[1], 0.8 * x[1] + applied];
    }
    assert_eq!(critic.rejections(), (1, Some(Rejection::NotExcited)));
    assert_eq!(critic.gain(), &k0);
}

#[test]
fn the_declared_probing_costs_what_the_critic_says() {
    // For a noise-free plant under a stabilizing gain K and probing e ~ N(0, σ²I), the
    // stationary average stage cost is σ² tr(R + Gᵀ P G) (docs/q_learning.md §4): here the
    // whole tail cost, since without probing the state would decay to 0. Checked three ways:
    // the critic's learned value, the true one (Lyapunov), the measured average.
    let p = plant(6); // n 2, m 1, T2 3, stable
    let (f, g) = p.true_augmented();
    let (qs, r) = p.weights();
    let k0 = initial_gain(&p, 13);
    let (mut critic, _) = learn(&p, &k0, 31);
    let k = critic.evaluated_gain().clone();
    let closed = &f - &g * &k;
    let value = lyapunov(&closed, &(&qs + k.transpose() * &r * &k)).unwrap();
    let sigma2 = 1.0; // probing_std = 1 in `learn`
    let truth = sigma2 * (&r + g.transpose() * &value * &g).trace();
    // The learned value is exact to the rounding of the known-answer test (≤ 5e-4 in P).
    assert!(
        (critic.probing_cost() - truth).abs() <= 1e-3 * truth,
        "learned {} vs true {truth}",
        critic.probing_cost()
    );
    // The measured average over 100 batches of 2 000 steps, after a 2 000-step settling (the
    // loop's slowest mode decays far faster). Batch means are nearly independent at this
    // length, so their spread gives the standard error; 4 standard errors is the tolerance.
    let (n, m) = (p.n(), p.m());
    let mut x = vec![0.0; n];
    let mut us: Vec<Vec<Real>> = vec![vec![0.0; m]; p.t2];
    let mut u = vec![0.0; m];
    let mut batch = Vec::new();
    let (mut sum, mut count) = (0.0, 0);
    for step in 0..202_000 {
        critic.step(&x, &mut u).unwrap();
        let c: Real = (0..n).map(|i| p.q[i] * x[i] * x[i]).sum::<Real>()
            + (0..m).map(|j| p.r[j] * u[j] * u[j]).sum::<Real>();
        us.push(u.clone());
        let u_del = &us[us.len() - 1 - p.t2];
        x = (0..n)
            .map(|i| {
                (0..n).map(|j| p.a[(i, j)] * x[j]).sum::<Real>()
                    + (0..m).map(|j| p.b[(i, j)] * u_del[j]).sum::<Real>()
            })
            .collect();
        if step >= 2_000 {
            sum += c;
            count += 1;
            if count == 2_000 {
                batch.push(sum / count as Real);
                (sum, count) = (0.0, 0);
            }
        }
    }
    let mean = batch.iter().sum::<Real>() / batch.len() as Real;
    let var = batch.iter().map(|b| (b - mean).powi(2)).sum::<Real>() / (batch.len() - 1) as Real;
    let se = (var / batch.len() as Real).sqrt();
    eprintln!(
        "probing cost: measured {mean:.4} ± {se:.4}, true {truth:.4}, learned {:.4}",
        critic.probing_cost()
    );
    assert!(se < 0.02 * truth, "too few samples to check: se {se}");
    assert!(
        (mean - truth).abs() <= 4.0 * se,
        "measured {mean} ± {se} vs {truth}"
    );
}

#[test]
fn the_same_seed_gives_the_same_bits() {
    let p = plant(5);
    let k0 = initial_gain(&p, 12);
    let (a, _) = learn(&p, &k0, 77);
    let (b, _) = learn(&p, &k0, 77);
    assert_eq!(a.gain(), b.gain());
    assert_eq!(a.q_matrix(), b.q_matrix());
    let (c, _) = learn(&p, &k0, 78);
    assert_ne!(c.q_matrix(), a.q_matrix(), "the probing seed is used");
}
