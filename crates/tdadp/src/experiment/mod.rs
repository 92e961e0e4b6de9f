//! Experiments: runs, comparisons of controllers and parameter sweeps, as library calls with
//! typed results (no files: `tdadp-output` writes them, the CLI and the Python package call
//! both).
//!
//! - [`run`]: one scenario to the end, with progress; [`RunSummary`] is its metrics, sized by
//!   the plant's channel count;
//! - [`compare`]: a catalogue of controller variants on one scenario over several seeds,
//!   with tuned baselines and variants of the caller's;
//! - [`sweep`]: a grid and/or seeded random draws over scenario keys, numbered so that run i
//!   depends on i alone (resumable, shardable, the same bytes whatever the thread count).
//!
//! A controller of your own runs wherever a built-in one does: give a [`ControllerFactory`]
//! (any `Fn(&ControllerContext) -> Result<Built, ConfigError>`), which is built from the same
//! context, seeds included, as the scenario's own controller.
//!
//! ```
//! use tdadp::control::{Built, open_loop::OpenLoop};
//! use tdadp::experiment::{self, ControllerSource};
//! let checked = tdadp::scenario::presets::find("paper-pid").unwrap()
//!     .checked_with(&[("steps", "1000")]).unwrap();
//! let zero = ControllerSource::custom("zero", |ctx: &tdadp::control::ControllerContext<'_>| {
//!     let m = ctx.input_dim;
//!     Ok(Built::new(Box::new(OpenLoop { dt_s: ctx.dt_s, times_s: vec![0.0], torques: vec![vec![0.0; m]] })))
//! });
//! let run = experiment::run(&checked, &zero, &experiment::RunOptions::default()).unwrap();
//! assert_eq!(run.summary.tail_rms.len(), 2);
//! ```

pub mod bench;
pub mod compare;
pub mod env;
pub mod external;
mod summary;
pub mod sweep;
pub mod tuning;
pub mod vector_env;

pub use summary::RunSummary;

use crate::control::{Built, ControllerContext, ControllerSettings, ModelKnowledge, Weights};
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, Scenario};
use crate::sim::RunResult;
use std::sync::Arc;

/// Reports the progress of long work: the CLI draws a bar from it, Python prints it.
pub trait Progress: Sync {
    /// The work is `total` units (steps of a run, or runs).
    fn start(&self, _total: u64) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
}

/// Cancellation of long work: a flag every executor polls (before each run is built and
/// every [`PROGRESS_CHUNK`] steps of a run), so that runs, comparisons, tunings and sweeps
/// stop within a few milliseconds of [`request`] and return [`ConfigError::Interrupted`].
///
/// The flag belongs to the process (as a signal does): [`Scope`]s count the work that may be
/// cancelled, and the flag clears when the last scope ends, so that work started afterwards
/// runs. Python sets it from its signal check (Ctrl-C); the command line exits on a signal
/// instead and never sets it.
pub mod cancel {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

    static REQUESTED: AtomicBool = AtomicBool::new(false);
    static SCOPES: AtomicUsize = AtomicUsize::new(0);

    /// Asks every running executor to stop.
    pub fn request() {
        REQUESTED.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for (one relaxed load: cheap enough to poll anywhere).
    pub fn requested() -> bool {
        REQUESTED.load(Ordering::Relaxed)
    }

    /// `Err(Interrupted)` if a stop was asked for.
    pub fn check() -> Result<(), crate::error::ConfigError> {
        if requested() {
            Err(crate::error::ConfigError::Interrupted)
        } else {
            Ok(())
        }
    }

    /// Work that may be cancelled; when the last scope ends, a request is forgotten.
    #[derive(Debug)]
    pub struct Scope(());

    impl Scope {
        /// Enters a scope.
        pub fn enter() -> Self {
            SCOPES.fetch_add(1, Ordering::SeqCst);
            Scope(())
        }
    }

    impl Drop for Scope {
        fn drop(&mut self) {
            if SCOPES.fetch_sub(1, Ordering::SeqCst) == 1 {
                REQUESTED.store(false, Ordering::SeqCst);
            }
        }
    }
}

/// No progress reporting.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// Builds a controller from the context a scenario gives its controller.
pub trait ControllerFactory: Send + Sync {
    /// The controller for this context (its plant, sampling period, reference, model, seed).
    fn build(&self, ctx: &ControllerContext<'_>) -> Result<Built, ConfigError>;
}

impl<F> ControllerFactory for F
where
    F: Fn(&ControllerContext<'_>) -> Result<Built, ConfigError> + Send + Sync,
{
    fn build(&self, ctx: &ControllerContext<'_>) -> Result<Built, ConfigError> {
        self(ctx)
    }
}

/// Which controller an experiment runs on a scenario.
#[derive(Clone)]
pub enum ControllerSource {
    /// The scenario's own `[controller]`.
    Scenario,
    /// A controller of the caller's, with its name.
    Custom {
        /// Name in tables and file names.
        name: String,
        /// How to build it.
        factory: Arc<dyn ControllerFactory>,
    },
}

impl ControllerSource {
    /// A custom controller called `name`, built by `factory`.
    pub fn custom(name: impl Into<String>, factory: impl ControllerFactory + 'static) -> Self {
        ControllerSource::Custom {
            name: name.into(),
            factory: Arc::new(factory),
        }
    }
}

impl std::fmt::Debug for ControllerSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControllerSource::Scenario => write!(f, "Scenario"),
            ControllerSource::Custom { name, .. } => write!(f, "Custom({name})"),
        }
    }
}

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Record the trajectory (every `output.record_every` steps of the scenario).
    pub record: bool,
    /// Start the scenario's learning controller from these weights (a warm start).
    pub weights: Option<Weights>,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Everything the simulation produced.
    pub result: RunResult,
    /// Its metrics in the shape of a table row.
    pub summary: RunSummary,
}

/// FNV-1a, for stable fingerprints (of a sweep definition, of a tuning).
/// `s` with the controller `settings` in place of its own, as a `[controller]` table of these
/// settings would give it: the scenario's nominal model stays for a controller that uses one
/// (the plant's default model if the scenario has none) and goes for one that uses none. Not
/// checked yet (the variants of a comparison and the candidates of a tuning check it with
/// their other changes).
pub fn with_controller(
    s: &Scenario,
    settings: Box<dyn ControllerSettings>,
) -> Result<Scenario, ConfigError> {
    let model = match (settings.knowledge(), &s.model) {
        (ModelKnowledge::None, _) => None,
        (_, Some(model)) => Some(model.clone()),
        (_, None) => Some(s.plant.read_model(None, "controller.model")?),
    };
    let mut out = s.clone();
    out.controller = settings;
    out.model = model;
    Ok(out)
}

pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Steps between two progress reports (and cancellation polls) of a run: ≈ 12 ms of the ADP
/// tracker even unoptimized (`paper`'s 20,000 steps took ≈ 1 s of CPU in a dev build), so
/// that a cancellation is seen well within the 0.2 s that Python promises for Ctrl-C.
const PROGRESS_CHUNK: usize = 250;

/// Runs `checked` under `source` to the end.
pub fn run(
    checked: &CheckedScenario,
    source: &ControllerSource,
    options: &RunOptions,
) -> Result<RunOutput, ConfigError> {
    run_with_progress(checked, source, options, &NoProgress)
}

/// [`run`], reporting steps done to `progress`.
pub fn run_with_progress(
    checked: &CheckedScenario,
    source: &ControllerSource,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunOutput, ConfigError> {
    cancel::check()?;
    let mut sim = match source {
        ControllerSource::Scenario => {
            checked.build_with_weights(options.record, options.weights.as_ref())?
        }
        ControllerSource::Custom { factory, .. } => {
            checked.build_with_controller(options.record, |ctx| factory.build(ctx))?
        }
    };
    progress.start(sim.steps_planned() as u64);
    while !sim.is_finished() {
        let before = sim.steps_done();
        cancel::check()?;
        sim.run_for(PROGRESS_CHUNK);
        progress.advance((sim.steps_done() - before) as u64);
        if sim.steps_done() == before {
            break;
        }
    }
    let result = sim.finish();
    Ok(RunOutput {
        summary: RunSummary::of(&result),
        result,
    })
}
