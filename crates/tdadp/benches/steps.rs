//! Criterion benchmarks: one plant step, one closed-loop step per controller (plant, delay
//! lines, controller with all its networks and updates), the whole paper preset, and the
//! Gaussian basis of the identifier three ways (batched `exp_poly`, node by node, node by node
//! with the C library's exp) so their ratio is measured in one run.
//!
//! `cargo bench -p tdadp` (the `tdadp bench` command prints the same as steps per second).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tdadp::approx::{Basis, GaussianRbf};
use tdadp::plant::wmr::{Discretization, Wmr, WmrParams};
use tdadp::plant::{Plant, PlantInput};
use tdadp::scenario::presets;

fn plant_step(c: &mut Criterion) {
    let plant = Wmr {
        params: WmrParams::default(),
        dt_s: 0.001,
        discretization: Discretization::Euler,
        initial_state: [0.0; 2],
    };
    let (x, xd, u) = ([1.2, 0.3], [1.19, 0.29], [1.3, 1.1]);
    let (mut next, mut aux, mut sig) = ([0.0; 2], [0.0; 2], [0.0; 3]);
    let mut k = 0;
    c.bench_function("plant step (WMR, eq. (72))", |b| {
        b.iter(|| {
            k += 1;
            let input = PlantInput {
                step: k,
                state: black_box(&x),
                delayed_state: &xd,
                applied_input: &u,
            };
            plant.step(&input, &mut aux, &mut next, &mut sig);
            black_box(next)
        })
    });
}

fn closed_loop_steps(c: &mut Criterion) {
    // The cases of `tdadp bench` (tdadp::experiment::bench), but the reference-arithmetic one
    // (20× slower, not a speed of the product).
    for case in tdadp::experiment::bench::CASES
        .iter()
        .filter(|c| !c.label.contains("reference loops"))
    {
        let mut o = case.overrides.to_vec();
        o.push(("steps", "1000000000"));
        let checked = presets::find(case.preset)
            .unwrap()
            .checked_with(&o)
            .unwrap();
        let mut sim = checked.build(false).unwrap();
        // Past the start-up transient.
        sim.run_for(2000);
        c.bench_function(&format!("closed-loop step: {}", case.label), |b| {
            b.iter(|| black_box(sim.step()))
        });
    }
}

fn paper_preset(c: &mut Criterion) {
    let checked = presets::load("paper").unwrap().check().unwrap();
    let mut group = c.benchmark_group("paper preset");
    group.sample_size(10);
    group.bench_function("20,000 steps, no files", |b| {
        b.iter(|| {
            let mut sim = checked.build(false).unwrap();
            sim.run();
            black_box(sim.finish().metrics)
        })
    });
    group.finish();
}

fn gaussian_basis(c: &mut Criterion) {
    // The identifier's basis of the paper preset: 27 Gaussians on the 4-dimensional z.
    let (lo, hi) = ([0.0, -1.5, 0.0, -1.5], [2.0, 1.5, 2.0, 1.5]);
    let make = || GaussianRbf::on_halton(27, &lo, &hi, 0.8, false);
    let z = [1.2, 0.4, 1.1, 0.5];
    let mut out = [0.0; 27];
    for (label, basis) in [
        ("27 Gaussians, batched exp_poly (the fast path)", make()),
        (
            "27 Gaussians, node by node, exp_poly (baseline build: fma calls)",
            make().with_reference_loops(true),
        ),
        (
            "27 Gaussians, node by node, C-library exp",
            make().with_library_exp(true),
        ),
    ] {
        c.bench_function(label, |b| {
            b.iter(|| {
                basis.eval(black_box(&z), &mut out);
                black_box(out[0])
            })
        });
    }
}

criterion_group!(
    benches,
    plant_step,
    closed_loop_steps,
    paper_preset,
    gaussian_basis
);
criterion_main!(benches);
