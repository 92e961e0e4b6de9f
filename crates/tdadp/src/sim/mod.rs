//! The closed loop: an executor that owns the loop of plant, true delays, controller and
//! reference, and hands every step to observers.
//!
//! At each step k:
//! 1. if the controller asked for excitation resets and k is a reset step, the system is
//!    re-placed ([`crate::control::EpisodeResets`]);
//! 2. the controller sees the measured ξ(k), the plant's declared measurements and the
//!    reference, and commands τ(k);
//! 3. the plant with its delay lines ([`DelayedPlant`]) applies `sat(τ(k − T2(k)))` with
//!    `ξ(k − T1(k))` and produces ξ(k+1): eq. (1);
//! 4. every observer whose [`ObserverMode`] asks for step k sees it ([`Observer`]): the
//!    metrics always, the recorded trajectory ([`Recorder`]) and the learning log
//!    ([`LearningLog`]) when asked for, and any the caller passes to [`Simulation::run_with`],
//!    all through the same calls; when the run ends each gets [`Observer::finish`];
//! 5. a non-finite or out-of-bound command, diagnostic or state stops the run with a
//!    [`Termination::Diverged`] naming the step and the signal.
//!
//! All buffers are sized in [`Simulation::new`]; a step allocates nothing.

mod delayed_plant;
mod learning_log;
mod observer;
mod trajectory;

pub use delayed_plant::{DelayedPlant, MeasurementNoise, PlantSetup};
pub use learning_log::{LearningLog, LearningSummary};
pub use observer::{Observer, ObserverMode, Recorder, RunEnd, RunLayout, StepRecord};
pub use trajectory::Trajectory;

use crate::Real;
use crate::control::{Built, Controller, ControllerReport, EpisodeResets, Observation, Weights};
use crate::metrics::{Metrics, MetricsAccumulator};
use crate::reference::Reference;
use serde::{Deserialize, Serialize};

/// A signal that became non-finite or left its bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Divergence {
    /// The step at which the offending value appeared.
    pub step: usize,
    /// Which signal (e.g. `state v`, `command tau1`, `diagnostic norm_critic_1`).
    pub signal: String,
    /// The offending value, as text (it may be NaN or infinite).
    pub value: String,
    /// The bound it broke.
    pub bound: Real,
}

impl Divergence {
    /// `signal` = `value` at `step` broke `bound`.
    pub fn new(step: usize, signal: String, value: Real, bound: Real) -> Self {
        Divergence {
            step,
            signal,
            value: format!("{value}"),
            bound,
        }
    }
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "diverged at step {}: {} = {} (bound {:e})",
            self.step, self.signal, self.value, self.bound
        )
    }
}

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
        /// Which signal (e.g. `state v`, `command tau1`, `diagnostic norm_critic_1`).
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

    /// The steps that ran (to the divergence, if any).
    pub fn steps_run(&self) -> usize {
        match self {
            Termination::Completed { steps } => *steps,
            Termination::Diverged { step, .. } => *step,
        }
    }
}

impl From<Divergence> for Termination {
    fn from(d: Divergence) -> Self {
        Termination::Diverged {
            step: d.step,
            signal: d.signal,
            value: d.value,
            bound: d.bound,
        }
    }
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
    pub report: ControllerReport,
    /// The controller's learned weights, if it has any.
    pub weights: Option<Weights>,
    /// The learning log's findings, if the log was on.
    pub learning: Option<LearningSummary>,
    /// Names of the controller diagnostics (columns of the trajectory).
    pub diagnostic_names: Vec<String>,
}

/// A closed loop ready to run.
pub struct Simulation {
    plant: DelayedPlant,
    controller: Box<dyn Controller>,
    reference: Box<dyn Reference>,
    resets: Option<EpisodeResets>,
    diagnostic_abs_max: Real,
    layout: RunLayout,
    k: usize,
    xd: Vec<Real>,
    error: Vec<Real>,
    command: Vec<Real>,
    diagnostics: Vec<Real>,
    reset_state: Vec<Real>,
    previous: PreviousStep,
    metrics: MetricsAccumulator,
    recorder: Option<Recorder>,
    learning: Option<LearningLog>,
    termination: Option<Termination>,
}

impl Simulation {
    /// The loop of `plant` (with its true delays) under `controller` tracking `reference`, for
    /// `steps` steps; a controller diagnostic beyond `diagnostic_abs_max` stops the run. Metrics
    /// are always kept; [`Simulation::record`] and [`Simulation::log_learning`] add the other
    /// standard observers.
    pub fn new(
        plant: DelayedPlant,
        controller: Built,
        reference: Box<dyn Reference>,
        steps: usize,
        diagnostic_abs_max: Real,
    ) -> Self {
        let n = plant.state().len();
        let m = plant.applied().len();
        let p = plant.plant();
        let layout = RunLayout {
            steps,
            dt_s: p.dt_s(),
            state_names: plant.state_names().to_vec(),
            input_names: plant.input_names().to_vec(),
            signal_names: p.signal_names(),
            diagnostic_names: controller.controller.diagnostic_names(),
            noisy_measurements: plant.has_measurement_noise(),
        };
        Simulation {
            previous: PreviousStep {
                state: vec![0.0; n],
                command: vec![0.0; m],
                signals: vec![0.0; layout.signal_names.len()],
                diagnostics: vec![0.0; layout.diagnostic_names.len()],
            },
            metrics: MetricsAccumulator::new(n, m, steps, layout.dt_s),
            diagnostics: vec![0.0; layout.diagnostic_names.len()],
            xd: vec![0.0; n],
            error: vec![0.0; n],
            command: vec![0.0; m],
            reset_state: vec![0.0; n],
            layout,
            plant,
            controller: controller.controller,
            resets: controller.resets,
            reference,
            diagnostic_abs_max,
            k: 0,
            recorder: None,
            learning: None,
            termination: None,
        }
    }

    /// Records every `every`-th step into the trajectory, with the unicycle pose if `pose`
    /// (the trajectory is sized for the whole run here).
    pub fn record(mut self, every: usize, pose: bool) -> Self {
        let mut recorder = Recorder::new(every, pose);
        recorder.start(&self.layout, self.controller.as_ref());
        self.recorder = Some(recorder);
        self
    }

    /// Keeps the learning log ([`LearningLog`]).
    pub fn log_learning(mut self) -> Self {
        let mut log = LearningLog::new();
        log.start(&self.layout, self.controller.as_ref());
        self.learning = Some(log);
        self
    }

    /// The shape of the run.
    pub fn layout(&self) -> &RunLayout {
        &self.layout
    }

    /// Steps run so far.
    pub fn steps_done(&self) -> usize {
        self.k
    }

    /// Steps planned.
    pub fn steps_planned(&self) -> usize {
        self.layout.steps
    }

    /// Whether the run has ended (completed or diverged).
    pub fn is_finished(&self) -> bool {
        self.termination.is_some() || self.k >= self.layout.steps
    }

    /// The controller (e.g. for its report mid-run).
    pub fn controller(&self) -> &dyn Controller {
        self.controller.as_ref()
    }

    /// Runs up to `n` more steps (fewer if the run ends).
    pub fn run_for(&mut self, n: usize) {
        for _ in 0..n {
            if !self.step_with(&mut []) {
                break;
            }
        }
    }

    /// Runs to the end.
    pub fn run(&mut self) {
        while self.step_with(&mut []) {}
    }

    /// Runs to the end with extra observers of the caller's.
    pub fn run_with(&mut self, observers: &mut [&mut dyn Observer]) {
        while self.step_with(observers) {}
    }

    /// Advances one step. Returns false once the run has ended. Allocates nothing.
    pub fn step(&mut self) -> bool {
        self.step_with(&mut [])
    }

    /// One step with extra observers (see the module docs for the order of events).
    pub fn step_with(&mut self, observers: &mut [&mut dyn Observer]) -> bool {
        self.step_inner(None, observers)
    }

    /// One step with the command τ(k) given from outside (an agent driving the plant, as
    /// [`crate::experiment::env`] does) instead of computed by the controller, whose
    /// `control` is then not called. Everything else is as [`Simulation::step`]: resets,
    /// delays, saturation, divergence checks, metrics and recording. `command` has the
    /// plant's input dimension. Returns false once the run has ended. Allocates nothing.
    pub fn step_commanded(&mut self, command: &[Real]) -> bool {
        self.step_inner(Some(command), &mut [])
    }

    /// The plant with its delay lines (its current step, measured and true state).
    pub fn plant(&self) -> &DelayedPlant {
        &self.plant
    }

    /// The desired trajectory.
    pub fn reference(&self) -> &dyn Reference {
        self.reference.as_ref()
    }

    /// How the run ended, once it has (None while it runs; a completed run says so only
    /// after the step that finds the steps done, or [`Simulation::finish`]).
    pub fn termination(&self) -> Option<&Termination> {
        self.termination.as_ref()
    }

    fn step_inner(
        &mut self,
        external: Option<&[Real]>,
        observers: &mut [&mut dyn Observer],
    ) -> bool {
        if self.termination.is_some() {
            return false;
        }
        let k = self.k;
        if k >= self.layout.steps {
            self.termination = Some(Termination::Completed { steps: k });
            self.end_observers(observers);
            return false;
        }
        if k == 0 {
            // The caller's observers start with the run (the standard ones did when attached).
            for o in observers.iter_mut() {
                o.start(&self.layout, self.controller.as_ref());
            }
        }
        // 1. Excitation resets.
        let mut new_episode = false;
        if let Some(resets) = &mut self.resets {
            self.reset_state.copy_from_slice(self.plant.state());
            if resets.draw(k, &mut self.reset_state) {
                self.plant.restart(&self.reset_state);
                new_episode = true;
            }
        }
        // 2. The controller commands τ(k) from what it measures.
        self.reference.desired(k, &mut self.xd);
        for (e, (x, xd)) in self
            .error
            .iter_mut()
            .zip(self.plant.state().iter().zip(&self.xd))
        {
            *e = x - xd;
        }
        let obs = Observation {
            step: k,
            state: self.plant.measured_state(),
            measurements: self.plant.measurements(),
            reference: self.reference.as_ref(),
            new_episode,
        };
        match external {
            Some(command) => self.command.copy_from_slice(command),
            None => self.controller.control(&obs, &mut self.command),
        }
        // 3. eq. (1) with the true delays (a bad command stops the run first).
        if let Err(d) = self.plant.apply(&self.command) {
            self.termination = Some(d.into());
            self.end_observers(observers);
            return false;
        }
        self.controller.diagnostics(&mut self.diagnostics);
        for (i, &d) in self.diagnostics.iter().enumerate() {
            if !d.is_finite() || d.abs() > self.diagnostic_abs_max {
                let name = format!("diagnostic {}", self.layout.diagnostic_names[i]);
                self.termination =
                    Some(Divergence::new(k, name, d, self.diagnostic_abs_max).into());
                self.end_observers(observers);
                return false;
            }
        }
        // 4. Observers see step k.
        let record = StepRecord {
            step: k,
            state: self.plant.state(),
            measured: self.plant.measured_state(),
            desired: &self.xd,
            error: &self.error,
            command: &self.command,
            applied: self.plant.applied(),
            delays: self.plant.delays(),
            signals: self.plant.signals(),
            diagnostics: &self.diagnostics,
        };
        let controller = self.controller.as_ref();
        let (layout, previous) = (&self.layout, &self.previous);
        show(&mut self.metrics, &record, layout, previous, controller);
        if let Some(r) = &mut self.recorder {
            show(r, &record, layout, previous, controller);
        }
        if let Some(l) = &mut self.learning {
            show(l, &record, layout, previous, controller);
        }
        for o in observers.iter_mut() {
            show(*o, &record, layout, previous, controller);
        }
        self.previous.keep(&record);
        // 5. ξ(k+1) becomes current.
        if let Err(d) = self.plant.advance() {
            self.termination = Some(d.into());
            self.end_observers(observers);
            return false;
        }
        self.k += 1;
        true
    }

    /// Ends the run early for the caller's `observers`: their final hook is told
    /// [`RunEnd::Stopped`] (or [`RunEnd::Completed`] if every planned step ran). Nothing if
    /// the run has already ended (the hooks were called then).
    pub fn stop_with(&mut self, observers: &mut [&mut dyn Observer]) {
        if self.termination.is_none() {
            self.end_observers(observers);
        }
    }

    /// How the run ended, or [`RunEnd::Stopped`] while it has not.
    fn run_end(&self) -> RunEnd<'_> {
        run_end(&self.termination, self.k, self.layout.steps)
    }

    /// The final hook of the caller's `observers`, once the run has ended.
    fn end_observers(&self, observers: &mut [&mut dyn Observer]) {
        let end = self.run_end();
        for o in observers.iter_mut() {
            o.finish(&end, self.controller.as_ref());
        }
    }

    /// Ends the run (if not ended) and returns its result.
    pub fn finish(mut self) -> RunResult {
        let end = run_end(&self.termination, self.k, self.layout.steps);
        let controller = self.controller.as_ref();
        Observer::finish(&mut self.metrics, &end, controller);
        if let Some(r) = &mut self.recorder {
            Observer::finish(r, &end, controller);
        }
        if let Some(l) = &mut self.learning {
            Observer::finish(l, &end, controller);
        }
        let termination = self
            .termination
            .take()
            .unwrap_or(Termination::Completed { steps: self.k });
        let controller = self.controller.as_ref();
        RunResult {
            termination,
            metrics: self
                .metrics
                .finish(&self.layout.state_names, &self.layout.input_names),
            trajectory: self.recorder.take().map(Recorder::into_trajectory),
            report: controller.report(),
            weights: crate::control::weights_of(controller),
            learning: self
                .learning
                .as_ref()
                .map(|l| l.finish(controller))
                .filter(|l| *l != LearningSummary::default()),
            diagnostic_names: self.layout.diagnostic_names.clone(),
        }
    }
}

/// How a run ended from its termination and the steps run of those planned.
fn run_end(termination: &Option<Termination>, steps_run: usize, planned: usize) -> RunEnd<'_> {
    match termination {
        Some(Termination::Diverged { step, signal, .. }) => RunEnd::Diverged {
            step: *step,
            signal,
        },
        _ if steps_run >= planned => RunEnd::Completed { steps: steps_run },
        _ => RunEnd::Stopped { steps: steps_run },
    }
}

/// The values of the signals at the step before, for [`ObserverMode::OnChange`] (sized at
/// [`Simulation::new`]; copied each step, no allocation).
struct PreviousStep {
    state: Vec<Real>,
    command: Vec<Real>,
    signals: Vec<Real>,
    diagnostics: Vec<Real>,
}

impl PreviousStep {
    fn keep(&mut self, r: &StepRecord<'_>) {
        self.state.copy_from_slice(r.state);
        self.command.copy_from_slice(r.command);
        self.signals.copy_from_slice(r.signals);
        self.diagnostics.copy_from_slice(r.diagnostics);
    }

    /// The named signal's value in `r` and at the step before (None: no such signal).
    fn values(&self, name: &str, r: &StepRecord<'_>, layout: &RunLayout) -> Option<(Real, Real)> {
        let groups: [(&[String], &[Real], &[Real]); 4] = [
            (&layout.state_names, r.state, &self.state),
            (&layout.input_names, r.command, &self.command),
            (&layout.signal_names, r.signals, &self.signals),
            (&layout.diagnostic_names, r.diagnostics, &self.diagnostics),
        ];
        groups.iter().find_map(|(names, now, before)| {
            let i = names.iter().position(|n| n == name)?;
            Some((now[i], before[i]))
        })
    }
}

/// Shows step `record` to `observer` if its mode asks for it: the one dispatch of built-in
/// and caller's observers alike.
fn show(
    observer: &mut dyn Observer,
    record: &StepRecord<'_>,
    layout: &RunLayout,
    previous: &PreviousStep,
    controller: &dyn Controller,
) {
    let mode = observer.mode();
    let values = match mode {
        ObserverMode::OnChange(name) => previous.values(name, record, layout),
        _ => None,
    };
    if mode.shows(record.step, values) {
        observer.observe(record, controller);
    }
}
