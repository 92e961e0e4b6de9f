//! Built-in scenarios. The base presets are TOML files shipped in the crate's `presets/` folder
//! and compiled into the binary; the robustness presets derive from `paper` by a few
//! documented overrides, and each has a `-servo` variant: the same overrides on `paper-servo`
//! (the ADP servo tracker, docs/servo.md).

use super::{CheckedScenario, Scenario};
use crate::config::parse_override_value;
use crate::error::ConfigError;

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

/// `paper`'s delay declaration, for the presets whose true delays leave it.
const PAPER_DECLARED: &str = "{ state_min = 16, state_max = 20, input_min = 10, input_max = 14, profile = { kind = \"random-walk\", hold_steps = 500 } }";

/// All built-in scenarios; the first is the default of `tdadp run`.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        summary: "Section V with the ADP tracker (practical profile): WMR on sand, v_d = 1.2, ω_d = 1.2 cos(kT), delays 18/12 estimated",
        source: Source::File(include_str!("../../presets/paper.toml")),
    },
    Preset {
        name: "paper-literal",
        summary: "Section V as printed: the ADP tracker with the paper's numbers, no fixes, no actuator limit",
        source: Source::File(include_str!("../../presets/paper-literal.toml")),
    },
    Preset {
        name: "paper-pid",
        summary: "The paper scenario under the PID baseline with nominal-model feedforward",
        source: Source::File(include_str!("../../presets/paper-pid.toml")),
    },
    Preset {
        name: "paper-mismatch",
        summary: "paper, true delays above the estimates: T1 = 20, T2 = 13 samples (estimates 18, 12)",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-mismatch\""),
                ("plant.delay.profile", "\"constant\""),
                ("plant.delay.state_min", "20"),
                ("plant.delay.state_max", "20"),
                ("plant.delay.input_min", "13"),
                ("plant.delay.input_max", "13"),
                // The designer was told paper's bounds: the baselines are tuned for those,
                // not for the true constant delays.
                ("tuning.declared_delay", PAPER_DECLARED),
            ],
        },
    },
    Preset {
        name: "paper-fast-delays",
        summary: "paper, the uncertain delay parts jumping inside their bounds every 5 samples",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-fast-delays\""),
                ("plant.delay.profile", "\"jump\""),
                ("plant.delay.profile.hold_steps", "5"),
            ],
        },
    },
    Preset {
        name: "paper-hill",
        summary: "paper on a hill: slope 10° · sin(2π t / 10 s)",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-hill\""),
                ("plant.slope.kind", "\"sine\""),
                ("plant.slope.amplitude_deg", "10.0"),
                ("plant.slope.period_s", "10.0"),
            ],
        },
    },
    Preset {
        name: "paper-soil-change",
        summary: "paper run for 100 s with the soil changing inside the tail, at t = 80 s: k_RC 0.064 → 0.2",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-soil-change\""),
                // The tail is the last 25 % (75–100 s): the change lands 5 s into it, so the
                // tail holds the transient and 20 s of the new soil, not only its aftermath.
                ("steps", "100000"),
                ("plant.soil.change.time_s", "80.0"),
                ("plant.soil.change.k_rc", "0.2"),
            ],
        },
    },
    Preset {
        name: "paper-2x-delays",
        summary: "paper with every delay doubled: true T1 ∈ [32, 40], T2 ∈ [20, 28], estimates 36, 24",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-2x-delays\""),
                ("plant.delay.state_nominal", "30"),
                ("plant.delay.state_min", "32"),
                ("plant.delay.state_max", "40"),
                ("plant.delay.input_nominal", "20"),
                ("plant.delay.input_min", "20"),
                ("plant.delay.input_max", "28"),
                ("controller.state_delay_estimate", "36"),
                ("controller.input_delay_estimate", "24"),
            ],
        },
    },
    Preset {
        name: "paper-3x-delays",
        summary: "paper with every delay tripled: true T1 ∈ [48, 60], T2 ∈ [30, 42], estimates 54, 36",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-3x-delays\""),
                ("plant.delay.state_nominal", "45"),
                ("plant.delay.state_min", "48"),
                ("plant.delay.state_max", "60"),
                ("plant.delay.input_nominal", "30"),
                ("plant.delay.input_min", "30"),
                ("plant.delay.input_max", "42"),
                ("controller.state_delay_estimate", "54"),
                ("controller.input_delay_estimate", "36"),
            ],
        },
    },
    Preset {
        name: "paper-model-error",
        summary: "paper with a wrong model: true mass and inertia +30 %, k_RC ×3, viscous losses ×2 (the controller's model unchanged)",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-model-error\""),
                ("plant.mass_kg", "34.32"),
                ("plant.inertia_kg_m2", "1.3"),
                ("plant.soil.k_rc", "0.192"),
                ("plant.viscous_v_n_s_m", "1.0"),
                ("plant.viscous_omega_n_m_s", "0.1"),
            ],
        },
    },
    Preset {
        name: "paper-delay-over",
        summary: "paper, true delays 4 samples above the estimates, outside the bounds the estimates were made for: T1 = 22, T2 = 16 (estimates 18, 12)",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-delay-over\""),
                ("plant.delay.profile", "\"constant\""),
                ("plant.delay.state_min", "22"),
                ("plant.delay.state_max", "22"),
                ("plant.delay.input_min", "16"),
                ("plant.delay.input_max", "16"),
                ("tuning.declared_delay", PAPER_DECLARED),
            ],
        },
    },
    Preset {
        name: "paper-delay-under",
        summary: "paper, true delays 4 samples below the estimates, outside the bounds the estimates were made for: T1 = 14, T2 = 8 (estimates 18, 12)",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-delay-under\""),
                ("plant.delay.profile", "\"constant\""),
                ("plant.delay.state_nominal", "14"),
                ("plant.delay.state_min", "14"),
                ("plant.delay.state_max", "14"),
                ("plant.delay.input_nominal", "8"),
                ("plant.delay.input_min", "8"),
                ("plant.delay.input_max", "8"),
                ("tuning.declared_delay", PAPER_DECLARED),
            ],
        },
    },
    Preset {
        name: "paper-noise",
        summary: "paper with white measurement noise on v and ω (σ = 1e-3 m/s, 1e-3 rad/s, seeded) in what the controller sees",
        source: Source::Derived {
            base: "paper",
            overrides: &[
                ("name", "\"paper-noise\""),
                ("sensor.noise_std", "[1e-3, 1e-3]"),
            ],
        },
    },
    Preset {
        name: "paper-servo",
        summary: "paper under the ADP servo tracker (docs/servo.md): the four networks on the delay-compensated, integral-augmented error, the lug ripple learned on the measured wheel angle",
        source: Source::File(include_str!("../../presets/paper-servo.toml")),
    },
    Preset {
        name: "paper-mismatch-servo",
        summary: "paper-mismatch under the ADP servo: true T1 = 20, T2 = 13 samples (estimates 18, 12)",
        source: Source::Servo {
            of: "paper-mismatch",
        },
    },
    Preset {
        name: "paper-fast-delays-servo",
        summary: "paper-fast-delays under the ADP servo: the uncertain delay parts jumping every 5 samples",
        source: Source::Servo {
            of: "paper-fast-delays",
        },
    },
    Preset {
        name: "paper-hill-servo",
        summary: "paper-hill under the ADP servo: slope 10° · sin(2π t / 10 s)",
        source: Source::Servo { of: "paper-hill" },
    },
    Preset {
        name: "paper-soil-change-servo",
        summary: "paper-soil-change under the ADP servo: 100 s, k_RC 0.064 → 0.2 at t = 80 s (inside the tail)",
        source: Source::Servo {
            of: "paper-soil-change",
        },
    },
    Preset {
        name: "paper-2x-delays-servo",
        summary: "paper-2x-delays under the ADP servo: true T1 ∈ [32, 40], T2 ∈ [20, 28], estimates 36, 24",
        source: Source::Servo {
            of: "paper-2x-delays",
        },
    },
    Preset {
        name: "paper-3x-delays-servo",
        summary: "paper-3x-delays under the ADP servo: true T1 ∈ [48, 60], T2 ∈ [30, 42], estimates 54, 36",
        source: Source::Servo {
            of: "paper-3x-delays",
        },
    },
    Preset {
        name: "paper-model-error-servo",
        summary: "paper-model-error under the ADP servo: true m, I +30 %, k_RC ×3, viscous ×2, the servo's model unchanged",
        source: Source::Servo {
            of: "paper-model-error",
        },
    },
    Preset {
        name: "paper-delay-over-servo",
        summary: "paper-delay-over under the ADP servo: true T1 = 22, T2 = 16 (estimates 18, 12)",
        source: Source::Servo {
            of: "paper-delay-over",
        },
    },
    Preset {
        name: "paper-delay-under-servo",
        summary: "paper-delay-under under the ADP servo: true T1 = 14, T2 = 8 (estimates 18, 12)",
        source: Source::Servo {
            of: "paper-delay-under",
        },
    },
    Preset {
        name: "paper-noise-servo",
        summary: "paper-noise under the ADP servo: white measurement noise σ = 1e-3 on v and ω",
        source: Source::Servo { of: "paper-noise" },
    },
    Preset {
        name: "paper-servo-wheel",
        summary: "paper-servo with the physical lug phase (lug_phase = \"wheel\": the integrated rolling angle, not the clock kT): the headline",
        source: Source::ServoWheel { of: "paper" },
    },
    Preset {
        name: "paper-servo-wheel-harmonics",
        summary: "paper-servo-wheel with a non-sinusoidal lug ripple: 2nd and 3rd harmonics at 0.3 and 0.15 of the first, which the servo's ripple model does not have",
        source: Source::Derived {
            base: "paper-servo",
            overrides: &[
                ("name", "\"paper-servo-wheel-harmonics\""),
                ("plant.soil.lug_phase", "\"wheel\""),
                // A lug bites fast and releases slowly: between a sawtooth's 1/n (0.5, 0.33)
                // and a smooth pulse's 1/n² (0.25, 0.11); docs/model.md §3.
                ("plant.soil.lug_harmonics", "[0.3, 0.15]"),
            ],
        },
    },
    Preset {
        name: "paper-mismatch-servo-wheel",
        summary: "paper-mismatch-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-mismatch",
        },
    },
    Preset {
        name: "paper-fast-delays-servo-wheel",
        summary: "paper-fast-delays-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-fast-delays",
        },
    },
    Preset {
        name: "paper-hill-servo-wheel",
        summary: "paper-hill-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel { of: "paper-hill" },
    },
    Preset {
        name: "paper-soil-change-servo-wheel",
        summary: "paper-soil-change-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-soil-change",
        },
    },
    Preset {
        name: "paper-2x-delays-servo-wheel",
        summary: "paper-2x-delays-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-2x-delays",
        },
    },
    Preset {
        name: "paper-3x-delays-servo-wheel",
        summary: "paper-3x-delays-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-3x-delays",
        },
    },
    Preset {
        name: "paper-model-error-servo-wheel",
        summary: "paper-model-error-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-model-error",
        },
    },
    Preset {
        name: "paper-delay-over-servo-wheel",
        summary: "paper-delay-over-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-delay-over",
        },
    },
    Preset {
        name: "paper-delay-under-servo-wheel",
        summary: "paper-delay-under-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel {
            of: "paper-delay-under",
        },
    },
    Preset {
        name: "paper-noise-servo-wheel",
        summary: "paper-noise-servo with the physical lug phase (lug_phase = \"wheel\")",
        source: Source::ServoWheel { of: "paper-noise" },
    },
    Preset {
        name: "open-loop",
        summary: "Model validation: the WMR under a torque schedule, no feedback",
        source: Source::File(include_str!("../../presets/open-loop.toml")),
    },
    Preset {
        name: "figure-eight",
        summary: "The WMR on sand following a closed figure-eight path under the PID baseline",
        source: Source::File(include_str!("../../presets/figure-eight.toml")),
    },
    Preset {
        name: "field-sand",
        summary: "The field plant wmr-terra (wheel spin on Wong–Reece terramechanics) on a Toyoura-like sand, the seed's two-state model as every controller's nominal model",
        source: Source::File(include_str!("../../presets/field-sand.toml")),
    },
    Preset {
        name: "field-lunar",
        summary: "field-sand on the Moon: lunar soil, g = 1.62 m/s² (the controllers' nominal model keeps the seed's sand and 9.81)",
        source: Source::Derived {
            base: "field-sand",
            overrides: &[
                ("name", "\"field-lunar\""),
                ("plant.gravity_m_s2", "1.62"),
                ("plant.soil", "{ preset = \"lunar\" }"),
            ],
        },
    },
    Preset {
        name: "field-slope",
        summary: "field-sand up a constant 10° slope (not in the controllers' nominal model)",
        source: Source::Derived {
            base: "field-sand",
            overrides: &[
                ("name", "\"field-slope\""),
                ("plant.slope", "{ kind = \"constant\", angle_deg = 10.0 }"),
            ],
        },
    },
    Preset {
        name: "field-soil-change",
        summary: "field-sand with the soil changing inside the tail window: Toyoura-like sand → dry sand at t = 17 s",
        source: Source::Derived {
            base: "field-sand",
            overrides: &[
                ("name", "\"field-soil-change\""),
                (
                    "plant.soil_change",
                    "{ time_s = 17.0, soil = { preset = \"dry-sand\" } }",
                ),
            ],
        },
    },
    Preset {
        name: "lq-check",
        summary: "ADP core sanity case: the Section III learners find the LQR of a double integrator online",
        source: Source::File(include_str!("../../presets/lq-check.toml")),
    },
];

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
            let shown = Scenario::from_toml(&p.text(), "shown", &[])
                .unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_eq!(
                s, shown,
                "{}: `scenario show` must print this scenario",
                p.name
            );
            s.check().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        }
    }

    #[test]
    fn every_servo_preset_has_a_wheel_variant_that_changes_only_the_lug_phase() {
        for name in std::iter::once(&"paper").chain(ROBUSTNESS) {
            let servo = servo_variant(name).unwrap().load().unwrap();
            let p = servo_wheel_variant(name)
                .unwrap_or_else(|| panic!("no servo-wheel variant of {name}"));
            assert_eq!(p.name, format!("{}-wheel", servo.name));
            let mut wheel = p.load().unwrap();
            assert_eq!(wheel.name, p.name);
            let soil = |s: &Scenario| s.plant.to_table()["soil"]["lug_phase"].clone();
            assert_eq!(soil(&servo).as_str(), Some("paper"), "{name}");
            assert_eq!(soil(&wheel).as_str(), Some("wheel"), "{name}");
            // Put the paper phase back (and the name): nothing else may differ.
            wheel = p
                .load_with(&[
                    ("name".into(), toml::Value::String(servo.name.clone())),
                    (
                        "plant.soil.lug_phase".into(),
                        toml::Value::String("paper".into()),
                    ),
                ])
                .unwrap();
            assert_eq!(wheel, servo, "{name}");
        }
    }

    #[test]
    fn the_harmonics_preset_is_paper_servo_wheel_with_two_harmonics() {
        let wheel = load("paper-servo-wheel").unwrap();
        let harmonics = load("paper-servo-wheel-harmonics").unwrap();
        assert_eq!(
            harmonics.plant.to_table()["soil"]["lug_harmonics"],
            toml::Value::try_from([0.3, 0.15]).unwrap()
        );
        let back = find("paper-servo-wheel-harmonics")
            .unwrap()
            .load_with(&[
                ("name".into(), toml::Value::String(wheel.name.clone())),
                (
                    "plant.soil.lug_harmonics".into(),
                    toml::Value::Array(vec![]),
                ),
            ])
            .unwrap();
        assert_eq!(back, wheel);
    }

    #[test]
    fn no_preset_without_harmonics_prints_the_key() {
        // Tuning fingerprints hash the resolved scenario: an empty list must leave it as it was.
        for p in PRESETS
            .iter()
            .filter(|p| p.name != "paper-servo-wheel-harmonics")
        {
            let text = load(p.name).unwrap().to_toml();
            assert!(!text.contains("lug_harmonics"), "{}", p.name);
        }
    }

    #[test]
    fn the_soil_changes_inside_the_tail_of_the_soil_change_presets() {
        for name in [
            "paper-soil-change",
            "paper-soil-change-servo",
            "paper-soil-change-servo-wheel",
        ] {
            let s = load(name).unwrap();
            let soil = s.plant.to_table()["soil"].clone();
            let change = soil["change"]["time_s"].as_float().unwrap();
            let length = s.steps as f64 * s.dt_s;
            // The tail of the run metrics (the last 25 %), as the metrics compute it.
            let tail_start = crate::metrics::tail_start(s.steps) as f64 * s.dt_s;
            assert!(
                change > tail_start && change < length,
                "{name}: the change at {change} s is outside the tail [{tail_start}, {length}] s"
            );
        }
    }

    #[test]
    fn every_robustness_preset_has_a_servo_variant_with_the_same_plant_and_delays() {
        let servo = load(SERVO_BASE).unwrap();
        for name in ROBUSTNESS {
            let p = servo_variant(name).unwrap_or_else(|| panic!("no servo variant of {name}"));
            assert_eq!(p.name, format!("{name}-servo"));
            let (of, with) = (load(name).unwrap(), p.load().unwrap());
            assert_eq!(with.controller.kind(), "adp-servo", "{name}");
            // Everything but the controller and the name is the robustness preset's.
            assert_eq!(of.plant.to_table(), with.plant.to_table(), "{name}");
            assert_eq!(of.delay, with.delay, "{name}");
            assert_eq!(of.tuning, with.tuning, "{name}");
            assert_eq!(of.sensor, with.sensor, "{name}");
            assert_eq!((of.steps, of.seed), (with.steps, with.seed), "{name}");
            // And the servo is paper-servo's, but for the delay estimates of 2× and 3×.
            let t = with.controller.to_table();
            for (k, v) in servo.controller.to_table() {
                if !k.ends_with("delay_estimate") {
                    assert_eq!(t.get(&k), Some(&v), "{name}: controller.{k}");
                }
            }
        }
    }
}
