//! Fixed budgets on what an input may make a run allocate (documented in `docs/scenario.md`,
//! "Budgets"). They are numbers, not fractions of the machine, so that what `tdadp check`
//! accepts does not depend on where it runs; every input that sizes memory is checked against
//! them before anything is allocated, and the error names the key, the estimate and the
//! limit.
//!
//! The other fixed limits live beside what they bound: [`crate::delay::MAX_DELAY_STEPS`],
//! [`crate::plant::linear::MAX_DIM`], [`crate::control::open_loop::MAX_SWITCHES`],
//! [`crate::control::adp_tracker::MAX_NODES`], [`crate::experiment::sweep::MAX_RUNS`],
//! [`crate::scenario::MAX_TUNING_SEEDS`] and [`MAX_STEPS`] here.

use crate::error::ConfigError;

/// The longest run, steps.
pub const MAX_STEPS: usize = 1_000_000_000;

/// The recorded trajectory of one run (held in memory until the run ends): rows × columns × 8
/// bytes at most this (2 GiB).
pub const RECORDING_BYTES: usize = 2 << 30;

/// The memory a controller's settings size (critic windows, Gram and covariance matrices, the
/// design's normal equations): at most this per run (2 GiB).
pub const CONTROLLER_BYTES: usize = 2 << 30;

/// Bytes in words: `1.5 GiB`, `320 MiB`, `12 kiB`.
pub fn bytes_text(bytes: usize) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else if b >= (1 << 20) as f64 {
        format!("{:.1} MiB", b / (1 << 20) as f64)
    } else {
        format!("{:.1} kiB", b / 1024.0)
    }
}

/// `Ok` if `estimate` ≤ `limit`; otherwise an error about `key` (whose value is `value`)
/// naming what the estimate is of, the estimate, the limit and `hint` (how to stay within).
pub fn check_bytes(
    key: &str,
    value: impl ToString,
    what: &str,
    estimate: usize,
    limit: usize,
    hint: &str,
) -> Result<(), ConfigError> {
    if estimate <= limit {
        return Ok(());
    }
    Err(ConfigError::invalid(
        key,
        value,
        format!(
            "{what} within the budget of {} (this needs ≈ {}; {hint}; docs/scenario.md, Budgets)",
            bytes_text(limit),
            bytes_text(estimate)
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_estimate_over_the_budget_is_an_error_naming_key_estimate_and_limit() {
        assert!(check_bytes("k", 1, "x", 10, 10, "h").is_ok());
        let e = check_bytes(
            "controller.window",
            100000,
            "the critic",
            3 << 30,
            2 << 30,
            "less",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`controller.window`"), "{e}");
        assert!(e.contains("3.0 GiB") && e.contains("2.0 GiB"), "{e}");
    }
}
