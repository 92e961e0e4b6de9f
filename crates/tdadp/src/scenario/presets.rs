//! Built-in scenarios, shipped as TOML files in `scenarios/` and compiled into the binary.

use super::Scenario;
use crate::error::ConfigError;

/// A built-in scenario: its name, one-line summary and TOML text.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// Name (`tdadp run NAME`).
    pub name: &'static str,
    /// One-line summary.
    pub summary: &'static str,
    /// The TOML text, as printed by `tdadp scenario show NAME`.
    pub toml: &'static str,
}

/// All built-in scenarios; the first is the default of `tdadp run`.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        summary: "The seed paper's Section V: WMR on sand, delays 18/12 estimated, v_d = 1.2, ω_d = 1.2 cos(kT)",
        toml: include_str!("../../../../scenarios/paper.toml"),
    },
    Preset {
        name: "open-loop",
        summary: "Model validation: the WMR under a torque schedule, no feedback",
        toml: include_str!("../../../../scenarios/open-loop.toml"),
    },
    Preset {
        name: "figure-eight",
        summary: "The WMR on sand following a closed figure-eight path under the PID baseline",
        toml: include_str!("../../../../scenarios/figure-eight.toml"),
    },
    Preset {
        name: "lq-check",
        summary: "ADP core sanity case: the Section III learners find the LQR of a double integrator online",
        toml: include_str!("../../../../scenarios/lq-check.toml"),
    },
];

/// The preset called `name`.
pub fn find(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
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
    Scenario::from_toml(preset.toml, name, &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_checks_and_round_trips_through_its_printed_form() {
        for p in PRESETS {
            let s = load(p.name).unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_eq!(s.name, p.name, "a preset's name key must match its name");
            let printed = s.to_toml();
            let again = Scenario::from_toml(&printed, "printed", &[])
                .unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_eq!(
                s, again,
                "{}: the resolved TOML must parse back to the same scenario",
                p.name
            );
            s.check().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        }
    }
}
