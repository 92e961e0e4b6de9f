//! Observers as the simulation calls them: the mode decides which steps an observer sees, the
//! final hook tells how the run ended, and a caller's observer runs beside the built-in ones.

use tdadp::Real;
use tdadp::control::Controller;
use tdadp::sim::{Observer, ObserverMode, RunEnd, RunLayout, StepRecord};

/// Counts its calls in a given mode and keeps the steps it saw and how the run ended.
struct Watcher {
    mode: ObserverMode<'static>,
    starts: usize,
    seen: Vec<usize>,
    ends: Vec<String>,
}

impl Watcher {
    fn new(mode: ObserverMode<'static>) -> Self {
        Watcher {
            mode,
            starts: 0,
            seen: Vec::new(),
            ends: Vec::new(),
        }
    }
}

impl Observer for Watcher {
    fn mode(&self) -> ObserverMode<'_> {
        self.mode
    }
    fn start(&mut self, layout: &RunLayout, _c: &dyn Controller) {
        self.starts += 1;
        self.seen.reserve(layout.steps);
    }
    fn observe(&mut self, r: &StepRecord<'_>, _c: &dyn Controller) {
        self.seen.push(r.step);
    }
    fn finish(&mut self, end: &RunEnd<'_>, _c: &dyn Controller) {
        self.ends.push(format!("{end:?}"));
    }
}

fn pid_run(steps: usize, extra: &[(&str, &str)]) -> tdadp::sim::Simulation {
    let steps = steps.to_string();
    let mut settings = vec![("steps", steps.as_str())];
    settings.extend_from_slice(extra);
    tdadp::scenario::presets::find("paper-pid")
        .unwrap()
        .checked_with(&settings)
        .unwrap()
        .build(false)
        .unwrap()
}

#[test]
fn an_every_n_observer_sees_the_ceiling_of_steps_over_n_calls() {
    // Steps 0, n, 2n, … below `steps`: ⌈steps / n⌉ of them, whether n divides steps or not.
    for (steps, n) in [(500usize, 7usize), (500, 5), (1, 3), (10, 1)] {
        let mut sim = pid_run(steps, &[]);
        let mut every = Watcher::new(ObserverMode::Every(n));
        let mut never = Watcher::new(ObserverMode::Never);
        sim.run_with(&mut [&mut every, &mut never]);
        assert_eq!(every.seen.len(), steps.div_ceil(n), "steps {steps}, n {n}");
        assert!(every.seen.iter().all(|k| k % n == 0));
        assert_eq!((never.starts, never.seen.len()), (1, 0));
        let completed = format!("{:?}", RunEnd::Completed { steps });
        assert_eq!(every.ends, std::slice::from_ref(&completed));
        assert_eq!(never.ends, [completed]);
    }
}

#[test]
fn the_final_hook_sees_the_step_at_which_a_run_diverged() {
    // A PID with gains of 1e12 commands torques past the command bound within a few steps.
    let mut sim = pid_run(2000, &[("controller.kp", "[1e12, 1e12]")]);
    let mut watcher = Watcher::new(ObserverMode::Always);
    sim.run_with(&mut [&mut watcher]);
    let result = sim.finish();
    let tdadp::sim::Termination::Diverged { step, signal, .. } = &result.termination else {
        panic!("the run should diverge: {:?}", result.termination);
    };
    assert!(*step < 2000);
    let want = format!(
        "{:?}",
        RunEnd::Diverged {
            step: *step,
            signal
        }
    );
    assert_eq!(
        watcher.ends,
        [want],
        "exactly one final call, naming the step"
    );
    // The divergent step itself is not observed: the steps seen are 0..step.
    assert_eq!(watcher.seen.len(), *step);
}

#[test]
fn a_callers_observer_runs_beside_the_built_in_recorder_and_metrics() {
    // The recorder (every 10th step) and the metrics are built-in observers; the caller's
    // observer in the same mode sees the same steps the trajectory holds rows for.
    let mut sim = pid_run(300, &[]).record(10, false);
    let mut mine = Watcher::new(ObserverMode::Every(10));
    sim.run_with(&mut [&mut mine]);
    let result = sim.finish();
    let t = result.trajectory.unwrap();
    let rows: Vec<Real> = t.column("step").unwrap();
    let seen: Vec<Real> = mine.seen.iter().map(|&k| k as Real).collect();
    assert_eq!(rows, seen);
    assert_eq!(result.metrics.tracking.len(), 2);
    assert_eq!(mine.ends.len(), 1);
}

/// Keeps the command τ1 of every step.
#[derive(Default)]
struct Tau1(Vec<Real>);

impl Observer for Tau1 {
    fn observe(&mut self, r: &StepRecord<'_>, _c: &dyn Controller) {
        self.0.push(r.command[0]);
    }
}

#[test]
fn an_on_change_observer_sees_the_steps_where_its_signal_moved() {
    // The observer on `tau1` must see step 0 and exactly the steps whose τ1 differs from the
    // step before (taken from an every-step observer). Under feedback τ1 moves every step
    // (all shown); without gains and feedforward it is 0 throughout (step 0 alone). An
    // unknown name is never shown.
    let mut sim = pid_run(300, &[]);
    let mut on_tau = Watcher::new(ObserverMode::OnChange("tau1"));
    let mut every = Tau1::default();
    sim.run_with(&mut [&mut on_tau, &mut every]);
    let tau = every.0;
    let want: Vec<usize> = (0..tau.len())
        .filter(|&k| k == 0 || tau[k].to_bits() != tau[k - 1].to_bits())
        .collect();
    assert_eq!(on_tau.seen, want);
    let mut sim = pid_run(
        3000,
        &[
            ("controller.kp", "[0, 0]"),
            ("controller.ki", "[0, 0]"),
            ("controller.feedforward", "false"),
        ],
    );
    let mut on_tau = Watcher::new(ObserverMode::OnChange("tau1"));
    let mut on_nothing = Watcher::new(ObserverMode::OnChange("no-such-signal"));
    let mut every = Tau1::default();
    sim.run_with(&mut [&mut on_tau, &mut on_nothing, &mut every]);
    let tau = every.0;
    let want: Vec<usize> = (0..tau.len())
        .filter(|&k| k == 0 || tau[k].to_bits() != tau[k - 1].to_bits())
        .collect();
    assert_eq!(on_tau.seen, want);
    assert_eq!(want, [0], "τ1 = 0 throughout: only step 0 is a change");
    assert!(on_nothing.seen.is_empty());
}

#[test]
fn stopping_early_tells_the_final_hook_so() {
    let mut sim = pid_run(500, &[]);
    let mut watcher = Watcher::new(ObserverMode::Always);
    for _ in 0..40 {
        sim.step_with(&mut [&mut watcher]);
    }
    sim.stop_with(&mut [&mut watcher]);
    assert_eq!(watcher.seen.len(), 40);
    assert_eq!(
        watcher.ends,
        [format!("{:?}", RunEnd::Stopped { steps: 40 })]
    );
}
