//! The closed-loop step allocates nothing: plant, delay lines, every controller with all its
//! networks and updates, and in-memory recording. A counting global allocator counts every
//! allocation made while whole runs step, after set-up.
//!
//! This file holds one test on purpose: the counter is global to the process.

// A global allocator is unsafe to implement; this wrapper only counts and defers to System.
#![allow(unsafe_code)]

use tdadp::scenario::presets;

#[path = "common/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{Counting, allocations};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn whole_runs_allocate_nothing_after_set_up() {
    // Every controller kind, with recording on (the trajectory is sized at set-up) and off.
    let smith = "{ kind = \"smith-pi\", correction_filter_s = 0.01, feedforward = \"reference\" }";
    let lqi = "{ kind = \"lqi\", input_delay_estimate = 24, feedforward = \"none\" }";
    let cases: &[(&str, &[(&str, &str)])] = &[
        ("paper", &[("steps", "20000")]),
        ("paper-literal", &[("steps", "3000")]),
        ("paper-pid", &[("steps", "20000")]),
        ("lq-check", &[("steps", "20000")]),
        ("open-loop", &[("steps", "15000")]),
        ("paper-fast-delays", &[("steps", "20000")]),
        ("paper-pid", &[("controller", "{ kind = \"smith-pi\" }")]),
        (
            "paper-pid",
            &[("controller", smith), ("sensor.noise_std", "[1e-3, 1e-3]")],
        ),
        ("paper-pid", &[("controller", "{ kind = \"lqi\" }")]),
        (
            "paper-pid",
            &[(
                "controller",
                "{ kind = \"lqi\", disturbance_observer = { ripple_basis = { kind = \"wheel-fourier\" } } }",
            )],
        ),
        (
            "paper-pid",
            &[("controller", lqi), ("sensor.noise_std", "[1e-3, 1e-3]")],
        ),
    ];
    for (preset, overrides) in cases {
        for record in [false, true] {
            let checked = presets::find(preset)
                .unwrap()
                .checked_with(overrides)
                .unwrap();
            let mut sim = checked.build(record).unwrap();
            let before = allocations();
            sim.run();
            let during = allocations() - before;
            assert!(
                !sim.finish().termination.diverged(),
                "{preset} {overrides:?}"
            );
            assert_eq!(
                during, 0,
                "{preset} {overrides:?} (record = {record}) allocated {during} times while running"
            );
        }
    }
    // The ADP servo: learning; with sensor noise and the wheel's lug phase; with the LSTD
    // critic, probing, linear and gain terms and two ripple harmonics; frozen; the q law.
    for overrides in [
        vec![],
        vec![
            ("sensor.noise_std", "[1e-3, 1e-3]"),
            ("plant.soil.lug_phase", "\"wheel\""),
        ],
        vec![
            (
                "controller.critic_law",
                "{ kind = \"lstd\", only_while_probing = true }",
            ),
            (
                "controller.probing",
                "{ kind = \"gaussian\", std_nm = 0.5 }",
            ),
            ("controller.identifier_linear_terms", "true"),
            ("controller.identifier_gain_terms", "true"),
            ("controller.ripple_harmonics", "2"),
        ],
        vec![("controller.learning", "false")],
        // The Q-function critic law: windows close (evaluation, improvement, the guards)
        // from step 2000 on, every 1192 steps.
        vec![
            ("controller.critic_law", "{ kind = \"q\" }"),
            ("steps", "5000"),
        ],
        // The wheel-angle Fourier basis with its doubles (21 orders, 85 features).
        vec![
            ("plant.soil.lug_phase", "\"wheel\""),
            (
                "controller.ripple_basis",
                "{ kind = \"wheel-fourier\", harmonics = 2 }",
            ),
        ],
    ] {
        for record in [false, true] {
            let checked = presets::find("paper-servo")
                .unwrap()
                .checked_with(&overrides)
                .unwrap();
            let mut sim = checked.build(record).unwrap();
            let before = allocations();
            sim.run();
            let during = allocations() - before;
            assert!(!sim.finish().termination.diverged(), "{overrides:?}");
            assert_eq!(
                during, 0,
                "paper-servo {overrides:?} (record = {record}) allocated {during} times"
            );
        }
    }
}
