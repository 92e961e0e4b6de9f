//! The regulator's settings (each key's declared range, the rules across keys) and its stage
//! cost eq. (20).

use super::*;
use crate::config::{Rule, Setting};

/// Settings that pass every check on a 2-state, 1-input plant (the `lq-check` preset's).
fn valid() -> AdpRegulatorConfig {
    AdpRegulatorConfig {
        q: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        r: vec![vec![1.0]],
        initial_gain: vec![vec![0.5, 1.0]],
        ..AdpRegulatorConfig::default()
    }
}

fn range_error(change: impl Fn(&mut AdpRegulatorConfig)) -> String {
    let mut c = valid();
    change(&mut c);
    match c.check_value("controller", Rule::ANY) {
        Ok(()) => panic!("accepted: {c:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn declared_ranges_are_checked_with_the_declared_words() {
    assert!(valid().check_value("controller", Rule::ANY).is_ok());
    type Change = fn(&mut AdpRegulatorConfig);
    // (the change, the key it names, the words of the key's `Rule` in its declaration)
    let cases: [(Change, &str, &str); 13] = [
        (
            |c| c.critic_rate = 1.0,
            "controller.critic_rate",
            "a learning rate in (0, 1)",
        ),
        (
            |c| c.action_rate = 0.0,
            "controller.action_rate",
            "a learning rate in (0, 1)",
        ),
        (
            |c| c.actor_residual_gate = -0.5,
            "controller.actor_residual_gate",
            "a finite number ≥ 0",
        ),
        (
            |c| c.window = 0,
            "controller.window",
            "an integer in 1 ..= 100000",
        ),
        (
            |c| c.learning_period = 100_001,
            "controller.learning_period",
            "an integer in 1 ..= 100000",
        ),
        (
            |c| c.rbf_count = 10_001,
            "controller.rbf_count",
            "an integer in 1 ..= 10000",
        ),
        (
            |c| c.state_delay_estimate = 100_001,
            "controller.state_delay_estimate",
            "≤ 100000 samples",
        ),
        (
            |c| c.input_delay_estimate = 100_001,
            "controller.input_delay_estimate",
            "≤ 100000 samples",
        ),
        (
            |c| c.noise_amplitude = Real::NAN,
            "controller.noise_amplitude",
            "a finite number ≥ 0",
        ),
        (
            |c| c.noise_decay_s = Some(0.0),
            "controller.noise_decay_s",
            "a finite number > 0",
        ),
        (
            |c| c.rbf_width = -1.0,
            "controller.rbf_width",
            "a finite number > 0",
        ),
        (
            |c| c.rbf_box = Real::INFINITY,
            "controller.rbf_box",
            "a finite number > 0",
        ),
        (
            |c| {
                c.resistance = Some(ResistanceNetwork {
                    q0: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
                    rate: 1.5,
                    ..ResistanceNetwork::default()
                })
            },
            "controller.resistance.rate",
            "a learning rate in (0, 1)",
        ),
    ];
    for (change, key, words) in cases {
        let msg = range_error(change);
        assert!(
            msg.contains(&format!("`{key}`")) && msg.contains(words),
            "{key}: {msg}"
        );
    }
}

#[test]
fn a_resistance_network_without_q0_is_refused_naming_q0() {
    let mut c = valid();
    c.resistance = Some(ResistanceNetwork::default());
    let msg = c.check_resistance(2, 1).unwrap_err().to_string();
    assert!(
        msg.contains("`controller.resistance.q0`") && msg.contains("missing"),
        "{msg}"
    );
    c.resistance = Some(ResistanceNetwork {
        q0: vec![vec![10.0, 0.0], vec![0.0, 10.0]],
        ..ResistanceNetwork::default()
    });
    assert!(c.check_resistance(2, 1).is_ok());
}

#[test]
fn the_reset_amplitude_is_checked_only_when_resets_happen() {
    // A rule across keys, kept as code: a = 0 draws nothing when there are no resets.
    let mut c = valid();
    c.reset_amplitude = 0.0;
    let msg = c.check_learning(2).unwrap_err().to_string();
    assert!(
        msg.contains("`controller.reset_amplitude`") && msg.contains("> 0"),
        "{msg}"
    );
    c.reset_every = 0;
    assert!(c.check_learning(2).is_ok());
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
