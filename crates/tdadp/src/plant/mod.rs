//! Plants: the systems under control, behind the small [`Plant`] trait.
//!
//! A plant is immutable during a run (its parameters are fixed); everything that changes lives
//! in explicit state the simulation owns: the state vector, the delay lines, and an optional
//! auxiliary vector for plant-internal states such as the lug phase of a wheel.
//!
//! - [`wmr::Wmr`]: the wheeled mobile robot on deformable soil of the seed paper's Section V,
//!   eq. (70)–(73).
//! - [`linear::LinearPlant`]: `x(k+1) = A x(k − T1) + B u(k − T2)` of any size.
//! - [`wmr_terra::WmrTerra`]: the same robot with wheel-spin dynamics on Wong–Reece
//!   terramechanics ([`terramechanics`]), a truth plant the seed's model does not contain.
//!
//! Each kind of plant is one module holding its settings (the `[plant]` section of a scenario,
//! checked there), its builder and its nominal [`Model`] (what a controller may know of it);
//! [`PLANTS`] lists the kinds. Adding a plant is one module and one line in [`PLANTS`].

pub mod linear;
pub mod terrain;
pub mod terramechanics;
pub mod wmr;
pub mod wmr_terra;

use crate::Real;
use crate::error::{ConfigError, Warning};
use crate::reference::ReferenceConfig;
use nalgebra::DMatrix;

/// Every kind of plant a scenario can name (`[plant] kind = …`).
pub const PLANTS: &[PlantKind] = &[wmr::KIND, linear::KIND, wmr_terra::KIND];

/// A kind of plant: its name in a scenario and how its settings are read.
#[derive(Debug, Clone, Copy)]
pub struct PlantKind {
    /// `kind` in `[plant]`.
    pub name: &'static str,
    /// One line for the docs and `tdadp scenario list`.
    pub summary: &'static str,
    /// Reads the `[plant]` table (without `kind` and `delay`) at the dotted path given.
    pub read: crate::config::ReadSettings<dyn PlantSettings>,
}

settings_object! {
    /// What every plant settings type gets for free from `Clone + Serialize`: its TOML keys
    /// (the resolved scenario), a boxed copy and `Any`.
    pub trait PlantObject for dyn PlantSettings
}

/// The settings of a plant, as a scenario gives them: checked, then built. A settings type
/// derives `Clone` and `Serialize` and gets [`PlantObject`] from them.
pub trait PlantSettings: PlantObject + std::fmt::Debug + Send + Sync {
    /// The kind.
    fn kind(&self) -> &'static str;
    /// (state dimension n, input dimension m), once checked.
    fn dims(&self) -> (usize, usize);
    /// Checks every rule (errors name the key under `plant.`).
    fn check(&self) -> Result<Vec<Warning>, ConfigError>;
    /// The plant, sampled at `dt_s`.
    fn build(&self, dt_s: Real) -> Box<dyn Plant>;
    /// The reference a scenario gets when it names none.
    fn default_reference(&self) -> ReferenceConfig;
    /// Whether the state is `[v, ω]` of a unicycle, so that a planar pose can be integrated
    /// (the path figure).
    fn planar_pose(&self) -> bool {
        false
    }
    /// True values of the plant that a learning controller may estimate, for `summary.json`
    /// (`plant_facts`) to show beside what it learned (default: none).
    fn facts(&self, _dt_s: Real) -> serde_json::Map<String, serde_json::Value> {
        serde_json::Map::new()
    }
    /// The names of the plant's state, signals and measurements at `dt_s`, without building it
    /// when the kind knows them (the `wmr` and `wmr-terra` plants do); by default the plant is
    /// built once and asked. [`crate::scenario::Scenario::check`] reads them here.
    fn names(&self, dt_s: Real) -> PlantNames {
        PlantNames::of(self.build(dt_s).as_ref())
    }
    /// Reads a controller's nominal model of this kind of plant (`[controller.model]`, None:
    /// the default model) at the dotted path given.
    fn read_model(
        &self,
        value: Option<toml::Value>,
        path: &str,
    ) -> Result<Box<dyn ModelSettings>, ConfigError>;
}

/// What a plant calls its signals ([`Plant::state_names`], [`Plant::signal_names`],
/// [`Plant::measurement_names`]), known before it is built ([`PlantSettings::names`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlantNames {
    /// The state components, in order.
    pub states: Vec<String>,
    /// The extra signals each step reports.
    pub signals: Vec<String>,
    /// What a controller may measure besides the state.
    pub measurements: Vec<String>,
}

impl PlantNames {
    /// The names a built plant gives.
    pub fn of(plant: &dyn Plant) -> PlantNames {
        PlantNames {
            states: plant.state_names(),
            signals: plant.signal_names(),
            measurements: plant.measurement_names(),
        }
    }
}

/// Reads settings of type `T` from a table (the `read` of a [`PlantKind`]).
pub fn read_settings<T>(
    value: toml::Value,
    path: &str,
) -> Result<Box<dyn PlantSettings>, ConfigError>
where
    T: PlantSettings + serde::de::DeserializeOwned + 'static,
{
    Ok(Box::new(crate::config::from_value::<T>(value, path)?))
}

/// What a controller may know of the plant: a nominal, delay-free, disturbance-free model
/// `ξ(k+1) = F(ξ(k), τ(k))`, sampled at the scenario's period.
pub trait Model: std::fmt::Debug + Send + Sync {
    /// n.
    fn state_dim(&self) -> usize;
    /// m.
    fn input_dim(&self) -> usize;
    /// g = ∂F/∂τ (n × m; constant for an affine plant).
    fn input_gain(&self) -> DMatrix<Real>;
    /// A = ∂F/∂ξ at the state `x` held by its equilibrium input (n × n).
    fn linearize(&self, x: &[Real]) -> DMatrix<Real>;
    /// One nominal step: `next = F(x, u)`. Must not allocate.
    fn predict(&self, x: &[Real], u: &[Real], next: &mut [Real]);
    /// The input that takes `x` to `next` in one nominal step (the feedforward), when g is
    /// invertible. Must not allocate.
    fn inverse(&self, x: &[Real], next: &[Real], u: &mut [Real]);
    /// The model as `Any`, for a controller that needs a particular kind.
    fn as_any(&self) -> &dyn std::any::Any;
}

settings_object! {
    /// What every model settings type gets for free from `Clone + Serialize`.
    pub trait ModelObject for dyn ModelSettings
}

/// A nominal model as a scenario gives it (`[controller.model]`); a settings type derives
/// `Clone` and `Serialize` and gets [`ModelObject`] from them.
pub trait ModelSettings: ModelObject + std::fmt::Debug + Send + Sync {
    /// Checks every rule (errors name the key under `path`).
    fn check(&self, path: &str) -> Result<(), ConfigError>;
    /// The model, sampled at `dt_s`.
    fn build(&self, dt_s: Real) -> Box<dyn Model>;
}

/// What a plant needs to advance one sample: the current and delayed state and the input that
/// actually reaches it (already delayed and saturated by the simulation).
#[derive(Debug, Clone, Copy)]
pub struct PlantInput<'a> {
    /// Step index k.
    pub step: usize,
    /// ξ(k).
    pub state: &'a [Real],
    /// ξ(k − T1(k)), with the true state delay.
    pub delayed_state: &'a [Real],
    /// τ(k − T2(k)) after saturation, with the true input delay.
    pub applied_input: &'a [Real],
}

/// A discrete-time plant `ξ(k+1) = F(k, ξ(k), ξ(k − T1), τ(k − T2))`, eq. (1).
///
/// The simulation owns the delay lines and hands the plant the delayed signals; the plant never
/// sees the controller or its estimates.
pub trait Plant: Send + Sync {
    /// Dimension n of the state ξ.
    fn state_dim(&self) -> usize;
    /// Dimension m of the input τ.
    fn input_dim(&self) -> usize;
    /// Sampling period T in seconds.
    fn dt_s(&self) -> Real;
    /// Column names of the state components (e.g. `v`, `omega`).
    fn state_names(&self) -> Vec<String>;
    /// Units of the state components, as tables print them (default `-`).
    fn state_units(&self) -> Vec<String> {
        vec!["-".into(); self.state_dim()]
    }
    /// Unit of the inputs, as tables print it (default `-`).
    fn input_unit(&self) -> String {
        "-".into()
    }
    /// ξ(0).
    fn initial_state(&self) -> Vec<Real>;
    /// Length of the auxiliary internal state (0 if none).
    fn aux_dim(&self) -> usize {
        0
    }
    /// The auxiliary state at k = 0.
    fn initial_aux(&self) -> Vec<Real> {
        vec![0.0; self.aux_dim()]
    }
    /// Names of extra signals the plant reports each step (e.g. the soil resistance torques).
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Names of what a controller may measure besides ξ(k) (e.g. the wheel angles its
    /// encoders give), in [`Plant::measure`] order. Default: nothing.
    fn measurement_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Writes the declared measurements at step `step` with state `state` and auxiliary state
    /// `aux`. Must not allocate.
    fn measure(&self, _step: usize, _state: &[Real], _aux: &[Real], _out: &mut [Real]) {}
    /// Advances one sample: writes ξ(k+1) to `next` and the extra signals of step k to
    /// `signals`, and updates `aux` in place. Must not allocate.
    fn step(
        &self,
        input: &PlantInput<'_>,
        aux: &mut [Real],
        next: &mut [Real],
        signals: &mut [Real],
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names a robot plant's settings state without building it are those the built plant
    /// gives (every controller's check and the recording's size read them).
    #[test]
    fn the_robot_plants_name_their_signals_as_their_built_plants_do() {
        let settings: [Box<dyn PlantSettings>; 2] = [
            Box::new(wmr::WmrConfig::default()),
            Box::new(wmr_terra::WmrTerraConfig::default()),
        ];
        for s in settings {
            assert_eq!(
                s.names(0.001),
                PlantNames::of(s.build(0.001).as_ref()),
                "{}",
                s.kind()
            );
        }
    }
}
