//! Controllers behind the small [`Controller`] trait.
//!
//! - [`adp_tracker::AdpTracker`]: the near-optimal tracker of Section IV (eq. (67));
//! - [`servo::AdpServo`]: the ADP servo tracker on the delay-compensated, integral-augmented
//!   error (docs/servo.md);
//! - [`adp_regulator::AdpRegulator`]: the Section III learners on a linear plant;
//! - [`pid::Pid`]: PID with nominal-model feedforward and anti-windup, the baseline a control
//!   engineer would use on the WMR;
//! - [`smith_pi::SmithPi`]: a discrete Smith-predictor PI on the nominal WMR model;
//! - [`lqi::Lqi`]: an LQ servo with integral action on the delay-augmented nominal model;
//! - [`open_loop::OpenLoop`]: a torque schedule, for model validation.
//!
//! # Writing a controller
//!
//! A controller gets, at every step k, an [`Observation`]: the measured state ξ(k) (in the
//! plant's state units: m/s and rad/s for the WMR), the plant's declared extra measurements
//! (for the WMR the wheels' lug phases in rad, as its encoders give them), and the known
//! reference ξ_d, which it may evaluate at any step (ahead of k for preview). It writes the
//! command τ(k) in the plant's input units (N·m per wheel side for the WMR). It never sees the
//! true delays: the command reaches the plant T2(k) samples later, saturated to the actuator
//! limit.
//!
//! ```
//! use tdadp::Real;
//! use tdadp::control::{Controller, Observation};
//!
//! /// A proportional law on each channel: τ_i = gain · (ξ_d,i − ξ_i), in N·m per unit error.
//! struct Proportional {
//!     gain: Real,
//!     desired: Vec<Real>,
//! }
//!
//! impl Controller for Proportional {
//!     fn name(&self) -> &str {
//!         "proportional"
//!     }
//!     fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]) {
//!         obs.reference.desired(obs.step, &mut self.desired);
//!         for (i, u) in command.iter_mut().enumerate() {
//!             *u = self.gain * (self.desired[i] - obs.state[i]);
//!         }
//!     }
//! }
//! ```
//!
//! `control` is the hot path: it must not allocate, lock or do I/O (size every buffer when the
//! controller is built). The other methods have defaults; a learning controller reports its
//! diagnostics and exposes its weights through them.
//!
//! # Built-in kinds
//!
//! Each kind is one module holding its settings (the `[controller]` section of a scenario,
//! checked there), its builder and the controller; [`CONTROLLERS`] lists them. Adding a kind is
//! one module and one line in [`CONTROLLERS`]. A controller of your own needs none of that to
//! run on any scenario's plant, delays and reference: see `tdadp::experiment`.

pub mod adp_regulator;
pub mod adp_tracker;
pub mod design;
pub mod diagnostics;
pub mod disturbance;
pub mod lqi;
pub mod nominal;
pub mod open_loop;
pub mod pid;
pub mod servo;

plain_setting!(disturbance::ObserverConfig);
pub mod smith_pi;

use crate::Real;
use crate::error::{ConfigError, Warning};
use crate::plant::Model;
use crate::reference::Reference;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Periodic state resets for excitation: every `every` steps a fresh episode starts from
/// `U(−amplitude, amplitude)ⁿ` around the origin or around the current state (a lab operator
/// re-placing the system). A learning controller asks for them when it is built; the
/// simulation carries them out and tells the controller ([`Observation::new_episode`]).
#[derive(Debug, Clone)]
pub struct EpisodeResets {
    every: usize,
    amplitude: Real,
    around_current: bool,
    rng: ChaCha8Rng,
}

impl EpisodeResets {
    /// Resets every `every` steps (0: never), seeded; around the current state if
    /// `around_current`, else around the origin.
    pub fn new(every: usize, amplitude: Real, around_current: bool, seed: u64) -> Self {
        EpisodeResets {
            every,
            amplitude,
            around_current,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// At a reset step, writes the new state into `state` and returns true.
    pub fn draw(&mut self, step: usize, state: &mut [Real]) -> bool {
        if self.every == 0 || step == 0 || !step.is_multiple_of(self.every) {
            return false;
        }
        for s in state.iter_mut() {
            let centre = if self.around_current { *s } else { 0.0 };
            *s = centre + self.rng.random_range(-self.amplitude..=self.amplitude);
        }
        true
    }
}

/// What a controller sees at step k. See the module docs.
#[derive(Clone, Copy)]
pub struct Observation<'a> {
    /// Step index k.
    pub step: usize,
    /// The measured ξ(k), in the plant's state units.
    pub state: &'a [Real],
    /// The plant's declared extra measurements at k (named by
    /// [`crate::plant::Plant::measurement_names`]; the WMR's wheel lug phases, rad).
    pub measurements: &'a [Real],
    /// The desired trajectory, known in advance.
    pub reference: &'a dyn Reference,
    /// The system was just re-placed (an excitation reset): the state does not follow from
    /// the previous step and the previous commands.
    pub new_episode: bool,
}

/// The learned weights of a controller, by network, one vector per channel (`weights.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Weights(pub BTreeMap<String, Vec<Vec<Real>>>);

impl Weights {
    /// Reads the weights of a `weights.json` document: `{"schema_version": 2, "weights": {…}}`,
    /// or the bare map of networks that version 1 wrote.
    pub fn from_json(doc: &serde_json::Value) -> Result<Self, String> {
        let map = match doc.get("schema_version") {
            Some(_) => doc.get("weights").ok_or("no `weights` in the document")?,
            None => doc,
        };
        serde_json::from_value(map.clone()).map_err(|e| e.to_string())
    }

    /// The most weight vectors a `weights.json` may hold (networks × channels: a handful).
    pub const MAX_VECTORS: usize = 10_000;

    /// Reads the text of a `weights.json` straight into the typed map (no generic JSON value
    /// first: a document costs about the memory of its numbers), either form of
    /// [`Weights::from_json`]. Before parsing, the arrays are counted on the text (each
    /// vector is one `[`): more than [`Weights::MAX_VECTORS`] + 1 per network is refused,
    /// so that a file of empty arrays cannot cost 24 bytes of vector per 2 bytes of text.
    pub fn from_json_text(text: &str) -> Result<Self, String> {
        let arrays = text.bytes().filter(|b| *b == b'[').count();
        if arrays > 2 * Self::MAX_VECTORS {
            return Err(format!(
                "{arrays} arrays: a weights file holds at most {} weight vectors",
                Self::MAX_VECTORS
            ));
        }
        /// The version-2 document; other fields are skipped without being kept.
        #[derive(Deserialize)]
        struct Document {
            schema_version: Option<serde::de::IgnoredAny>,
            weights: Option<Weights>,
        }
        let doc: Document = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let weights = match (doc.schema_version, doc.weights) {
            (Some(_), Some(w)) => w,
            (Some(_), None) => return Err("no `weights` in the document".into()),
            // Version 1: the bare map of networks.
            (None, _) => serde_json::from_str(text).map_err(|e| e.to_string())?,
        };
        let vectors: usize = weights.0.values().map(Vec::len).sum();
        if vectors > Self::MAX_VECTORS {
            return Err(format!(
                "{vectors} weight vectors, more than the {} allowed",
                Self::MAX_VECTORS
            ));
        }
        Ok(weights)
    }
}

/// What a controller reports at the end of a run, besides its weights: value matrices, gains,
/// residuals (the `controller_report` of `summary.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
#[serde(transparent)]
pub struct ControllerReport(pub serde_json::Map<String, serde_json::Value>);

/// A feedback law `τ(k) = κ(ξ(0..=k), ξ_d)`, possibly learning while it controls. See the
/// module docs for the units and an example.
pub trait Controller: Send {
    /// Short name, e.g. `pid` or `adp-tracker`.
    fn name(&self) -> &str;
    /// Computes the command τ(k). The hot path: must not allocate, lock or do I/O.
    fn control(&mut self, obs: &Observation<'_>, command: &mut [Real]);
    /// Names of the diagnostics this controller reports each step, following the convention of
    /// [`diagnostics`] (weight norms, Bellman residuals, …).
    fn diagnostic_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Writes the current diagnostics, in [`Controller::diagnostic_names`] order. Called every
    /// step: must not allocate.
    fn diagnostics(&self, _out: &mut [Real]) {}
    /// Calls `f(network, channel, weights)` for every learned weight vector, in a fixed order.
    /// Must not allocate.
    fn visit_weights(&self, _f: &mut dyn FnMut(&str, usize, &[Real])) {}
    /// Replaces the weights with `weights` (as [`weights_of`] gives them; a warm start).
    fn load_weights(&mut self, _weights: &Weights) -> Result<(), String> {
        Err(format!(
            "the {} controller has no weights to load",
            self.name()
        ))
    }
    /// What the controller learned or wants recorded at the end of a run.
    fn report(&self) -> ControllerReport {
        ControllerReport::default()
    }
}

/// The controller's weights, collected by network, or None if it has none.
pub fn weights_of(controller: &dyn Controller) -> Option<Weights> {
    let mut map: BTreeMap<String, Vec<Vec<Real>>> = BTreeMap::new();
    controller.visit_weights(&mut |network, channel, w| {
        let entry = map.entry(network.to_string()).or_default();
        if entry.len() <= channel {
            entry.resize(channel + 1, Vec::new());
        }
        entry[channel] = w.to_vec();
    });
    (!map.is_empty()).then_some(Weights(map))
}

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

/// A row-major matrix-vector product `out = M v` on slices (no allocation).
pub(crate) fn mat_vec(m: &nalgebra::DMatrix<Real>, v: &[Real], out: &mut [Real]) {
    for i in 0..m.nrows() {
        out[i] = (0..m.ncols()).map(|j| m[(i, j)] * v[j]).sum();
    }
}
