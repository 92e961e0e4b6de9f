//! The table of built-in scenarios: each preset's name, summary and where its TOML comes from
//! (a shipped file, overrides of another preset, or a robustness preset's overrides on the servo).

use super::{Preset, Source};

/// `paper`'s delay declaration, for the presets whose true delays leave it.
const PAPER_DECLARED: &str = "{ state_min = 16, state_max = 20, input_min = 10, input_max = 14, profile = { kind = \"random-walk\", hold_steps = 500 } }";

/// All built-in scenarios; the first is the default of `tdadp run`.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        summary: "Section V with the ADP tracker (practical profile): WMR on sand, v_d = 1.2, ω_d = 1.2 cos(kT), delays 18/12 estimated",
        source: Source::File(include_str!("../../../presets/paper.toml")),
    },
    Preset {
        name: "paper-literal",
        summary: "Section V as printed: the ADP tracker with the paper's numbers, no fixes, no actuator limit",
        source: Source::File(include_str!("../../../presets/paper-literal.toml")),
    },
    Preset {
        name: "paper-pid",
        summary: "The paper scenario under the PID baseline with nominal-model feedforward",
        source: Source::File(include_str!("../../../presets/paper-pid.toml")),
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
        source: Source::File(include_str!("../../../presets/paper-servo.toml")),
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
        source: Source::File(include_str!("../../../presets/open-loop.toml")),
    },
    Preset {
        name: "figure-eight",
        summary: "The WMR on sand following a closed figure-eight path under the PID baseline",
        source: Source::File(include_str!("../../../presets/figure-eight.toml")),
    },
    Preset {
        name: "field-sand",
        summary: "The field plant wmr-terra (wheel spin on Wong–Reece terramechanics) on a Toyoura-like sand, the seed's two-state model as every controller's nominal model",
        source: Source::File(include_str!("../../../presets/field-sand.toml")),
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
        source: Source::File(include_str!("../../../presets/lq-check.toml")),
    },
];
