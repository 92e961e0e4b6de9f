//! Built-in scenarios. The base presets are TOML files shipped in the crate's `presets/` folder
//! and compiled into the binary; the robustness presets derive from `paper` by a few
//! documented overrides, and each has a `-servo` variant: the same overrides on `paper-servo`
//! (the ADP servo tracker, docs/servo.md).

use super::{CheckedScenario, Scenario};
use crate::config::parse_override_value;
use crate::error::ConfigError;

mod catalogue;
#[cfg(test)]
mod tests;

pub use catalogue::PRESETS;

/// Where a preset's TOML comes from.
#[derive(Debug, Clone, Copy)]
pub enum Source {
    /// A shipped TOML file.
    File(&'static str),
    /// Another preset with `key = value` overrides (values in TOML syntax).
    Derived {
        /// The preset it starts from.
        base: &'static str,
        /// The keys it changes.
        overrides: &'static [(&'static str, &'static str)],
    },
    /// The overrides of the robustness preset `of` (its name replaced by this preset's) on
    /// `paper-servo`: the same plant, delays, sensor and reference under the ADP servo.
    Servo {
        /// The robustness preset whose overrides it takes.
        of: &'static str,
    },
    /// The same as [`Source::Servo`] with the physical lug phase (`plant.soil.lug_phase =
    /// "wheel"`, the integrated rolling angle) instead of the paper's clock kT.
    ServoWheel {
        /// The robustness preset whose overrides it takes.
        of: &'static str,
    },
}

/// What the `-servo-wheel` presets change on `paper-servo` besides their robustness
/// preset's overrides.
const WHEEL: &[(&str, &str)] = &[("plant.soil.lug_phase", "\"wheel\"")];

/// A built-in scenario.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// Name (`tdadp run NAME`).
    pub name: &'static str,
    /// One-line summary.
    pub summary: &'static str,
    /// Its TOML.
    pub source: Source,
}

/// The field presets (the `wmr-terra` truth plant under the seed's nominal model).
pub const FIELD: &[&str] = &[
    "field-sand",
    "field-lunar",
    "field-slope",
    "field-soil-change",
];

/// The names of the robustness presets (derived from `paper`).
pub const ROBUSTNESS: &[&str] = &[
    "paper-mismatch",
    "paper-fast-delays",
    "paper-hill",
    "paper-soil-change",
    "paper-2x-delays",
    "paper-3x-delays",
    "paper-model-error",
    "paper-delay-over",
    "paper-delay-under",
    "paper-noise",
];

/// The base of the `-servo` variants.
pub const SERVO_BASE: &str = "paper-servo";

/// The `-servo` variant of the robustness preset (or `paper`) called `name`.
pub fn servo_variant(name: &str) -> Option<&'static Preset> {
    if name == "paper" {
        return find(SERVO_BASE);
    }
    PRESETS
        .iter()
        .find(|p| matches!(p.source, Source::Servo { of } if of == name))
}

/// The `-servo-wheel` variant (the servo under the physical lug phase) of the robustness
/// preset (or `paper`) called `name`.
pub fn servo_wheel_variant(name: &str) -> Option<&'static Preset> {
    PRESETS
        .iter()
        .find(|p| matches!(p.source, Source::ServoWheel { of } if of == name))
}

/// The preset called `name`.
pub fn find(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

impl Preset {
    /// The overrides of a derived preset, parsed.
    fn overrides(&self) -> Vec<(String, toml::Value)> {
        let mut out = parse_overrides(self.override_text());
        if let Source::Servo { .. } | Source::ServoWheel { .. } = self.source {
            out.retain(|(k, _)| k != "name");
            out.insert(
                0,
                (
                    "name".to_string(),
                    toml::Value::String(self.name.to_string()),
                ),
            );
        }
        if let Source::ServoWheel { .. } = self.source {
            out.extend(parse_overrides(WHEEL));
        }
        out
    }

    /// The overrides as written (a servo variant's: those of the preset it follows).
    fn override_text(&self) -> &'static [(&'static str, &'static str)] {
        match self.source {
            Source::File(_) => &[],
            Source::Derived { overrides, .. } => overrides,
            Source::Servo { of } | Source::ServoWheel { of } => find(of)
                .expect("a servo variant follows a built-in preset")
                .override_text(),
        }
    }

    /// The preset a derived preset starts from.
    fn base(&self) -> Option<&'static str> {
        match self.source {
            Source::File(_) => None,
            Source::Derived { base, .. } => Some(base),
            Source::Servo { .. } | Source::ServoWheel { .. } => Some(SERVO_BASE),
        }
    }

    /// The preset as TOML a user can copy, edit and run (`tdadp scenario show NAME`): the
    /// shipped file, or for a derived preset the resolved scenario with a header naming its
    /// base and overrides.
    pub fn text(&self) -> String {
        match self.source {
            Source::File(t) => t.to_string(),
            Source::Derived { .. } | Source::Servo { .. } | Source::ServoWheel { .. } => {
                let base = self.base().unwrap_or_default();
                let mut head = match self.source {
                    Source::Servo { of } => format!(
                        "# {}: the `{base}` preset with the overrides of `{of}`\n",
                        self.name
                    ),
                    Source::ServoWheel { of } => format!(
                        "# {}: the `{base}` preset with the overrides of `{of}` and\n",
                        self.name
                    ),
                    _ => format!("# {}: the `{base}` preset with\n", self.name),
                };
                let wheel = match self.source {
                    Source::ServoWheel { .. } => WHEEL,
                    _ => &[],
                };
                for (k, v) in self.override_text().iter().chain(wheel) {
                    head.push_str(&format!("#   {k} = {v}\n"));
                }
                let s = self.load().expect("built-in presets parse");
                head + &s.to_toml()
            }
        }
    }

    /// Parses the preset, applying `extra` overrides after its own.
    pub fn load_with(&self, extra: &[(String, toml::Value)]) -> Result<Scenario, ConfigError> {
        let (text, mut overrides) = match (self.source, self.base()) {
            (Source::File(t), _) => (t, Vec::new()),
            (_, base) => (
                base.and_then(find)
                    .and_then(|b| match b.source {
                        Source::File(t) => Some(t),
                        _ => None,
                    })
                    .expect("a derived preset's base is a shipped file"),
                self.overrides(),
            ),
        };
        overrides.extend_from_slice(extra);
        Scenario::from_toml(text, self.name, &overrides)
    }

    /// Parses the preset.
    pub fn load(&self) -> Result<Scenario, ConfigError> {
        self.load_with(&[])
    }

    /// The preset with `overrides` given as text, dotted keys and TOML values as `--set` takes
    /// them, parsed and checked: ready to [`CheckedScenario::build`].
    ///
    /// ```
    /// let paper = tdadp::scenario::presets::find("paper").unwrap();
    /// let checked = paper.checked_with(&[("steps", "100")]).unwrap();
    /// assert_eq!(checked.scenario().steps, 100);
    /// ```
    pub fn checked_with(&self, overrides: &[(&str, &str)]) -> Result<CheckedScenario, ConfigError> {
        self.load_with(&parse_overrides(overrides))?.check()
    }
}

/// `(key, value)` pairs with the values in TOML syntax, parsed as `--set` parses them.
fn parse_overrides(overrides: &[(&str, &str)]) -> Vec<(String, toml::Value)> {
    overrides
        .iter()
        .map(|(k, v)| (k.to_string(), parse_override_value(v)))
        .collect()
}

/// Parses the preset called `name`.
pub fn load(name: &str) -> Result<Scenario, ConfigError> {
    let preset = find(name).ok_or_else(|| {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        ConfigError::invalid(
            "scenario",
            name,
            format!("a file or a built-in preset: {}", names.join(", ")),
        )
    })?;
    preset.load()
}
