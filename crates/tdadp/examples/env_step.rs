//! The Rust side of examples/python/benchmark.py: the environment's step (constant action, as
//! the Python measurement) and the paper run, timed the same way (best of three).
//!
//! ```sh
//! cargo run --release -p tdadp --example env_step
//! ```

use std::time::Instant;
use tdadp::experiment::env::{Env, EnvOptions};
use tdadp::experiment::{self, ControllerSource, RunOptions};
use tdadp::scenario::presets;

fn main() {
    let checked = presets::find("paper").unwrap().checked_with(&[]).unwrap();
    let mut env = Env::new(&checked, &EnvOptions::default()).unwrap();
    let mut obs = vec![0.0; env.layout().len()];
    let steps = checked.scenario().steps;
    let step_ns = (0..3)
        .map(|_| {
            env.reset(Some(0), &mut obs).unwrap();
            let t = Instant::now();
            for _ in 0..steps - 1 {
                env.step(&[1.0, -1.0], &mut obs).unwrap();
            }
            t.elapsed().as_secs_f64() / (steps - 1) as f64 * 1e9
        })
        .fold(f64::INFINITY, f64::min);
    let options = RunOptions {
        record: true,
        weights: None,
    };
    let run_s = (0..9)
        .map(|_| {
            let t = Instant::now();
            experiment::run(&checked, &ControllerSource::Scenario, &options).unwrap();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min);
    println!("env_step_ns={step_ns:.1} run_paper_s={run_s:.4}");
}
