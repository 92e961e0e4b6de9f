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

pub mod presets;
mod tuning;
mod upgrade;

pub use tuning::{DeclaredDelay, MAX_TUNING_SEEDS, TuningConfig};

pub use upgrade::upgrade;

use crate::Real;
use crate::config::{from_value, non_negative, parse_table, positive, set_dotted, truncated};
use crate::control::{
    Built, CONTROLLERS, ControllerContext, ControllerKind, ControllerSettings, ModelKnowledge,
    Weights,
};
use crate::delay::DelayConfig;
use crate::error::{ConfigError, Warning};
use crate::plant::{Model, ModelSettings, PLANTS, PlantKind, PlantSettings};
use crate::reference::ReferenceConfig;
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

/// The kinds of plant and controller a scenario may name: the built-in ones
/// ([`Registry::builtin`]), and any a program adds ([`Registry::with_controller`],
/// [`Registry::with_plant`]) so that its own kinds are read from TOML like the built-in ones.
#[derive(Debug, Clone)]
pub struct Registry {
    plants: Vec<PlantKind>,
    controllers: Vec<ControllerKind>,
}

impl Registry {
    /// The built-in kinds ([`crate::plant::PLANTS`], [`crate::control::CONTROLLERS`]).
    pub fn builtin() -> Self {
        Registry {
            plants: PLANTS.to_vec(),
            controllers: CONTROLLERS.to_vec(),
        }
    }

    /// Adds (or replaces, by name) a controller kind.
    pub fn with_controller(mut self, kind: ControllerKind) -> Self {
        self.controllers.retain(|k| k.name != kind.name);
        self.controllers.push(kind);
        self
    }

    /// Adds (or replaces, by name) a plant kind.
    pub fn with_plant(mut self, kind: PlantKind) -> Self {
        self.plants.retain(|k| k.name != kind.name);
        self.plants.push(kind);
        self
    }

    /// The plant kind called `name`.
    pub fn plant(&self, name: &str) -> Option<&PlantKind> {
        self.plants.iter().find(|k| k.name == name)
    }

    /// The controller kind called `name`.
    pub fn controller(&self, name: &str) -> Option<&ControllerKind> {
        self.controllers.iter().find(|k| k.name == name)
    }
}

impl Default for Registry {
    fn default() -> Self {
        Self::builtin()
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
    /// The desired trajectory.
    pub reference: ReferenceConfig,
    /// The controller (`[controller]`).
    pub controller: Box<dyn ControllerSettings>,
    /// The controller's nominal model (`[controller.model]`), for a controller that uses one.
    pub model: Option<Box<dyn ModelSettings>>,
    /// Divergence bounds.
    pub limits: LimitsConfig,
    /// How a comparison tunes its baselines here (`[tuning]`).
    pub tuning: TuningConfig,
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

const TOP_KEYS: [&str; 14] = [
    "schema",
    "name",
    "description",
    "steps",
    "seed",
    "dt_s",
    "plant",
    "actuator",
    "sensor",
    "reference",
    "controller",
    "limits",
    "output",
    "tuning",
];

/// Removes `key` from a table section and deserializes it (None if absent).
fn take<T: serde::de::DeserializeOwned>(
    section: &mut Table,
    key: &str,
    prefix: &str,
) -> Result<Option<T>, ConfigError> {
    section
        .remove(key)
        .map(|v| from_value(v, &crate::config::join(prefix, key)))
        .transpose()
}

/// Removes the section `key` from a table and deserializes it (None if absent); the section
/// must be a table (serde would read an array into a struct by position: `actuator = []`
/// would silently drop the limit).
fn take_section<T: serde::de::DeserializeOwned>(
    t: &mut Table,
    key: &str,
    prefix: &str,
) -> Result<Option<T>, ConfigError> {
    let full = crate::config::join(prefix, key);
    match t.remove(key) {
        None => Ok(None),
        Some(Value::Table(section)) => from_value(Value::Table(section), &full).map(Some),
        Some(other) => Err(ConfigError::parse(
            full,
            format_args!("expected a table, found {}", other.type_str()),
        )),
    }
}

/// A section that must be a table (`plant`, `controller`): an array read by position or a
/// bare value is refused.
fn section(value: Value, key: &str) -> Result<Table, ConfigError> {
    match value {
        Value::Table(t) => Ok(t),
        other => Err(ConfigError::parse(
            key,
            format_args!("expected a table, found {}", other.type_str()),
        )),
    }
}

/// The `kind` of a section, one of `kinds`.
fn kind_of(t: &mut Table, key: &str, kinds: &[&str]) -> Result<String, ConfigError> {
    let allowed = kinds
        .iter()
        .map(|k| format!("\"{k}\""))
        .collect::<Vec<_>>()
        .join(", ");
    match t.remove("kind") {
        Some(Value::String(s)) if kinds.contains(&s.as_str()) => Ok(s),
        Some(Value::String(s)) => Err(ConfigError::invalid(
            format!("{key}.kind"),
            format!("\"{}\"", truncated(&s)),
            allowed,
        )),
        Some(other) => Err(ConfigError::parse(
            format!("{key}.kind"),
            format_args!("expected a string, found {}", other.type_str()),
        )),
        None => Err(ConfigError::parse(
            format!("{key}.kind"),
            format_args!("missing (one of {allowed})"),
        )),
    }
}

impl Scenario {
    /// Parses a scenario from TOML text, applying `overrides` (`key`, `value`) first.
    /// `origin` names the source in error messages (a file path or a preset name).
    pub fn from_toml(
        text: &str,
        origin: &str,
        overrides: &[(String, Value)],
    ) -> Result<Self, ConfigError> {
        Self::from_toml_in(text, origin, overrides, Arc::new(Registry::builtin()))
    }

    /// [`Scenario::from_toml`] with the kinds of `registry`.
    pub fn from_toml_in(
        text: &str,
        origin: &str,
        overrides: &[(String, Value)],
        registry: Arc<Registry>,
    ) -> Result<Self, ConfigError> {
        let mut table = parse_table(text, origin)?;
        if !table.contains_key("schema") {
            return Err(ConfigError::parse(
                "schema",
                format_args!(
                    "missing: {} is a version-1 scenario (tdadp 0.1); `tdadp scenario upgrade {}` rewrites it for version {SCHEMA_VERSION}",
                    truncated(origin),
                    truncated(origin)
                ),
            ));
        }
        for (key, value) in overrides {
            set_dotted(&mut table, key, value.clone())?;
        }
        Self::from_table_in(table, registry)
    }

    /// Builds a scenario from a TOML table of the current version.
    pub fn from_table(t: Table) -> Result<Self, ConfigError> {
        Self::from_table_in(t, Arc::new(Registry::builtin()))
    }

    /// This scenario with `overrides` (dotted keys, as `--set` gives them), read with the same
    /// kinds.
    pub fn with_overrides(&self, overrides: &[(String, Value)]) -> Result<Self, ConfigError> {
        let mut table = self.to_table();
        for (key, value) in overrides {
            set_dotted(&mut table, key, value.clone())?;
        }
        Self::from_table_in(table, self.registry.clone())
    }

    /// [`Scenario::from_table`] with the kinds of `registry`.
    pub fn from_table_in(mut t: Table, registry: Arc<Registry>) -> Result<Self, ConfigError> {
        match t.remove("schema") {
            Some(Value::Integer(v)) if v == i64::from(SCHEMA_VERSION) => {}
            Some(other) => {
                return Err(ConfigError::invalid(
                    "schema",
                    truncated(&other.to_string()),
                    format!(
                        "{SCHEMA_VERSION} (`tdadp scenario upgrade FILE` rewrites a version-1 file)"
                    ),
                ));
            }
            None => {
                return Err(ConfigError::parse(
                    "schema",
                    format_args!("missing (this tdadp reads version {SCHEMA_VERSION})"),
                ));
            }
        }
        if let Some(unknown) = t.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
            return Err(ConfigError::Parse {
                key: Some(unknown.clone()),
                message: format!(
                    "`{}`: unknown key (keys valid here: {})",
                    truncated(unknown),
                    TOP_KEYS.join(", ")
                ),
            });
        }
        let name: String = take(&mut t, "name", "")?.unwrap_or_else(|| "unnamed".into());
        let description = take(&mut t, "description", "")?.unwrap_or_default();
        let steps = take(&mut t, "steps", "")?.unwrap_or(20_000);
        let seed = take(&mut t, "seed", "")?.unwrap_or(0);
        let dt_s = take(&mut t, "dt_s", "")?.unwrap_or(0.001);
        let (plant, delay) = Self::read_plant(t.remove("plant"), &registry)?;
        let actuator = take_section(&mut t, "actuator", "")?.unwrap_or_default();
        let sensor = take_section(&mut t, "sensor", "")?.unwrap_or_default();
        let reference = take(&mut t, "reference", "")?.unwrap_or_else(|| plant.default_reference());
        let (controller, model) =
            Self::read_controller(t.remove("controller"), plant.as_ref(), &registry)?;
        let limits = take_section(&mut t, "limits", "")?.unwrap_or_default();
        let output = take_section(&mut t, "output", "")?.unwrap_or_default();
        let tuning = take_section(&mut t, "tuning", "")?.unwrap_or_default();
        Ok(Scenario {
            name,
            description,
            steps,
            seed,
            dt_s,
            plant,
            delay,
            actuator,
            sensor,
            reference,
            controller,
            model,
            limits,
            output,
            tuning,
            registry,
        })
    }

    fn read_plant(
        value: Option<Value>,
        registry: &Registry,
    ) -> Result<(Box<dyn PlantSettings>, DelayConfig), ConfigError> {
        let value = value.ok_or_else(|| {
            ConfigError::parse("plant", "missing (a scenario needs a [plant] table)")
        })?;
        let mut t = section(value, "plant")?;
        let kinds: Vec<&str> = registry.plants.iter().map(|k| k.name).collect();
        let kind = kind_of(&mut t, "plant", &kinds)?;
        let delay = take_section(&mut t, "delay", "plant")?.unwrap_or_default();
        let read = registry
            .plant(&kind)
            .expect("kind_of checked the name")
            .read;
        Ok((read(Value::Table(t), "plant")?, delay))
    }

    #[allow(clippy::type_complexity)]
    fn read_controller(
        value: Option<Value>,
        plant: &dyn PlantSettings,
        registry: &Registry,
    ) -> Result<(Box<dyn ControllerSettings>, Option<Box<dyn ModelSettings>>), ConfigError> {
        let value = value.ok_or_else(|| {
            ConfigError::parse(
                "controller",
                "missing (a scenario needs a [controller] table)",
            )
        })?;
        let mut t = section(value, "controller")?;
        let kinds: Vec<&str> = registry.controllers.iter().map(|k| k.name).collect();
        let kind = kind_of(&mut t, "controller", &kinds)?;
        let model = t.remove("model");
        let read = registry
            .controller(&kind)
            .expect("kind_of checked the name")
            .read;
        let controller = read(Value::Table(t), "controller")?;
        let model = if controller.knowledge() == ModelKnowledge::None {
            if model.is_some() {
                return Err(ConfigError::parse(
                    "controller.model",
                    format_args!(
                        "does not apply to kind \"{kind}\" (it uses no model of the plant)"
                    ),
                ));
            }
            None
        } else {
            Some(plant.read_model(model, "controller.model")?)
        };
        Ok((controller, model))
    }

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
        t.insert("reference".into(), value(&self.reference));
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
        // The plant is built once here (after its own check), for the names the controller's
        // check and the recording's size need.
        let parts = self.parts();
        let ctx = self.context(&parts);
        warnings.extend(self.controller.check(&ctx)?);
        let diagnostics = self.controller.diagnostic_count(&ctx);
        let layout = diagnostics.map(|d| self.layout(parts.plant.as_ref(), d));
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
        self.reference.check(n)?;
        self.tuning.check()?;
        if let Some(model) = &self.model {
            model.check("controller.model")?;
        }
        Ok(warnings)
    }

    /// The plant, the reference and the nominal model, built (each once).
    fn parts(&self) -> Parts {
        let (n, _) = self.plant.dims();
        Parts {
            plant: self.plant.build(self.dt_s),
            reference: self.reference.build(self.dt_s, n),
            model: self.model.as_ref().map(|m| m.build(self.dt_s)),
        }
    }

    /// The layout of a run of this scenario on `plant` (built from it) whose controller
    /// reports `diagnostics` diagnostics (without building the controller).
    fn layout(&self, plant: &dyn crate::plant::Plant, diagnostics: usize) -> crate::sim::RunLayout {
        crate::sim::RunLayout {
            steps: self.steps,
            dt_s: self.dt_s,
            state_names: plant.state_names(),
            input_names: (1..=plant.input_dim()).map(|i| format!("tau{i}")).collect(),
            signal_names: plant.signal_names(),
            diagnostic_names: vec![String::new(); diagnostics],
            noisy_measurements: self.sensor.noise_std.is_some(),
        }
    }

    fn context<'a>(&'a self, parts: &'a Parts) -> ControllerContext<'a> {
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
            measurement_names: parts.plant.measurement_names(),
            plant_has_delays: self.delay.state_max > 0 || self.delay.input_max > 0,
        }
    }
}

/// What a scenario builds besides its controller: the plant, the reference and the nominal
/// model.
struct Parts {
    plant: Box<dyn crate::plant::Plant>,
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

/// A settings value as TOML (settings are plain data: this cannot fail).
fn value<T: Serialize>(v: &T) -> Value {
    Value::try_from(v).expect("settings serialize to TOML")
}

/// A scenario that passed every check; the only way to build a simulation.
#[derive(Debug, Clone)]
pub struct CheckedScenario {
    scenario: Scenario,
    warnings: Vec<Warning>,
}

impl CheckedScenario {
    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Allowed but questionable settings.
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The same checked scenario with another seed (no rule depends on the seed): what an
    /// environment's seeded reset runs.
    pub fn with_seed(&self, seed: u64) -> CheckedScenario {
        let mut c = self.clone();
        c.scenario.seed = seed;
        c
    }

    /// Calls `f` with the context the scenario's controller is checked against and built
    /// with (for designs and custom controllers).
    pub fn with_context<R>(&self, f: impl FnOnce(&ControllerContext<'_>) -> R) -> R {
        let parts = self.scenario.parts();
        f(&self.scenario.context(&parts))
    }

    /// Builds the simulation, recording the trajectory if `record` is true.
    pub fn build(&self, record: bool) -> Result<Simulation, ConfigError> {
        self.build_with_weights(record, None)
    }

    /// Builds the simulation with a learning controller starting from `weights` (the
    /// `weights.json` of an earlier run; required when the scenario names
    /// `controller.initial_weights`, whose file the caller reads).
    pub fn build_with_weights(
        &self,
        record: bool,
        weights: Option<&Weights>,
    ) -> Result<Simulation, ConfigError> {
        self.build_with_controller(record, |ctx| self.scenario.controller.build(ctx, weights))
    }

    /// Builds the simulation of this scenario's plant, delays, sensor and reference under a
    /// controller of the caller's, made by `make` from the same context (and so the same
    /// seeds) the scenario's own controller would get.
    ///
    /// ```
    /// use tdadp::control::{Built, open_loop::OpenLoop};
    /// let paper = tdadp::scenario::presets::find("paper").unwrap();
    /// let checked = paper.checked_with(&[("steps", "100")]).unwrap();
    /// let mut sim = checked
    ///     .build_with_controller(false, |ctx| {
    ///         let zero = OpenLoop { dt_s: ctx.dt_s, times_s: vec![0.0], torques: vec![vec![0.0; 2]] };
    ///         Ok(Built::new(Box::new(zero)))
    ///     })
    ///     .unwrap();
    /// sim.run();
    /// assert_eq!(sim.finish().termination.steps_run(), 100);
    /// ```
    ///
    /// With `output.trajectory = false` nothing is recorded whatever `record` says.
    pub fn build_with_controller(
        &self,
        record: bool,
        make: impl FnOnce(&ControllerContext<'_>) -> Result<Built, ConfigError>,
    ) -> Result<Simulation, ConfigError> {
        let s = &self.scenario;
        let sim = self.simulation(make)?;
        if !(record && s.output.trajectory) {
            return Ok(sim);
        }
        self.check_recording(sim.layout())?;
        Ok(sim.record(s.output.record_every, s.plant.planar_pose()))
    }

    /// `Ok` unless the scenario names `controller.initial_weights`: for the callers that
    /// start every run cold (`what`: a comparison, a sweep, Python), which would otherwise
    /// accept it here and fail at the first build.
    pub fn cold_start_only(&self, what: &str) -> Result<(), ConfigError> {
        match self.scenario.controller.initial_weights() {
            None => Ok(()),
            Some(path) => Err(ConfigError::invalid(
                "controller.initial_weights",
                path,
                format!(
                    "none here: only `tdadp run` reads a weights file, {what} starts every run cold (remove the key)"
                ),
            )),
        }
    }

    /// Builds the simulation once without running it and checks what only a build knows (the
    /// recorded trajectory's size): [`Scenario::check`] does this for a scenario without
    /// `controller.initial_weights`; a caller that read that file passes its weights here.
    pub fn check_build(&self, weights: Option<&Weights>) -> Result<(), ConfigError> {
        let sim = self.simulation(|ctx| self.scenario.controller.build(ctx, weights))?;
        if self.scenario.output.trajectory {
            self.check_recording(sim.layout())?;
        }
        Ok(())
    }

    /// The recorded trajectory (rows × columns of 8 bytes, held until the run ends) against
    /// [`crate::budget::RECORDING_BYTES`].
    fn check_recording(&self, layout: &crate::sim::RunLayout) -> Result<(), ConfigError> {
        let s = &self.scenario;
        let columns = crate::sim::Trajectory::columns(layout, s.plant.planar_pose()).len();
        let row_bytes = columns.max(1).saturating_mul(std::mem::size_of::<Real>());
        let rows = s.steps / s.output.record_every + 1;
        let max_rows = (crate::budget::RECORDING_BYTES / row_bytes).max(2);
        crate::budget::check_bytes(
            "output.record_every",
            s.output.record_every,
            &format!("a recorded trajectory ({rows} rows of {columns} columns)"),
            rows.saturating_mul(row_bytes),
            crate::budget::RECORDING_BYTES,
            &format!(
                "output.record_every ≥ {}, or output.trajectory = false to keep the metrics only",
                s.steps / (max_rows - 1) + 1
            ),
        )
    }

    /// The simulation, not recording.
    fn simulation(
        &self,
        make: impl FnOnce(&ControllerContext<'_>) -> Result<Built, ConfigError>,
    ) -> Result<Simulation, ConfigError> {
        let s = &self.scenario;
        let parts = s.parts();
        let controller = make(&s.context(&parts))?;
        let Parts {
            plant, reference, ..
        } = parts;
        let (state_delay, input_delay) = s.delay.schedules(
            stream_seed(s.seed, seed::STATE_DELAY),
            stream_seed(s.seed, seed::INPUT_DELAY),
        );
        let setup = PlantSetup {
            state_delay,
            input_delay,
            state_history: s
                .delay
                .state_history
                .clone()
                .unwrap_or_else(|| plant.initial_state()),
            input_history: s
                .delay
                .input_history
                .clone()
                .unwrap_or_else(|| vec![0.0; plant.input_dim()]),
            input_limit: s.actuator.torque_limit_nm,
            state_abs_max: s.limits.state_abs_max,
            command_abs_max: s.limits.command_abs_max,
            measurement_noise: s.sensor.noise_std.clone().map(|std| MeasurementNoise {
                std,
                seed: stream_seed(s.seed, seed::MEASUREMENT_NOISE),
            }),
        };
        Ok(Simulation::new(
            DelayedPlant::new(plant, setup),
            controller,
            reference,
            s.steps,
            s.limits.diagnostic_abs_max,
        )
        .log_learning())
    }
}
