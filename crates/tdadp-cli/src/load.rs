//! Finding a scenario: a file path or a built-in preset name, plus `--set` and `--seed`.

use crate::Failure;
use anyhow::anyhow;
use tdadp::scenario::{CheckedScenario, Scenario, parse_override_value, presets};

/// The error for an unknown preset name.
pub fn unknown_preset(name: &str) -> anyhow::Error {
    let names: Vec<&str> = presets::PRESETS.iter().map(|p| p.name).collect();
    anyhow!(
        "no scenario file or built-in preset called `{name}` (presets: {})",
        names.join(", ")
    )
}

/// Parses `KEY=VALUE` overrides.
pub fn overrides(set: &[String], seed: Option<u64>) -> Result<Vec<(String, toml::Value)>, Failure> {
    let mut out = Vec::new();
    for item in set {
        let (key, value) = item.split_once('=').ok_or_else(|| {
            Failure::input(anyhow!(
                "--set `{item}`: expected KEY=VALUE, e.g. plant.mass_kg=30"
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

/// A checked scenario with the learned weights it starts from, if it names any.
pub struct Loaded {
    /// The scenario.
    pub checked: CheckedScenario,
    /// The content of `controller.initial_weights`.
    pub weights: Option<tdadp::control::Weights>,
}

impl Loaded {
    /// Builds the simulation (bad weights are bad input).
    pub fn build(&self, record: bool) -> Result<tdadp::sim::Simulation, Failure> {
        self.checked
            .build_with_weights(record, self.weights.as_ref())
            .map_err(Failure::input)
    }
}

/// Loads, overrides and checks a scenario, and reads the weights file it names (relative to
/// the scenario file's folder). Every problem is bad input (exit code 2).
pub fn load(what: &str, set: &[String], seed: Option<u64>) -> Result<Loaded, Failure> {
    let checked = load_checked(what, set, seed)?;
    let weights = match checked.scenario().controller.initial_weights() {
        Some(file) => {
            let base = std::path::Path::new(what)
                .parent()
                .filter(|_| std::path::Path::new(what).is_file());
            let path = base.map_or_else(|| std::path::PathBuf::from(file), |b| b.join(file));
            let text = std::fs::read_to_string(&path).map_err(|e| {
                Failure::input(anyhow!(
                    "`controller.initial_weights`: cannot read {}: {e}",
                    path.display()
                ))
            })?;
            let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
                Failure::input(anyhow!(
                    "`controller.initial_weights`: {} is not JSON: {e}",
                    path.display()
                ))
            })?;
            let weights = tdadp::control::Weights::from_json(&value).map_err(|e| {
                Failure::input(anyhow!(
                    "`controller.initial_weights`: {} is not a weights file: {e}",
                    path.display()
                ))
            })?;
            Some(weights)
        }
        None => None,
    };
    Ok(Loaded { checked, weights })
}

/// Loads, overrides and checks a scenario.
pub fn load_checked(
    what: &str,
    set: &[String],
    seed: Option<u64>,
) -> Result<CheckedScenario, Failure> {
    let overrides = overrides(set, seed)?;
    let path = std::path::Path::new(what);
    let scenario = if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Failure::input(anyhow!("cannot read {what}: {e}")))?;
        Scenario::from_toml(&text, what, &overrides)
    } else if let Some(p) = presets::find(what) {
        p.load_with(&overrides)
    } else if what.ends_with(".toml") || what.contains(std::path::MAIN_SEPARATOR) {
        return Err(Failure::input(anyhow!("cannot read {what}: no such file")));
    } else {
        return Err(Failure::input(unknown_preset(what)));
    };
    scenario.and_then(Scenario::check).map_err(Failure::input)
}

/// `tdadp scenario upgrade FILE`: rewrites a version-1 scenario for the current format, keeping
/// the original beside it as `FILE.v1` (comments are not carried over; the values are).
pub fn upgrade(file: &std::path::Path) -> Result<u8, Failure> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| Failure::input(anyhow!("cannot read {}: {e}", file.display())))?;
    let origin = file.display().to_string();
    let table = tdadp::config::parse_table(&text, &origin).map_err(Failure::input)?;
    let upgraded = tdadp::scenario::upgrade(table).map_err(Failure::input)?;
    // The result must be a valid scenario of the current version before anything is written.
    let scenario = Scenario::from_table(upgraded.clone()).map_err(Failure::input)?;
    let backup = file.with_extension(
        file.extension()
            .map_or("v1".to_string(), |e| format!("{}.v1", e.to_string_lossy())),
    );
    if backup.exists() {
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
    let tmp = file.with_extension("upgrade.tmp");
    std::fs::write(&tmp, out).map_err(Failure::other)?;
    std::fs::copy(file, &backup).map_err(Failure::other)?;
    std::fs::rename(&tmp, file).map_err(Failure::other)?;
    say!(
        "upgraded {} ({}, version {}); the original is {}",
        file.display(),
        scenario.name,
        tdadp::scenario::SCHEMA_VERSION,
        backup.display()
    );
    Ok(0)
}
