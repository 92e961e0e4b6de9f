//! Prints the automatic design of the `paper` preset's tracker (TDADP-2, TDADP-3): the nominal
//! linearized error model, the LQR gain, each critic channel's value share and the automatic P0.
//!
//! `cargo run --release -p tdadp --example design`

use tdadp::control::adp_tracker::TrackerConfig;
use tdadp::scenario::presets;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let checked = presets::load("paper")?.check()?;
    let tracker = checked
        .scenario()
        .controller
        .as_any()
        .downcast_ref::<TrackerConfig>()
        .ok_or("paper has no tracker")?;
    checked.with_context(|ctx| {
        let model = tracker.nominal_model(ctx)?;
        println!("A_e = {}g = {}", model.a, model.g);
        let (shares, k) = tracker.lqr_design(&model)?;
        println!("K (τ_e = −K e) = {k}");
        for (i, p) in shares.iter().enumerate() {
            println!("critic channel {} value share P_{} = {p}", i + 1, i + 1);
        }
        println!("automatic P0 = {:?}", tracker.auto_p0(&model));
        Ok(())
    })
}
