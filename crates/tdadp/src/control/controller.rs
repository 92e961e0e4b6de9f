//! The interface between a controller and the simulation: [`Controller`], what it sees each
//! step ([`Observation`]), what it learned ([`Weights`], [`ControllerReport`]) and the
//! excitation it may ask for ([`EpisodeResets`]). See the docs of [`crate::control`].

use crate::Real;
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

/// A row-major matrix-vector product `out = M v` on slices (no allocation).
pub(crate) fn mat_vec(m: &nalgebra::DMatrix<Real>, v: &[Real], out: &mut [Real]) {
    for i in 0..m.nrows() {
        out[i] = (0..m.ncols()).map(|j| m[(i, j)] * v[j]).sum();
    }
}
