//! Observers: what watches a run step by step without taking part in it: metrics, the recorded
//! trajectory (with the planar pose of a unicycle-like plant), the learning log, or anything a
//! caller writes. The simulation calls every observer after each step; observers must not
//! allocate in [`Observer::observe`] (they size their buffers in [`Observer::start`]).

use super::Trajectory;
use crate::Real;
use crate::control::Controller;
use crate::metrics::MetricsAccumulator;

/// The shape of a run, given to every observer before the first step.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLayout {
    /// Steps planned.
    pub steps: usize,
    /// Sampling period T, s.
    pub dt_s: Real,
    /// Names of the state components (`v`, `omega`, `x1`, …).
    pub state_names: Vec<String>,
    /// Names of the inputs (`tau1`, …).
    pub input_names: Vec<String>,
    /// Names of the plant's extra signals.
    pub signal_names: Vec<String>,
    /// Names of the controller's diagnostics.
    pub diagnostic_names: Vec<String>,
    /// Whether the controller sees a noisy state (the measured state is then recorded too).
    pub noisy_measurements: bool,
}

/// Everything about step k, after the plant produced ξ(k+1).
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    /// k.
    pub step: usize,
    /// The true ξ(k).
    pub state: &'a [Real],
    /// What the controller measured of ξ(k).
    pub measured: &'a [Real],
    /// ξ_d(k).
    pub desired: &'a [Real],
    /// The tracking error e(k) = ξ(k) − ξ_d(k) (eq. (44)), on the true state.
    pub error: &'a [Real],
    /// The command τ(k).
    pub command: &'a [Real],
    /// The applied input sat(τ(k − T2(k))).
    pub applied: &'a [Real],
    /// The true (T1(k), T2(k)).
    pub delays: (usize, usize),
    /// The plant's extra signals of step k.
    pub signals: &'a [Real],
    /// The controller's diagnostics after its step k.
    pub diagnostics: &'a [Real],
}

/// Watches a run. See the module docs.
pub trait Observer {
    /// Called once before the first step.
    fn start(&mut self, _layout: &RunLayout, _controller: &dyn Controller) {}
    /// Called after every step. Must not allocate.
    fn observe(&mut self, record: &StepRecord<'_>, controller: &dyn Controller);
}

impl Observer for MetricsAccumulator {
    fn observe(&mut self, r: &StepRecord<'_>, _controller: &dyn Controller) {
        self.add(r.step, r.error, r.command, r.applied);
    }
}

/// Records every n-th step into a [`Trajectory`] (sized for the whole run at start), with the
/// planar pose of actual and desired motion when the state is `[v, ω]` of a unicycle.
#[derive(Debug, Clone)]
pub struct Recorder {
    every: usize,
    pose: bool,
    measured: bool,
    dt_s: Real,
    trajectory: Trajectory,
    row: Vec<Real>,
    pose_actual: [Real; 3],
    pose_desired: [Real; 3],
}

impl Recorder {
    /// Records every `every` (≥ 1) steps; `pose`: also integrate the unicycle pose (x, y,
    /// heading) of the actual and the desired motion (Fig. 3).
    pub fn new(every: usize, pose: bool) -> Self {
        Recorder {
            every: every.max(1),
            pose,
            measured: false,
            dt_s: 0.0,
            trajectory: Trajectory::with_capacity(Vec::new(), 0),
            row: Vec::new(),
            pose_actual: [0.0; 3],
            pose_desired: [0.0; 3],
        }
    }

    /// The recorded trajectory.
    pub fn into_trajectory(self) -> Trajectory {
        self.trajectory
    }
}

impl Observer for Recorder {
    fn start(&mut self, layout: &RunLayout, _controller: &dyn Controller) {
        let columns = Trajectory::columns(layout, self.pose);
        self.row = Vec::with_capacity(columns.len());
        self.trajectory = Trajectory::with_capacity(columns, layout.steps / self.every + 1);
        self.dt_s = layout.dt_s;
        self.measured = layout.noisy_measurements;
        self.pose_actual = [0.0; 3];
        self.pose_desired = [0.0; 3];
    }

    fn observe(&mut self, r: &StepRecord<'_>, _controller: &dyn Controller) {
        if r.step.is_multiple_of(self.every) {
            let k = r.step as Real;
            self.row.clear();
            self.row.extend_from_slice(&[k, k * self.dt_s]);
            self.row.extend_from_slice(r.state);
            self.row.extend_from_slice(r.desired);
            self.row.extend_from_slice(r.error);
            if self.measured {
                self.row.extend_from_slice(r.measured);
            }
            self.row.extend_from_slice(r.command);
            self.row.extend_from_slice(r.applied);
            if self.pose {
                self.row.extend_from_slice(&self.pose_actual);
                self.row.extend_from_slice(&self.pose_desired);
            }
            self.row
                .extend_from_slice(&[r.delays.0 as Real, r.delays.1 as Real]);
            self.row.extend_from_slice(r.signals);
            self.row.extend_from_slice(r.diagnostics);
            self.trajectory.push_row(&self.row);
        }
        if self.pose {
            integrate_pose(&mut self.pose_actual, r.state[0], r.state[1], self.dt_s);
            integrate_pose(
                &mut self.pose_desired,
                r.desired[0],
                r.desired[1],
                self.dt_s,
            );
        }
    }
}

/// Unicycle kinematics, Euler: x += T v cos φ, y += T v sin φ, φ += T ω (Fig. 3).
fn integrate_pose(pose: &mut [Real; 3], v: Real, omega: Real, dt: Real) {
    pose[0] += dt * v * pose[2].cos();
    pose[1] += dt * v * pose[2].sin();
    pose[2] += dt * omega;
}
