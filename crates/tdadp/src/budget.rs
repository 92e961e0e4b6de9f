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
//!
//! The budgets of the entry points (the command line and Python call the same checks, so
//! that neither can ask the library for more than the other): evaluation seeds
//! ([`check_seeds`]), worker threads ([`check_jobs`]), vector environments
//! ([`check_vector_envs`]), the nesting of a value handed in as a tree ([`MAX_NESTING`]),
//! and the size of every file read ([`read_file`], with the caps [`SCENARIO_FILE_BYTES`],
//! [`WEIGHTS_FILE_BYTES`], [`TUNING_FILE_BYTES`], [`SWEEP_FILE_BYTES`]).

use crate::error::ConfigError;
use std::io::Read;
use std::path::Path;

/// The most evaluation seeds of a comparison or an evaluation plan (every variant runs on
/// each, at the scenario's delays and at every corner).
pub const MAX_SEEDS: usize = 1000;

/// The most worker threads a sweep may ask for.
pub const MAX_JOBS: usize = 256;

/// The most environments of one vector environment.
pub const MAX_VECTOR_ENVS: usize = 65_536;

/// What the environments of one vector environment may hold together (delay registers,
/// controllers, observation buffers): 4 GiB.
pub const VECTOR_ENV_BYTES: usize = 4 << 30;

/// The deepest nesting of a value given as a tree (a Python dict or list, a JSON document):
/// a scenario is at most a few tables deep; a deeper or cyclic value is refused.
pub const MAX_NESTING: usize = 64;

/// The largest scenario or sweep definition file, bytes.
pub const SCENARIO_FILE_BYTES: u64 = 4 << 20;

/// The largest sweep file tdadp reads back (`manifest.json`, `progress-*.csv`, `shard-*.csv`,
/// `results.csv`): 1 GiB (a million rows of a few hundred bytes).
pub const SWEEP_FILE_BYTES: u64 = 1 << 30;

/// The largest `weights.json`, bytes.
pub const WEIGHTS_FILE_BYTES: u64 = 64 << 20;

/// The largest stored tuning file, bytes.
pub const TUNING_FILE_BYTES: u64 = 1 << 20;

/// `n` evaluation seeds starting at `first` (the scenario's seed): 1 ..= [`MAX_SEEDS`], and
/// the last one, `first + n − 1`, a seed a scenario may have (≤ i64::MAX, the largest TOML
/// integer), so that no seed wraps.
pub fn check_seeds(key: &str, n: usize, first: u64) -> Result<(), ConfigError> {
    if n == 0 || n > MAX_SEEDS {
        return Err(ConfigError::invalid(
            key,
            n,
            format!("an integer in 1 ..= {MAX_SEEDS} (docs/scenario.md, Budgets)"),
        ));
    }
    let last = first.checked_add(n as u64 - 1);
    if last.is_none_or(|l| l > i64::MAX as u64) {
        return Err(ConfigError::invalid(
            "seed",
            first,
            format!(
                "a seed with room for {n} evaluation seeds after it: ≤ {} (the last seed must be ≤ 2^63 − 1)",
                i64::MAX as u64 - (n as u64 - 1)
            ),
        ));
    }
    Ok(())
}

/// `jobs` worker threads: 0 (one per core) ..= [`MAX_JOBS`].
pub fn check_jobs(key: &str, jobs: usize) -> Result<(), ConfigError> {
    if jobs > MAX_JOBS {
        return Err(ConfigError::invalid(
            key,
            jobs,
            format!("0 (one per core) ..= {MAX_JOBS} worker threads"),
        ));
    }
    Ok(())
}

/// `n` vector environments of `per_env` bytes each: 1 ..= [`MAX_VECTOR_ENVS`], and together
/// within [`VECTOR_ENV_BYTES`].
pub fn check_vector_envs(key: &str, n: usize, per_env: usize) -> Result<(), ConfigError> {
    if n == 0 || n > MAX_VECTOR_ENVS {
        return Err(ConfigError::invalid(
            key,
            n,
            format!("an integer in 1 ..= {MAX_VECTOR_ENVS} environments"),
        ));
    }
    check_bytes(
        key,
        n,
        "the environments",
        n.saturating_mul(per_env),
        VECTOR_ENV_BYTES,
        "fewer environments or a smaller declared delay bound",
    )
}

/// Why a file could not be read (one line, naming the file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cannot read {path}: {reason}")]
pub struct ReadError {
    /// The file as given.
    pub path: String,
    /// Why.
    pub reason: String,
}

/// Reads a regular file of at most `max` bytes as UTF-8 text: the one reader of every file
/// tdadp reads. A folder, a device, a FIFO or a socket (checked before it is opened, so a
/// FIFO does not block, and again on the opened file, so nothing swapped in between is
/// read), a file over `max` bytes (checked on its size and again while reading, so a file
/// that grows is cut off), or text that is not UTF-8 is an error naming the file.
pub fn read_file(path: &Path, max: u64) -> Result<String, ReadError> {
    let fail = |reason: String| ReadError {
        path: crate::error::truncated_to(&path.display().to_string(), 200),
        reason,
    };
    let kind = |m: &std::fs::Metadata| -> Result<(), ReadError> {
        if m.is_dir() {
            Err(fail("it is a directory".into()))
        } else if !m.is_file() {
            Err(fail("not a regular file".into()))
        } else if m.len() > max {
            Err(fail(format!(
                "{} bytes, more than the {max} allowed",
                m.len()
            )))
        } else {
            Ok(())
        }
    };
    kind(&std::fs::metadata(path).map_err(|e| fail(e.to_string()))?)?;
    let file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    kind(&file.metadata().map_err(|e| fail(e.to_string()))?)?;
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(e.to_string()))?;
    if bytes.len() as u64 > max {
        return Err(fail(format!("more than the {max} bytes allowed")));
    }
    String::from_utf8(bytes).map_err(|_| fail("not UTF-8 text".into()))
}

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

    /// Issue 21: the seeds wrapped past i64 (`seed = 2^63 − 1` with 2 seeds) and a huge
    /// count aborted on allocation; both are refused here, before anything is allocated.
    #[test]
    fn seed_counts_and_the_last_seed_are_within_the_budget() {
        assert!(check_seeds("seeds", 1, 0).is_ok());
        assert!(check_seeds("seeds", MAX_SEEDS, 0).is_ok());
        assert!(check_seeds("seeds", 1, i64::MAX as u64).is_ok());
        for n in [0, MAX_SEEDS + 1, usize::MAX] {
            let e = check_seeds("seeds", n, 0).unwrap_err();
            assert_eq!(e.key(), Some("seeds"), "{e}");
        }
        let e = check_seeds("seeds", 2, i64::MAX as u64).unwrap_err();
        assert_eq!(e.key(), Some("seed"), "{e}");
        assert!(check_seeds("seeds", 2, u64::MAX).is_err());
    }

    #[test]
    fn vector_envs_and_jobs_are_capped() {
        assert!(check_vector_envs("num_envs", 1, 1 << 20).is_ok());
        assert!(check_vector_envs("num_envs", 0, 1).is_err());
        assert!(check_vector_envs("num_envs", MAX_VECTOR_ENVS + 1, 1).is_err());
        // 256 environments of 32 MiB each is 8 GiB: over the 4 GiB budget.
        assert!(check_vector_envs("num_envs", 256, 32 << 20).is_err());
        assert!(check_jobs("jobs", 0).is_ok() && check_jobs("jobs", MAX_JOBS).is_ok());
        assert!(check_jobs("jobs", MAX_JOBS + 1).is_err());
    }

    /// A device (`/dev/zero` hung a reader once), a folder and a file over the cap are
    /// refused with one line naming the file; a file within the cap is read.
    #[test]
    fn the_reader_takes_only_regular_files_within_the_cap() {
        let dir = std::env::temp_dir().join(format!("tdadp-budget-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("f.txt");
        std::fs::write(&file, "12345").unwrap();
        assert_eq!(read_file(&file, 5).unwrap(), "12345");
        let e = read_file(&file, 4).unwrap_err().to_string();
        assert!(e.contains("f.txt") && e.contains("more than the 4"), "{e}");
        let e = read_file(&dir, 100).unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
        if Path::new("/dev/zero").exists() {
            let e = read_file(Path::new("/dev/zero"), 100)
                .unwrap_err()
                .to_string();
            assert!(e.contains("not a regular file"), "{e}");
        }
        #[cfg(unix)]
        {
            let link = dir.join("zero");
            let _ = std::fs::remove_file(&link);
            std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
            assert!(read_file(&link, 100).is_err());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
