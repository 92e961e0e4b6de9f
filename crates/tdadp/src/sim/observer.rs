//! Observers: what watches a run step by step without taking part in it: metrics, the recorded
//! trajectory (with the planar pose of a unicycle-like plant), the learning log, or anything a
//! caller writes. The simulation calls an observer after the steps its [`ObserverMode`] asks
//! for (every step, every n-th, when a named signal changes, or never) and once more when the
//! run ends ([`Observer::finish`], with how it ended: [`RunEnd`]). The built-in observers go
//! through the same calls as a caller's. Observers must not allocate in [`Observer::observe`]
//! (they size their buffers in [`Observer::start`]).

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

/// Which steps an observer is shown (modelled on argmin's observer modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverMode<'a> {
    /// Every step.
    Always,
    /// No step (the observer still starts and finishes).
    Never,
    /// Steps 0, n, 2n, …: ⌈steps / n⌉ calls over a run of `steps` (n = 0 is taken as 1).
    Every(usize),
    /// The steps at which the named signal (a state, command, plant signal or diagnostic
    /// name of the [`RunLayout`]) differs from its value at the step before, and step 0. A
    /// name the run does not have: no step.
    OnChange(&'a str),
}

impl ObserverMode<'_> {
    /// Whether step `step` is shown, given the signal's value now and at the step before
    /// (`values`, for [`ObserverMode::OnChange`]: None when the run has no such signal).
    pub(super) fn shows(&self, step: usize, values: Option<(Real, Real)>) -> bool {
        match *self {
            ObserverMode::Always => true,
            ObserverMode::Never => false,
            ObserverMode::Every(n) => step.is_multiple_of(n.max(1)),
            // NaN to NaN is no change; the bits compare, so −0 → +0 is one.
            ObserverMode::OnChange(_) => {
                values.is_some_and(|(now, before)| step == 0 || now.to_bits() != before.to_bits())
            }
        }
    }
}

/// How a run ended, as the final hook [`Observer::finish`] is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunEnd<'a> {
    /// Every planned step ran.
    Completed {
        /// Steps run.
        steps: usize,
    },
    /// A signal became non-finite or left its bound at step `step`.
    Diverged {
        /// The step of the offending value.
        step: usize,
        /// Which signal (e.g. `state v`, `command tau1`).
        signal: &'a str,
    },
    /// The caller ended the run after `steps` steps, before the planned number.
    Stopped {
        /// Steps run.
        steps: usize,
    },
}

/// Watches a run. See the module docs.
pub trait Observer {
    /// Which steps [`Observer::observe`] is called for. Read at every step (it may change).
    /// Default: every step.
    fn mode(&self) -> ObserverMode<'_> {
        ObserverMode::Always
    }
    /// Called once before the first step.
    fn start(&mut self, _layout: &RunLayout, _controller: &dyn Controller) {}
    /// Called after the steps [`Observer::mode`] asks for. Must not allocate.
    fn observe(&mut self, record: &StepRecord<'_>, controller: &dyn Controller);
    /// Called once when the run ends, with how it ended.
    fn finish(&mut self, _end: &RunEnd<'_>, _controller: &dyn Controller) {}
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
    /// Every `every`-th step; every step when the pose is integrated (it needs each one).
    fn mode(&self) -> ObserverMode<'_> {
        if self.pose {
            ObserverMode::Always
        } else {
            ObserverMode::Every(self.every)
        }
    }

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
