//! `tdadp run` and `tdadp check`.

use crate::progress::Bar;
use crate::{Failure, load};
use std::path::{Path, PathBuf};
use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::sim::{RunResult, Termination};

/// The output folder: `--out` if given, otherwise `runs/NAME`, or `runs/NAME-2`, … if taken.
/// An occupied `--out` is refused before anything runs (see `tdadp_output::folder`).
pub fn out_dir(out: Option<PathBuf>, name: &str, force: bool) -> Result<PathBuf, Failure> {
    match out {
        Some(dir) => {
            tdadp_output::folder::check_target(&dir, force).map_err(Failure::input)?;
            Ok(dir)
        }
        None => Ok(tdadp_output::folder::free_folder(Path::new("runs"), name)),
    }
}

/// Prints the metrics table of a run.
pub fn print_metrics(result: &RunResult) {
    let m = &result.metrics;
    say!(
        "{:<10} {:>12} {:>12} {:>12} {:>12}",
        "channel",
        "RMS",
        "tail RMS",
        "tail max|e|",
        "IAE"
    );
    for c in &m.tracking {
        let (tail_rms, tail_max) = c.tail.map_or(("-".to_string(), "-".to_string()), |t| {
            (format!("{:.3e}", t.rms), format!("{:.3e}", t.max_abs))
        });
        say!(
            "{:<10} {:>12.3e} {:>12} {:>12} {:>12.3e}",
            c.channel,
            c.whole.rms,
            tail_rms,
            tail_max,
            c.whole.iae
        );
    }
    for e in &m.effort {
        say!(
            "{:<10} RMS {:.3}, peak applied {:.3}, peak commanded {:.3}",
            e.input,
            e.rms,
            e.peak,
            e.peak_commanded
        );
    }
    say!("{METRICS_FOOTER}");
}

/// What the columns of the metrics table mean, printed under it (docs: README, "Reading the
/// numbers").
pub const METRICS_FOOTER: &str = "e = state − desired state. RMS, IAE = Σ|e|·T: over the whole run; tail: over its\n\
last 25 % (the steady state that comparisons rank). peak applied: the input after the delay\n\
and the actuator limit; peak commanded: before them.";

fn print_warnings(checked: &tdadp::scenario::CheckedScenario) {
    for w in checked.warnings() {
        tell!("warning: `{}`: {}", w.key, w.message);
    }
}

/// `tdadp run`.
pub fn run(
    what: &str,
    out: Option<PathBuf>,
    set: &[String],
    seed: Option<u64>,
    force: bool,
    svg: bool,
) -> Result<u8, Failure> {
    let loaded = load::load(what, set, seed)?;
    let checked = &loaded.checked;
    print_warnings(checked);
    let name = &checked.scenario().name;
    let target = out_dir(out, name, force)?;
    let options = RunOptions {
        record: true,
        weights: loaded.weights.clone(),
    };
    let bar = Bar::new(name.clone(), "steps");
    let output =
        experiment::run_with_progress(checked, &ControllerSource::Scenario, &options, &bar)
            .map_err(Failure::input)?;
    bar.finish();
    let result = output.result;
    let written = tdadp_output::run::write_run(&target, checked, &result, svg, force)
        .map_err(Failure::other)?;
    print_metrics(&result);
    match &result.termination {
        Termination::Completed { steps } => {
            say!("completed {steps} steps; wrote {}", written.display());
            Ok(0)
        }
        Termination::Diverged {
            step,
            signal,
            value,
            bound,
        } => {
            say!("wrote {}", written.display());
            tell!(
                "error: the run diverged at step {step}: {signal} = {value} (bound {bound:e}); what ran is written"
            );
            Ok(3)
        }
    }
}

/// `tdadp check`.
pub fn check(what: &str, set: &[String]) -> Result<u8, Failure> {
    let loaded = load::load(what, set, None)?;
    print_warnings(&loaded.checked);
    let s = loaded.checked.scenario();
    say!(
        "{}: ok ({} steps of {} s, controller {}, model knowledge: {})",
        s.name,
        s.steps,
        s.dt_s,
        s.controller.kind(),
        s.controller.knowledge().label()
    );
    Ok(0)
}
