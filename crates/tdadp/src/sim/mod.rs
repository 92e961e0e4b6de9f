//! The closed loop: plant, true delays, controller and reference, stepped sample by sample.
//!
//! At each step k:
//! 1. the controller sees ξ(k) (and the reference) and commands τ(k);
//! 2. the input delay line returns `τ(k − T2(k))`, saturated to the actuator limit: the
//!    *applied* input;
//! 3. the state delay line returns `ξ(k − T1(k))`;
//! 4. the plant advances to ξ(k+1);
//! 5. metrics and (optionally) the trajectory are recorded; a non-finite or out-of-bound
//!    signal stops the run with a [`Termination::Diverged`] naming the step and the signal.
//!
//! All buffers are sized in [`Simulation::new`]; [`Simulation::step`] allocates nothing.

mod trajectory;

pub use trajectory::Trajectory;

use crate::Real;
use crate::control::{Controller, Observation};
use crate::delay::{DelayLine, DelaySchedule};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::plant::{Plant, PlantInput};
use crate::reference::Reference;
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "kebab-case")]
pub enum Termination {
    /// All planned steps ran.
    Completed {
        /// Steps run.
        steps: usize,
    },
    /// A signal became non-finite or left its configured bound.
    Diverged {
        /// The step at which the offending value appeared.
        step: usize,
        /// Which signal (e.g. `state v`, `command tau1`, `diagnostic critic_norm_1`).
        signal: String,
        /// The offending value, as text (it may be NaN or infinite).
        value: String,
        /// The bound it broke.
        bound: Real,
    },
}

impl Termination {
    /// Whether the run diverged.
    pub fn diverged(&self) -> bool {
        matches!(self, Termination::Diverged { .. })
    }
}

/// Loop settings that are not part of the plant, the controller or the reference.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    /// Number of steps to run.
    pub steps: usize,
    /// |τ_i| limit on the applied input, N·m (None: no saturation).
    pub torque_limit: Option<Real>,
    /// Divergence bound on |ξ_i|.
    pub state_abs_max: Real,
    /// Divergence bound on |τ_i| commanded.
    pub command_abs_max: Real,
    /// Divergence bound on |diagnostic_i| (weight norms and the like).
    pub diagnostic_abs_max: Real,
    /// State history ξ(k) for k < 0.
    pub state_history: Vec<Real>,
    /// Input history τ(k) for k < 0.
    pub input_history: Vec<Real>,
    /// Record every n-th step into the trajectory (None: no trajectory, metrics only).
    pub record_every: Option<usize>,
}

/// What a finished (or stopped) run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// How it ended.
    pub termination: Termination,
    /// Metrics over the steps that ran.
    pub metrics: Metrics,
    /// The recorded trajectory, if recording was on.
    pub trajectory: Option<Trajectory>,
    /// The controller's end-of-run report.
    pub controller_report: serde_json::Value,
    /// Names of the controller diagnostics (columns of the trajectory).
    pub diagnostic_names: Vec<String>,
}

/// A closed loop ready to run.
pub struct Simulation {
    plant: Box<dyn Plant>,
    controller: Box<dyn Controller>,
    reference: Box<dyn Reference>,
    state_delay: DelaySchedule,
    input_delay: DelaySchedule,
    state_line: DelayLine,
    input_line: DelayLine,
    settings: LoopSettings,
    state_names: Vec<String>,
    input_names: Vec<String>,
    diagnostic_names: Vec<String>,
    k: usize,
    x: Vec<Real>,
    x_next: Vec<Real>,
    xd: Vec<Real>,
    error: Vec<Real>,
    command: Vec<Real>,
    applied: Vec<Real>,
    aux: Vec<Real>,
    signals: Vec<Real>,
    diagnostics: Vec<Real>,
    pose: [Real; 3],
    pose_desired: [Real; 3],
    metrics: MetricsAccumulator,
    trajectory: Option<Trajectory>,
    row: Vec<Real>,
    termination: Option<Termination>,
}

impl Simulation {
    /// Builds the loop and sizes every buffer. The delay schedules give the *true* delays.
    pub fn new(
        plant: Box<dyn Plant>,
        controller: Box<dyn Controller>,
        reference: Box<dyn Reference>,
        state_delay: DelaySchedule,
        input_delay: DelaySchedule,
        settings: LoopSettings,
    ) -> Self {
        let (n, m) = (plant.state_dim(), plant.input_dim());
        let x = plant.initial_state();
        let state_line = DelayLine::new(n, state_delay.max(), &settings.state_history);
        let input_line = DelayLine::new(m, input_delay.max(), &settings.input_history);
        let state_names = plant.state_names();
        let input_names: Vec<String> = (1..=m).map(|i| format!("tau{i}")).collect();
        let diagnostic_names = controller.diagnostic_names();
        let signal_names = plant.signal_names();
        let metrics = MetricsAccumulator::new(n, m, settings.steps, plant.dt_s());
        let trajectory = settings.record_every.map(|every| {
            let columns = Trajectory::columns(
                &state_names,
                &input_names,
                plant.is_unicycle(),
                &signal_names,
                &diagnostic_names,
            );
            Trajectory::with_capacity(columns, settings.steps / every + 1)
        });
        let ncols = trajectory.as_ref().map_or(0, |t| t.columns.len());
        Simulation {
            aux: plant.initial_aux(),
            signals: vec![0.0; signal_names.len()],
            diagnostics: vec![0.0; diagnostic_names.len()],
            x_next: vec![0.0; n],
            xd: vec![0.0; n],
            error: vec![0.0; n],
            command: vec![0.0; m],
            applied: vec![0.0; m],
            row: Vec::with_capacity(ncols),
            x,
            plant,
            controller,
            reference,
            state_delay,
            input_delay,
            state_line,
            input_line,
            settings,
            state_names,
            input_names,
            diagnostic_names,
            k: 0,
            pose: [0.0; 3],
            pose_desired: [0.0; 3],
            metrics,
            trajectory,
            termination: None,
        }
    }

    /// Steps run so far.
    pub fn steps_done(&self) -> usize {
        self.k
    }

    /// Steps planned.
    pub fn steps_planned(&self) -> usize {
        self.settings.steps
    }

    /// Whether the run has ended (completed or diverged).
    pub fn is_finished(&self) -> bool {
        self.termination.is_some()
    }

    fn diverge(&mut self, step: usize, signal: String, value: Real, bound: Real) {
        self.termination = Some(Termination::Diverged {
            step,
            signal,
            value: format!("{value}"),
            bound,
        });
    }

    /// Runs up to `n` more steps (fewer if the run ends).
    pub fn run_for(&mut self, n: usize) {
        for _ in 0..n {
            if !self.step() {
                break;
            }
        }
    }

    /// Runs to the end.
    pub fn run(&mut self) {
        while self.step() {}
    }

    /// Advances one step. Returns false once the run has ended. Allocates nothing.
    pub fn step(&mut self) -> bool {
        if self.termination.is_some() {
            return false;
        }
        let k = self.k;
        if k >= self.settings.steps {
            self.termination = Some(Termination::Completed { steps: k });
            return false;
        }
        let dt = self.plant.dt_s();
        if self.controller.episode_reset(k, &mut self.x) {
            // A fresh episode: the histories restart from the new state and zero input.
            self.state_line.fill(&self.x);
            self.applied.fill(0.0);
            self.input_line.fill(&self.applied);
        }
        self.reference.desired(k, &mut self.xd);
        for i in 0..self.x.len() {
            self.error[i] = self.x[i] - self.xd[i];
        }
        // 1. The controller commands τ(k) from ξ(k).
        let obs = Observation {
            step: k,
            state: &self.x,
            reference: self.reference.as_ref(),
        };
        self.controller.control(&obs, &mut self.command);
        for i in 0..self.command.len() {
            let u = self.command[i];
            if !u.is_finite() || u.abs() > self.settings.command_abs_max {
                let name = format!("command {}", self.input_names[i]);
                self.diverge(k, name, u, self.settings.command_abs_max);
                return false;
            }
        }
        self.controller.diagnostics(&mut self.diagnostics);
        for i in 0..self.diagnostics.len() {
            let d = self.diagnostics[i];
            if !d.is_finite() || d.abs() > self.settings.diagnostic_abs_max {
                let name = format!("diagnostic {}", self.diagnostic_names[i]);
                self.diverge(k, name, d, self.settings.diagnostic_abs_max);
                return false;
            }
        }
        // 2.–3. True delays: applied input τ(k − T2(k)) saturated, delayed state ξ(k − T1(k)).
        self.input_line.push(&self.command);
        self.state_line.push(&self.x);
        let t2 = self.input_delay.next_delay();
        let t1 = self.state_delay.next_delay();
        self.applied.copy_from_slice(self.input_line.delayed(t2));
        if let Some(limit) = self.settings.torque_limit {
            for u in &mut self.applied {
                *u = u.clamp(-limit, limit);
            }
        }
        // 4. The plant advances.
        let input = PlantInput {
            step: k,
            state: &self.x,
            delayed_state: self.state_line.delayed(t1),
            applied_input: &self.applied,
        };
        self.plant
            .step(&input, &mut self.aux, &mut self.x_next, &mut self.signals);
        // 5. Record step k.
        self.metrics
            .add(k, &self.error, &self.command, &self.applied);
        if let Some(traj) = &mut self.trajectory {
            let every = self.settings.record_every.unwrap_or(1);
            if k.is_multiple_of(every) {
                self.row.clear();
                self.row.extend_from_slice(&[k as Real, k as Real * dt]);
                self.row.extend_from_slice(&self.x);
                self.row.extend_from_slice(&self.xd);
                self.row.extend_from_slice(&self.error);
                self.row.extend_from_slice(&self.command);
                self.row.extend_from_slice(&self.applied);
                if self.plant.is_unicycle() {
                    self.row.extend_from_slice(&self.pose);
                    self.row.extend_from_slice(&self.pose_desired);
                }
                self.row.extend_from_slice(&[t1 as Real, t2 as Real]);
                self.row.extend_from_slice(&self.signals);
                self.row.extend_from_slice(&self.diagnostics);
                traj.push_row(&self.row);
            }
        }
        if self.plant.is_unicycle() {
            integrate_pose(&mut self.pose, self.x[0], self.x[1], dt);
            integrate_pose(&mut self.pose_desired, self.xd[0], self.xd[1], dt);
        }
        for i in 0..self.x_next.len() {
            let x = self.x_next[i];
            if !x.is_finite() || x.abs() > self.settings.state_abs_max {
                let name = format!("state {}", self.state_names[i]);
                self.diverge(k + 1, name, x, self.settings.state_abs_max);
                return false;
            }
        }
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.k += 1;
        true
    }

    /// The controller's report now (e.g. its learned weights mid-run). Not for the hot path.
    pub fn controller_report(&self) -> serde_json::Value {
        self.controller.report()
    }

    /// Ends the run (if not ended) and returns its result.
    pub fn finish(mut self) -> RunResult {
        if self.termination.is_none() {
            self.termination = Some(Termination::Completed { steps: self.k });
        }
        RunResult {
            termination: self.termination.take().expect("set above"),
            metrics: self.metrics.finish(&self.state_names, &self.input_names),
            trajectory: self.trajectory.take(),
            controller_report: self.controller.report(),
            diagnostic_names: self.diagnostic_names.clone(),
        }
    }
}

/// Unicycle kinematics, Euler: x += T v cos φ, y += T v sin φ, φ += T ω (Fig. 3).
fn integrate_pose(pose: &mut [Real; 3], v: Real, omega: Real, dt: Real) {
    pose[0] += dt * v * pose[2].cos();
    pose[1] += dt * v * pose[2].sin();
    pose[2] += dt * omega;
}
