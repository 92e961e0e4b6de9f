//! Runs the seed paper's Section V scenario (the built-in `paper` preset) with the library API
//! and prints the tail tracking errors.
//!
//! `cargo run --release -p tdadp --example paper_pid`

use tdadp::scenario::presets;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let checked = presets::load("paper")?.check()?;
    let mut sim = checked.build(false)?;
    sim.run();
    let result = sim.finish();
    println!("termination: {:?}", result.termination);
    for c in &result.metrics.tracking {
        let tail = c.tail.expect("the run completed");
        println!(
            "{:>6}: tail RMS {:.3e}, tail max |e| {:.3e}",
            c.channel, tail.rms, tail.max_abs
        );
    }
    Ok(())
}
