//! Runs a built-in preset without recording or writing anything (for profiling).
//!
//! `cargo run --release -p tdadp --example run_preset -- paper 20000`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper".into());
    let steps: i64 = args.next().map_or(Ok(20_000), |s| s.parse())?;
    let preset = tdadp::scenario::presets::find(&name).ok_or("no such preset")?;
    let s = preset.load_with(&[("steps".into(), toml::Value::Integer(steps))])?;
    let mut sim = s.check()?.build(false)?;
    let start = std::time::Instant::now();
    sim.run();
    let secs = start.elapsed().as_secs_f64();
    let r = sim.finish();
    println!(
        "{name}: {:?}, {:.3} µs/step",
        r.termination,
        secs * 1e6 / steps as f64
    );
    Ok(())
}
