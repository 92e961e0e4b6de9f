//! `tdadp run` and `tdadp check`.

use crate::{Failure, figures, load, output};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tdadp::sim::{RunResult, Simulation, Termination};

/// Runs `sim` to the end, with a progress bar on stderr if it is a terminal and the run takes
/// longer than a second.
pub fn run_with_progress(sim: &mut Simulation, label: &str) {
    const CHUNK: usize = 2000;
    let start = Instant::now();
    let terminal = std::io::stderr().is_terminal();
    let mut bar: Option<ProgressBar> = None;
    while !sim.is_finished() {
        sim.run_for(CHUNK);
        if sim.steps_done() >= sim.steps_planned() {
            sim.step(); // records completion
        }
        if bar.is_none() && terminal && start.elapsed() > Duration::from_secs(1) {
            let b = ProgressBar::new(sim.steps_planned() as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix} [{bar:40}] {pos}/{len} steps, {per_sec}, ETA {eta}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            b.set_prefix(label.to_string());
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(sim.steps_done() as u64);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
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
            "{:<10} RMS {:.3} N·m, peak applied {:.3} N·m, peak commanded {:.3} N·m",
            e.input,
            e.rms,
            e.peak,
            e.peak_commanded
        );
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
    for w in checked.warnings() {
        eprintln!("warning: `{}`: {}", w.key, w.message);
    }
    let scenario = checked.scenario();
    let out_dir = output::choose_out_dir(out, &scenario.name, force)?;
    let mut sim = loaded.build(true)?;
    run_with_progress(&mut sim, &scenario.name);
    let result = sim.finish();
    let staging = output::Staging::new(&out_dir).map_err(Failure::other)?;
    output::write_run(staging.path(), checked, &result).map_err(Failure::other)?;
    if let Some(traj) = &result.trajectory {
        figures::draw_all(traj, staging.path(), &scenario.name, svg).map_err(Failure::other)?;
    }
    staging.commit(force).map_err(Failure::other)?;
    print_metrics(&result);
    match &result.termination {
        Termination::Completed { steps } => {
            say!("completed {steps} steps; wrote {}", out_dir.display());
            Ok(0)
        }
        Termination::Diverged {
            step,
            signal,
            value,
            bound,
        } => {
            say!("wrote {}", out_dir.display());
            eprintln!(
                "error: the run diverged at step {step}: {signal} = {value} (bound {bound:e}); what ran is written"
            );
            Ok(3)
        }
    }
}

/// `tdadp check`.
pub fn check(what: &str, set: &[String]) -> Result<u8, Failure> {
    let loaded = load::load(what, set, None)?;
    let checked = &loaded.checked;
    for w in checked.warnings() {
        eprintln!("warning: `{}`: {}", w.key, w.message);
    }
    let s = checked.scenario();
    // Building catches the rules that need the assembled parts (e.g. the weights file).
    loaded.build(false)?;
    say!(
        "{}: ok ({} steps of {} s, controller {})",
        s.name,
        s.steps,
        s.dt_s,
        s.controller.kind()
    );
    Ok(0)
}
