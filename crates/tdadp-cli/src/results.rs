//! `tdadp results`: every comparison of docs/results.md run again (reusing the stored
//! tunings, tuning where none matches) and the file written as a whole.

use crate::progress::Bar;
use crate::{Failure, load};
use std::path::Path;
use tdadp::experiment::compare::{self, CompareOptions};
use tdadp_output::results::{DELAY_MARGIN, SCENARIOS, Section, document};

/// `tdadp results`.
pub fn results(out: &Path, tunings: &Path, seeds: usize, steps: usize) -> Result<u8, Failure> {
    tdadp::budget::check_seeds("--seeds", seeds, 0).map_err(Failure::input)?;
    let mut comparisons = Vec::new();
    for name in SCENARIOS {
        let loaded = load::load(name, &[], None)?;
        let options = CompareOptions {
            seeds,
            steps: Some(steps),
            delay_margin: DELAY_MARGIN.contains(name),
            lookup: Some(tdadp_output::tunings::lookup(tunings)),
            ..CompareOptions::default()
        };
        tell!("comparing controllers on {name}…");
        let bar = Bar::new(format!("results {name}"), "runs");
        let c = compare::compare_with_progress(&loaded.checked, &options, &bar)
            .map_err(Failure::input)?;
        bar.finish();
        for r in c.tuning.iter().filter(|r| !r.reused) {
            tdadp_output::tunings::write_tuning(tunings, &r.tuned).map_err(Failure::other)?;
        }
        let summary = tdadp::scenario::presets::find(name).map_or("", |p| p.summary);
        comparisons.push((summary, c));
    }
    let sections: Vec<Section<'_>> = comparisons
        .iter()
        .map(|(summary, c)| Section {
            summary,
            command: format!(
                "tdadp compare {} --seeds {seeds} --steps {steps} --tunings {}{}",
                c.scenario,
                tunings.display(),
                if c.delay_margin.is_some() {
                    " --delay-margin"
                } else {
                    ""
                }
            ),
            comparison: c,
        })
        .collect();
    tdadp_output::folder::write_atomic(out, document(&sections).as_bytes())
        .map_err(Failure::other)?;
    say!("wrote {}", out.display());
    Ok(0)
}
