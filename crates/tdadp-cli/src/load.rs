//! Finding a scenario: a file path or a built-in preset name, plus `--set` and `--seed`; the
//! weights file it names; sweep files; and `tdadp scenario upgrade`.

use crate::Failure;
use anyhow::anyhow;
use std::path::{Path, PathBuf};
use tdadp::config::parse_override_value;
use tdadp::control::Weights;
use tdadp::scenario::{CheckedScenario, Scenario, presets};

/// The largest scenario or sweep file read (a scenario of a 64-state plant is about 100 kB).
pub const MAX_SCENARIO_BYTES: u64 = tdadp::budget::SCENARIO_FILE_BYTES;
/// The largest `weights.json` read.
pub const MAX_WEIGHTS_BYTES: u64 = tdadp::budget::WEIGHTS_FILE_BYTES;

/// The error for an unknown preset name.
pub fn unknown_preset(name: &str) -> anyhow::Error {
    let names: Vec<&str> = presets::PRESETS.iter().map(|p| p.name).collect();
    anyhow!(
        "no scenario file or built-in preset called `{}` (presets: {})",
        tdadp::config::truncated(name),
        names.join(", ")
    )
}

/// Reads a regular file of at most `max` bytes as text (a directory, a device or a huge file
/// is an error naming it): the library's one reader, [`tdadp::budget::read_file`].
pub fn read_text(path: &Path, max: u64) -> Result<String, Failure> {
    tdadp::budget::read_file(path, max).map_err(Failure::input)
}

/// Parses `KEY=VALUE` overrides.
pub fn overrides(set: &[String], seed: Option<u64>) -> Result<Vec<(String, toml::Value)>, Failure> {
    let mut out = Vec::new();
    for item in set {
        let (key, value) = item.split_once('=').ok_or_else(|| {
            Failure::input(anyhow!(
                "--set `{}`: expected KEY=VALUE, e.g. plant.mass_kg=30",
                tdadp::config::truncated(item)
            ))
        })?;
        out.push((key.trim().to_string(), parse_override_value(value.trim())));
    }
    if let Some(seed) = seed {
        let seed = i64::try_from(seed)
            .map_err(|_| Failure::input(anyhow!("--seed {seed}: must be below 2^63")))?;
        out.push(("seed".into(), toml::Value::Integer(seed)));
    }
    Ok(out)
}

/// A scenario as given on the command line: a file (read) or a preset name.
fn scenario_of(what: &str, overrides: &[(String, toml::Value)]) -> Result<Scenario, Failure> {
    let path = Path::new(what);
    if path.exists() {
        let text = read_text(path, MAX_SCENARIO_BYTES)?;
        Scenario::from_toml(&text, what, overrides).map_err(Failure::input)
    } else if let Some(p) = presets::find(what) {
        p.load_with(overrides).map_err(Failure::input)
    } else if what.ends_with(".toml") || what.contains(std::path::MAIN_SEPARATOR) {
        Err(Failure::input(anyhow!(
            "cannot read {}: no such file",
            tdadp::config::truncated(what)
        )))
    } else {
        Err(Failure::input(unknown_preset(what)))
    }
}

/// A checked scenario with the learned weights it starts from, if it names any.
pub struct Loaded {
    /// The scenario.
    pub checked: CheckedScenario,
    /// The content of `controller.initial_weights`.
    pub weights: Option<Weights>,
}

/// Loads, overrides and checks a scenario, and reads the weights file it names (relative to
/// the scenario file's folder). Every problem is bad input (exit code 2).
pub fn load(what: &str, set: &[String], seed: Option<u64>) -> Result<Loaded, Failure> {
    let checked = scenario_of(what, &overrides(set, seed)?)?
        .check()
        .map_err(Failure::input)?;
    let weights = match checked.scenario().controller.initial_weights() {
        Some(file) => {
            let base = Path::new(what)
                .parent()
                .filter(|_| Path::new(what).is_file());
            let path = base.map_or_else(|| PathBuf::from(file), |b| b.join(file));
            let text = read_text(&path, MAX_WEIGHTS_BYTES).map_err(|f| {
                Failure::input(anyhow!("`controller.initial_weights`: {}", f.error))
            })?;
            let weights = Weights::from_json_text(&text).map_err(|e| {
                Failure::input(anyhow!(
                    "`controller.initial_weights`: {} is not a weights file: {e}",
                    path.display()
                ))
            })?;
            // The weights must fit the controller's networks, and the run its budgets: a
            // build now says so, before anything runs or is written.
            checked
                .check_build(Some(&weights))
                .map_err(Failure::input)?;
            Some(weights)
        }
        None => None,
    };
    Ok(Loaded { checked, weights })
}

/// The loader of a sweep file's `base` and `controllers`: a file relative to the sweep file,
/// or a preset.
pub fn sweep_loader(
    dir: &Path,
) -> impl Fn(&str) -> Result<Scenario, tdadp::error::ConfigError> + '_ {
    move |what: &str| {
        let path = dir.join(what);
        if path.exists() {
            let text = read_text(&path, MAX_SCENARIO_BYTES).map_err(|f| {
                tdadp::error::ConfigError::Parse {
                    key: None,
                    message: format!("sweep: {}", f.error),
                }
            })?;
            Scenario::from_toml(&text, &path.display().to_string(), &[])
        } else {
            match presets::find(what) {
                Some(p) => p.load(),
                None => Err(tdadp::error::ConfigError::Parse {
                    key: None,
                    message: format!(
                        "sweep: no file or preset called `{}`",
                        tdadp::config::truncated(what)
                    ),
                }),
            }
        }
    }
}

/// `tdadp scenario upgrade FILE`: rewrites a version-1 scenario for the current format, keeping
/// the original beside it as `FILE.v1` (comments are not carried over; the values are).
pub fn upgrade(file: &Path) -> Result<u8, Failure> {
    let text = read_text(file, MAX_SCENARIO_BYTES)?;
    let origin = file.display().to_string();
    let table = tdadp::config::parse_table(&text, &origin).map_err(Failure::input)?;
    let upgraded = tdadp::scenario::upgrade(table).map_err(Failure::input)?;
    // The result must be a valid scenario of the current version before anything is written.
    let scenario = Scenario::from_table(upgraded.clone()).map_err(Failure::input)?;
    let backup = file.with_extension(
        file.extension()
            .map_or("v1".to_string(), |e| format!("{}.v1", e.to_string_lossy())),
    );
    // Whatever is at the backup's name — a file, a link, a dangling link — stays untouched.
    if std::fs::symlink_metadata(&backup).is_ok() {
        return Err(Failure::input(anyhow!(
            "{} exists: move it away before upgrading {} again",
            backup.display(),
            file.display()
        )));
    }
    let out = format!(
        "# Upgraded from version 1 by tdadp {} (the original is {}).\n{}",
        env!("CARGO_PKG_VERSION"),
        backup.display(),
        toml::to_string(&upgraded).map_err(Failure::other)?
    );
    // The backup holds exactly the text that was read, in a file created exclusively
    // (`O_EXCL`: a link planted meanwhile is not followed).
    tdadp_output::folder::write_new(&backup, text.as_bytes()).map_err(Failure::other)?;
    tdadp_output::folder::write_atomic(file, out.as_bytes()).map_err(Failure::other)?;
    say!(
        "upgraded {} ({}, version {}); the original is {}",
        file.display(),
        scenario.name,
        tdadp::scenario::SCHEMA_VERSION,
        backup.display()
    );
    Ok(0)
}
