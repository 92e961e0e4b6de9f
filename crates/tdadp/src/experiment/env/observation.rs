//! What the agent sees: the names and bounds of the observation's blocks (the time, the
//! measured state, the declared measurements, the reference and its previews, the commands in
//! flight), as the module docs of [`super`] list them.

use super::EnvSpec;
use crate::Real;

/// Names and bounds of the observation's components (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationLayout {
    /// One name per component.
    pub names: Vec<String>,
    /// Lower bounds.
    pub low: Vec<Real>,
    /// Upper bounds.
    pub high: Vec<Real>,
    /// n.
    pub state_dim: usize,
    /// m.
    pub input_dim: usize,
    /// q, the declared measurements.
    pub measurement_dim: usize,
    /// D, the commands in flight.
    pub in_flight: usize,
}

impl ObservationLayout {
    /// The number of components.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are none (never for a scenario).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Offset of the measured state.
    pub fn state_offset(&self) -> usize {
        1
    }

    /// Offset of the declared measurements.
    pub fn measurement_offset(&self) -> usize {
        1 + self.state_dim
    }

    /// Offset of ξ_d(k) (the four reference blocks follow each other).
    pub fn reference_offset(&self) -> usize {
        1 + self.state_dim + self.measurement_dim
    }

    /// Offset of τ(k − 1) (the commands in flight).
    pub fn in_flight_offset(&self) -> usize {
        self.reference_offset() + 4 * self.state_dim
    }
}

/// The observation's names and bounds (see the module docs).
pub(super) fn layout(
    spec: &EnvSpec,
    measurement_names: &[String],
    state_bound: Real,
    command_bound: Real,
    in_flight: usize,
) -> ObservationLayout {
    let (n, m) = (spec.state_dim, spec.input_dim);
    let mut names = vec!["t_s".to_string()];
    let mut low = vec![0.0];
    let mut high = vec![spec.steps as Real * spec.dt_s];
    let mut block = |prefix: &str, bound: Real, names_of: &[String]| {
        for s in names_of {
            names.push(format!("{prefix}{s}"));
            low.push(-bound);
            high.push(bound);
        }
    };
    block("y_", state_bound, &spec.state_names);
    // Declared measurements (wheel angles) grow without bound in principle; a finite box keeps
    // the space well defined.
    block("", MEASUREMENT_BOUND, measurement_names);
    for prefix in ["ref_", "ref_next_", "ref_preview_", "ref_preview_next_"] {
        block(prefix, state_bound, &spec.state_names);
    }
    for j in 1..=in_flight {
        let lagged: Vec<String> = (1..=m).map(|i| format!("tau{i}_lag{j}")).collect();
        block("", command_bound, &lagged);
    }
    ObservationLayout {
        names,
        low,
        high,
        state_dim: n,
        input_dim: m,
        measurement_dim: measurement_names.len(),
        in_flight,
    }
}

/// The bound declared for the plant's extra measurements in the observation box.
pub const MEASUREMENT_BOUND: Real = 1e9;
