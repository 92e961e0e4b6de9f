//! The library API in 20 lines: runs the seed paper's Section V scenario (the built-in `paper`
//! preset, the ADP tracker of eq. (67) on the delayed WMR) and prints the tail errors.
//!
//! `cargo run --release -p tdadp --example run_paper`

use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::scenario::presets;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let checked = presets::load("paper")?.check()?;
    let run = experiment::run(
        &checked,
        &ControllerSource::Scenario,
        &RunOptions::default(),
    )?;
    println!("termination: {:?}", run.result.termination);
    for (channel, (rms, max)) in run
        .summary
        .channels
        .iter()
        .zip(run.summary.tail_rms.iter().zip(&run.summary.tail_max))
    {
        let show = |x: &Option<f64>| x.map_or("diverged".into(), |v| format!("{v:.3e}"));
        println!(
            "{channel:>6}: tail RMS {}, tail max |e| {}",
            show(rms),
            show(max)
        );
    }
    Ok(())
}
