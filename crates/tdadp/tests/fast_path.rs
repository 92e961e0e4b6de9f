//! The fast arithmetic of a control step (vector kernels for the Gaussians and the critic's
//! window sums, the window sums updated incrementally) gives the results of the straightforward
//! loops to rounding: on whole paper-preset runs every recorded signal agrees within 1e-12
//! (relative to the signal's scale). And the project's `exp_poly` in place of the C library's
//! `exp` moves a whole run less than a one-ulp change of a network parameter does. The ADP
//! servo's closed-form checks give the decisions of the library's eigenvalue routines.

mod common;

use tdadp::sim::Trajectory;

fn run(preset: &str, overrides: &[(&str, &str)]) -> Trajectory {
    let mut o = vec![("output.record_every", "7")];
    o.extend_from_slice(overrides);
    common::run_preset(preset, &o, true).trajectory.unwrap()
}

/// The largest difference between two runs over every recorded signal, relative to the
/// signal's largest magnitude in `b`, and the signal it is in.
fn worst_relative_difference(a: &Trajectory, b: &Trajectory) -> (f64, String) {
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0, String::new());
    for (j, col) in a.columns.iter().enumerate() {
        let (x, y): (Vec<f64>, Vec<f64>) = (0..a.len()).map(|i| (a.row(i)[j], b.row(i)[j])).unzip();
        let scale = y.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-300);
        let d = x
            .iter()
            .zip(&y)
            .fold(0.0_f64, |m, (p, q)| m.max((p - q).abs()))
            / scale;
        if d > worst.0 {
            worst = (d, col.clone());
        }
    }
    worst
}

#[test]
fn fast_and_straightforward_arithmetic_agree_on_whole_runs() {
    for preset in ["paper", "paper-hill"] {
        let fast = run(preset, &[]);
        let slow = run(preset, &[("controller.reference_arithmetic", "true")]);
        let (worst, signal) = worst_relative_difference(&fast, &slow);
        assert!(
            worst <= 1e-12,
            "{preset}: {signal} differs by {worst:e} of its scale"
        );
    }
}

#[test]
fn the_servos_closed_forms_agree_with_the_library_on_whole_runs() {
    // The ADP servo's actor checks (Cholesky, the 2 × 2 curvature in closed form, the
    // Schur–Cohn stability test) against nalgebra's eigenvalue routines; the decisions are the
    // same and the curvature differs by rounding only.
    for preset in ["paper-servo", "paper-3x-delays-servo"] {
        let fast = run(preset, &[]);
        let slow = run(preset, &[("controller.reference_arithmetic", "true")]);
        let (worst, signal) = worst_relative_difference(&fast, &slow);
        assert!(
            worst <= 1e-12,
            "{preset}: {signal} differs by {worst:e} of its scale"
        );
    }
}

#[test]
fn the_c_library_exp_moves_a_run_less_than_one_ulp_of_a_parameter() {
    // exp_poly and the C library's exp differ by at most one ulp (src/kernels/exp.rs tests), on
    // about 1.5 % of arguments. The closed loop amplifies such rounding-level changes; how much
    // is measured here by moving the Gaussians' width by one ulp (1.0 → 1.0 + 2⁻⁵²), a change
    // of every feature by about one ulp. Swapping the exp must not move the run more.
    let base = run("paper", &[]);
    let libm = run("paper", &[("controller.libm_exp", "true")]);
    let nudged = run("paper", &[("controller.error_width", "1.0000000000000002")]);
    let (by_exp, exp_signal) = worst_relative_difference(&libm, &base);
    let (by_ulp, ulp_signal) = worst_relative_difference(&nudged, &base);
    assert!(by_exp > 0.0, "the C library's exp should change some bits");
    assert!(
        by_exp <= by_ulp,
        "exp swap: {by_exp:e} ({exp_signal}); one ulp of the width: {by_ulp:e} ({ulp_signal})"
    );
}
