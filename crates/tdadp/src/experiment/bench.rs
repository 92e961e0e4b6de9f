//! The benchmark cases of `tdadp bench` and of the criterion benches, in one place: closed-loop
//! steps per second for the paper preset and each controller, measured against the plant alone
//! (the same plant, delays and loop under a zero open-loop command) in the same process, so that
//! the ratios compare across machines.

use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, presets};
use std::time::Instant;

/// One benchmark case: a preset with `(key, value)` overrides in TOML syntax.
#[derive(Debug, Clone, Copy)]
pub struct BenchCase {
    /// What is measured.
    pub label: &'static str,
    /// The preset.
    pub preset: &'static str,
    /// The overrides.
    pub overrides: &'static [(&'static str, &'static str)],
}

impl BenchCase {
    /// The case's scenario, checked.
    pub fn checked(&self) -> Result<CheckedScenario, ConfigError> {
        presets::find(self.preset)
            .ok_or_else(|| ConfigError::invalid("preset", self.preset, "a built-in preset"))?
            .checked_with(self.overrides)
    }
}

/// The cases; the first (the plant alone) is the reference of the ratios.
pub const CASES: &[BenchCase] = &[
    BenchCase {
        label: "plant only (paper plant, delays, zero command)",
        preset: "paper",
        overrides: &[(
            "controller",
            "{ kind = \"open-loop\", times_s = [0.0], torques = [[0.0, 0.0]] }",
        )],
    },
    BenchCase {
        label: "plant only (field-sand wmr-terra, delays, 1.5 N·m)",
        preset: "field-sand",
        overrides: &[(
            "controller",
            "{ kind = \"open-loop\", times_s = [0.0], torques = [[1.5, 1.5]] }",
        )],
    },
    BenchCase {
        label: "paper preset: adp-tracker, law (53)",
        preset: "paper",
        overrides: &[],
    },
    BenchCase {
        label: "adp-tracker, least-squares critic",
        preset: "paper",
        overrides: &[(
            "controller.critic_law",
            "{ kind = \"least-squares\", initial_covariance = 1.0 }",
        )],
    },
    BenchCase {
        label: "adp-tracker, frozen",
        preset: "paper",
        overrides: &[
            ("controller.learn_critic", "false"),
            ("controller.learn_action", "false"),
            ("controller.learn_resistance", "false"),
            ("controller.learn_identifier", "false"),
        ],
    },
    BenchCase {
        label: "adp-tracker, reference loops + C-library exp",
        preset: "paper",
        overrides: &[
            ("controller.reference_arithmetic", "true"),
            ("controller.libm_exp", "true"),
        ],
    },
    BenchCase {
        label: "adp-servo (paper-servo), learning",
        preset: "paper-servo",
        overrides: &[],
    },
    BenchCase {
        label: "adp-servo, frozen",
        preset: "paper-servo",
        overrides: &[("controller.learning", "false")],
    },
    BenchCase {
        label: "adp-servo, q critic law (D̄ = 14, 596 unknowns)",
        preset: "paper-servo",
        overrides: &[("controller.critic_law", "{ kind = \"q\" }")],
    },
    BenchCase {
        label: "adp-servo, wheel-fourier ripple (11 orders)",
        preset: "paper-servo-wheel-harmonics",
        overrides: &[("controller.ripple_basis", "{ kind = \"wheel-fourier\" }")],
    },
    BenchCase {
        label: "pid (paper-pid)",
        preset: "paper-pid",
        overrides: &[],
    },
    BenchCase {
        label: "adp-regulator (lq-check, 2 states)",
        preset: "lq-check",
        overrides: &[],
    },
];

/// The shortest time one sample runs for: a plant-only run (2 ms) is too short to time alone.
const SAMPLE_SECONDS: f64 = 0.05;

/// Steps per second of `repeats` samples of `case` without recording: (best, median). A
/// sample is as many whole runs as fill 50 ms, after an untimed warm-up of the same length (the
/// CPU's clock ramps up, pages fault in). Only the stepping is timed, not the set-up of each
/// run. Other work on the machine can only slow a sample down, so the best one is the
/// machine's own speed. A run that diverges is an error.
pub fn steps_per_second(case: &BenchCase, repeats: usize) -> Result<(f64, f64), String> {
    let checked = case.checked().map_err(|e| e.to_string())?;
    let steps = checked.scenario().steps;
    let one_sample = || -> Result<f64, String> {
        let (mut secs, mut runs) = (0.0, 0);
        while secs < SAMPLE_SECONDS {
            let mut sim = checked.build(false).map_err(|e| e.to_string())?;
            let start = Instant::now();
            sim.run();
            secs += start.elapsed().as_secs_f64();
            runs += 1;
            let result = std::hint::black_box(sim.finish());
            if let crate::sim::Termination::Diverged { step, signal, .. } = &result.termination {
                return Err(format!(
                    "{}: the benchmark run diverged at step {step} ({signal})",
                    case.label
                ));
            }
        }
        Ok((runs * steps) as f64 / secs)
    };
    best_and_median(repeats, one_sample)
}

/// The row of the data-driven Q-function critic ([`crate::learning::q_function`]).
pub const Q_CRITIC_LABEL: &str = "q-critic learning step (4 signals, 2 inputs, D̄ = 14)";

/// Steps per run of the Q-function critic's case: 4 of its 1 192-transition windows.
const Q_CRITIC_STEPS: usize = 4_768;

/// One run of the Q-function critic at the WMR servo's size (its default settings: the 4-dim
/// error and integral, 2 inputs, a register of D̄ = 14 commands, probing on, a window closing
/// every 1 192 steps with its solve and improvement) on a stable linear toy loop whose
/// commands arrive 12 steps late; the seconds spent stepping, the toy plant included (about
/// 30 flops a step). Set-up is not timed.
fn q_critic_run() -> Result<f64, String> {
    use crate::learning::q_function::{QCritic, QCriticSettings};
    let settings = QCriticSettings::default();
    let initial_gain = nalgebra::DMatrix::zeros(settings.inputs(), settings.state_dim());
    let mut critic = QCritic::new(&settings, &initial_gain, 1).map_err(|e| e.to_string())?;
    const DELAY: usize = 12;
    let mut y = [0.1, -0.1, 0.05, 0.0];
    let mut sent = [[0.0; 2]; DELAY + 1];
    let mut u = [0.0; 2];
    let start = Instant::now();
    for k in 0..Q_CRITIC_STEPS {
        critic
            .step(&y, &mut u)
            .map_err(|e| format!("{Q_CRITIC_LABEL}: {e}"))?;
        sent[k % (DELAY + 1)] = u;
        let late = sent[(k + 1) % (DELAY + 1)];
        y = [
            0.95 * y[0] + 0.02 * y[1] + 0.1 * late[0],
            0.95 * y[1] - 0.02 * y[0] + 0.1 * late[1],
            0.9 * y[2] + 0.05 * y[0],
            0.9 * y[3] + 0.05 * y[1],
        ];
    }
    let secs = start.elapsed().as_secs_f64();
    std::hint::black_box(critic.gain());
    Ok(secs)
}

/// Learning steps per second of the Q-function critic's case, sampled as
/// [`steps_per_second`] samples: (best, median).
pub fn q_critic_steps_per_second(repeats: usize) -> Result<(f64, f64), String> {
    let one_sample = || -> Result<f64, String> {
        let (mut secs, mut runs) = (0.0, 0);
        while secs < SAMPLE_SECONDS {
            secs += q_critic_run()?;
            runs += 1;
        }
        Ok((runs * Q_CRITIC_STEPS) as f64 / secs)
    };
    best_and_median(repeats, one_sample)
}

/// One warm-up sample, then `repeats` (at least one) samples of `one_sample` (steps per
/// second): the best and the median.
fn best_and_median(
    repeats: usize,
    mut one_sample: impl FnMut() -> Result<f64, String>,
) -> Result<(f64, f64), String> {
    one_sample()?;
    let mut rates = (0..repeats.max(1))
        .map(|_| one_sample())
        .collect::<Result<Vec<_>, _>>()?;
    rates.sort_by(f64::total_cmp);
    Ok((rates[rates.len() - 1], rates[rates.len() / 2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_is_a_valid_scenario() {
        for case in CASES {
            case.checked()
                .unwrap_or_else(|e| panic!("{}: {e}", case.label));
        }
    }
}
