//! The Section III learners reproduce the LQ answers (docs/method.md §3): on linear
//! systems of sizes 1×1 up to 4×2, stable and unstable, the learned value matrix P and gain K
//! come within 5 % (relative Frobenius norm) of the Riccati solution, with one set of default
//! settings; and with a zero-sum resistance term they approach the game Riccati solution.
//!
//! The reference solutions come from `tdadp::lq`, which iterates the Riccati difference
//! equation and shares no code with the learners.

mod common;

use common::{Case, cases, learn, matrix_of, rel, scenario};
use nalgebra::DMatrix;
use tdadp::lq::game_dare;
use tdadp::scenario::Scenario;

#[test]
fn learned_p_and_k_match_the_riccati_solution_with_the_default_settings() {
    let cases = cases();
    assert!(cases.len() >= 6);
    let mut failures = Vec::new();
    for case in &cases {
        let (ep, ek, reached) = learn(case, 20_000, "");
        println!(
            "{:<22} |P−P*|/|P*| = {ep:.2e}  |K−K*|/|K*| = {ek:.2e}  within 5 % from step {reached:?}",
            case.name
        );
        if !(ep < 0.05 && ek < 0.05) {
            failures.push(format!("{}: P error {ep:.3}, K error {ek:.3}", case.name));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn the_defaults_converge_on_every_system_for_many_seeds() {
    // One set of defaults for every system: over 10 seeds (resets differ) × 7 systems, every
    // run must end within 5 % of the Riccati solution.
    let mut failures = Vec::new();
    for seed in 1..=10 {
        for case in &cases() {
            let (ep, ek, _) = learn(case, 20_000, &format!("seed = {seed}"));
            if !(ep < 0.05 && ek < 0.05) {
                failures.push(format!("{} seed {seed}: P {ep:.3}, K {ek:.3}", case.name));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn the_resistance_network_learns_the_zero_sum_game_solution() {
    // x⁺ = A x + B u + d with the resistance network playing d (E = I), cost
    // xᵀx + uᵀu − γ² dᵀd, γ² = 300 (the smallest round value with a saddle point is between 100 and 300; the game gain K ≈ [3.0, 4.0] is far from the LQR gain [0.92, 1.68]): the game Riccati equation has a solution (checked) and the
    // learned P, K and K_d approach it.
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 0.1]);
    let e = DMatrix::identity(2, 2);
    let gamma2 = 300.0;
    let game = game_dare(
        &a,
        &b,
        &e,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(1, 1),
        gamma2,
    )
    .unwrap();
    let mut bd = DMatrix::zeros(2, 3);
    bd.columns_mut(0, 1).copy_from(&b);
    bd.columns_mut(1, 2).copy_from(&e);
    let case = Case {
        name: "game",
        a,
        b: bd,
        k0: DMatrix::from_row_slice(1, 2, &[0.5, 1.0]),
    };
    let text = scenario(
        &case,
        20_000,
        &format!(
            "resistance = {{ disturbance_inputs = 2, q0 = [[{gamma2:?}, 0.0], [0.0, {gamma2:?}]] }}"
        ),
    )
    .replace(
        "r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]",
        "r = [[1.0]]",
    );
    let s = Scenario::from_toml(&text, "game", &[]).unwrap();
    let mut sim = s.check().unwrap().build(false).unwrap();
    sim.run();
    let r = sim.finish();
    assert!(!r.termination.diverged(), "{:?}", r.termination);
    let rep = serde_json::to_value(&r.report).unwrap();
    let (ep, ek, ekd) = (
        rel(&matrix_of(&rep["critic"]["value_matrix"]), &game.p),
        rel(&matrix_of(&rep["action"]["gain"]), &game.k),
        rel(&matrix_of(&rep["resistance"]["gain"]), &game.k_d),
    );
    println!("game: P {ep:.2e}, K {ek:.2e}, K_d {ekd:.2e}");
    assert!(
        ep < 0.05 && ek < 0.05 && ekd < 0.05,
        "P {ep}, K {ek}, K_d {ekd}"
    );
}

#[test]
fn bellman_residual_falls_during_learning() {
    // The Bellman residual decreases (docs/method.md §6): the residual at the end of learning is below the one at the start.
    let case = &cases()[0];
    let s = Scenario::from_toml(&scenario(case, 20_000, ""), case.name, &[]).unwrap();
    let mut sim = s.check().unwrap().build(false).unwrap();
    sim.run();
    let rep = serde_json::to_value(sim.finish().report).unwrap();
    let (start, end) = (
        rep["critic"]["bellman_residual_rms_start"]
            .as_f64()
            .unwrap(),
        rep["critic"]["bellman_residual_rms_end"].as_f64().unwrap(),
    );
    assert!(end < 1e-3 * start, "start {start}, end {end}");
}
