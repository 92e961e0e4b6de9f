//! `tdadp compare`: the library's comparison (`tdadp::experiment::compare`) with a progress
//! bar and stored tunings (by default the project's own, read only), written to a folder and
//! printed.

use crate::progress::Bar;
use crate::run::out_dir;
use crate::{Failure, load};
use anyhow::anyhow;
use std::path::PathBuf;
use tdadp::experiment::compare::{self, CompareOptions};
use tdadp::experiment::tuning::SearchSpace;

/// The command's settings beyond the scenario and the output folder.
pub struct Settings {
    /// Evaluation seeds.
    pub seeds: usize,
    /// Where stored tunings come from.
    pub tunings: StoredTunings,
    /// The small search.
    pub quick: bool,
    /// Runs at the declared corners.
    pub corners: bool,
    /// Only these variants.
    pub variants: Option<Vec<String>>,
    /// The delay-margin curves.
    pub delay_margin: bool,
    /// The `-dob` baselines on a scenario whose controller is not the servo.
    pub observer_baselines: bool,
    /// Steps of the evaluation runs.
    pub steps: Option<usize>,
}

/// Where `tdadp compare` finds stored tunings of its baselines.
pub enum StoredTunings {
    /// `--tunings DIR`: reused where they match, new ones written there.
    Folder(PathBuf),
    /// The default: the tunings shipped with the project ([`SHIPPED_TUNINGS`], relative to
    /// the working directory, as in a clone), reused where they match and never written (new
    /// tunings go to the output folder only).
    Shipped,
    /// `--retune`: every baseline tuned afresh.
    None,
}

/// The folder of the tunings shipped with the project (`tdadp results` keeps it current).
pub const SHIPPED_TUNINGS: &str = "docs/results/tunings";

/// `tdadp compare`.
pub fn compare(
    what: &str,
    out: Option<PathBuf>,
    set: &[String],
    settings: Settings,
    force: bool,
) -> Result<u8, Failure> {
    let seeds = settings.seeds;
    // The library's budget (it checks again); here so that no file is read first.
    tdadp::budget::check_seeds("--seeds", seeds, 0).map_err(Failure::input)?;
    if let Some(n) = settings.steps
        && (n == 0 || n > tdadp::budget::MAX_STEPS)
    {
        return Err(Failure::input(anyhow!(
            "--steps {n}: an integer in 1 ..= {}",
            tdadp::budget::MAX_STEPS
        )));
    }
    let loaded = load::load(what, set, None)?;
    let scenario = loaded.checked.scenario();
    tdadp::budget::check_seeds("--seeds", seeds, scenario.seed).map_err(Failure::input)?;
    let target = out_dir(out, &format!("compare-{}", scenario.name), force)?;
    let read_from = match &settings.tunings {
        StoredTunings::Folder(dir) => Some(dir.clone()),
        StoredTunings::Shipped => {
            let shipped = PathBuf::from(SHIPPED_TUNINGS);
            if shipped.is_dir() {
                tell!(
                    "reusing the stored tunings in {SHIPPED_TUNINGS} where they match the scenario (--retune tunes afresh)"
                );
                Some(shipped)
            } else {
                None
            }
        }
        StoredTunings::None => None,
    };
    let options = CompareOptions {
        seeds,
        search: if settings.quick {
            SearchSpace::quick()
        } else {
            SearchSpace::default()
        },
        lookup: read_from.as_deref().map(tdadp_output::tunings::lookup),
        corners: settings.corners,
        only: settings.variants,
        delay_margin: settings.delay_margin,
        observer_baselines: settings.observer_baselines,
        steps: settings.steps,
        ..CompareOptions::default()
    };
    tell!(
        "comparing controllers on {} over {seeds} seed(s) (tuning the baselines first)…",
        scenario.name
    );
    let bar = Bar::new(format!("compare {}", scenario.name), "runs");
    let comparison =
        compare::compare_with_progress(&loaded.checked, &options, &bar).map_err(Failure::input)?;
    bar.finish();
    // The comparison first: a tunings folder that cannot be written does not lose it.
    let written =
        tdadp_output::compare::write_comparison(&target, &loaded.checked, &comparison, force)
            .map_err(Failure::other)?;
    say_text!("{}", comparison.markdown());
    say!("wrote {}", written.display());
    if let StoredTunings::Folder(dir) = &settings.tunings {
        for r in comparison.tuning.iter().filter(|r| !r.reused) {
            tdadp_output::tunings::write_tuning(dir, &r.tuned).map_err(|e| {
                Failure::other(anyhow!(
                    "the comparison is in {}, but its tunings could not be stored: {e}",
                    written.display()
                ))
            })?;
        }
    }
    Ok(0)
}
