//! The disturbance observer's wheel-angle Fourier basis (`ripple_basis = "wheel-fourier"`,
//! docs/servo.md §6): a ripple block that is not told the lug count N learns the lug ripple of
//! a plant with N ≠ 15 nearly as well as the lug model told the right N.
//!
//! Checked by breaking the code once on purpose: with the Fourier block's weight update removed
//! (its features zeroed in the observer's update step, so its weights stay at zero) both
//! assertions of `the_fourier_basis_tracks_omega_within_1_2x_of_the_servo_told_n` failed: the
//! strongest order came out 10 (all amplitudes zero) instead of 12, and, with that assertion
//! disabled, the ratio at N = 12 was 4.60 (ω 3.83e-3, the uncancelled ripple, against 8.31e-4).

mod common;

use tdadp::Real;
use tdadp::sim::RunResult;

/// The physical lug phase with the higher harmonics of the fair-tables issue ([0.3, 0.15]).
const PRESET: &str = "paper-servo-wheel-harmonics";
/// Short runs (10 s; the tail is the last 2.5 s), three seeds of the random-walk delays.
const STEPS: &str = "10000";
const SEEDS: [&str; 3] = ["1", "2", "3"];

fn run(lugs: u32, seed: &str, controller: (&str, &str)) -> RunResult {
    let n = lugs.to_string();
    let r = common::run_preset(
        PRESET,
        &[
            ("steps", STEPS),
            ("seed", seed),
            ("plant.soil.lug_count", &n),
            controller,
        ],
        false,
    );
    assert!(
        !r.termination.diverged(),
        "N = {lugs}, seed {seed} diverged"
    );
    r
}

fn omega_tail(r: &RunResult) -> Real {
    r.metrics.tracking[1].tail.as_ref().unwrap().rms
}

#[test]
fn the_fourier_basis_tracks_omega_within_1_2x_of_the_servo_told_n() {
    for lugs in [12_u32, 17] {
        let told = lugs.to_string();
        let (mut fourier, mut told_n) = (0.0, 0.0);
        for seed in SEEDS {
            let f = run(
                lugs,
                seed,
                ("controller.ripple_basis", "{ kind = \"wheel-fourier\" }"),
            );
            told_n += omega_tail(&run(lugs, seed, ("controller.lug_count", &told)));
            fourier += omega_tail(&f);
            // The order the block found: the plant's lug ripple at order N on the ω channel is
            // T d F_N A_RC / I = 2.6e-4 per step and side (summary's plant_facts); every other
            // order of 10 … 20 carries only what the delay-uncertain residual leaks into it
            // (measured ≤ 2.5e-5, a tenth). So the strongest order is N exactly.
            let strongest = &f.report.0["ripple"]["strongest_order"];
            assert_eq!(
                strongest[1].as_u64(),
                Some(u64::from(lugs)),
                "N = {lugs}, seed {seed}: the ω ripple's strongest order is {strongest}"
            );
        }
        // The claim: the mean ω tail over the seeds ≤ 1.2× the lug model's told the
        // right N (same settings otherwise). Both share the floor that the preview's phase
        // error at the ±2-step delay uncertainty leaves (N ϑ̇ ≈ 200 rad/s, 0.4 rad per 2 ms);
        // the Fourier block adds the estimation noise of its 40 other weights. Measured (release
        // binary, these runs): 1.10 at N = 12 and 1.11 at N = 17 (20 s runs, 5 seeds: 1.06, 1.05).
        let ratio = fourier / told_n;
        assert!(
            ratio <= 1.2,
            "N = {lugs}: ω tail {:.3e} with the Fourier basis, {:.3e} told N: ratio {ratio:.3}",
            fourier / 3.0,
            told_n / 3.0
        );
    }
}
