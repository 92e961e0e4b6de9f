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
//! ([`crate::learning::cost::StageCost`]) with the weights of the scenario's `[reward]`
//! ([`crate::scenario::RewardConfig`]: `error_weight` = p1, `error_cross_weight` = p2,
//! `delayed_error_weight` = p3, `torque_weight` = s1, `torque_cross_weight` = s2,
//! `delayed_torque_weight` = s3). A weight left out is the scenario's ADP tracker's
//! (`controller.p1` …) when its controller is the tracker, else the section's constant (p1 = 1,
//! p3 = 0.1, s1 = 0.01, the others 0). Errors before k = 0 are e(0); commands before 0 are the
//! input history. A step that diverges ends the episode (`terminated`) with the reward
//! −`reward.divergence_cost` (by default the cost at the divergence bounds).

use crate::Real;
use crate::control::{Built, Controller, Observation};
use crate::error::ConfigError;
use crate::learning::cost::StageCost;
use crate::scenario::CheckedScenario;
use crate::seed::stream_seed;
use crate::sim::{RunResult, Simulation, Termination};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

mod history;
mod observation;
mod policy;
mod reward;

pub use observation::{MEASUREMENT_BOUND, ObservationLayout};
pub use policy::BuiltinPolicy;

use history::History;
use observation::layout;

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
    weights: StageCost,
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
        let weights = reward::stage_cost(checked);
        let divergence_cost = reward::divergence_cost(checked, &weights);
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

    /// The reward's stage cost (its diagonal weights, no resistance term).
    pub fn weights(&self) -> &StageCost {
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
        let cost = self
            .weights
            .by_channel(&self.error, e_del, &self.command, u_del);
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
