//! Scenarios: a plant with its true delays, an actuator, a sensor, a reference and a
//! controller, in TOML (the file format, version [`SCHEMA_VERSION`]).
//!
//! The path from text to a running loop has three stages, each testable alone:
//!
//! 1. [`Scenario::from_toml`] parses the text (plus `--set` overrides): every section is read
//!    by the module of its kind (plants in [`crate::plant::PLANTS`], controllers in
//!    [`crate::control::CONTROLLERS`]); unknown keys, keys of another kind and wrong types are
//!    rejected with the dotted key and the keys valid there;
//! 2. [`Scenario::check`] checks every range and consistency rule once, returning warnings for
//!    settings that are allowed but questionable; a [`CheckedScenario`] exists only after it;
//! 3. [`CheckedScenario::build`] makes the [`Simulation`] (or
//!    [`CheckedScenario::build_with_controller`] with a controller of the caller's).
//!
//! A resolved scenario ([`Scenario::to_toml`]) holds every key that applies, defaults
//! included, and parses back to the same scenario. Every key, its unit and default are
//! documented in `docs/scenario.md`; the built-in presets ([`presets`]) ship as TOML files.
//! Files of version 1 (tdadp 0.1) are named as such, and [`upgrade`] rewrites them.

mod checked;
pub mod presets;
mod read;
mod reward;
mod tuning;
mod upgrade;

pub use checked::CheckedScenario;
pub use read::Registry;
pub use reward::RewardConfig;
pub use tuning::{DeclaredDelay, MAX_TUNING_SEEDS, TuningConfig};

pub use upgrade::upgrade;

use crate::Real;
use crate::config::ReadSettings;
use crate::config::{from_value, non_negative, parse_table, positive, set_dotted, truncated};
use crate::control::{
    Built, CONTROLLERS, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Weights,
};
use crate::delay::DelayConfig;
use crate::delay::{DELAY_PROFILES, DelayProfileKind, DelayProfileSettings};
use crate::error::{ConfigError, Warning};
use crate::plant::{Model, ModelSettings, PLANTS, PlantKind, PlantNames, PlantSettings};
use crate::reference::{REFERENCES, ReferenceKind, ReferenceSettings};
use crate::seed::{self, stream_seed};
use crate::sim::{DelayedPlant, MeasurementNoise, PlantSetup, Simulation};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use toml::{Table, Value};

pub use crate::config::{parse_override_value, set_dotted as set_key};

/// Version of the scenario format this library reads and writes (the `schema` key), and of
/// the output files it describes.
pub const SCHEMA_VERSION: u32 = 2;

/// `[actuator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// |τ_i| limit on the applied input, input units (N·m for the WMR; default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit_nm: Option<Real>,
}

/// `[sensor]`: what a controller measures of the state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation of white Gaussian noise on each measured state component, in the
    /// state's units (default: exact measurements). Seeded from the scenario seed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_std: Option<Vec<Real>>,
}

/// `[limits]`: a run stops as diverged when a signal leaves these bounds or is not finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitsConfig {
    /// Bound on |ξ_i| (default 1000, state units).
    pub state_abs_max: Real,
    /// Bound on |τ_i| commanded (default 10000, input units).
    pub command_abs_max: Real,
    /// Bound on |diagnostic| such as weight norms (default 1e8).
    pub diagnostic_abs_max: Real,
}

impl Default for LimitsConfig {
    fn default() -> Self {
        LimitsConfig {
            state_abs_max: 1e3,
            command_abs_max: 1e4,
            diagnostic_abs_max: 1e8,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Record every n-th step in `trajectory.csv` (default 1; metrics always use every step).
    pub record_every: usize,
    /// Record the trajectory at all (default true). `false` keeps the metrics, the summary
    /// and the learned weights but records nothing per step, so that a run of any length
    /// stays flat in memory (no `trajectory.csv`, no figures). Left out of the resolved
    /// scenario at its default.
    #[serde(skip_serializing_if = "is_true")]
    pub trajectory: bool,
}

fn is_true(v: &bool) -> bool {
    *v
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            record_every: 1,
            trajectory: true,
        }
    }
}

/// A complete scenario, every default filled in. Serializes to TOML that parses back to the
/// same scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name, used in output folders and summaries.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Number of steps to run (default 20000).
    pub steps: usize,
    /// Seed of every random process of the run (delays, probing noise, sensor noise).
    pub seed: u64,
    /// Sampling period T, s (default 0.001).
    pub dt_s: Real,
    /// The plant (`[plant]`).
    pub plant: Box<dyn PlantSettings>,
    /// The plant's true delays (`[plant.delay]`).
    pub delay: DelayConfig,
    /// Actuator limits.
    pub actuator: ActuatorConfig,
    /// What the controller measures.
    pub sensor: SensorConfig,
    /// The desired trajectory (`[reference]`).
    pub reference: Box<dyn ReferenceSettings>,
    /// The controller (`[controller]`).
    pub controller: Box<dyn ControllerSettings>,
    /// The controller's nominal model (`[controller.model]`), for a controller that uses one.
    pub model: Option<Box<dyn ModelSettings>>,
    /// Divergence bounds.
    pub limits: LimitsConfig,
    /// How a comparison tunes its baselines here (`[tuning]`).
    pub tuning: TuningConfig,
    /// The weights of an environment's reward (`[reward]`).
    pub reward: RewardConfig,
    /// What is recorded.
    pub output: OutputConfig,
    /// The kinds the scenario was read with (its variants are read with them too).
    pub registry: Arc<Registry>,
}

impl PartialEq for Scenario {
    fn eq(&self, other: &Self) -> bool {
        self.to_table() == other.to_table()
    }
}

impl Scenario {
    /// The scenario as a TOML table (every key that applies, defaults included).
    pub fn to_table(&self) -> Table {
        let mut t = Table::new();
        t.insert("schema".into(), Value::Integer(i64::from(SCHEMA_VERSION)));
        t.insert("name".into(), Value::String(self.name.clone()));
        t.insert(
            "description".into(),
            Value::String(self.description.clone()),
        );
        t.insert("steps".into(), value(&(self.steps as i64)));
        t.insert("seed".into(), value(&(self.seed as i64)));
        t.insert("dt_s".into(), Value::Float(self.dt_s));
        let mut plant = Table::new();
        plant.insert("kind".into(), Value::String(self.plant.kind().into()));
        plant.extend(self.plant.to_table());
        plant.insert("delay".into(), value(&self.delay));
        t.insert("plant".into(), Value::Table(plant));
        t.insert("actuator".into(), value(&self.actuator));
        if self.sensor != SensorConfig::default() {
            t.insert("sensor".into(), value(&self.sensor));
        }
        t.insert(
            "reference".into(),
            kinded(self.reference.kind(), self.reference.to_table()),
        );
        let mut controller = Table::new();
        controller.insert("kind".into(), Value::String(self.controller.kind().into()));
        controller.extend(self.controller.to_table());
        if let Some(model) = &self.model {
            controller.insert("model".into(), Value::Table(model.to_table()));
        }
        t.insert("controller".into(), Value::Table(controller));
        t.insert("limits".into(), value(&self.limits));
        t.insert("output".into(), value(&self.output));
        if self.tuning != TuningConfig::default() {
            t.insert("tuning".into(), value(&self.tuning));
        }
        if self.reward != RewardConfig::default() {
            t.insert("reward".into(), value(&self.reward));
        }
        tables_last(t)
    }

    /// This scenario as TOML text (every key that applies, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_table()).expect("a TOML table serializes")
    }

    /// Checks every rule; returns the checked scenario and its warnings.
    ///
    /// The recorded trajectory's size is checked against [`crate::budget::RECORDING_BYTES`]
    /// too (from the controller's [`ControllerSettings::diagnostic_count`], or else by building
    /// the simulation once without running it), so that whatever `check` accepts, a build does
    /// not refuse. A caller that reads `controller.initial_weights` checks that build with
    /// [`CheckedScenario::check_build`].
    pub fn check(self) -> Result<CheckedScenario, ConfigError> {
        let mut warnings = self.check_rules()?;
        // The names the controller's check and the recording's size need, from the plant's
        // settings (which build the plant only for a kind that cannot name them otherwise).
        let names = self.plant.names(self.dt_s);
        let parts = self.parts();
        let ctx = self.context(&parts, names.measurements.clone());
        warnings.extend(self.controller.check(&ctx)?);
        let diagnostics = self.controller.diagnostic_count(&ctx);
        let layout = diagnostics.map(|d| self.layout(names, d));
        drop(ctx);
        let checked = CheckedScenario {
            scenario: self,
            warnings,
        };
        let s = &checked.scenario;
        match layout {
            Some(layout) if s.output.trajectory => checked.check_recording(&layout)?,
            Some(_) => {}
            None if s.controller.initial_weights().is_none() => checked.check_build(None)?,
            None => {}
        }
        Ok(checked)
    }

    /// Every rule but the controller's (which needs the context of a built plant).
    fn check_rules(&self) -> Result<Vec<Warning>, ConfigError> {
        if self.steps == 0 || self.steps > crate::budget::MAX_STEPS {
            return Err(ConfigError::invalid(
                "steps",
                self.steps,
                "an integer in 1 ..= 1e9",
            ));
        }
        positive("dt_s", self.dt_s)?;
        check_name(&self.name)?;
        let warnings = self.plant.check()?;
        let (n, m) = self.plant.dims();
        self.delay.check(n, m)?;
        if let Some(limit) = self.actuator.torque_limit_nm {
            positive("actuator.torque_limit_nm", limit)?;
        }
        if let Some(std) = &self.sensor.noise_std {
            crate::config::check_vector("sensor.noise_std", std, n)?;
            for (i, s) in std.iter().enumerate() {
                non_negative(&format!("sensor.noise_std[{i}]"), *s)?;
            }
        }
        positive("limits.state_abs_max", self.limits.state_abs_max)?;
        positive("limits.command_abs_max", self.limits.command_abs_max)?;
        positive("limits.diagnostic_abs_max", self.limits.diagnostic_abs_max)?;
        if self.output.record_every == 0 {
            return Err(ConfigError::invalid("output.record_every", 0, "≥ 1"));
        }
        crate::reference::check_reference(self.reference.as_ref(), n)?;
        self.tuning.check()?;
        self.reward.check(n, m)?;
        if let Some(model) = &self.model {
            model.check("controller.model")?;
        }
        Ok(warnings)
    }

    /// The reference and the nominal model, built (each once).
    fn parts(&self) -> Parts {
        let (n, _) = self.plant.dims();
        Parts {
            reference: self.reference.build(self.dt_s, n),
            model: self.model.as_ref().map(|m| m.build(self.dt_s)),
        }
    }

    /// The layout of a run of this scenario on a plant named `names` whose controller
    /// reports `diagnostics` diagnostics (without building the plant or the controller).
    fn layout(&self, names: PlantNames, diagnostics: usize) -> crate::sim::RunLayout {
        let (_, m) = self.plant.dims();
        crate::sim::RunLayout {
            steps: self.steps,
            dt_s: self.dt_s,
            state_names: names.states,
            input_names: (1..=m).map(|i| format!("tau{i}")).collect(),
            signal_names: names.signals,
            diagnostic_names: vec![String::new(); diagnostics],
            noisy_measurements: self.sensor.noise_std.is_some(),
        }
    }

    /// The context of the controller's check and build; `measurement_names`: the plant's.
    fn context<'a>(
        &'a self,
        parts: &'a Parts,
        measurement_names: Vec<String>,
    ) -> ControllerContext<'a> {
        let (n, m) = self.plant.dims();
        ControllerContext {
            plant_kind: self.plant.kind(),
            state_dim: n,
            input_dim: m,
            dt_s: self.dt_s,
            steps: self.steps,
            seed: self.seed,
            input_limit: self.actuator.torque_limit_nm,
            reference: parts.reference.as_ref(),
            model: parts.model.as_deref(),
            measurement_names,
            plant_has_delays: self.delay.state_max > 0 || self.delay.input_max > 0,
        }
    }
}

/// What a scenario builds for its controller besides the plant: the reference and the
/// nominal model.
struct Parts {
    reference: Box<dyn crate::reference::Reference>,
    model: Option<Box<dyn Model>>,
}

/// A name that can be a folder name and a table title: 1 to 100 characters, no slashes,
/// no control characters.
fn check_name(name: &str) -> Result<(), ConfigError> {
    let bad = name.trim().is_empty()
        || name.chars().count() > 100
        || name.contains(['/', '\\'])
        || name.chars().any(char::is_control)
        || name == "."
        || name == "..";
    if bad {
        return Err(ConfigError::invalid(
            "name",
            format!("\"{}\"", name.escape_debug()),
            "a non-empty name of at most 100 characters without slashes or control characters",
        ));
    }
    Ok(())
}

/// The table with each level's plain values before its sub-tables (the order TOML needs).
fn tables_last(t: Table) -> Table {
    let (tables, values): (Vec<_>, Vec<_>) = t
        .into_iter()
        .partition(|(_, v)| matches!(v, Value::Table(_)));
    values
        .into_iter()
        .chain(tables.into_iter().map(|(k, v)| match v {
            Value::Table(inner) => (k, Value::Table(tables_last(inner))),
            other => (k, other),
        }))
        .collect()
}

/// A kinded section as the scenario writes it: the kind's name alone when it has no keys,
/// else a table with `kind` first.
fn kinded(kind: &str, keys: Table) -> Value {
    if keys.is_empty() {
        return Value::String(kind.into());
    }
    let mut t = Table::new();
    t.insert("kind".into(), Value::String(kind.into()));
    t.extend(keys);
    Value::Table(t)
}

/// A settings value as TOML (settings are plain data: this cannot fail).
fn value<T: Serialize>(v: &T) -> Value {
    Value::try_from(v).expect("settings serialize to TOML")
}
