//! Reading a scenario: the registry of kinds, the TOML text or table with its overrides,
//! each section with its dotted-key errors.

use super::*;

/// The kinds of plant, controller, reference and delay profile a scenario may name: the
/// built-in ones ([`Registry::builtin`]), and any a program adds ([`Registry::with_controller`],
/// [`Registry::with_plant`], [`Registry::with_reference`], [`Registry::with_delay_profile`])
/// so that its own kinds are read from TOML like the built-in ones.
#[derive(Debug, Clone)]
pub struct Registry {
    plants: Vec<PlantKind>,
    controllers: Vec<ControllerKind>,
    references: Vec<ReferenceKind>,
    delay_profiles: Vec<DelayProfileKind>,
}

impl Registry {
    /// The built-in kinds ([`crate::plant::PLANTS`], [`crate::control::CONTROLLERS`],
    /// [`crate::reference::REFERENCES`], [`crate::delay::DELAY_PROFILES`]).
    pub fn builtin() -> Self {
        Registry {
            plants: PLANTS.to_vec(),
            controllers: CONTROLLERS.to_vec(),
            references: REFERENCES.to_vec(),
            delay_profiles: DELAY_PROFILES.to_vec(),
        }
    }

    /// Adds (or replaces, by name) a reference kind.
    pub fn with_reference(mut self, kind: ReferenceKind) -> Self {
        self.references.retain(|k| k.name != kind.name);
        self.references.push(kind);
        self
    }

    /// Adds (or replaces, by name) a delay profile kind (for `[plant.delay]` and
    /// `[tuning.declared_delay]`).
    pub fn with_delay_profile(mut self, kind: DelayProfileKind) -> Self {
        self.delay_profiles.retain(|k| k.name != kind.name);
        self.delay_profiles.push(kind);
        self
    }

    /// Reads a reference (`value`: the `[reference]` section, at dotted path `path`).
    pub fn read_reference(
        &self,
        value: Value,
        path: &str,
    ) -> Result<Box<dyn ReferenceSettings>, ConfigError> {
        let kinds: Vec<_> = self.references.iter().map(|k| (k.name, k.read)).collect();
        read_kinded(value, path, &kinds)
    }

    /// Reads a delay profile (`value`: a `profile`, at dotted path `path`).
    pub fn read_delay_profile(
        &self,
        value: Value,
        path: &str,
    ) -> Result<Box<dyn DelayProfileSettings>, ConfigError> {
        let kinds: Vec<_> = self
            .delay_profiles
            .iter()
            .map(|k| (k.name, k.read))
            .collect();
        read_kinded(value, path, &kinds)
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

/// A kinded value at `path` whose kind is one of `kinds` (name, how its settings are read):
/// the messages of a `kinded!` value, the valid kinds in the registry's order.
fn read_kinded<T: ?Sized>(
    value: Value,
    path: &str,
    kinds: &[(&'static str, ReadSettings<T>)],
) -> Result<Box<T>, ConfigError> {
    let names: Vec<&str> = kinds.iter().map(|k| k.0).collect();
    let (kind, rest) = crate::config::read_kind(value, path, &names)?;
    let read = kinds
        .iter()
        .find(|k| k.0 == kind)
        .expect("read_kind checked the name")
        .1;
    read(Value::Table(rest), path).map_err(|e| crate::config::for_kind(e, &kind))
}

/// Removes the `profile` of a delay section (a table), for the registry to read.
fn take_profile(section: &mut Value) -> Option<Value> {
    match section {
        Value::Table(t) => t.remove("profile"),
        _ => None,
    }
}

const TOP_KEYS: [&str; 15] = [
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
    "reward",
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
        let reference = match t.remove("reference") {
            Some(v) => registry.read_reference(v, "reference")?,
            None => Box::new(plant.default_reference()),
        };
        let (controller, model) =
            Self::read_controller(t.remove("controller"), plant.as_ref(), &registry)?;
        let limits = take_section(&mut t, "limits", "")?.unwrap_or_default();
        let output = take_section(&mut t, "output", "")?.unwrap_or_default();
        let declared_profile = t
            .get_mut("tuning")
            .and_then(|v| v.as_table_mut())
            .and_then(|tuning| tuning.get_mut("declared_delay"))
            .and_then(take_profile);
        let mut tuning: TuningConfig = take_section(&mut t, "tuning", "")?.unwrap_or_default();
        if let (Some(v), Some(declared)) = (declared_profile, tuning.declared_delay.as_mut()) {
            declared.profile = registry.read_delay_profile(v, "tuning.declared_delay.profile")?;
        }
        let reward = take_section(&mut t, "reward", "")?.unwrap_or_default();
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
            reward,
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
        let profile = t.get_mut("delay").and_then(take_profile);
        let mut delay: DelayConfig = take_section(&mut t, "delay", "plant")?.unwrap_or_default();
        if let Some(v) = profile {
            delay.profile = registry.read_delay_profile(v, "plant.delay.profile")?;
        }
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
}
