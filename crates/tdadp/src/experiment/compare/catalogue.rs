//! The variants a comparison runs: the ADP tracker's ablations (for a scenario whose
//! controller is the tracker), the ADP servo learning and frozen, the tuned baselines and the
//! feedforward alone (for a `wmr` plant), and the variants that do not apply, with the reason.

use super::{Skipped, Variant, VariantSource};
use crate::control::adp_tracker::{
    CriticLawConfig, CriticStart, InitialPolicy, LeastSquaresCritic, TrackerConfig,
};
use crate::control::disturbance::ObserverConfig;
use crate::control::pid::PidConfig;
use crate::control::servo::ServoConfig;
use crate::control::{ControllerSettings, ModelKnowledge};
use crate::experiment::tuning::Family;
use crate::scenario::Scenario;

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

/// A variant of the figure family `family` whose controller has the settings `settings`.
fn variant(
    name: &str,
    family: &str,
    learning: &str,
    settings: Box<dyn ControllerSettings>,
) -> Variant {
    Variant {
        name: name.into(),
        family: family.into(),
        learning: learning.into(),
        knowledge: ModelKnowledge::Nominal,
        source: VariantSource::Settings(settings),
    }
}

/// The ADP tracker's variants of the scenario's tracker `own` on `n` state channels.
fn tracker_variants(own: &TrackerConfig, n: usize) -> Vec<Variant> {
    let with = |change: &dyn Fn(&mut TrackerConfig)| {
        let mut t = own.clone();
        change(&mut t);
        Box::new(t)
    };
    let tracker = |name: &str, learning: &str, change: &dyn Fn(&mut TrackerConfig)| {
        variant(name, "adp", learning, with(change))
    };
    // One network's learning switched off.
    let off = |t: &mut TrackerConfig, net: &str| match net {
        "critic" => t.learn_critic = false,
        "action" => t.learn_action = false,
        "resistance" => t.learn_resistance = false,
        _ => t.learn_identifier = false,
    };
    let mut out = vec![
        tracker("adp", "all", &|_| {}),
        tracker("adp-ls", "all (least-squares critic)", &|t| {
            t.critic_law = CriticLawConfig::LeastSquares(LeastSquaresCritic {
                initial_covariance: 1e4,
                ..LeastSquaresCritic::default()
            });
            t.learning_period = 100;
            match &mut t.initial_policy {
                InitialPolicy::Paper(start) => start.critic = vec![0.0; n],
                InitialPolicy::Lqr(start) => start.critic = CriticStart::Constant(vec![0.0; n]),
            }
            t.actor_start_step = 5000;
        }),
        tracker("adp-frozen", "none", &|t| {
            for net in ["critic", "action", "resistance", "identifier"] {
                off(t, net);
            }
        }),
        tracker("adp-identifier-only", "identifier", &|t| {
            for net in ["critic", "action", "resistance"] {
                off(t, net);
            }
        }),
    ];
    for net in ["critic", "action", "resistance", "identifier"] {
        out.push(tracker(
            &format!("adp-no-{net}-learning"),
            "all but one",
            &|t| off(t, net),
        ));
    }
    out.push(tracker("adp-no-delay-comp", "all", &|t| {
        t.state_delay_estimate = 0;
        t.input_delay_estimate = 0;
        t.preview = false;
    }));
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
fn servo_variants(scenario: &Scenario) -> Vec<Variant> {
    let own = scenario.controller.as_any().downcast_ref::<ServoConfig>();
    let base = own.cloned().unwrap_or_else(|| {
        let declared = scenario.tuning.declared(&scenario.delay);
        ServoConfig {
            state_delay_estimate: (declared.state_min + declared.state_max) / 2,
            input_delay_estimate: (declared.input_min + declared.input_max) / 2,
            ..ServoConfig::default()
        }
    });
    let frozen = ServoConfig {
        learning: false,
        ..base.clone()
    };
    let observer = ServoConfig {
        learn_critic: false,
        learn_actor: false,
        ..base.clone()
    };
    vec![
        variant("adp-servo", SERVO_FAMILY, "all", Box::new(base)),
        variant(
            "adp-servo-observer",
            SERVO_FAMILY,
            "identifier and resistance (critic and actor frozen)",
            Box::new(observer),
        ),
        variant("adp-servo-frozen", SERVO_FAMILY, "none", Box::new(frozen)),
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
fn feedforward_only(preview: usize) -> Variant {
    let pid = PidConfig {
        kp: [0.0; 2],
        ki: [0.0; 2],
        preview_steps: preview,
        ..PidConfig::default()
    };
    variant("feedforward-only", "baseline", "–", Box::new(pid))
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
    if let Some(own) = scenario.controller.as_any().downcast_ref::<TrackerConfig>() {
        c.adp.extend(tracker_variants(own, n));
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
    if scenario.registry.controller(SERVO_FAMILY).is_some() {
        c.adp.extend(servo_variants(scenario));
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
    c.fixed.push(feedforward_only(estimate));
    c
}
