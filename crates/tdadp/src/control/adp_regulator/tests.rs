//! The regulator's settings (each key's declared range, the rules across keys) and its stage
//! cost eq. (20).

use super::*;
use crate::config::parse_override_value;
use crate::scenario::{Scenario, presets};

/// The message of `tdadp check lq-check --set key=value` (the preset is the regulator's).
fn error_with(overrides: &[(&str, &str)]) -> String {
    let base = presets::find("lq-check").unwrap().text();
    let overrides: Vec<_> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), parse_override_value(v)))
        .collect();
    match Scenario::from_toml(&base, "test", &overrides).and_then(Scenario::check) {
        Ok(_) => panic!("{overrides:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

fn accepted(overrides: &[(&str, &str)]) -> bool {
    let base = presets::find("lq-check").unwrap().text();
    let overrides: Vec<_> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), parse_override_value(v)))
        .collect();
    Scenario::from_toml(&base, "test", &overrides)
        .and_then(Scenario::check)
        .is_ok()
}

#[test]
fn declared_ranges_are_checked_with_the_declared_words() {
    // (key, bad value, the words of the key's `Rule` in its declaration)
    let cases = [
        ("controller.critic_rate", "1.0", "a learning rate in (0, 1)"),
        ("controller.action_rate", "0.0", "a learning rate in (0, 1)"),
        (
            "controller.actor_residual_gate",
            "-0.5",
            "a finite number ≥ 0",
        ),
        ("controller.window", "0", "an integer in 1 ..= 100000"),
        (
            "controller.learning_period",
            "100001",
            "an integer in 1 ..= 100000",
        ),
        ("controller.rbf_count", "10001", "an integer in 1 ..= 10000"),
        (
            "controller.state_delay_estimate",
            "100001",
            "≤ 100000 samples",
        ),
        (
            "controller.input_delay_estimate",
            "100001",
            "≤ 100000 samples",
        ),
        ("controller.noise_amplitude", "nan", "a finite number ≥ 0"),
        ("controller.noise_decay_s", "0.0", "a finite number > 0"),
        ("controller.rbf_width", "-1.0", "a finite number > 0"),
        ("controller.rbf_box", "inf", "a finite number > 0"),
        (
            "controller.resistance",
            "{ q0 = [[1.0, 0.0], [0.0, 1.0]], rate = 1.5 }",
            "a learning rate in (0, 1)",
        ),
    ];
    for (key, value, words) in cases {
        let msg = error_with(&[(key, value)]);
        let named = if key == "controller.resistance" {
            "controller.resistance.rate"
        } else {
            key
        };
        assert!(
            msg.contains(&format!("`{named}`")) && msg.contains(words),
            "{key} = {value}: {msg}"
        );
    }
}

#[test]
fn a_resistance_network_without_q0_is_refused_naming_q0() {
    let msg = error_with(&[("controller.resistance", "{ rate = 0.1 }")]);
    assert!(
        msg.contains("`controller.resistance.q0`") && msg.contains("missing"),
        "{msg}"
    );
    assert!(accepted(&[(
        "controller.resistance",
        "{ q0 = [[10.0, 0.0], [0.0, 10.0]] }"
    )]));
}

#[test]
fn the_reset_amplitude_is_checked_only_when_resets_happen() {
    // A rule across keys, kept as code: a = 0 draws nothing when there are no resets.
    let msg = error_with(&[("controller.reset_amplitude", "0.0")]);
    assert!(
        msg.contains("`controller.reset_amplitude`") && msg.contains("> 0"),
        "{msg}"
    );
    assert!(accepted(&[
        ("controller.reset_amplitude", "0.0"),
        ("controller.reset_every", "0"),
    ]));
}

#[test]
fn the_stage_cost_is_eq_20_term_by_term() {
    let m = |v: Real| DMatrix::from_element(1, 1, v);
    let cost = StageCost {
        q: [m(1.0), m(0.25), m(2.0)],
        r: [m(0.5), m(0.1), m(0.2)],
        q0: Some(m(4.0)),
    };
    // ξ = 2, ξ_d1 = −1, τ = 3, τ_d2 = 1, Δ̂ = 0.5, by hand:
    // 1·4 + 2·0.25·2·(−1) + 2·1 + 0.5·9 + 2·0.1·3·1 + 0.2·1 − 4·0.25 = 9.3.
    let c = cost.eval(&[2.0], &[-1.0], &[3.0], &[1.0], &[0.5]);
    // A dozen roundings of numbers below 10: 1e-12 is far above them, far below any term.
    assert!((c - 9.3).abs() < 1e-12, "{c}");
    // The cross weight is ξᵀ Q2 ξ_d1, not ξ_d1ᵀ Q2 ξ: a Q2 with one entry above the diagonal
    // tells them apart (1 one way, 0 the other).
    let z = DMatrix::zeros(2, 2);
    let mut q2 = DMatrix::zeros(2, 2);
    q2[(0, 1)] = 1.0;
    let cross = StageCost {
        q: [z.clone(), q2, z.clone()],
        r: [m(0.0), m(0.0), m(0.0)],
        q0: None,
    };
    let c = cross.eval(&[1.0, 0.0], &[0.0, 1.0], &[0.0], &[0.0], &[]);
    // Products and sums of 0 and 1: exact.
    assert!((c - 2.0).abs() < 1e-15, "{c}");
}
