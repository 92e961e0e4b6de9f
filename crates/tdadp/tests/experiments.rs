//! The experiments from Rust, without the command line: a plant kind and a controller kind
//! written here (outside the library, as a user would) are read from TOML through a
//! registry, checked, and go through run, compare and sweep like built-in ones; a 3-channel
//! linear plant goes through compare (the WMR-only variants listed as skipped, with the reason)
//! and sweep; and a controller given as a closure runs on a built-in scenario.

use serde::{Deserialize, Serialize};
use std::sync::Arc;
use tdadp::Real;
use tdadp::control::{
    Built, Controller, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Observation, Weights, read_settings,
};
use tdadp::error::{ConfigError, Warning};
use tdadp::experiment::compare::{CompareOptions, Variant, compare};
use tdadp::experiment::sweep::Sweep;
use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::plant::linear::{LinearModelConfig, LinearPlant};
use tdadp::plant::{ModelSettings, Plant, PlantKind, PlantSettings};
use tdadp::reference::ReferenceConfig;
use tdadp::scenario::{Registry, Scenario};
use tdadp::sim::{Observer, RunLayout, StepRecord};

/// A test plant: n integrators, x(k+1) = x(k) + T·gain·u(k − T2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Integrators {
    channels: usize,
    gain: Real,
}

impl PlantSettings for Integrators {
    fn kind(&self) -> &'static str {
        "integrators"
    }
    fn dims(&self) -> (usize, usize) {
        (self.channels, self.channels)
    }
    fn check(&self) -> Result<Vec<Warning>, ConfigError> {
        if self.channels == 0 || self.channels > 8 {
            return Err(ConfigError::invalid(
                "plant.channels",
                self.channels,
                "1 ..= 8",
            ));
        }
        Ok(Vec::new())
    }
    fn build(&self, dt_s: Real) -> Box<dyn Plant> {
        let n = self.channels;
        Box::new(LinearPlant {
            a: nalgebra::DMatrix::identity(n, n),
            b: nalgebra::DMatrix::identity(n, n) * (dt_s * self.gain),
            x0: nalgebra::DVector::zeros(n),
            dt_s,
        })
    }
    fn default_reference(&self) -> ReferenceConfig {
        ReferenceConfig::Zero(Default::default())
    }
    fn read_model(
        &self,
        _value: Option<toml::Value>,
        _path: &str,
    ) -> Result<Box<dyn ModelSettings>, ConfigError> {
        let n = self.channels;
        let eye = |s: Real| {
            (0..n)
                .map(|i| (0..n).map(|j| if i == j { s } else { 0.0 }).collect())
                .collect()
        };
        Ok(Box::new(LinearModelConfig {
            a: eye(1.0),
            b: eye(0.001 * self.gain),
        }))
    }
}

/// A test controller: τ_i = gain · (ξ_d,i − ξ_i).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProportionalSettings {
    gain: Real,
}

struct Proportional {
    gain: Real,
    desired: Vec<Real>,
}

impl Controller for Proportional {
    fn name(&self) -> &str {
        "proportional"
    }
    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
        obs.reference.desired(obs.step, &mut self.desired);
        for (i, u) in command.iter_mut().enumerate() {
            *u = self.gain * (self.desired[i] - obs.state[i]);
        }
    }
}

impl ControllerSettings for ProportionalSettings {
    fn kind(&self) -> &'static str {
        "proportional"
    }
    fn knowledge(&self) -> ModelKnowledge {
        ModelKnowledge::None
    }
    fn check(&self, _ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError> {
        if !(self.gain.is_finite() && self.gain >= 0.0) {
            return Err(ConfigError::invalid("controller.gain", self.gain, "≥ 0"));
        }
        Ok(Vec::new())
    }
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        _weights: Option<&Weights>,
    ) -> Result<Built, ConfigError> {
        Ok(Built::new(Box::new(Proportional {
            gain: self.gain,
            desired: vec![0.0; ctx.state_dim],
        })))
    }
}

fn registry() -> Arc<Registry> {
    Arc::new(
        Registry::builtin()
            .with_plant(PlantKind {
                name: "integrators",
                summary: "n integrators (a test plant)",
                read: tdadp::plant::read_settings::<Integrators>,
            })
            .with_controller(ControllerKind {
                name: "proportional",
                summary: "a proportional law (a test controller)",
                read: read_settings::<ProportionalSettings>,
            }),
    )
}

const CUSTOM: &str = r#"
schema = 2
name = "custom"
steps = 2000
dt_s = 0.001
[plant]
kind = "integrators"
channels = 3
gain = 2.0
[plant.delay]
input_min = 5
input_max = 5
input_nominal = 5
[reference]
kind = "constant"
value = [1.0, -1.0, 0.5]
[controller]
kind = "proportional"
gain = 20.0
"#;

#[test]
fn a_plant_and_a_controller_of_the_users_read_check_and_run_like_built_in_ones() {
    let s = Scenario::from_toml_in(CUSTOM, "custom", &[], registry()).unwrap();
    // Unknown keys of the user's kinds are rejected with the keys valid there.
    let bad = [("controller.colour".to_string(), toml::Value::Integer(1))];
    let err = Scenario::from_toml_in(CUSTOM, "custom", &bad, registry())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("controller.colour") && err.contains("gain"),
        "{err}"
    );
    // The built-in registry does not know them.
    assert!(Scenario::from_toml(CUSTOM, "custom", &[]).is_err());
    let checked = s.check().unwrap();
    let run = experiment::run(
        &checked,
        &ControllerSource::Scenario,
        &RunOptions::default(),
    )
    .unwrap();
    assert_eq!(run.summary.channels, ["x1", "x2", "x3"]);
    // A stable proportional loop (pole 1 − T·gain·k = 0.96 per step, a 5-step delay) settles
    // on the constant reference: after 1500 steps the error is far below 1e-6 of its start.
    for c in 0..3 {
        assert!(run.summary.tail_max[c].unwrap() < 1e-6, "{:?}", run.summary);
    }
    // The resolved TOML reads back to the same scenario with the same registry.
    let again =
        Scenario::from_toml_in(&checked.scenario().to_toml(), "again", &[], registry()).unwrap();
    assert!(again == *checked.scenario());
}

#[test]
fn a_three_channel_plant_goes_through_compare_and_sweep() {
    let s = Scenario::from_toml_in(CUSTOM, "custom", &[], registry()).unwrap();
    let checked = s.check().unwrap();
    // A closure controller as an extra variant beside the scenario's own (none of the
    // catalogue applies: the ADP variants need the tracker, the PID a wmr plant).
    let zero = ControllerSource::custom("zero", |ctx: &ControllerContext<'_>| {
        Ok(Built::new(Box::new(Proportional {
            gain: 0.0,
            desired: vec![0.0; ctx.state_dim],
        })))
    });
    let own = Variant {
        name: "scenario".into(),
        family: "custom".into(),
        learning: "–".into(),
        knowledge: ModelKnowledge::None,
        source: tdadp::experiment::compare::VariantSource::Overrides(vec![]),
    };
    let options = CompareOptions {
        seeds: 2,
        extra: vec![
            own,
            Variant::custom("zero", "–", ModelKnowledge::None, zero),
        ],
        ..CompareOptions::default()
    };
    let c = compare(&checked, &options).unwrap();
    assert_eq!(c.channels.len(), 3);
    let names: Vec<&str> = c.variants.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["scenario", "zero"]);
    for skipped in [
        "adp-*",
        "adp-servo",
        "adp-servo-frozen",
        "pid",
        "pid-preview",
        "feedforward-only",
    ] {
        let s = c.skipped.iter().find(|s| s.name == skipped).unwrap();
        assert!(!s.reason.is_empty());
    }
    // The table has a column per channel; the zero controller leaves the error at the
    // reference: tail RMS |ξ_d| = 1, 1, 0.5 exactly (the plant starts at 0 and never moves).
    let md = c.markdown();
    assert!(md.contains("tail RMS e_x3"), "{md}");
    let zero_row = &c.variants[1];
    for (ch, want) in [1.0, 1.0, 0.5].iter().enumerate() {
        let got = zero_row.tail_rms(ch).mean.unwrap();
        assert!((got - want).abs() < 1e-12, "channel {ch}: {got}");
    }
    // A sweep over the controller's gain, with a zipped axis of two keys.
    let text = r#"
base = "custom"
[parameters]
"controller.gain" = [5.0, 20.0]
[zip.reference]
"reference.value" = [[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]
"plant.gain" = [2.0, 1.0]
"#;
    let base = checked.scenario().clone();
    let sweep = Sweep::from_toml(text, "s.toml", &|_| Ok(base.clone())).unwrap();
    assert_eq!(sweep.total(), 4);
    sweep.validate(0..4).unwrap();
    let header = sweep.header();
    for col in [
        "reference.value",
        "plant.gain",
        "tail_rms_x1",
        "tail_rms_x3",
    ] {
        assert!(header.split(',').any(|c| c == col), "{header}");
    }
    let (row, _) = sweep.run(3).unwrap();
    assert!(row.line.starts_with("3,proportional,20,"), "{}", row.line);
    // A row read back is accepted only if it is exactly this sweep's run.
    let text = format!("{header}\n{}\n3,proportional,5.0,garbage\n", row.line);
    let (rows, _) = sweep.parse_rows(&text).unwrap();
    assert_eq!(rows.len(), 1);
}

#[test]
fn a_closure_controller_runs_on_a_built_in_scenario_with_its_delays_and_reference() {
    let checked = tdadp::scenario::presets::find("paper-pid")
        .unwrap()
        .checked_with(&[("steps", "3000")])
        .unwrap();
    // The scenario's context: the WMR's 2 channels, its sampling period, the paper reference
    // and the nominal model (a controller that uses one).
    let seen = Arc::new(std::sync::Mutex::new(None));
    let record = seen.clone();
    let source = ControllerSource::custom("p", move |ctx: &ControllerContext<'_>| {
        *record.lock().unwrap() = Some((ctx.state_dim, ctx.dt_s, ctx.measurement_names.clone()));
        Ok(Built::new(Box::new(Proportional {
            gain: 5.0,
            desired: vec![0.0; ctx.state_dim],
        })))
    });
    let run = experiment::run(
        &checked,
        &source,
        &RunOptions {
            record: true,
            weights: None,
        },
    )
    .unwrap();
    let (n, dt, measurements) = seen.lock().unwrap().clone().unwrap();
    assert_eq!((n, dt), (2, 0.001));
    assert_eq!(measurements, ["lug_phase_1_rad", "lug_phase_2_rad"]);
    // The trajectory has the scenario's delays (10..14 samples) and the pose of a unicycle.
    let t = run.result.trajectory.unwrap();
    let delays = t.column("input_delay").unwrap();
    assert!(delays.iter().all(|d| (10.0..=14.0).contains(d)));
    assert!(t.column("x_m").is_some());
}

/// Counts the steps it sees and keeps the last error.
#[derive(Default)]
struct Counter {
    started: usize,
    steps: usize,
    last_error: Vec<Real>,
}

impl Observer for Counter {
    fn start(&mut self, layout: &RunLayout, _c: &dyn Controller) {
        self.started += 1;
        self.last_error = vec![0.0; layout.state_names.len()];
    }
    fn observe(&mut self, r: &StepRecord<'_>, _c: &dyn Controller) {
        self.steps += 1;
        self.last_error.copy_from_slice(r.error);
    }
}

#[test]
fn a_callers_observer_sees_every_step_once_after_one_start() {
    let checked = tdadp::scenario::presets::find("paper-pid")
        .unwrap()
        .checked_with(&[("steps", "500")])
        .unwrap();
    let mut sim = checked.build(false).unwrap();
    let mut counter = Counter::default();
    sim.run_with(&mut [&mut counter]);
    let result = sim.finish();
    assert_eq!((counter.started, counter.steps), (1, 500));
    // The last error the observer saw is the metrics' last sample: both are e(499).
    assert_eq!(counter.last_error.len(), 2);
    assert!(result.metrics.tracking[0].whole.max_abs >= counter.last_error[0].abs());
}

/// The stored tunings of the scenarios published in docs/results.md keep their fingerprints:
/// recomputed from the tuning's scenario (a preset), protocol and family with the published
/// search (the start and space of `tdadp results`), every baseline of every published scenario
/// has a stored file whose fingerprint is the one recomputed (a tuning is reused only where it
/// matches, so a change of what the fingerprint reads, the scenario's table, the model or the
/// family's text, would make them all stale at once). The folder also holds tunings of earlier
/// versions (the scenarios docs/results.md says are to be tuned again, and older files of
/// published ones), whose fingerprints do not match by design.
#[test]
fn the_published_stored_tunings_keep_their_fingerprints() {
    use std::collections::{BTreeMap, BTreeSet};
    use tdadp::experiment::tuning::{Bench, START, SearchSpace, Tuned};
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let results = std::fs::read_to_string(format!("{root}/docs/results.md")).unwrap();
    // The headings "## `NAME` — …" of the generated sections.
    let published: BTreeSet<String> = results
        .lines()
        .filter_map(|l| l.strip_prefix("## `")?.split('`').next().map(String::from))
        .collect();
    assert!(published.contains("paper") && published.contains("paper-servo"));
    // (scenario, baseline) → whether one of its files matches.
    let mut matched: BTreeMap<(String, String), bool> = BTreeMap::new();
    for entry in std::fs::read_dir(format!("{root}/docs/results/tunings")).unwrap() {
        let path = entry.unwrap().path();
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let t: Tuned = serde_json::from_value(json["tuning"].clone()).unwrap();
        if !published.contains(&t.scenario) {
            continue;
        }
        let s = tdadp::scenario::presets::load(&t.scenario).unwrap();
        let fingerprint =
            Bench::new(&t.protocol, &s).fingerprint(&t.family, START, &SearchSpace::default());
        *matched
            .entry((t.scenario.clone(), t.name.clone()))
            .or_default() |= fingerprint == t.fingerprint;
    }
    // paper's four baselines, and paper-servo's two -dob ones, at least.
    assert!(matched.len() >= 6, "{matched:?}");
    let stale: Vec<_> = matched.iter().filter(|(_, ok)| !**ok).collect();
    assert!(stale.is_empty(), "no stored tuning matches: {stale:?}");
}

/// `[reward] torque_weight` changes an environment's reward exactly as the formula says: with
/// s2 = s3 = 0 the torque weight enters r(k) only as s1 Σ_j τ_j², so on the same trajectory (the
/// reward does not act on the plant) the two rewards of every step differ by
/// (s1' − s1) Σ_j τ_j², up to the rounding of the sums (a few ulps of |r|).
#[test]
fn a_reward_section_sets_the_torque_weight_of_the_environment() {
    use tdadp::experiment::env::{Env, EnvOptions};
    let preset = tdadp::scenario::presets::find("paper-pid").unwrap();
    let steps = |extra: &[(&str, &str)]| -> Vec<Real> {
        let mut o = vec![("steps", "50")];
        o.extend_from_slice(extra);
        let checked = preset.checked_with(&o).unwrap();
        let mut env = Env::new(&checked, &EnvOptions::default()).unwrap();
        let mut obs = vec![0.0; env.layout().len()];
        env.reset(Some(3), &mut obs).unwrap();
        (0..40)
            .map(|k| {
                let tau = [2.0 + 0.1 * k as Real, -1.5];
                env.step(&tau, &mut obs).unwrap().reward
            })
            .collect()
    };
    // paper-pid's controller is not the tracker: s1 is the section's constant 0.01.
    let (default, weighted) = (
        steps(&[]),
        steps(&[("reward.torque_weight", "[0.5, 0.25]")]),
    );
    for (k, (a, b)) in default.iter().zip(&weighted).enumerate() {
        let tau = [2.0 + 0.1 * k as Real, -1.5];
        let expected = (0.5 - 0.01) * tau[0] * tau[0] + (0.25 - 0.01) * tau[1] * tau[1];
        let tolerance = 8.0 * Real::EPSILON * (a.abs() + b.abs());
        assert!(
            ((a - b) - expected).abs() <= tolerance,
            "step {k}: {a} − {b} vs {expected}"
        );
    }
}

/// Without `[reward]` the environment of a tracker's scenario rewards with the tracker's own
/// weights (paper: s1 = 0.002), as before the section existed; given keys replace them; an
/// unknown key or a list of the wrong length is refused, naming it.
#[test]
fn the_reward_follows_the_tracker_unless_given_and_refuses_unknown_keys() {
    use tdadp::experiment::env::{Env, EnvOptions};
    let paper = tdadp::scenario::presets::find("paper").unwrap();
    let env = |o: &[(&str, &str)]| {
        Env::new(&paper.checked_with(o).unwrap(), &EnvOptions::default()).unwrap()
    };
    let own = env(&[]);
    assert_eq!(own.weights().r[0].0, vec![0.002, 0.002]);
    assert_eq!(own.weights().q[2].0, vec![0.1, 0.1]);
    let given = env(&[("reward.torque_weight", "[0.5, 0.5]")]);
    assert_eq!(given.weights().r[0].0, vec![0.5, 0.5]);
    assert_eq!(given.weights().q[0].0, own.weights().q[0].0);
    let err = paper.checked_with(&[("reward.nope", "1")]).unwrap_err();
    assert!(err.to_string().contains("reward.nope"), "{err}");
    let err = paper
        .checked_with(&[("reward.torque_weight", "[0.5]")])
        .unwrap_err();
    assert!(err.to_string().contains("reward.torque_weight"), "{err}");
    // A resolved scenario writes the section only when a key is given, and reads it back.
    assert!(!paper.load().unwrap().to_toml().contains("[reward]"));
    let s = paper
        .load_with(&[(
            "reward.divergence_cost".into(),
            tdadp::scenario::parse_override_value("1e9"),
        )])
        .unwrap();
    let again = Scenario::from_toml(&s.to_toml(), "resolved", &[]).unwrap();
    assert_eq!(again.reward.divergence_cost, Some(1e9));
}

/// A test reference: a ramp ξ_d,i = rate_i · t (any number of states).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RampSettings {
    rate: Vec<Real>,
}

struct Ramp {
    dt_s: Real,
    rate: Vec<Real>,
}

impl tdadp::reference::Reference for Ramp {
    fn dim(&self) -> usize {
        self.rate.len()
    }
    fn desired(&self, step: usize, out: &mut [Real]) {
        let t = step as Real * self.dt_s;
        for (o, r) in out.iter_mut().zip(&self.rate) {
            *o = r * t;
        }
    }
}

impl tdadp::reference::ReferenceSettings for RampSettings {
    fn kind(&self) -> &'static str {
        "ramp"
    }
    fn check(&self, n: usize) -> Result<(), ConfigError> {
        tdadp::config::check_vector("reference.rate", &self.rate, n)
    }
    fn build(&self, dt_s: Real, _n: usize) -> Box<dyn tdadp::reference::Reference> {
        Box::new(Ramp {
            dt_s,
            rate: self.rate.clone(),
        })
    }
}

/// A test delay profile: each delay sits at its lower bound for `hold_steps` samples, then at
/// its upper bound for as long, and so on (the seed plays no part).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AlternateSettings {
    hold_steps: usize,
}

#[derive(Debug, Clone)]
struct Alternate {
    min: usize,
    max: usize,
    hold_steps: usize,
    step: usize,
}

impl tdadp::delay::DelayProcess for Alternate {
    fn next_delay(&mut self) -> usize {
        let k = self.step;
        self.step += 1;
        if (k / self.hold_steps).is_multiple_of(2) {
            self.min
        } else {
            self.max
        }
    }
    fn clone_box(&self) -> Box<dyn tdadp::delay::DelayProcess> {
        Box::new(self.clone())
    }
}

impl tdadp::delay::DelayProfileSettings for AlternateSettings {
    fn kind(&self) -> &'static str {
        "alternate"
    }
    fn check(&self, section: &str) -> Result<(), ConfigError> {
        if self.hold_steps == 0 {
            return Err(ConfigError::invalid(
                format!("{section}.profile.hold_steps"),
                0,
                "≥ 1",
            ));
        }
        Ok(())
    }
    fn schedule(
        &self,
        min: usize,
        max: usize,
        _state: bool,
        _seed: u64,
    ) -> tdadp::delay::DelaySchedule {
        let process = Alternate {
            min,
            max,
            hold_steps: self.hold_steps,
            step: 0,
        };
        tdadp::delay::DelaySchedule::custom(min, max, Box::new(process))
    }
}

const OWN_REFERENCE_AND_PROFILE: &str = r#"
schema = 2
name = "ramp"
steps = 400
dt_s = 0.001
[plant]
kind = "integrators"
channels = 2
gain = 2.0
[plant.delay]
input_min = 2
input_max = 6
profile = { kind = "alternate", hold_steps = 50 }
[reference]
kind = "ramp"
rate = [1.0, -2.0]
[controller]
kind = "proportional"
gain = 20.0
"#;

#[test]
fn a_reference_and_a_delay_profile_of_the_users_read_check_and_run_like_built_in_ones() {
    let own = || {
        Arc::new(
            Arc::unwrap_or_clone(registry())
                .with_reference(tdadp::reference::ReferenceKind {
                    name: "ramp",
                    summary: "ξ_d = rate · t (a test reference)",
                    read: tdadp::reference::read_settings::<RampSettings>,
                })
                .with_delay_profile(tdadp::delay::DelayProfileKind {
                    name: "alternate",
                    summary: "min and max in turn (a test profile)",
                    read: tdadp::delay::read_settings::<AlternateSettings>,
                }),
        )
    };
    let s = Scenario::from_toml_in(OWN_REFERENCE_AND_PROFILE, "ramp", &[], own()).unwrap();
    // Without them the registry names the kinds it knows, the built-in ones first.
    let err = Scenario::from_toml_in(OWN_REFERENCE_AND_PROFILE, "ramp", &[], registry())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("`plant.delay.profile.kind`")
            && err.contains("\"constant\", \"random-walk\", \"jump\", \"sine\", \"square\""),
        "{err}"
    );
    // Their own keys are checked, and a stray key is named with the kind's valid keys.
    let stray = [("reference.colour".to_string(), toml::Value::Integer(1))];
    let err = Scenario::from_toml_in(OWN_REFERENCE_AND_PROFILE, "ramp", &stray, own())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(
            "`reference.colour`: unknown key for kind \"ramp\" (keys valid here: kind, rate)"
        ),
        "{err}"
    );
    let short = [(
        "reference.rate".to_string(),
        toml::Value::Array(vec![toml::Value::Float(1.0)]),
    )];
    let err = Scenario::from_toml_in(OWN_REFERENCE_AND_PROFILE, "ramp", &short, own())
        .unwrap()
        .check()
        .unwrap_err();
    assert_eq!(err.key(), Some("reference.rate"));
    let checked = s.check().unwrap();
    let run = experiment::run(
        &checked,
        &ControllerSource::Scenario,
        &RunOptions {
            record: true,
            weights: None,
        },
    )
    .unwrap();
    let t = run.result.trajectory.unwrap();
    // Every recorded step k has the profile's delay (2 samples when ⌊k / 50⌋ is even, else 6)
    // and the reference's value ξ_d = rate · kT, computed the same way (exact).
    let steps = t.column("step").unwrap();
    let delays = t.column("input_delay").unwrap();
    let (x1, x2) = (t.column("x1_d").unwrap(), t.column("x2_d").unwrap());
    assert!(steps.len() > 300);
    for (i, &k) in steps.iter().enumerate() {
        let k = k as usize;
        let expected: Real = if (k / 50).is_multiple_of(2) { 2.0 } else { 6.0 };
        assert_eq!(delays[i].to_bits(), expected.to_bits(), "step {k}");
        let time = k as Real * 0.001;
        let bits = |a: Real, b: Real| (a.to_bits(), b.to_bits());
        assert_eq!(
            bits(x1[i], x2[i]),
            bits(1.0 * time, -2.0 * time),
            "step {k}"
        );
    }
    // The resolved TOML writes both as read and reads back to the same scenario.
    let text = checked.scenario().to_toml();
    assert!(
        text.contains("kind = \"ramp\"") && text.contains("kind = \"alternate\""),
        "{text}"
    );
    let again = Scenario::from_toml_in(&text, "again", &[], own()).unwrap();
    assert!(again == *checked.scenario());
}
