//! The registry of controller kinds: [`CONTROLLERS`], what a kind is ([`ControllerKind`]),
//! the settings a scenario gives one ([`ControllerSettings`]), what they are checked against
//! and built with ([`ControllerContext`]) and what a build gives ([`Built`]).

use super::controller::{Controller, EpisodeResets, Weights};
use super::{adp_regulator, adp_tracker, lqi, open_loop, pid, servo, smith_pi};
use crate::Real;
use crate::error::{ConfigError, Warning};
use crate::plant::Model;
use crate::reference::Reference;
use serde::{Deserialize, Serialize};

/// A built controller with the excitation protocol it asks the simulation to carry out.
pub struct Built {
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// Episode resets the simulation should perform (None: none).
    pub resets: Option<EpisodeResets>,
}

impl Built {
    /// A controller without resets.
    pub fn new(controller: Box<dyn Controller>) -> Self {
        Built {
            controller,
            resets: None,
        }
    }
}

/// Every built-in kind of controller a scenario can name (`[controller] kind = …`).
pub const CONTROLLERS: &[ControllerKind] = &[
    pid::KIND,
    smith_pi::KIND,
    lqi::KIND,
    open_loop::KIND,
    adp_regulator::KIND,
    adp_tracker::KIND,
    servo::KIND,
];

pub use crate::config::ReadSettings;

/// A kind of controller: its name in a scenario and how its settings are read.
#[derive(Debug, Clone, Copy)]
pub struct ControllerKind {
    /// `kind` in `[controller]`.
    pub name: &'static str,
    /// One line for the docs.
    pub summary: &'static str,
    /// Reads the `[controller]` table (without `kind` and `model`) at the dotted path given.
    pub read: ReadSettings<dyn ControllerSettings>,
}

/// Reads settings of type `T` from a table (the `read` of a [`ControllerKind`]).
pub fn read_settings<T>(
    value: toml::Value,
    path: &str,
) -> Result<Box<dyn ControllerSettings>, ConfigError>
where
    T: ControllerSettings + serde::de::DeserializeOwned + 'static,
{
    Ok(Box::new(crate::config::from_value::<T>(value, path)?))
}

/// What a controller knows of the plant, declared in every comparison table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKnowledge {
    /// Nothing: it acts on the measurements alone.
    None,
    /// The input gain g (the actuator map), nothing of the dynamics.
    InputGain,
    /// A nominal model of the plant (`[controller.model]`), which need not be the true plant.
    Nominal,
    /// The true plant.
    Exact,
}

impl ModelKnowledge {
    /// How comparison tables print it.
    pub fn label(self) -> &'static str {
        match self {
            ModelKnowledge::None => "none",
            ModelKnowledge::InputGain => "g only",
            ModelKnowledge::Nominal => "nominal model",
            ModelKnowledge::Exact => "exact",
        }
    }
}

/// What a controller's settings are checked against and built with: the plant's shape, the
/// sampling period, the reference, the nominal model (for a controller that uses one), the
/// actuator limit it knows and its seed.
pub struct ControllerContext<'a> {
    /// The plant's kind (`wmr`, `linear`).
    pub plant_kind: &'a str,
    /// n.
    pub state_dim: usize,
    /// m.
    pub input_dim: usize,
    /// T, s.
    pub dt_s: Real,
    /// Steps planned.
    pub steps: usize,
    /// The scenario seed (each controller derives its own streams, [`crate::seed`]).
    pub seed: u64,
    /// The actuator limit on the applied input, which the controller may know.
    pub input_limit: Option<Real>,
    /// The desired trajectory.
    pub reference: &'a dyn Reference,
    /// The nominal model, for a controller whose knowledge is at least g.
    pub model: Option<&'a dyn Model>,
    /// Names of the plant's declared measurements ([`Observation::measurements`]).
    pub measurement_names: Vec<String>,
    /// Whether the plant has delays at all (for the checks of settings that ignore them; a
    /// controller never learns the true delays).
    pub plant_has_delays: bool,
}

impl ControllerContext<'_> {
    /// The nominal model, or an error naming the controller (the scenario layer gives one to
    /// every controller that declares it uses one).
    pub fn model(&self) -> Result<&dyn Model, ConfigError> {
        self.model.ok_or_else(|| {
            ConfigError::invalid(
                "controller.model",
                "none",
                "a nominal model (this controller uses one)",
            )
        })
    }
}

settings_object! {
    /// What every controller settings type gets for free from `Clone + Serialize`: its TOML
    /// keys, a boxed copy and `Any`; nothing to write by hand.
    pub trait SettingsObject for dyn ControllerSettings
}

/// The settings of a controller as a scenario gives them: checked, then built. A settings
/// type derives `Clone` and `Serialize` and gets [`SettingsObject`] (its TOML, a boxed copy)
/// from them.
pub trait ControllerSettings: SettingsObject + std::fmt::Debug + Send + Sync {
    /// The kind.
    fn kind(&self) -> &'static str;
    /// What the controller knows of the plant (None: it gets no `[controller.model]`).
    fn knowledge(&self) -> ModelKnowledge;
    /// The lug count N the controller is told, if it models the lug ripple (wheel-design
    /// knowledge beyond the nominal model, stated in every comparison table). Default: none.
    fn lug_model(&self) -> Option<u32> {
        None
    }
    /// Checks every rule against the context (errors name the key under `controller.`);
    /// returns warnings for settings that are allowed but questionable.
    fn check(&self, ctx: &ControllerContext<'_>) -> Result<Vec<Warning>, ConfigError>;
    /// The controller, starting from `weights` if given (a warm start).
    fn build(
        &self,
        ctx: &ControllerContext<'_>,
        weights: Option<&Weights>,
    ) -> Result<Built, ConfigError>;
    /// A `weights.json` the controller starts from, as a path the caller reads (relative to
    /// the scenario file), if the settings name one.
    fn initial_weights(&self) -> Option<&str> {
        None
    }
    /// How many diagnostics the built controller reports (its
    /// [`Controller::diagnostic_names`]), if the settings know without building: the
    /// scenario's check sizes the recorded trajectory with it. None (the default): the check
    /// builds the controller once to count them.
    fn diagnostic_count(&self, _ctx: &ControllerContext<'_>) -> Option<usize> {
        None
    }
}
