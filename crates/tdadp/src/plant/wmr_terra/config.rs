//! `[plant]` with `kind = "wmr-terra"`: how a scenario's table is read (soil presets
//! resolved) and written, checked and built.

use super::*;

/// The `wmr-terra` plant kind.
pub const KIND: PlantKind = PlantKind {
    name: "wmr-terra",
    summary: "the WMR with wheel-spin dynamics on Wong–Reece terramechanics (a truth plant the seed's model does not contain)",
    read: read_wmr_terra,
};

fn read_wmr_terra(value: toml::Value, path: &str) -> Result<Box<dyn PlantSettings>, ConfigError> {
    let toml::Value::Table(mut t) = value else {
        return Err(ConfigError::parse(path, "expected a table"));
    };
    let mut config = WmrTerraConfig::default();
    if let Some(v) = t.remove("initial_state") {
        config.initial_state = from_value(v, &format!("{path}.initial_state"))?;
    }
    // A soil may start from a preset (`preset = "NAME"`): resolve it to every key.
    let resolve = |v: toml::Value, key: &str| -> Result<toml::Value, ConfigError> {
        let soil = read_soil(v, key)?;
        Ok(toml::Value::try_from(&soil).expect("a soil serializes"))
    };
    if let Some(v) = t.remove("soil") {
        t.insert("soil".into(), resolve(v, &format!("{path}.soil"))?);
    }
    if let Some(toml::Value::Table(change)) = t.get_mut("soil_change")
        && let Some(v) = change.remove("soil")
    {
        let key = format!("{path}.soil_change.soil");
        change.insert("soil".into(), resolve(v, &key)?);
    }
    config.params = from_value(toml::Value::Table(t), path)?;
    Ok(Box::new(config))
}

/// `[plant]` with `kind = "wmr-terra"`: the initial state and the robot's parameters, soil
/// and slope.
/// (Read by hand, the soil presets resolved; written as one table, the parameters
/// flattened.)
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct WmrTerraConfig {
    /// ξ(0) = [v, ω], [m/s, rad/s] (default [0, 0]).
    pub initial_state: [Real; 2],
    /// Physical parameters, soil and slope.
    #[serde(flatten)]
    pub params: WmrTerraParams,
}

impl PlantSettings for WmrTerraConfig {
    fn kind(&self) -> &'static str {
        KIND.name
    }
    fn dims(&self) -> (usize, usize) {
        (2, 2)
    }
    fn check(&self) -> Result<Vec<Warning>, ConfigError> {
        self.params.check("plant")?;
        check_vector("plant.initial_state", &self.initial_state, 2)?;
        Ok(Vec::new())
    }
    fn build(&self, dt_s: Real) -> Box<dyn Plant> {
        Box::new(
            WmrTerra::new(self.params.clone(), dt_s, self.initial_state)
                .expect("check() found that the soil carries the wheel"),
        )
    }
    fn names(&self, _dt_s: Real) -> PlantNames {
        crate::plant::wmr::robot_names(&WmrTerra::SIGNALS)
    }
    fn default_reference(&self) -> ReferenceConfig {
        ReferenceConfig::Paper(Default::default())
    }
    fn planar_pose(&self) -> bool {
        true
    }
    /// The controllers' model is the seed's two-state WMR (its parameter table, linear soil
    /// `R_C0 + k_RC s` at s = 0.1), whatever the field plant: the truth is not in it.
    fn read_model(
        &self,
        value: Option<toml::Value>,
        path: &str,
    ) -> Result<Box<dyn ModelSettings>, ConfigError> {
        Ok(Box::new(match value {
            Some(v) => from_value::<WmrModelConfig>(v, path)?,
            None => WmrModelConfig::default(),
        }))
    }
}
