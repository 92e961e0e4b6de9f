//! Tracking reduces to regulation (docs/method.md §6): on a linear plant with an exact,
//! frozen identifier the feedforward eq. (66) is exact, the error obeys e(k+1) = A e + B τ_e, and
//! the tracking critic and action must learn the error-LQR solution.

use nalgebra::DMatrix;
use serde_json::json;
use tdadp::lq::dare;
use tdadp::scenario::Scenario;

const SCENARIO: &str = r#"
schema = 2
name = "tracking-linear"
steps = 20000
seed = 3
dt_s = 0.01
[plant]
kind = "linear"
a = [[0.95, 0.1], [-0.05, 0.9]]
b = [[0.5, 0.1], [0.0, 0.4]]
x0 = [0.0, 0.0]
[reference]
kind = "sinusoid"
offset = [1.0, -0.5]
amplitude = [0.3, 0.2]
frequency_rad_s = [0.5, 0.3]
phase_rad = [0.0, 1.0]
[controller]
kind = "adp-tracker"
critic_terms = "quadratic"
action_terms = "linear"
resistance_terms = "linear"
identifier_terms = "linear"
critic_nodes = [1, 1]
action_nodes = [1, 1]
resistance_nodes = [1, 1]
identifier_nodes = [1, 1]
critic_rate = [0.9, 0.9]
action_rate = [0.05, 0.05]
resistance_rate = [0.05, 0.05]
identifier_rate = [0.1, 0.1]
error_box = [2.0, 2.0]
identifier_box_lo = [-2.0, -2.0]
identifier_box_hi = [2.0, 2.0]
initial_policy = { kind = "paper", critic = [0.0, 0.0], action = [0.0, 0.0] }
initial_resistance = [0.0, 0.0]
initial_identifier = [0.0, 0.0]
p1 = [1.0, 1.0]
p3 = [0.0, 0.0]
s1 = [1.0, 1.0]
p0 = 1e6
state_delay_estimate = 0
input_delay_estimate = 0
window = 100
actor_start_step = 1000
learn_identifier = false
learn_resistance = false
reset_every = 100
reset_amplitude = 1.0
"#;

/// The plant's A (as in SCENARIO).
const A: [[f64; 2]; 2] = [[0.95, 0.1], [-0.05, 0.9]];

/// Identifier weights that make it exact: the increment f(ξ) − ξ = (A − I) ξ, on the first
/// half of z = [ξ; ξ(k − 0)].
fn exact_identifier(a: &[[f64; 2]; 2]) -> Vec<Vec<f64>> {
    (0..2)
        .map(|i| {
            (0..4)
                .map(|j| {
                    if j < 2 {
                        a[i][j] - if i == j { 1.0 } else { 0.0 }
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

#[test]
fn tracking_learners_reach_the_error_lqr_on_a_linear_plant() {
    let a = DMatrix::from_fn(2, 2, |i, j| A[i][j]);
    let b = DMatrix::from_row_slice(2, 2, &[0.5, 0.1, 0.0, 0.4]);
    let lqr = dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(2, 2)).unwrap();
    // A stabilizing initial gain far from the optimum (a much cheaper-control design).
    let k0 = dare(
        &a,
        &b,
        &(0.01 * DMatrix::identity(2, 2)),
        &(10.0 * DMatrix::identity(2, 2)),
    )
    .unwrap()
    .k;
    // Weights: critic 0 (quadratic: 3 per channel); action channel i = −K0 row i (linear);
    // identifier exact: increment f(ξ) − ξ = (A − I) ξ on z = [ξ; ξ(k − 0)] (first half).
    let ident = exact_identifier(&A);
    let action: Vec<Vec<f64>> = (0..2)
        .map(|i| (0..2).map(|j| -k0[(i, j)]).collect())
        .collect();
    let weights = json!({
        "critic": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "action": action,
        "resistance": [[0.0, 0.0], [0.0, 0.0]],
        "identifier": ident,
    });
    let s = Scenario::from_toml(SCENARIO, "tracking-linear", &[])
        .unwrap()
        .check()
        .unwrap();
    let weights = tdadp::control::Weights::from_json(&weights).unwrap();
    let mut sim = s.build_with_weights(false, Some(&weights)).unwrap();
    sim.run();
    let r = sim.finish();
    assert!(!r.termination.diverged(), "{:?}", r.termination);
    let w = serde_json::to_value(r.weights.as_ref().unwrap()).unwrap();
    // J_e = Σ_i J_e,i: the value matrix is the sum of the channels' quadratic forms.
    let q = tdadp::approx::Quadratic::new(2);
    let mut p = DMatrix::zeros(2, 2);
    for i in 0..2 {
        let wi: Vec<f64> = serde_json::from_value(w["critic"][i].clone()).unwrap();
        p += DMatrix::from_row_slice(2, 2, &q.to_matrix(&wi));
    }
    let k = DMatrix::from_fn(2, 2, |i, j| -w["action"][i][j].as_f64().unwrap());
    let (ep, ek) = (
        (&p - &lqr.p).norm() / lqr.p.norm(),
        (&k - &lqr.k).norm() / lqr.k.norm(),
    );
    let ek0 = (&k0 - &lqr.k).norm() / lqr.k.norm();
    println!("error-LQR: P error {ep:.2e}, K error {ek:.2e} (initial K error {ek0:.2e})");
    assert!(
        ek0 > 0.2,
        "the initial gain must start far from the optimum"
    );
    assert!(ep < 0.05 && ek < 0.05, "P error {ep}, K error {ek}");
}

#[test]
fn exact_feedforward_keeps_a_plant_started_on_the_reference_on_it() {
    // τ_e = 0 and the identifier exact: e(k+1) = A e(k) from e(0) = 0 stays 0 up to rounding
    // (each step adds a few ulps of |ξ| ≈ 1: far below 1e-12 over 20,000 steps).
    let ident = exact_identifier(&A);
    let weights = json!({
        "critic": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "action": [[0.0, 0.0], [0.0, 0.0]],
        "resistance": [[0.0, 0.0], [0.0, 0.0]],
        "identifier": ident,
    });
    // ξ_d(0) = offset + amplitude · sin(phase) = [1.0, −0.5 + 0.2 sin 1].
    let x0 = format!("x0 = [1.0, {:?}]", -0.5 + 0.2 * 1f64.sin());
    let text = SCENARIO
        .replace("x0 = [0.0, 0.0]", &x0)
        .replace("reset_every = 100", "reset_every = 0");
    let overrides: Vec<(String, toml::Value)> = ["learn_critic", "learn_action"]
        .iter()
        .map(|k| (format!("controller.{k}"), toml::Value::Boolean(false)))
        .collect();
    let s = Scenario::from_toml(&text, "exact-ff", &overrides)
        .unwrap()
        .check()
        .unwrap();
    let weights = tdadp::control::Weights::from_json(&weights).unwrap();
    let mut sim = s.build_with_weights(false, Some(&weights)).unwrap();
    sim.run();
    let r = sim.finish();
    for c in &r.metrics.tracking {
        assert!(
            c.whole.max_abs < 1e-12,
            "{}: max |e| = {}",
            c.channel,
            c.whole.max_abs
        );
    }
}
