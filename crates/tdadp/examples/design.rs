//! Prints the automatic design of the `paper` preset's tracker (TDADP-2, TDADP-3): the nominal
//! linearized error model, the LQR gain, each critic channel's value share and the automatic P0.
//!
//! `cargo run --release -p tdadp --example design`

use tdadp::scenario::{ControllerConfig, presets, tracker};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = presets::load("paper")?;
    let ControllerConfig::AdpTracker(c) = &s.controller else {
        return Err("paper has no tracker".into());
    };
    let model = tracker::nominal_model(&s);
    println!("A_e = {}g = {}", model.a, model.g);
    let (shares, k) = tracker::lqr_design(&model, c)?;
    println!("K (τ_e = −K e) = {k}");
    for (i, p) in shares.iter().enumerate() {
        println!("critic channel {} value share P_{} = {p}", i + 1, i + 1);
    }
    println!("automatic P0 = {:?}", tracker::auto_p0(&model, c));
    Ok(())
}
