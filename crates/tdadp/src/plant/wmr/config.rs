//! `[plant]` with `kind = "wmr"`: how a scenario's table is read and written, checked and built.

use super::{Discretization, LugPhase, Wmr, WmrModelConfig, WmrParams};
use crate::Real;
use crate::config::{check_vector, from_value};
use crate::error::{ConfigError, Warning};
use crate::plant::{ModelSettings, Plant, PlantKind, PlantNames, PlantSettings};
use crate::reference::ReferenceConfig;

/// The `wmr` plant kind.
pub const KIND: PlantKind = PlantKind {
    name: "wmr",
    summary: "the wheeled mobile robot on deformable soil of Section V, eq. (70)–(73)",
    read: read_wmr,
};

fn read_wmr(value: toml::Value, path: &str) -> Result<Box<dyn PlantSettings>, ConfigError> {
    let toml::Value::Table(mut t) = value else {
        return Err(ConfigError::parse(path, "expected a table"));
    };
    let mut config = WmrConfig::default();
    if let Some(v) = t.remove("discretization") {
        config.discretization = from_value(v, &format!("{path}.discretization"))?;
    }
    if let Some(v) = t.remove("initial_state") {
        config.initial_state = from_value(v, &format!("{path}.initial_state"))?;
    }
    config.params = from_value(toml::Value::Table(t), path)?;
    Ok(Box::new(config))
}

/// `[plant]` with `kind = "wmr"`: the discretization, the initial state and the robot's
/// physical parameters, soil and slope.
/// (Read by hand, as three sections of one table; written as one, with the parameters
/// flattened.)
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct WmrConfig {
    /// `euler` (default, Euler step of eq. (72)) or `literal-73` (eq. (73) as printed).
    pub discretization: Discretization,
    /// ξ(0) = [v, ω], [m/s, rad/s] (default [0, 0]).
    pub initial_state: [Real; 2],
    /// Physical parameters, soil and slope.
    #[serde(flatten)]
    pub params: WmrParams,
}

impl PlantSettings for WmrConfig {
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
        Box::new(Wmr {
            params: self.params.clone(),
            dt_s,
            discretization: self.discretization,
            initial_state: self.initial_state,
        })
    }
    fn names(&self, _dt_s: Real) -> PlantNames {
        crate::plant::wmr::robot_names(&Wmr::SIGNALS)
    }
    fn default_reference(&self) -> ReferenceConfig {
        ReferenceConfig::Paper(Default::default())
    }
    fn planar_pose(&self) -> bool {
        true
    }
    /// The lug term's first harmonic in ξ(k+1) (Euler of eq. (72), flat ground, at speed where
    /// sgn ≈ 1), per step at `dt_s`: per side T F_N A_RC / (m cos β) on v and T d F_N A_RC / I
    /// on ω (F_N = m g / 2), and, when both sides share one phase (`lug_phase = "paper"`),
    /// their sum |e^{jNξ0_1} ± e^{jNξ0_2}| times that (+ on v, − on ω: the sides push ω
    /// oppositely). What the servo's resistance network should find (docs/servo.md §6).
    fn facts(&self, dt_s: Real) -> serde_json::Map<String, serde_json::Value> {
        let p = &self.params;
        let soil = &p.soil;
        let normal = p.mass_kg * p.gravity_m_s2 / 2.0;
        let per_side = [
            dt_s * normal * soil.lug_ripple / (p.mass_kg * p.body_pitch_deg.to_radians().cos()),
            dt_s * p.half_track_m * normal * soil.lug_ripple / p.inertia_kg_m2,
        ];
        let n = Real::from(soil.lug_count);
        let [a, b] = soil.lug_phase_offset_rad.map(|o| n * o);
        let sum = ((a.cos() + b.cos()).powi(2) + (a.sin() + b.sin()).powi(2)).sqrt();
        let difference = ((a.cos() - b.cos()).powi(2) + (a.sin() - b.sin()).powi(2)).sqrt();
        let mut out = serde_json::Map::new();
        out.insert(
            "lug_term_first_harmonic_per_side".into(),
            serde_json::json!(per_side),
        );
        if soil.lug_phase == LugPhase::Paper {
            out.insert(
                "lug_term_first_harmonic_common_phase".into(),
                serde_json::json!([per_side[0] * sum, per_side[1] * difference]),
            );
        }
        out
    }
    /// The default model is the paper's parameter table, whatever the true plant: a
    /// controller's knowledge does not follow changes of the plant.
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
