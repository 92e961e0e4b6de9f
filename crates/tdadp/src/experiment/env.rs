//! A step-by-step environment over any scenario's plant, with its true delays, actuator limit,
//! sensor and reference: `reset(seed)` and `step(command)`, for an agent outside the library
//! (a reinforcement-learning policy, the Python package's Gymnasium environment, a
//! hardware-in-the-loop harness).
//!
//! The environment runs the same [`crate::sim::Simulation`] as [`super::run`], with the
//! command of every step given from outside ([`crate::sim::Simulation::step_commanded`]): the
//! same delays, saturation, divergence checks and metrics, so that a built-in controller driven
//! step by step ([`BuiltinPolicy`]) gives the bits of [`super::run`].
//!
//! # What the agent sees (the observation, [`ObservationLayout`])
//!
//! What a controller of the scenario may see at step k, flattened, in this order (n states,
//! m inputs, q declared measurements, D = the declared upper bound of the input delay):
//!
//! | block | length | content |
//! |---|---|---|
//! | `t_s` | 1 | time k·T, s (a controller may evaluate the known reference at any step) |
//! | `y_<state>` | n | the measured state ξ(k) (with the sensor's noise, if any) |
//! | `<measurement>` | q | the plant's declared measurements (the WMR's lug phases, rad) |
//! | `ref_<state>` | n | ξ_d(k) |
//! | `ref_next_<state>` | n | ξ_d(k + 1) |
//! | `ref_preview_<state>` | n | ξ_d(k + T̂2) |
//! | `ref_preview_next_<state>` | n | ξ_d(k + T̂2 + 1) |
//! | `<input>_lag<j>` | D·m | the commands τ(k − j) sent before, j = 1 … D (the most recent first): those that may still be in flight |
//!
//! T̂1, T̂2 are the middles of the declared delay bounds (`tuning.declared_delay`, by default
//! the plant's `[plant.delay]` bounds), never the true delays, which stay hidden.
//!
//! # Reward
//!
//! `reward(k) = −r(k)`, the stage cost of eq. (20) on the tracking error e = ξ − ξ_d (true
//! state, as the metrics) and the command, without the resistance term (Δ is not measured):
//!
//! ```text
//! r(k) = Σ_i [p1 e_i² + 2 p2 e_i e_i(k−T̂1) + p3 e_i(k−T̂1)²] + Σ_j [s1 τ_j² + 2 s2 τ_j τ_j(k−T̂2) + s3 τ_j(k−T̂2)²]
//! ```
//!
//! with the weights P1–P3, S1–S3 of the scenario's ADP tracker (`controller.p1` …), or for a
//! scenario with another controller the tracker's defaults (p1 = 1, p3 = 0.1, s1 = 0.01, the
//! others 0). Errors before k = 0 are e(0); commands before 0 are the input history. A step
//! that diverges ends the episode (`terminated`) with the cost at the divergence bounds.

use crate::Real;
use crate::control::adp_tracker::TrackerConfig;
use crate::control::{Built, Controller, Observation};
use crate::error::ConfigError;
use crate::reference::Reference;
use crate::scenario::CheckedScenario;
use crate::seed::stream_seed;
use crate::sim::{RunResult, Simulation, Termination};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

/// The seed stream of an environment's episode seeds (after a seeded reset).
const EPISODES: u64 = 0xE0;
/// The seed stream of an episode's scenario draws.
const DRAWS: u64 = 0xE1;

/// A distribution a scenario key is drawn from at every reset.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Uniform in [low, high] (a float).
    Uniform(Real, Real),
    /// An integer in low ..= high, uniformly.
    Integers(i64, i64),
    /// One of the values, uniformly.
    Choice(Vec<Value>),
}

/// A scenario key drawn at every reset (e.g. `plant.soil.k_rc` uniform in [0.05, 0.2]).
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioDraw {
    /// The dotted key, as `--set` takes it.
    pub key: String,
    /// Its distribution.
    pub distribution: Distribution,
}

/// How an environment is set up.
#[derive(Debug, Clone, Default)]
pub struct EnvOptions {
    /// Actions in [−1, 1], scaled to the actuator limit (default: actions in input units).
    pub normalized_actions: bool,
    /// Record the trajectory (every `output.record_every` steps), for [`Env::finish`].
    pub record: bool,
    /// Scenario keys drawn anew at every reset, from the episode's seed.
    pub draws: Vec<ScenarioDraw>,
}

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

/// What one step gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// −r(k), eq. (20) (see the module docs).
    pub reward: Real,
    /// The run diverged at this step.
    pub terminated: bool,
    /// The scenario's steps are done.
    pub truncated: bool,
}

/// The stage cost's weights (diagonals), per state and per input.
#[derive(Debug, Clone, PartialEq)]
pub struct StageWeights {
    /// p1, p2, p3 per state channel.
    pub state: [Vec<Real>; 3],
    /// s1, s2, s3 per input channel.
    pub input: [Vec<Real>; 3],
}

impl StageWeights {
    /// The scenario's tracker weights where they fit the plant, else the tracker's defaults
    /// for every channel.
    fn of(checked: &CheckedScenario) -> Self {
        let s = checked.scenario();
        let (n, m) = s.plant.dims();
        let defaults = TrackerConfig::default();
        let tracker = s.controller.as_any().downcast_ref::<TrackerConfig>();
        let pick = |own: Option<&Vec<Real>>, default: &[Real], len: usize| -> Vec<Real> {
            match own {
                Some(v) if v.len() == len => v.clone(),
                _ => vec![default[0]; len],
            }
        };
        StageWeights {
            state: [
                pick(tracker.map(|t| &t.p1), &defaults.p1, n),
                pick(tracker.map(|t| &t.p2), &defaults.p2, n),
                pick(tracker.map(|t| &t.p3), &defaults.p3, n),
            ],
            input: [
                pick(tracker.map(|t| &t.s1), &defaults.s1, m),
                pick(tracker.map(|t| &t.s2), &defaults.s2, m),
                pick(tracker.map(|t| &t.s3), &defaults.s3, m),
            ],
        }
    }

    /// r(k) of eq. (20) without the resistance term.
    pub fn cost(&self, e: &[Real], e_del: &[Real], u: &[Real], u_del: &[Real]) -> Real {
        let [p1, p2, p3] = &self.state;
        let [s1, s2, s3] = &self.input;
        let mut r = 0.0;
        for i in 0..e.len() {
            r += p1[i] * e[i] * e[i] + 2.0 * p2[i] * e[i] * e_del[i] + p3[i] * e_del[i] * e_del[i];
        }
        for j in 0..u.len() {
            r += s1[j] * u[j] * u[j] + 2.0 * s2[j] * u[j] * u_del[j] + s3[j] * u_del[j] * u_del[j];
        }
        r
    }
}

/// A fixed-size history of vectors, the most recent first (no allocation after `new`).
#[derive(Debug, Clone)]
struct History {
    dim: usize,
    len: usize,
    head: usize,
    data: Vec<Real>,
}

impl History {
    fn new(dim: usize, len: usize) -> Self {
        History {
            dim,
            len: len.max(1),
            head: 0,
            data: vec![0.0; dim * len.max(1)],
        }
    }

    fn fill(&mut self, v: &[Real]) {
        for row in self.data.chunks_mut(self.dim.max(1)) {
            row[..self.dim].copy_from_slice(v);
        }
        self.head = 0;
    }

    fn push(&mut self, v: &[Real]) {
        self.head = (self.head + self.len - 1) % self.len;
        let at = self.head * self.dim;
        self.data[at..at + self.dim].copy_from_slice(v);
    }

    /// The vector pushed `lag` pushes ago (0: the last one).
    fn get(&self, lag: usize) -> &[Real] {
        let at = ((self.head + lag) % self.len) * self.dim;
        &self.data[at..at + self.dim]
    }
}

/// The controller of an environment's simulation: the agent gives every command.
struct External;

impl Controller for External {
    fn name(&self) -> &str {
        "external"
    }
    fn control(&mut self, _obs: &Observation<'_>, _command: &mut [Real]) {}
}

/// The shape of an environment: dimensions, delay estimates and bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// n.
    pub state_dim: usize,
    /// m.
    pub input_dim: usize,
    /// T, s.
    pub dt_s: Real,
    /// Steps of an episode (the scenario's `steps`).
    pub steps: usize,
    /// T̂1, T̂2: the middles of the declared delay bounds.
    pub delay_estimates: (usize, usize),
    /// The bound of every command component: the actuator limit, or the divergence bound on
    /// commands when the scenario has none.
    pub action_bound: Real,
    /// Actions in [−1, 1], scaled by `action_bound`.
    pub normalized_actions: bool,
    /// Names of the state components.
    pub state_names: Vec<String>,
}

/// A scenario's plant as an environment. See the module docs.
pub struct Env {
    base: CheckedScenario,
    draws: Vec<ScenarioDraw>,
    record: bool,
    spec: EnvSpec,
    layout: ObservationLayout,
    weights: StageWeights,
    divergence_cost: Real,
    command_bound: Real,
    sim: Option<Simulation>,
    episode: Option<CheckedScenario>,
    default_seed: u64,
    episode_seed: u64,
    episodes: Option<ChaCha8Rng>,
    ended: bool,
    command: Vec<Real>,
    commands: History,
    errors: History,
    xd: Vec<Real>,
    error: Vec<Real>,
}

impl Env {
    /// The environment of `checked` (reset it before the first step). Errors name the key of
    /// a draw that does not apply.
    pub fn new(checked: &CheckedScenario, options: &EnvOptions) -> Result<Self, ConfigError> {
        let s = checked.scenario();
        let (n, m) = s.plant.dims();
        let declared = s.tuning.declared(&s.delay);
        let t1 = (declared.state_min + declared.state_max) / 2;
        let t2 = (declared.input_min + declared.input_max) / 2;
        let in_flight = declared.input_max;
        let plant = s.plant.build(s.dt_s);
        let state_names = plant.state_names();
        let measurement_names = plant.measurement_names();
        let action_bound = s
            .actuator
            .torque_limit_nm
            .unwrap_or(s.limits.command_abs_max);
        let spec = EnvSpec {
            state_dim: n,
            input_dim: m,
            dt_s: s.dt_s,
            steps: s.steps,
            delay_estimates: (t1, t2),
            action_bound,
            normalized_actions: options.normalized_actions,
            state_names: state_names.clone(),
        };
        let layout = layout(
            &spec,
            &measurement_names,
            s.limits.state_abs_max,
            s.limits.command_abs_max,
            in_flight,
        );
        let weights = StageWeights::of(checked);
        let worst_e = vec![s.limits.state_abs_max; n];
        let worst_u = vec![s.limits.command_abs_max; m];
        let divergence_cost = weights
            .cost(&worst_e, &worst_e, &worst_u, &worst_u)
            .abs()
            .min(Real::MAX);
        for d in &options.draws {
            check_draw(d)?;
        }
        let env = Env {
            base: checked.clone(),
            draws: options.draws.clone(),
            record: options.record,
            layout,
            weights,
            divergence_cost,
            command_bound: s.limits.command_abs_max,
            sim: None,
            episode: None,
            default_seed: s.seed,
            episode_seed: s.seed,
            episodes: None,
            ended: true,
            command: vec![0.0; m],
            commands: History::new(m, in_flight.max(t2) + 1),
            errors: History::new(n, t1 + 1),
            xd: vec![0.0; n],
            error: vec![0.0; n],
            spec,
        };
        // Every draw must give a scenario that checks: try the draws of the default seed.
        if !env.draws.is_empty() {
            env.episode_scenario(env.default_seed)?;
        }
        Ok(env)
    }

    /// Another environment of the same scenario and options, not reset yet.
    pub fn replica(&self) -> Env {
        Env {
            base: self.base.clone(),
            draws: self.draws.clone(),
            record: self.record,
            spec: self.spec.clone(),
            layout: self.layout.clone(),
            weights: self.weights.clone(),
            divergence_cost: self.divergence_cost,
            command_bound: self.command_bound,
            sim: None,
            episode: None,
            default_seed: self.default_seed,
            episode_seed: self.default_seed,
            episodes: None,
            ended: true,
            command: self.command.clone(),
            commands: self.commands.clone(),
            errors: self.errors.clone(),
            xd: self.xd.clone(),
            error: self.error.clone(),
        }
    }

    /// The seed of the first unseeded reset (default: the scenario's seed).
    pub fn set_default_seed(&mut self, seed: u64) {
        self.default_seed = seed;
    }

    /// The shape of the environment.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// The observation's layout.
    pub fn layout(&self) -> &ObservationLayout {
        &self.layout
    }

    /// The reward's weights.
    pub fn weights(&self) -> &StageWeights {
        &self.weights
    }

    /// The scenario the environment was made of.
    pub fn scenario(&self) -> &CheckedScenario {
        &self.base
    }

    /// The scenario of the current episode: the base with the episode's seed and draws (None
    /// before the first reset).
    pub fn episode(&self) -> Option<&CheckedScenario> {
        self.episode.as_ref()
    }

    /// The seed of the current episode.
    pub fn episode_seed(&self) -> u64 {
        self.episode_seed
    }

    /// The current step k.
    pub fn step_index(&self) -> usize {
        self.sim.as_ref().map_or(0, Simulation::steps_done)
    }

    /// The tracking error e(k) = ξ(k) − ξ_d(k) of the current step (true state).
    pub fn tracking_error(&self) -> &[Real] {
        &self.error
    }

    /// The true state ξ(k) (for diagnostics; not part of the observation).
    pub fn true_state(&self) -> &[Real] {
        self.sim.as_ref().map_or(&[], |s| s.plant().state())
    }

    /// The true delays (T1, T2) of the last step (for diagnostics; hidden from the agent).
    pub fn true_delays(&self) -> (usize, usize) {
        self.sim.as_ref().map_or((0, 0), |s| s.plant().delays())
    }

    /// The simulation of the current episode (None before the first reset).
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// The episode's scenario: the base with the episode's seed and draws.
    fn episode_scenario(&self, seed: u64) -> Result<CheckedScenario, ConfigError> {
        if self.draws.is_empty() {
            return Ok(self.base.with_seed(seed));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(seed, DRAWS));
        let mut overrides = vec![("seed".to_string(), Value::Integer(seed as i64))];
        for d in &self.draws {
            let v = match &d.distribution {
                Distribution::Uniform(lo, hi) => Value::Float(rng.random_range(*lo..=*hi)),
                Distribution::Integers(lo, hi) => Value::Integer(rng.random_range(*lo..=*hi)),
                Distribution::Choice(values) => values[rng.random_range(0..values.len())].clone(),
            };
            overrides.push((d.key.clone(), v));
        }
        self.base.scenario().with_overrides(&overrides)?.check()
    }

    /// Starts an episode: with `seed`, a run of the scenario with that seed (and its draws);
    /// without, the next seed of the last seeded reset's stream (the first unseeded reset runs
    /// the default seed). Writes the observation of step 0 into `obs`.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [Real]) -> Result<(), ConfigError> {
        let seed = match (seed, &mut self.episodes) {
            (Some(s), _) => {
                self.episodes = Some(ChaCha8Rng::seed_from_u64(stream_seed(s, EPISODES)));
                s
            }
            (None, Some(rng)) => rng.random::<u64>() >> 1,
            (None, None) => {
                let s = self.default_seed;
                self.episodes = Some(ChaCha8Rng::seed_from_u64(stream_seed(s, EPISODES)));
                s
            }
        };
        self.check_obs_len(obs)?;
        let checked = self.episode_scenario(seed)?;
        let sim =
            checked.build_with_controller(self.record, |_| Ok(Built::new(Box::new(External))))?;
        self.episode_seed = seed;
        let input_history = checked
            .scenario()
            .delay
            .input_history
            .clone()
            .unwrap_or_else(|| vec![0.0; self.spec.input_dim]);
        self.commands.fill(&input_history);
        self.sim = Some(sim);
        self.episode = Some(checked);
        self.ended = false;
        self.update_error();
        self.errors.fill(&self.error);
        self.write_observation(obs);
        Ok(())
    }

    fn check_obs_len(&self, obs: &[Real]) -> Result<(), ConfigError> {
        if obs.len() != self.layout.len() {
            return Err(ConfigError::invalid(
                "observation",
                format!("{} components", obs.len()),
                format!("a buffer of {} components", self.layout.len()),
            ));
        }
        Ok(())
    }

    /// Applies `action` as τ(k) (scaled if actions are normalized), advances the plant and
    /// writes the observation of step k + 1 into `obs`. Allocates nothing.
    pub fn step(&mut self, action: &[Real], obs: &mut [Real]) -> Result<StepOutcome, ConfigError> {
        if action.len() != self.spec.input_dim {
            return Err(ConfigError::invalid(
                "action",
                format!("{} components", action.len()),
                format!("{} components (the plant's inputs)", self.spec.input_dim),
            ));
        }
        self.check_obs_len(obs)?;
        let Some(sim) = self.sim.as_mut().filter(|_| !self.ended) else {
            return Err(ConfigError::invalid(
                "step",
                "after the episode ended",
                "reset() first",
            ));
        };
        let scale = if self.spec.normalized_actions {
            self.spec.action_bound
        } else {
            1.0
        };
        for (c, a) in self.command.iter_mut().zip(action) {
            *c = a * scale;
        }
        // e(k − T̂1) and τ(k − T̂2): the histories hold k − 1, k − 2, … before this push.
        let (t1, t2) = self.spec.delay_estimates;
        let e_del = match t1 {
            0 => &self.error[..],
            _ => self.errors.get(t1 - 1),
        };
        let u_del = match t2 {
            0 => &self.command[..],
            _ => self.commands.get(t2 - 1),
        };
        let cost = self.weights.cost(&self.error, e_del, &self.command, u_del);
        let running = sim.step_commanded(&self.command);
        let terminated = !running && sim.termination().is_some_and(Termination::diverged);
        let truncated = !terminated && sim.steps_done() >= self.spec.steps;
        self.errors.push(&self.error);
        // A command the plant refused (non-finite or beyond the bound, ending the episode)
        // enters the observation inside the box.
        let b = self.command_bound;
        for c in &mut self.command {
            *c = if c.is_finite() { c.clamp(-b, b) } else { 0.0 };
        }
        self.commands.push(&self.command);
        self.ended = terminated || truncated;
        self.update_error();
        self.write_observation(obs);
        let reward = if terminated || !cost.is_finite() {
            -self.divergence_cost
        } else {
            -cost
        };
        Ok(StepOutcome {
            reward,
            terminated,
            truncated,
        })
    }

    /// Ends the episode and returns its result (metrics, recorded trajectory): what
    /// [`super::run`] returns for a built-in controller. None before the first reset.
    pub fn finish(&mut self) -> Option<RunResult> {
        self.ended = true;
        self.sim.take().map(Simulation::finish)
    }

    fn update_error(&mut self) {
        let Some(sim) = &self.sim else { return };
        sim.reference().desired(sim.steps_done(), &mut self.xd);
        for ((e, x), xd) in self.error.iter_mut().zip(sim.plant().state()).zip(&self.xd) {
            *e = x - xd;
        }
    }

    /// Writes the observation of the current step (see the module docs).
    pub fn write_observation(&self, obs: &mut [Real]) {
        let Some(sim) = &self.sim else { return };
        let l = &self.layout;
        let (n, m) = (l.state_dim, l.input_dim);
        let k = sim.steps_done();
        let plant = sim.plant();
        obs[0] = k as Real * self.spec.dt_s;
        obs[1..1 + n].copy_from_slice(plant.measured_state());
        let q = l.measurement_offset();
        obs[q..q + l.measurement_dim].copy_from_slice(plant.measurements());
        let r = l.reference_offset();
        let t2 = self.spec.delay_estimates.1;
        for (b, at) in [k, k + 1, k + t2, k + t2 + 1].into_iter().enumerate() {
            sim.reference()
                .desired(at, &mut obs[r + b * n..r + (b + 1) * n]);
        }
        let f = l.in_flight_offset();
        for j in 0..l.in_flight {
            obs[f + j * m..f + (j + 1) * m].copy_from_slice(self.commands.get(j));
        }
    }
}

/// The observation's names and bounds (see the module docs).
fn layout(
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

/// A draw's distribution must be one that can be sampled.
fn check_draw(d: &ScenarioDraw) -> Result<(), ConfigError> {
    let ok = match &d.distribution {
        Distribution::Uniform(lo, hi) => lo.is_finite() && hi.is_finite() && lo <= hi,
        Distribution::Integers(lo, hi) => lo <= hi,
        Distribution::Choice(values) => !values.is_empty(),
    };
    if ok {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            d.key.clone(),
            format!("{:?}", d.distribution),
            "a uniform range with finite low ≤ high, an integer range low ≤ high, or a non-empty list of values",
        ))
    }
}

/// A built-in controller as a policy on an [`Env`]: the scenario's own `[controller]` (or
/// another given as a table), built from the same context and seed as in [`super::run`], fed
/// from the observation. Driven step by step it gives the bits of [`super::run`].
pub struct BuiltinPolicy {
    scenario: CheckedScenario,
    controller: Box<dyn Controller>,
    reference: Box<dyn Reference>,
    layout: ObservationLayout,
    dt_s: Real,
    last_step: Option<usize>,
    seed: u64,
}

impl BuiltinPolicy {
    /// The controller of `checked` (with its `[controller]` replaced by `controller`, a
    /// `[controller]` table, if given), seeded with `seed` (None: the scenario's), for the
    /// observations of `env`.
    pub fn new(
        env: &Env,
        controller: Option<Value>,
        seed: Option<u64>,
    ) -> Result<Self, ConfigError> {
        let base = env.scenario();
        let scenario = match controller {
            None => base.clone(),
            Some(table) => base
                .scenario()
                .with_overrides(&[("controller".to_string(), table)])?
                .check()?,
        };
        let seed = seed.unwrap_or(scenario.scenario().seed);
        let mut policy = BuiltinPolicy {
            controller: Box::new(External),
            reference: scenario
                .scenario()
                .reference
                .build(scenario.scenario().dt_s, env.spec().state_dim),
            scenario,
            layout: env.layout().clone(),
            dt_s: env.spec().dt_s,
            last_step: None,
            seed,
        };
        policy.reset(Some(seed))?;
        Ok(policy)
    }

    /// The controller's name.
    pub fn name(&self) -> &str {
        self.controller.name()
    }

    /// The controller (its weights, report).
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// A fresh controller for a new episode, seeded with `seed` (None: the last seed).
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(), ConfigError> {
        if let Some(s) = seed {
            self.seed = s;
        }
        let checked = self.scenario.with_seed(self.seed);
        let built = checked.with_context(|ctx| checked.scenario().controller.build(ctx, None))?;
        if built.resets.is_some() {
            return Err(ConfigError::invalid(
                "controller",
                built.controller.name().to_string(),
                "a controller without excitation resets (an environment's episode does not re-place the plant)",
            ));
        }
        self.controller = built.controller;
        self.last_step = None;
        Ok(())
    }

    /// The command τ(k) for the observation `obs` of step k. A step 0 after later steps starts
    /// a fresh controller (a new episode, same seed). Allocates nothing (except that fresh
    /// start).
    pub fn act(&mut self, obs: &[Real], command: &mut [Real]) -> Result<(), ConfigError> {
        let l = &self.layout;
        if obs.len() != l.len() || command.len() != l.input_dim {
            return Err(ConfigError::invalid(
                "observation",
                format!("{} components", obs.len()),
                format!("{} components, of this policy's environment", l.len()),
            ));
        }
        let step = (obs[0] / self.dt_s).round().max(0.0) as usize;
        if step == 0 && self.last_step.is_some_and(|s| s > 0) {
            self.reset(None)?;
        }
        self.last_step = Some(step);
        let l = &self.layout;
        let o = Observation {
            step,
            state: &obs[l.state_offset()..l.state_offset() + l.state_dim],
            measurements: &obs[l.measurement_offset()..l.measurement_offset() + l.measurement_dim],
            reference: self.reference.as_ref(),
            new_episode: false,
        };
        self.controller.control(&o, command);
        Ok(())
    }
}
