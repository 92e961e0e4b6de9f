//! The fast arithmetic of the learning laws (fused window update, four-way dot products)
//! gives the results of the straightforward loops to rounding: on whole paper-preset runs every
//! recorded signal agrees within 1e-12 (relative to the signal's scale).

mod common;

use tdadp::sim::Trajectory;

fn run(preset: &str, reference: bool) -> Trajectory {
    let reference = if reference { "true" } else { "false" };
    let o = [
        ("controller.reference_arithmetic", reference),
        ("output.record_every", "7"),
    ];
    common::run_preset(preset, &o, true).trajectory.unwrap()
}

#[test]
fn fast_and_straightforward_arithmetic_agree_on_whole_runs() {
    for preset in ["paper", "paper-hill"] {
        let (fast, slow) = (run(preset, false), run(preset, true));
        assert_eq!(fast.columns, slow.columns);
        for (j, col) in fast.columns.iter().enumerate() {
            let (a, b): (Vec<f64>, Vec<f64>) = (0..fast.len())
                .map(|i| (fast.row(i)[j], slow.row(i)[j]))
                .unzip();
            let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs())).max(1e-300);
            let worst = a
                .iter()
                .zip(&b)
                .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                worst <= 1e-12 * scale,
                "{preset}: {col} differs by {worst:e} (scale {scale:e})"
            );
        }
    }
}
