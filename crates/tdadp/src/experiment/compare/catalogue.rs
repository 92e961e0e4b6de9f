//! The variants a comparison runs: the ADP tracker's ablations (for a scenario whose
//! controller is the tracker), the ADP servo learning and frozen, the tuned baselines and the
//! feedforward alone (for a `wmr` plant), and the variants that do not apply, with the reason.

use super::{Skipped, Variant, VariantSource};
use crate::Real;
use crate::config::parse_override_value;
use crate::control::ModelKnowledge;
use crate::control::adp_tracker::TrackerConfig;
use crate::control::disturbance::ObserverConfig;
use crate::control::servo::ServoConfig;
use crate::experiment::tuning::Family;
use crate::scenario::Scenario;
use toml::Value;

/// The catalogue of a scenario: variants run as they are, baselines to tune, and the skipped.
pub(super) struct Catalogue {
    /// The ADP variants, run as they are.
    pub adp: Vec<Variant>,
    /// The baselines tuned by the protocol, by name.
    pub tuned: Vec<(String, Family)>,
    /// Untuned baselines (the feedforward alone), run after the tuned ones.
    pub fixed: Vec<Variant>,
    /// What does not apply.
    pub skipped: Vec<Skipped>,
}

fn v(text: &str) -> Value {
    parse_override_value(text)
}

/// `[c, c, …]` for n channels, as TOML.
fn per_channel(c: Real, n: usize) -> Value {
    Value::Array(vec![Value::Float(c); n])
}

fn overrides(name: &str, learning: &str, overrides: Vec<(String, Value)>) -> Variant {
    Variant {
        name: name.into(),
        family: "adp".into(),
        learning: learning.into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Overrides(overrides),
    }
}

/// The ADP tracker's variants (for a scenario whose controller is the tracker).
fn tracker_variants(n: usize) -> Vec<Variant> {
    let off = |k: &str| (format!("controller.learn_{k}"), v("false"));
    let mut out = vec![
        overrides("adp", "all", vec![]),
        overrides(
            "adp-ls",
            "all (least-squares critic)",
            vec![
                (
                    "controller.critic_law".into(),
                    v("{ kind = \"least-squares\", initial_covariance = 1e4 }"),
                ),
                ("controller.learning_period".into(), v("100")),
                (
                    "controller.initial_policy.critic".into(),
                    per_channel(0.0, n),
                ),
                ("controller.actor_start_step".into(), v("5000")),
            ],
        ),
        overrides(
            "adp-frozen",
            "none",
            vec![
                off("critic"),
                off("action"),
                off("resistance"),
                off("identifier"),
            ],
        ),
        overrides(
            "adp-identifier-only",
            "identifier",
            vec![off("critic"), off("action"), off("resistance")],
        ),
    ];
    for net in ["critic", "action", "resistance", "identifier"] {
        out.push(overrides(
            &format!("adp-no-{net}-learning"),
            "all but one",
            vec![off(net)],
        ));
    }
    out.push(overrides(
        "adp-no-delay-comp",
        "all",
        vec![
            ("controller.state_delay_estimate".into(), v("0")),
            ("controller.input_delay_estimate".into(), v("0")),
            ("controller.preview".into(), v("false")),
        ],
    ));
    out
}

/// The family of the ADP servo's variants in the figures.
pub(super) const SERVO_FAMILY: &str = "adp-servo";

/// The ADP servo's learning twins (for a `wmr` plant): `adp-servo`, everything learning;
/// `adp-servo-observer`, the critic and actor frozen (only the disturbance observer, its
/// identifier and resistance networks, learns); `adp-servo-frozen`, `learning = false` (its LQI
/// design and the nominal feedforward).
/// The scenario's own servo if its controller is one; otherwise the servo's defaults with the
/// delay estimates T̂1, T̂2 = the middles of the declared bounds (what the designer was told,
/// as for the baselines) and the scenario's `[controller.model]`.
fn servo_variants(scenario: &Scenario, model: Option<&toml::Table>) -> Vec<Variant> {
    let mut base = Vec::new();
    if scenario
        .controller
        .as_any()
        .downcast_ref::<ServoConfig>()
        .is_none()
    {
        let declared = scenario.tuning.declared(&scenario.delay);
        let mut t = toml::Table::new();
        t.insert("kind".into(), Value::String("adp-servo".into()));
        let mid = |lo: usize, hi: usize| Value::Integer(((lo + hi) / 2) as i64);
        t.insert(
            "state_delay_estimate".into(),
            mid(declared.state_min, declared.state_max),
        );
        t.insert(
            "input_delay_estimate".into(),
            mid(declared.input_min, declared.input_max),
        );
        if let Some(m) = model {
            t.insert("model".into(), Value::Table(m.clone()));
        }
        base.push(("controller".to_string(), Value::Table(t)));
    }
    let mut frozen = base.clone();
    frozen.push(("controller.learning".into(), v("false")));
    let mut observer = base.clone();
    observer.push(("controller.learn_critic".into(), v("false")));
    observer.push(("controller.learn_actor".into(), v("false")));
    let variant = |name: &str, learning: &str, overrides| Variant {
        name: name.into(),
        family: SERVO_FAMILY.into(),
        learning: learning.into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Overrides(overrides),
    };
    vec![
        variant("adp-servo", "all", base),
        variant(
            "adp-servo-observer",
            "identifier and resistance (critic and actor frozen)",
            observer,
        ),
        variant("adp-servo-frozen", "none", frozen),
    ]
}

/// The disturbance observer the `-dob` baselines hold: the scenario's servo's if its controller
/// is one, otherwise the servo's defaults, with the delay estimates at the middles of the
/// declared bounds (what the servo variants are told), so that every controller with an
/// observer has the same disturbance knowledge.
fn same_observer(scenario: &Scenario, declared: &crate::delay::DelayConfig) -> ObserverConfig {
    match scenario.controller.as_any().downcast_ref::<ServoConfig>() {
        Some(servo) => servo.observer_config(),
        None => ObserverConfig {
            state_delay_estimate: (declared.state_min + declared.state_max) / 2,
            input_delay_estimate: (declared.input_min + declared.input_max) / 2,
            ..ObserverConfig::default()
        },
    }
}

/// The feedforward alone: the PID with zero gains and the preview `preview`.
fn feedforward_only(preview: usize, model: Option<&toml::Table>) -> Variant {
    let mut t = toml::Table::new();
    t.insert("kind".into(), Value::String("pid".into()));
    t.insert("kp".into(), per_channel(0.0, 2));
    t.insert("ki".into(), per_channel(0.0, 2));
    t.insert("preview_steps".into(), Value::Integer(preview as i64));
    if let Some(m) = model {
        t.insert("model".into(), Value::Table(m.clone()));
    }
    Variant {
        name: "feedforward-only".into(),
        family: "baseline".into(),
        learning: "–".into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Overrides(vec![("controller".into(), Value::Table(t))]),
    }
}

/// The names of the ADP servo's variants (for a `wmr` plant), in catalogue order.
pub(super) const SERVO: [&str; 3] = ["adp-servo", "adp-servo-observer", "adp-servo-frozen"];

/// The names of the baselines of a `wmr` plant, in catalogue order.
pub(super) const BASELINES: [&str; 7] = [
    "pid",
    "pid-preview",
    "smith-pi",
    "lqi",
    "smith-pi-dob",
    "lqi-dob",
    "feedforward-only",
];

/// The catalogue for `scenario`; the `-dob` baselines with `observer_baselines` or when the
/// scenario's controller is the servo (its same-knowledge counterparts).
pub(super) fn catalogue(scenario: &Scenario, observer_baselines: bool) -> Catalogue {
    let (n, _) = scenario.plant.dims();
    let mut c = Catalogue {
        adp: Vec::new(),
        tuned: Vec::new(),
        fixed: Vec::new(),
        skipped: Vec::new(),
    };
    if scenario
        .controller
        .as_any()
        .downcast_ref::<TrackerConfig>()
        .is_some()
    {
        c.adp.extend(tracker_variants(n));
    } else {
        c.skipped.push(Skipped {
            name: "adp-*".into(),
            reason: format!(
                "the ADP variants vary the scenario's tracker, and its controller is `{}`",
                scenario.controller.kind()
            ),
        });
    }
    // `wmr-terra` (the field plant) declares the WMR's state, measurements and nominal model.
    if !matches!(scenario.plant.kind(), "wmr" | "wmr-terra") {
        for name in SERVO {
            c.skipped.push(Skipped {
                name: name.into(),
                reason: format!(
                    "needs a wmr plant (its nominal model and lug phases), and this one is `{}`",
                    scenario.plant.kind()
                ),
            });
        }
        for name in BASELINES {
            c.skipped.push(Skipped {
                name: name.into(),
                reason: format!(
                    "needs a wmr plant (its feedback acts in [v, ω] coordinates), and this one is `{}`",
                    scenario.plant.kind()
                ),
            });
        }
        return c;
    }
    let model = scenario.model.as_ref().map(|m| m.to_table());
    if scenario.registry.controller(SERVO_FAMILY).is_some() {
        c.adp.extend(servo_variants(scenario, model.as_ref()));
    } else {
        for name in SERVO {
            c.skipped.push(Skipped {
                name: name.into(),
                reason: "its controller kind `adp-servo` is not in the scenario's registry".into(),
            });
        }
    }
    // The baselines' delay estimate: the middle of the declared input-delay bounds (what the
    // designer was told), rounded down.
    let declared = scenario.tuning.declared(&scenario.delay);
    let estimate = (declared.input_min + declared.input_max) / 2;
    let observer = same_observer(scenario, &declared);
    let observer_baselines = observer_baselines
        || scenario
            .controller
            .as_any()
            .downcast_ref::<ServoConfig>()
            .is_some();
    let mut tuned = vec![
        ("pid".into(), Family::Pid { preview_steps: 0 }),
        (
            "pid-preview".into(),
            Family::Pid {
                preview_steps: estimate,
            },
        ),
        (
            "smith-pi".into(),
            Family::SmithPi {
                input_delay_estimate: estimate,
                observer: None,
            },
        ),
        (
            "lqi".into(),
            Family::Lqi {
                input_delay_estimate: estimate,
                observer: None,
            },
        ),
    ];
    if observer_baselines {
        tuned.push((
            "smith-pi-dob".into(),
            Family::SmithPi {
                input_delay_estimate: estimate,
                observer: Some(observer.clone()),
            },
        ));
        tuned.push((
            "lqi-dob".into(),
            Family::Lqi {
                input_delay_estimate: estimate,
                observer: Some(observer),
            },
        ));
    }
    // A registry without a baseline's kind (a custom registry) skips that baseline.
    for (name, family) in tuned {
        if scenario.registry.controller(family.kind()).is_some() {
            c.tuned.push((name, family));
        } else {
            c.skipped.push(Skipped {
                reason: format!(
                    "its controller kind `{}` is not in the scenario's registry",
                    family.kind()
                ),
                name,
            });
        }
    }
    c.fixed.push(feedforward_only(estimate, model.as_ref()));
    c
}
