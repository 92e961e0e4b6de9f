//! `tdadp compare`: the library's comparison (`tdadp::experiment::compare`) with a progress
//! bar, written to a folder and printed.

use crate::progress::Bar;
use crate::run::out_dir;
use crate::{Failure, load};
use anyhow::anyhow;
use std::path::PathBuf;
use tdadp::experiment::compare::{self, CompareOptions};

/// The most seeds a comparison may ask for (every variant runs on each).
pub const MAX_SEEDS: usize = 1000;

/// `tdadp compare`.
pub fn compare(
    what: &str,
    out: Option<PathBuf>,
    set: &[String],
    seeds: usize,
    force: bool,
) -> Result<u8, Failure> {
    if seeds == 0 || seeds > MAX_SEEDS {
        return Err(Failure::input(anyhow!(
            "--seeds {seeds}: an integer in 1 ..= {MAX_SEEDS}"
        )));
    }
    let loaded = load::load(what, set, None)?;
    let scenario = loaded.checked.scenario();
    let target = out_dir(out, &format!("compare-{}", scenario.name), force)?;
    eprintln!(
        "comparing controllers on {} over {seeds} seed(s) (tuning the baselines first)…",
        scenario.name
    );
    let bar = Bar::new(format!("compare {}", scenario.name), "runs");
    let options = CompareOptions {
        seeds,
        ..CompareOptions::default()
    };
    let comparison =
        compare::compare_with_progress(&loaded.checked, &options, &bar).map_err(Failure::input)?;
    bar.finish();
    let written =
        tdadp_output::compare::write_comparison(&target, &loaded.checked, &comparison, force)
            .map_err(Failure::other)?;
    say_text!("{}", comparison.markdown());
    say!("wrote {}", written.display());
    Ok(0)
}
