//! `tdadp results`: every comparison of docs/results.md run again (reusing the stored
//! tunings, tuning where none matches) and the file written as a whole.

use crate::progress::Bar;
use crate::{Failure, load};
use std::path::Path;
use tdadp::experiment::compare::{self, CompareOptions};
use tdadp_output::results::{DELAY_MARGIN, SCENARIOS, Section, document, hand_written};

/// The largest results file read back for its hand-written sections (today's is 60 kB).
const RESULTS_FILE_BYTES: u64 = 16 << 20;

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
    // The hand-written sections of the file being replaced are kept, as they are, at its end.
    let previous = if out.exists() {
        tdadp::budget::read_file(out, RESULTS_FILE_BYTES)
            .map_err(|e| Failure::other(anyhow::anyhow!(e)))?
    } else {
        String::new()
    };
    let mut doc = document(&sections);
    let kept = hand_written(&previous);
    if !kept.is_empty() {
        doc = format!("{}\n{kept}", doc.trim_end_matches('\n'));
    }
    tdadp_output::folder::write_atomic(out, doc.as_bytes()).map_err(Failure::other)?;
    say!("wrote {}", out.display());
    Ok(0)
}
