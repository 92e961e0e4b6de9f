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
    let weights = match &checked.scenario().controller {
        tdadp::scenario::ControllerConfig::AdpTracker(c) => match &c.initial_weights {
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
        },
        _ => None,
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
