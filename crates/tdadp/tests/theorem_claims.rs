//! The checkable claims of Theorem 2 (docs/method.md §6) on the `paper` preset: everything
//! stays finite and bounded (weights, state, tracking error), the tracking error enters a small
//! set, and the identifier error shrinks; and the same run ten times longer stays bounded.

mod common;

use tdadp::sim::{RunResult, Trajectory};

fn run(overrides: &[(&str, &str)]) -> RunResult {
    common::run_preset("paper", overrides, true)
}

/// Max |column| over the rows in [from, to) (fractions of the run).
fn max_over(t: &Trajectory, col: &str, from: f64, to: f64) -> f64 {
    let v = t.column(col).unwrap_or_else(|| panic!("no column {col}"));
    let (a, b) = (
        (from * v.len() as f64) as usize,
        (to * v.len() as f64) as usize,
    );
    v[a..b].iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

fn check_bounded(r: &RunResult) {
    // Nothing non-finite: the simulation stops at the first non-finite or out-of-bound signal
    // (state 1e3, command 1e4, every weight norm 1e8), so completion proves it.
    assert!(!r.termination.diverged(), "{:?}", r.termination);
    let t = r.trajectory.as_ref().unwrap();
    // Uniformly ultimately bounded: no signal grows. The max over the second half stays
    // within twice the max over the first half (which holds the start-up transient).
    for col in t
        .columns
        .iter()
        .filter(|c| c.starts_with("norm_") || c.starts_with("e_") || *c == "v" || *c == "omega")
    {
        let (first, second) = (max_over(t, col, 0.0, 0.5), max_over(t, col, 0.5, 1.0));
        assert!(
            second.is_finite() && second <= 2.0 * first + 1e-12,
            "{col} grew: {first} then {second}"
        );
    }
}

#[test]
fn paper_preset_satisfies_the_theorem_claims() {
    let r = run(&[("output.record_every", "10")]);
    check_bounded(&r);
    let m = &r.metrics;
    // The error enters a small set: the tail max of ‖e‖ is below 5 % of ‖e(0)‖ (= 1.2·√2).
    let tail_max = m.tail_max_error_norm.unwrap();
    assert!(
        tail_max < 0.05 * m.initial_error_norm,
        "tail max {tail_max} vs ‖e(0)‖ {}",
        m.initial_error_norm
    );
    // ... and below the max over the first 10 % of the run.
    let t = r.trajectory.as_ref().unwrap();
    assert!(tail_max < max_over(t, "e_v", 0.0, 0.1).max(max_over(t, "e_omega", 0.0, 0.1)));
    // The identifier error shrinks (tail RMS below the RMS over the first 10 %).
    let learning = r.learning.as_ref().unwrap();
    let (head, tail) = (
        learning.identifier_error_rms_head.unwrap(),
        learning.identifier_error_rms_tail.unwrap(),
    );
    assert!(tail < head, "identifier error: head {head}, tail {tail}");
}

#[test]
fn paper_preset_stays_bounded_ten_times_longer() {
    let r = run(&[("steps", "200000"), ("output.record_every", "100")]);
    check_bounded(&r);
    let m = &r.metrics;
    assert!(m.tail_max_error_norm.unwrap() < 0.05 * m.initial_error_norm);
}

#[test]
fn the_identifier_gain_k_d_is_vacuous_as_implemented() {
    // docs/method.md §6: the prediction is ξ̂(k) = p(k) − K_d ξ̃(k−1), with p the network's own
    // one-step prediction, and ξ̃(k) = ξ(k) − ξ̂(k) = ξ(k) − p(k) + K_d ξ̃(k−1); the update
    // eq. (65) uses ξ̃(k) − K_d ξ̃(k−1) = ξ(k) − p(k), in which K_d cancels, and ξ̂ drives no
    // command. So the weights and the commands do not depend on K_d, up to the rounding of
    // adding and removing K_d ξ̃, which the closed loop amplifies to about 1e-12–1e-11 of a
    // signal's scale (docs/method.md §10); 1e-9 of the tail RMS is above that. If K_d is ever
    // made to matter, this test fails and the docs must change with it.
    let short = [("steps", "5000")];
    let a = common::run_preset(
        "paper",
        &[short[0], ("controller.identifier_gain", "0.1")],
        false,
    );
    let b = common::run_preset(
        "paper",
        &[short[0], ("controller.identifier_gain", "0.5")],
        false,
    );
    for c in 0..2 {
        let (x, y) = (
            a.metrics.tracking[c].tail.as_ref().unwrap().rms,
            b.metrics.tracking[c].tail.as_ref().unwrap().rms,
        );
        assert!(
            (x - y).abs() <= 1e-9 * x.abs(),
            "channel {c}: tail RMS {x:e} with K_d = 0.1, {y:e} with K_d = 0.5"
        );
    }
}
