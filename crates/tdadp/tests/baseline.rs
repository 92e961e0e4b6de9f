//! The PID baseline on the paper scenario (`paper-pid`): it follows the reference, and previewing the known
//! reference by the estimated input delay removes most of the delay's cost in ω.

mod common;

use tdadp::sim::RunResult;

fn run(overrides: &[(&str, &str)]) -> RunResult {
    common::run_preset("paper-pid", overrides, false)
}

#[test]
fn pid_baseline_follows_the_paper_reference() {
    let r = run(&[]);
    assert!(!r.termination.diverged());
    let m = &r.metrics;
    // Theorem 2's "the error enters a small set" (docs/method.md §6): the tail max of ‖e‖ is at most 5 %
    // of ‖e(0)‖ = 1.2·√2.
    let tail_max = m.tail_max_error_norm.unwrap();
    assert!(
        tail_max < 0.05 * m.initial_error_norm,
        "tail max {tail_max} vs ‖e(0)‖ {}",
        m.initial_error_norm
    );
}

#[test]
fn preview_by_the_input_delay_estimate_reduces_the_yaw_rate_error() {
    // With the integrator and the lug ripple off, the tail error in ω is what the 10–14 sample
    // input delay costs a PD whose feedforward acts T2 samples late: feeding forward the
    // reference T̂2 = 12 samples ahead cancels its nominal part, so the tail RMS in ω must drop
    // clearly (by half at least; measured: about 10×). Both must track (the PD has no
    // integrator to wind up at the start-up saturation).
    let base = [
        ("plant.soil.lug_ripple", "0.0"),
        ("controller.ki", "[0.0, 0.0]"),
    ];
    let plain = run(&base);
    let preview = run(&[base[0], base[1], ("controller.preview_steps", "12")]);
    for r in [&plain, &preview] {
        assert!(r.metrics.tail_max_error_norm.unwrap() < 0.05 * r.metrics.initial_error_norm);
    }
    let (plain, preview) = (
        plain.metrics.tracking[1].tail.unwrap().rms,
        preview.metrics.tracking[1].tail.unwrap().rms,
    );
    assert!(preview < 0.5 * plain, "preview {preview} vs none {plain}");
}
