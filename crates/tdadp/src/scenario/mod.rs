//! Scenarios: a plant, its true delays, an actuator, a reference and a controller, in TOML.
//!
//! The path from text to a running loop has three stages, each testable alone:
//!
//! 1. [`Scenario::from_toml`] parses the text (plus `--set` overrides), rejects unknown keys and
//!    wrong types, and fills defaults;
//! 2. [`Scenario::check`] checks every range and consistency rule once, returning warnings for
//!    settings that are allowed but questionable; a [`CheckedScenario`] exists only after it;
//! 3. [`CheckedScenario::build`] makes the [`Simulation`].
//!
//! Every key, its unit and default are documented in `docs/scenario.md`; the built-in presets
//! ([`presets`]) are TOML files shipped in `scenarios/`.

mod check;
mod parse;
pub mod presets;
pub mod tracker;

use crate::Real;
use crate::control::adp_regulator::{
    AdpRegulator, AdpRegulatorConfig, RegulatorParts, StageCost, make_basis,
};
use crate::control::open_loop::OpenLoop;
use crate::control::pid::{Pid, PidConfig};
use crate::control::{Built, Weights};
use crate::delay::{DelayProfile, DelaySchedule};
use crate::error::{ConfigError, Warning};
use crate::plant::Plant;
use crate::plant::linear::LinearPlant;
use crate::plant::wmr::{Discretization, Wmr, WmrParams};
use crate::reference::{FigureEight, Reference, ReferenceConfig, ReferenceKind, Sinusoid};
use crate::seed::{self, stream_seed};
use crate::sim::{DelayedPlant, PlantSetup, Simulation};
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

pub use parse::{parse_override_value, set_dotted};

/// Version of the layout of `summary.json` and of the scenario format.
pub const SCHEMA_VERSION: u32 = 1;

/// A complete scenario, every default filled in. Serializes to TOML that parses back to the
/// same scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    /// Name, used in output folders and summaries.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Number of steps to run (default 20000).
    pub steps: usize,
    /// Seed of every random process of the run (delays, probing noise).
    pub seed: u64,
    /// Sampling period T, s (default 0.001).
    pub dt_s: Real,
    /// The plant, its initial state and its true delays.
    pub plant: PlantConfig,
    /// Actuator limits.
    pub actuator: ActuatorConfig,
    /// The desired trajectory.
    pub reference: ReferenceConfig,
    /// The controller.
    pub controller: ControllerConfig,
    /// Divergence bounds.
    pub limits: LimitsConfig,
    /// What is recorded.
    pub output: OutputConfig,
}

/// The plant section (`[plant]`), by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PlantConfig {
    /// `kind = "wmr"`: the wheeled mobile robot of Section V.
    Wmr(WmrConfig),
    /// `kind = "linear"`: x(k+1) = A x(k − T1) + B u(k − T2).
    Linear(LinearConfig),
}

/// `[plant]` with `kind = "wmr"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WmrConfig {
    /// Always `wmr`.
    pub kind: String,
    /// `euler` (default, Euler step of eq. (72)) or `literal-73` (eq. (73) as printed).
    pub discretization: Discretization,
    /// ξ(0) = [v, ω], [m/s, rad/s] (default [0, 0]).
    pub initial_state: [Real; 2],
    /// Physical parameters, soil and slope.
    #[serde(flatten)]
    pub params: WmrParams,
    /// The true delays.
    pub delay: DelayConfig,
}

/// `[plant]` with `kind = "linear"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearConfig {
    /// Always `linear`.
    pub kind: String,
    /// A, n × n, rows.
    pub a: Vec<Vec<Real>>,
    /// B, n × m, rows.
    pub b: Vec<Vec<Real>>,
    /// x(0), length n.
    pub x0: Vec<Real>,
    /// The true delays.
    #[serde(default = "DelayConfig::none")]
    pub delay: DelayConfig,
}

/// The true delays of the plant (`[plant.delay]`), in samples. Each total delay is a nominal
/// part plus an uncertain part: `T = T_0 + T_k` with the total kept in `[min, max]`, so
/// `T_k ∈ [min − T_0, max − T_0]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DelayConfig {
    /// T1,0: nominal state delay, samples (default 0).
    pub state_nominal: usize,
    /// Lower bound of the total state delay T1, samples (≥ `state_nominal`; default 0).
    pub state_min: usize,
    /// Upper bound of the total state delay T1, samples (default 0).
    pub state_max: usize,
    /// T2,0: nominal input delay, samples (default 0).
    pub input_nominal: usize,
    /// Lower bound of the total input delay T2, samples (≥ `input_nominal`; default 0).
    pub input_min: usize,
    /// Upper bound of the total input delay T2, samples (default 0).
    pub input_max: usize,
    /// How the uncertain parts move: `constant` (min = max), `random-walk` (slow, default),
    /// `jump` (fast) or `sine`.
    pub profile: DelayProfile,
    /// Samples between moves (`random-walk`, `jump`) or the period (`sine`) (default 500).
    pub hold_steps: usize,
    /// ξ(k) for k < 0 (default: the initial state).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_history: Option<Vec<Real>>,
    /// τ(k) for k < 0 (default: zero).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_history: Option<Vec<Real>>,
}

impl DelayConfig {
    /// No delay at all.
    pub fn none() -> Self {
        DelayConfig {
            state_nominal: 0,
            state_min: 0,
            state_max: 0,
            input_nominal: 0,
            input_min: 0,
            input_max: 0,
            profile: DelayProfile::Constant,
            hold_steps: 500,
            state_history: None,
            input_history: None,
        }
    }
}

impl Default for DelayConfig {
    fn default() -> Self {
        Self::none()
    }
}

/// `[actuator]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// |τ_i| limit on the applied input, N·m (default: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit_nm: Option<Real>,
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
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig { record_every: 1 }
    }
}

/// The controller section (`[controller]`), by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ControllerConfig {
    /// `kind = "pid"`.
    Pid(PidConfig),
    /// `kind = "open-loop"`.
    OpenLoop(OpenLoopConfig),
    /// `kind = "adp-regulator"`: the Section III learners on a linear plant.
    AdpRegulator(Box<AdpRegulatorConfig>),
    /// `kind = "adp-tracker"`: the Section IV tracker.
    AdpTracker(Box<tracker::TrackerConfig>),
}

impl ControllerConfig {
    /// The `kind` string.
    pub fn kind(&self) -> &str {
        match self {
            ControllerConfig::Pid(_) => "pid",
            ControllerConfig::OpenLoop(_) => "open-loop",
            ControllerConfig::AdpRegulator(_) => "adp-regulator",
            ControllerConfig::AdpTracker(_) => "adp-tracker",
        }
    }
}

/// `[controller]` with `kind = "open-loop"`: a piecewise-constant torque schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopConfig {
    /// Always `open-loop`.
    pub kind: String,
    /// Switching times, s, increasing.
    pub times_s: Vec<Real>,
    /// The input from each switching time on, one vector of m values per time, N·m.
    pub torques: Vec<Vec<Real>>,
}

const TOP_KEYS: [&str; 11] = [
    "name",
    "description",
    "steps",
    "seed",
    "dt_s",
    "plant",
    "actuator",
    "reference",
    "controller",
    "limits",
    "output",
];

impl Scenario {
    /// Parses a scenario from TOML text, applying `overrides` (`key`, `value`) first.
    /// `origin` names the source in error messages (a file path or a preset name).
    pub fn from_toml(
        text: &str,
        origin: &str,
        overrides: &[(String, Value)],
    ) -> Result<Self, ConfigError> {
        let mut table = parse::parse_table(text, origin)?;
        for (key, value) in overrides {
            set_dotted(&mut table, key, value.clone())?;
        }
        Self::from_table(table)
    }

    /// Builds a scenario from a TOML table.
    pub fn from_table(mut t: Table) -> Result<Self, ConfigError> {
        if let Some(unknown) = t.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
            return Err(ConfigError::Parse {
                message: format!(
                    "`{unknown}`: unknown key (expected one of {})",
                    TOP_KEYS.join(", ")
                ),
            });
        }
        let name: String = parse::take(&mut t, "name", "")?.unwrap_or_else(|| "unnamed".into());
        let description = parse::take(&mut t, "description", "")?.unwrap_or_default();
        let steps = parse::take(&mut t, "steps", "")?.unwrap_or(20_000);
        let seed = parse::take(&mut t, "seed", "")?.unwrap_or(0);
        let dt_s = parse::take(&mut t, "dt_s", "")?.unwrap_or(0.001);
        let plant_value = t.remove("plant").ok_or_else(|| ConfigError::Parse {
            message: "`plant`: missing (a scenario needs a [plant] table)".into(),
        })?;
        let plant = parse_plant(plant_value)?;
        let actuator = parse::take(&mut t, "actuator", "")?.unwrap_or_default();
        let reference = match t.remove("reference") {
            Some(v) => parse::from_value(v, "reference")?,
            None => ReferenceConfig {
                kind: match plant {
                    PlantConfig::Wmr(_) => ReferenceKind::Paper,
                    PlantConfig::Linear(_) => ReferenceKind::Zero,
                },
                ..ReferenceConfig::default()
            },
        };
        let controller_value = t.remove("controller").ok_or_else(|| ConfigError::Parse {
            message: "`controller`: missing (a scenario needs a [controller] table)".into(),
        })?;
        let controller = parse_controller(controller_value)?;
        let limits = parse::take(&mut t, "limits", "")?.unwrap_or_default();
        let output = parse::take(&mut t, "output", "")?.unwrap_or_default();
        Ok(Scenario {
            name,
            description,
            steps,
            seed,
            dt_s,
            plant,
            actuator,
            reference,
            controller,
            limits,
            output,
        })
    }

    /// This scenario as TOML text (every key, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes")
    }

    /// Checks every rule; returns the checked scenario and its warnings.
    pub fn check(self) -> Result<CheckedScenario, ConfigError> {
        let warnings = check::check(&self)?;
        Ok(CheckedScenario {
            scenario: self,
            warnings,
        })
    }
}

fn parse_plant(value: Value) -> Result<PlantConfig, ConfigError> {
    let kind = parse::kind_of(&value, "plant", None)?;
    match kind.as_str() {
        "wmr" => {
            let Value::Table(mut t) = value else {
                unreachable!("kind_of found a key")
            };
            t.remove("kind");
            let discretization =
                parse::take(&mut t, "discretization", "plant")?.unwrap_or(Discretization::Euler);
            let initial_state =
                parse::take(&mut t, "initial_state", "plant")?.unwrap_or([0.0, 0.0]);
            let delay = parse::take(&mut t, "delay", "plant")?.unwrap_or_default();
            let params = parse::from_value(Value::Table(t), "plant")?;
            Ok(PlantConfig::Wmr(WmrConfig {
                kind,
                discretization,
                initial_state,
                params,
                delay,
            }))
        }
        "linear" => Ok(PlantConfig::Linear(parse::from_value(value, "plant")?)),
        other => Err(ConfigError::invalid(
            "plant.kind",
            format!("\"{other}\""),
            "\"wmr\" or \"linear\"",
        )),
    }
}

fn parse_controller(value: Value) -> Result<ControllerConfig, ConfigError> {
    let kind = parse::kind_of(&value, "controller", None)?;
    match kind.as_str() {
        "pid" => Ok(ControllerConfig::Pid(parse::from_value(
            value,
            "controller",
        )?)),
        "open-loop" => Ok(ControllerConfig::OpenLoop(parse::from_value(
            value,
            "controller",
        )?)),
        "adp-regulator" => Ok(ControllerConfig::AdpRegulator(Box::new(parse::from_value(
            value,
            "controller",
        )?))),
        "adp-tracker" => Ok(ControllerConfig::AdpTracker(Box::new(parse::from_value(
            value,
            "controller",
        )?))),
        other => Err(ConfigError::invalid(
            "controller.kind",
            format!("\"{other}\""),
            "\"pid\", \"open-loop\", \"adp-regulator\" or \"adp-tracker\"",
        )),
    }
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
        let s = &self.scenario;
        let (plant, delay): (Box<dyn Plant>, &DelayConfig) = match &s.plant {
            PlantConfig::Wmr(w) => (
                Box::new(Wmr {
                    params: w.params.clone(),
                    dt_s: s.dt_s,
                    discretization: w.discretization,
                    initial_state: w.initial_state,
                }),
                &w.delay,
            ),
            PlantConfig::Linear(l) => (
                Box::new(LinearPlant {
                    a: check::matrix(&l.a),
                    b: check::matrix(&l.b),
                    x0: nalgebra::DVector::from_column_slice(&l.x0),
                    dt_s: s.dt_s,
                }),
                &l.delay,
            ),
        };
        let n = plant.state_dim();
        let reference = build_reference(s, n);
        if record {
            // The recorded trajectory is held in memory until the run ends: refuse a recording
            // that would not fit rather than abort on an allocation failure.
            const BUDGET_BYTES: usize = 4 << 30;
            let rows = s.steps / s.output.record_every + 1;
            let bytes = rows
                .saturating_mul(64)
                .saturating_mul(std::mem::size_of::<Real>());
            if bytes > BUDGET_BYTES {
                return Err(ConfigError::invalid(
                    "output.record_every",
                    s.output.record_every,
                    format!(
                        "a value that keeps the recorded rows under 4 GiB (at least {})",
                        s.steps / (BUDGET_BYTES / 512) + 1
                    ),
                ));
            }
        }
        let limit = s.actuator.torque_limit_nm;
        let controller = match &s.controller {
            ControllerConfig::Pid(c) => {
                let PlantConfig::Wmr(w) = &s.plant else {
                    unreachable!("check() requires the wmr plant for pid")
                };
                Built::new(Box::new(Pid::new(
                    c.clone(),
                    w.params.clone(),
                    s.dt_s,
                    limit,
                )))
            }
            ControllerConfig::AdpRegulator(c) => {
                let PlantConfig::Linear(l) = &s.plant else {
                    unreachable!("check() requires the linear plant for adp-regulator")
                };
                let seed = stream_seed(s.seed, seed::REGULATOR);
                Built {
                    controller: Box::new(build_regulator(c, l, s.dt_s, seed)),
                    resets: AdpRegulator::resets(c, seed),
                }
            }
            ControllerConfig::AdpTracker(c) => {
                let mut built = tracker::build_tracker(c, s, stream_seed(s.seed, seed::TRACKER))?;
                match (weights, &c.initial_weights) {
                    (Some(w), _) => built.controller.load_weights(w).map_err(|e| {
                        ConfigError::invalid(
                            "controller.initial_weights",
                            c.initial_weights.as_deref().unwrap_or("(given)"),
                            format!("weights for this controller's bases: {e}"),
                        )
                    })?,
                    (None, Some(path)) => {
                        return Err(ConfigError::invalid(
                            "controller.initial_weights",
                            path,
                            "a weights.json read by the caller (build_with_weights)",
                        ));
                    }
                    (None, None) => {}
                }
                built
            }
            ControllerConfig::OpenLoop(c) => Built::new(Box::new(OpenLoop {
                dt_s: s.dt_s,
                times_s: c.times_s.clone(),
                torques: c.torques.clone(),
            })),
        };
        let setup = PlantSetup {
            state_delay: DelaySchedule::new(
                delay.state_min,
                delay.state_max,
                delay.profile,
                delay.hold_steps,
                stream_seed(s.seed, seed::STATE_DELAY),
            ),
            input_delay: DelaySchedule::new(
                delay.input_min,
                delay.input_max,
                delay.profile,
                delay.hold_steps,
                stream_seed(s.seed, seed::INPUT_DELAY),
            ),
            state_history: delay
                .state_history
                .clone()
                .unwrap_or_else(|| plant.initial_state()),
            input_history: delay
                .input_history
                .clone()
                .unwrap_or_else(|| vec![0.0; plant.input_dim()]),
            input_limit: limit,
            state_abs_max: s.limits.state_abs_max,
            command_abs_max: s.limits.command_abs_max,
            measurement_noise: None,
        };
        let pose = matches!(s.plant, PlantConfig::Wmr(_));
        let sim = Simulation::new(
            DelayedPlant::new(plant, setup),
            controller,
            reference,
            s.steps,
            s.limits.diagnostic_abs_max,
        )
        .log_learning();
        Ok(if record {
            sim.record(s.output.record_every, pose)
        } else {
            sim
        })
    }
}

/// The desired trajectory of a scenario for an n-state plant.
pub fn build_reference(s: &Scenario, n: usize) -> Box<dyn Reference> {
    match s.reference.kind {
        ReferenceKind::Paper => Box::new(Sinusoid::paper(s.dt_s)),
        ReferenceKind::Constant => Box::new(Sinusoid::constant(s.dt_s, s.reference.value.clone())),
        ReferenceKind::Zero => Box::new(Sinusoid::constant(s.dt_s, vec![0.0; n])),
        ReferenceKind::Sinusoid => Box::new(Sinusoid {
            dt_s: s.dt_s,
            offset: s.reference.offset.clone(),
            amplitude: s.reference.amplitude.clone(),
            frequency_rad_s: s.reference.frequency_rad_s.clone(),
            phase_rad: s.reference.phase_rad.clone(),
        }),
        ReferenceKind::FigureEight => Box::new(FigureEight {
            dt_s: s.dt_s,
            size_m: s.reference.size_m,
            period_s: s.reference.period_s,
        }),
    }
}

fn zeros_or(m: &Option<Vec<Vec<Real>>>, r: usize) -> nalgebra::DMatrix<Real> {
    m.as_ref()
        .map_or_else(|| nalgebra::DMatrix::zeros(r, r), |m| check::matrix(m))
}

/// Assembles the Section III regulator from its (checked) settings and the linear plant.
fn build_regulator(
    c: &AdpRegulatorConfig,
    l: &LinearConfig,
    dt_s: Real,
    seed: u64,
) -> AdpRegulator {
    let b = check::matrix(&l.b);
    let n = b.nrows();
    let q_dist = c.disturbance_inputs;
    let m_u = b.ncols() - q_dist;
    let g = b.columns(0, m_u).into_owned();
    let e = if q_dist > 0 {
        b.columns(m_u, q_dist).into_owned()
    } else {
        nalgebra::DMatrix::identity(n, n)
    };
    let critic_basis = make_basis(c.critic_basis, n, c);
    let action_basis = make_basis(c.action_basis, n, c);
    let resistance_basis = c.q0.as_ref().map(|_| make_basis(c.resistance_basis, n, c));
    // τ = −K0 ξ: the linear block of the action weights is −K0ᵀ (row-major L × m), the rest 0.
    let k0 = check::matrix(&c.initial_gain);
    let mut action_initial = vec![0.0; action_basis.len() * m_u];
    for j in 0..n {
        for col in 0..m_u {
            action_initial[j * m_u + col] = -k0[(col, j)];
        }
    }
    let critic_initial = c
        .initial_critic
        .clone()
        .unwrap_or_else(|| vec![0.0; critic_basis.len()]);
    let cost = StageCost {
        q: [check::matrix(&c.q), zeros_or(&c.q2, n), zeros_or(&c.q3, n)],
        r: [
            check::matrix(&c.r),
            zeros_or(&c.r2, m_u),
            zeros_or(&c.r3, m_u),
        ],
        q0: c.q0.as_ref().map(|m| check::matrix(m)),
    };
    AdpRegulator::new(
        c,
        dt_s,
        seed,
        RegulatorParts {
            critic_basis,
            action_basis,
            resistance_basis,
            critic_initial,
            action_initial,
            g,
            e,
            drives_disturbance: q_dist > 0,
            cost,
        },
    )
}
