//! High-gain starts (docs/method.md §3, "the actor's step"): with the default settings the
//! Section III learners reach the LQR solution from initial gains K0 = c·K_LQR, c ∈ [1, 10],
//! on 20 seeded random systems (2–5 states, 1–3 inputs, half of them open-loop unstable;
//! [`random_cases`], seed [`SEED`]): P and K within 1 % (relative Frobenius norm) of the
//! Riccati solution within 50,000 steps.
//!
//! Why the normalization is needed: the lagged actor iteration multiplies the output error by
//! `1 − α_τ s (1 + λ_i)`, λ_i the eigenvalues of `R⁻¹BᵀP̂B`, s = φᵀφ/(1 + φᵀφ) < 1, which leaves
//! (−1, 1) once `α_τ s (1 + λ_max) > 2`. A high-gain admissible K0 has a large value P_K0 and
//! puts the plain law eq. (28) outside that range; the tests below check that such starts exist
//! in the set and that the plain law diverges on them.

mod common;

use common::{Case, cases, matrix_of, rel, scenario};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use tdadp::lq::{dare, lyapunov, spectral_radius};
use tdadp::scenario::Scenario;

/// The seed of the random systems and of the factors c (rejection-sampled).
const SEED: u64 = 2025;
/// The step budget and the tolerance of the claim (issue 11, item 3). The tolerance is a
/// convergence tolerance, not an accuracy floor: a quadratic critic and a linear action
/// represent P and K exactly, and at the fixed point the errors fall to rounding (≤ 1e-9
/// measured), so 1 % measures only how far learning has gone. The budget: every policy the
/// actor passes through must first be evaluated by the critic (the gate freezes it for a window
/// of 101 updates whenever the residual leaves 1 %), and from K0 = c·K_LQR the Newton-normalized
/// actor shrinks the gain error by 1 − α_τ s ≈ 0.95 per update along the excited direction, so
/// a relative error c − 1 ≤ 9 needs ln(900)/0.05 ≈ 140 updates per direction, ~700 on ℝ⁵, i.e.
/// a few thousand steps with the evaluation windows; 50,000 leaves a margin of more than 2×
/// over the slowest system measured (the table in docs/method.md).
const STEPS: usize = 50_000;
const TOL: f64 = 0.01;
/// α_τ of the defaults.
const ACTION_RATE: f64 = 0.05;

/// A random test system of the high-gain check: its size, whether A is open-loop stable, and
/// the factor c of its initial gain K0 = c·K_LQR.
struct RandomCase {
    case: Case,
    stable: bool,
    c: f64,
}

/// `count` seeded random systems: system i (from 0) is open-loop stable iff i is even
/// (spectral radius of A drawn from U(0.5, 0.95), else from U(1.02, 1.25)); n from
/// {2, …, 5}, m from {1, …, min(3, n)}, entries of A (before scaling to the radius) and B from
/// U(−1, 1), kept when the controllability matrix has smallest singular value > 0.1. The
/// initial gain is K0 = c·K_LQR (Q = I, R = I) with c from U(1, 10), drawn again until the
/// spectral radius of A − B K0 is ≤ 0.99 (after 1000 rejected draws of c the system itself is
/// drawn again).
fn random_cases(seed: u64, count: usize) -> Vec<RandomCase> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    while out.len() < count {
        let stable = out.len() % 2 == 0;
        let n = rng.random_range(2..=5usize);
        let m = rng.random_range(1..=n.min(3));
        let radius = if stable {
            rng.random_range(0.5..0.95)
        } else {
            rng.random_range(1.02..1.25)
        };
        let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let a = &a * (radius / spectral_radius(&a));
        let b = DMatrix::from_fn(n, m, |_, _| rng.random_range(-1.0..1.0));
        let mut ctrb = DMatrix::zeros(n, n * m);
        let mut ak = DMatrix::identity(n, n);
        for i in 0..n {
            ctrb.columns_mut(i * m, m).copy_from(&(&ak * &b));
            ak = &a * ak;
        }
        if ctrb.singular_values().min() <= 0.1 {
            continue;
        }
        let lqr = dare(&a, &b, &DMatrix::identity(n, n), &DMatrix::identity(m, m)).unwrap();
        for _ in 0..1000 {
            let c: f64 = rng.random_range(1.0..=10.0);
            let k0 = &lqr.k * c;
            if spectral_radius(&(&a - &b * &k0)) <= 0.99 {
                out.push(RandomCase {
                    case: Case {
                        name: "random",
                        a,
                        b,
                        k0,
                    },
                    stable,
                    c,
                });
                break;
            }
        }
    }
    out
}

/// The outcome of [`learn_to`].
#[derive(Debug, Clone)]
#[allow(dead_code)] // read through Debug in the failure messages
struct Learned {
    /// Relative Frobenius errors of P and K at the end (infinite if not finite).
    p_error: f64,
    k_error: f64,
    /// The first step (in chunks of 250) from which both errors stay below the tolerance.
    reached: Option<usize>,
    /// The step at which the run diverged.
    diverged: Option<usize>,
}

/// Runs `steps` steps with the `extra` settings and measures the errors against the Riccati
/// solution (Q = I, R = I) every 250 steps; a diverged run is reported, not a panic.
fn learn_to(case: &Case, steps: usize, extra: &str) -> Learned {
    let (n, m) = (case.a.nrows(), case.b.ncols());
    let lqr = dare(
        &case.a,
        &case.b,
        &DMatrix::identity(n, n),
        &DMatrix::identity(m, m),
    )
    .unwrap();
    let s = Scenario::from_toml(&scenario(case, steps, extra), case.name, &[]).unwrap();
    let mut sim = s.check().unwrap().build(false).unwrap();
    // A diverged run's weights may not be finite (JSON null): its errors are infinite.
    let errors = |report: &serde_json::Value| {
        let of = |v: &serde_json::Value, want: &DMatrix<f64>| {
            serde_json::from_value::<Vec<Vec<f64>>>(v.clone())
                .map_or(f64::INFINITY, |_| rel(&matrix_of(v), want))
        };
        (
            of(&report["critic"]["value_matrix"], &lqr.p),
            of(&report["action"]["gain"], &lqr.k),
        )
    };
    let mut reached = None;
    while !sim.is_finished() && sim.steps_done() < steps {
        sim.run_for(250);
        let (ep, ek) = errors(&serde_json::to_value(sim.controller().report()).unwrap());
        if ep < TOL && ek < TOL {
            reached.get_or_insert(sim.steps_done());
        } else {
            reached = None;
        }
    }
    let r = sim.finish();
    let (p_error, k_error) = errors(&serde_json::to_value(&r.report).unwrap());
    Learned {
        p_error,
        k_error,
        reached,
        diverged: match r.termination {
            tdadp::sim::Termination::Diverged { step, .. } => Some(step),
            _ => None,
        },
    }
}

/// `1 + λ_max(R⁻¹ BᵀP_K B)` (R = I) with P_K the value of the policy u = −Kx (Q = I): the
/// largest eigenvalue of the lagged actor's Jacobian M̂ at the critic that evaluates K.
fn curvature(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>) -> f64 {
    let n = a.nrows();
    let p = lyapunov(&(a - b * k), &(DMatrix::identity(n, n) + k.transpose() * k)).unwrap();
    1.0 + (b.transpose() * p * b).symmetric_eigenvalues().max()
}

#[test]
fn the_random_set_spans_the_claimed_systems() {
    // What the claim quantifies over: 2–5 states, 1–3 inputs, stable and unstable, c in
    // [1, 10], every start admissible with margin (ρ ≤ 0.99), and some starts outside the
    // plain law's stable range α_τ (1 + λ_max) < 2 (else the claim would not test the
    // normalization).
    let cases = random_cases(SEED, 20);
    assert_eq!(cases.len(), 20);
    assert!(cases.iter().any(|c| c.stable) && cases.iter().any(|c| !c.stable));
    for rc in &cases {
        let (a, b, k0) = (&rc.case.a, &rc.case.b, &rc.case.k0);
        assert!((2..=5).contains(&a.nrows()) && (1..=3).contains(&b.ncols()));
        assert!((1.0..=10.0).contains(&rc.c));
        assert!(spectral_radius(&(a - b * k0)) <= 0.99);
        assert_eq!(spectral_radius(a) < 1.0, rc.stable);
    }
    assert!(
        cases
            .iter()
            .any(|rc| ACTION_RATE * curvature(&rc.case.a, &rc.case.b, &rc.case.k0) > 2.0)
    );
}

#[test]
fn high_gain_starts_on_20_random_systems_reach_the_riccati_solution_within_1_percent_in_50000_steps()
 {
    let cases = random_cases(SEED, 20);
    let mut failures = Vec::new();
    for (i, rc) in cases.iter().enumerate() {
        let r = learn_to(&rc.case, STEPS, "");
        println!(
            "system {:2}: {}×{} {:8} c = {:.2}  1 + λ_max = {:7.1}  P error {:.2e}  K error {:.2e}  within 1 % from step {:?}",
            i + 1,
            rc.case.a.nrows(),
            rc.case.b.ncols(),
            if rc.stable { "stable" } else { "unstable" },
            rc.c,
            curvature(&rc.case.a, &rc.case.b, &rc.case.k0),
            r.p_error,
            r.k_error,
            r.reached
        );
        if r.diverged.is_some() || !(r.p_error < TOL && r.k_error < TOL) || r.reached.is_none() {
            failures.push(format!("system {}: {r:?}", i + 1));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn without_the_curvature_normalization_the_high_curvature_starts_of_the_set_diverge() {
    // The systems of the set whose initial policy puts the plain law outside its stable range
    // with a margin (α_τ (1 + λ_max) > 2.5, s ≈ 0.9 at reset amplitude 3): with
    // `actor_normalization = "none"` some of them must diverge, while the test above has all
    // of them converge with the defaults.
    let cases = random_cases(SEED, 20);
    let risky: Vec<_> = cases
        .iter()
        .enumerate()
        .filter(|(_, rc)| ACTION_RATE * curvature(&rc.case.a, &rc.case.b, &rc.case.k0) > 2.5)
        .collect();
    assert!(!risky.is_empty());
    let mut diverged = 0;
    for (i, rc) in risky {
        let r = learn_to(&rc.case, STEPS, "actor_normalization = \"none\"");
        println!("system {:2} without normalization: {r:?}", i + 1);
        diverged += r.diverged.is_some() as usize;
    }
    assert!(
        diverged > 0,
        "no high-curvature start diverged without the normalization"
    );
}

/// The 4×2 open-loop unstable system of the LQ table from a high-gain admissible start: among
/// K0 = K_LQR + s ‖K_LQR‖_F Z, with 200 seeded random directions Z (entries U(−1, 1), unit
/// Frobenius norm, seed 11) and s on a grid of 0.25 in (0, 10], kept with ρ(A − BK0) ≤ 0.99, the
/// one of largest `1 + λ_max` of its value. Returns the case, s and `1 + λ_max`.
fn high_gain_4x2() -> (Case, f64, f64) {
    let base = cases()
        .into_iter()
        .find(|c| c.name == "4x2 unstable")
        .unwrap();
    let (n, m) = (base.a.nrows(), base.b.ncols());
    let k = dare(
        &base.a,
        &base.b,
        &DMatrix::identity(n, n),
        &DMatrix::identity(m, m),
    )
    .unwrap()
    .k;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut best = (0.0, 0.0, k.clone());
    for _ in 0..200 {
        let z = DMatrix::from_fn(m, n, |_, _| rng.random_range(-1.0..1.0));
        let z = z.normalize() * k.norm();
        for i in 1..=40 {
            let s = i as f64 * 0.25;
            let k0 = &k + &z * s;
            if spectral_radius(&(&base.a - &base.b * &k0)) <= 0.99 {
                let curv = curvature(&base.a, &base.b, &k0);
                if curv > best.1 {
                    best = (s, curv, k0);
                }
            }
        }
    }
    let (s, curv, k0) = best;
    (
        Case {
            name: "4x2 unstable, high gain",
            k0,
            ..base
        },
        s,
        curv,
    )
}

#[test]
fn a_high_gain_start_on_the_4x2_unstable_system_converges_where_the_plain_law_diverges() {
    let (case, s, curv) = high_gain_4x2();
    println!("s = {s}, 1 + λ_max = {curv:.1}, K0 = {}", case.k0);
    // Far outside the plain law's range α_τ (1 + λ_max) < 2.
    assert!(ACTION_RATE * curv > 4.0, "1 + λ_max = {curv}");
    let plain = learn_to(&case, STEPS, "actor_normalization = \"none\"");
    println!("plain law: {plain:?}");
    assert!(plain.diverged.is_some(), "{plain:?}");
    let r = learn_to(&case, STEPS, "");
    println!("defaults: {r:?}");
    assert!(r.diverged.is_none() && r.p_error < TOL && r.k_error < TOL && r.reached.is_some());
}

#[test]
fn without_the_critic_gate_starts_diverge_that_the_defaults_learn() {
    // The gate (`actor_residual_gate`) keeps the actor from acting on a critic that has not yet
    // evaluated the current policy. Of 240 systems of this generator (seeds 1–12, 20 each) the
    // 20 of seed 2025 happen not to need it; these 5 do (measured: each diverges 20–370 steps
    // after the actor starts without the gate, and all reach 1 % by step 16,250 with it).
    for (seed, system) in [(1u64, 14usize), (4, 6), (7, 2), (9, 10), (11, 13)] {
        let rc = &random_cases(seed, system)[system - 1];
        let off = learn_to(&rc.case, STEPS, "actor_residual_gate = 0.0");
        assert!(
            off.diverged.is_some(),
            "seed {seed} system {system}: {off:?}"
        );
        let on = learn_to(&rc.case, STEPS, "");
        assert!(
            on.diverged.is_none() && on.p_error < TOL && on.k_error < TOL && on.reached.is_some(),
            "seed {seed} system {system}: {on:?}"
        );
    }
}
