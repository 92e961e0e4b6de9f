//! `tdadp bench`: closed-loop steps per second on this machine, for the paper preset and for
//! each controller, measured in one process against the plant alone (the same plant, delays
//! and loop under a zero open-loop command), so the ratios are comparable across machines.

use crate::Failure;
use std::time::Instant;
use tdadp::scenario::presets;

/// The shortest time one sample runs for: a plant-only run (2 ms) is too short to time alone.
const SAMPLE_SECONDS: f64 = 0.05;

/// Steps per second of `repeats` samples of `preset` with `overrides`, without recording: the
/// best sample and the median. A sample is as many whole runs as fill [`SAMPLE_SECONDS`], and
/// the samples follow an untimed warm-up of the same length (the CPU's clock ramps up, pages
/// fault in). Only the stepping is timed, not the set-up of each run. Other work on the
/// machine can only slow a sample down, so the best one is the machine's own speed.
fn steps_per_second(
    preset: &str,
    overrides: &[(&str, &str)],
    repeats: usize,
) -> Result<(f64, f64), Failure> {
    let checked = presets::find(preset)
        .expect("a built-in preset")
        .checked_with(overrides)
        .map_err(Failure::input)?;
    let steps = checked.scenario().steps;
    let one_sample = || -> Result<f64, Failure> {
        let (mut secs, mut runs) = (0.0, 0);
        while secs < SAMPLE_SECONDS {
            let mut sim = checked.build(false).map_err(Failure::input)?;
            let start = Instant::now();
            sim.run();
            secs += start.elapsed().as_secs_f64();
            runs += 1;
            let result = std::hint::black_box(sim.finish());
            if let tdadp::sim::Termination::Diverged { step, signal, .. } = &result.termination {
                return Err(Failure::other(anyhow::anyhow!(
                    "{preset}: the benchmark run diverged at step {step} ({signal})"
                )));
            }
        }
        Ok((runs * steps) as f64 / secs)
    };
    one_sample()?;
    let mut rates = (0..repeats)
        .map(|_| one_sample())
        .collect::<Result<Vec<_>, _>>()?;
    rates.sort_by(f64::total_cmp);
    Ok((rates[rates.len() - 1], rates[rates.len() / 2]))
}

/// A benchmark case: label, preset, overrides.
type Case<'a> = (&'a str, &'a str, &'a [(&'a str, &'a str)]);

/// `tdadp bench`.
pub fn bench(repeats: usize) -> Result<u8, Failure> {
    let repeats = repeats.max(1);
    let plant_only: &[(&str, &str)] = &[(
        "controller",
        "{ kind = \"open-loop\", times_s = [0.0], torques = [[0.0, 0.0]] }",
    )];
    let cases: &[Case] = &[
        (
            "plant only (paper plant, delays, zero command)",
            "paper",
            plant_only,
        ),
        ("paper preset: adp-tracker, law (53)", "paper", &[]),
        (
            "adp-tracker, least-squares critic",
            "paper",
            &[
                ("controller.critic_law", "\"least-squares\""),
                ("controller.ls_initial_covariance", "1.0"),
            ],
        ),
        (
            "adp-tracker, frozen",
            "paper",
            &[
                ("controller.learn_critic", "false"),
                ("controller.learn_action", "false"),
                ("controller.learn_resistance", "false"),
                ("controller.learn_identifier", "false"),
            ],
        ),
        (
            "adp-tracker, reference loops + C-library exp",
            "paper",
            &[
                ("controller.reference_arithmetic", "true"),
                ("controller.libm_exp", "true"),
            ],
        ),
        ("pid (paper-pid)", "paper-pid", &[]),
        ("adp-regulator (lq-check, 2 states)", "lq-check", &[]),
    ];
    say!(
        "{:<52} {:>14} {:>12} {:>14} {:>14}",
        "case",
        "best steps/s",
        "µs/step",
        "× plant-only",
        "median µs/step"
    );
    let mut base = None;
    for (label, preset, overrides) in cases {
        let (best, median) = steps_per_second(preset, overrides, repeats)?;
        let base_rate = *base.get_or_insert(best);
        say!(
            "{label:<52} {best:>14.0} {:>12.3} {:>14.1} {:>14.3}",
            1e6 / best,
            base_rate / best,
            1e6 / median
        );
    }
    Ok(0)
}
