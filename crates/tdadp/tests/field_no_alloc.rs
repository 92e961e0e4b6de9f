//! The field plant's closed loop allocates nothing after set-up: the `wmr-terra` step (its
//! table reads, the spin update, the soil change) under the ADP tracker and the baselines. A counting global allocator counts every allocation while whole runs step.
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
fn field_plant_runs_allocate_nothing_after_set_up() {
    // The ADP tracker on field-slope (on field-sand it diverges, docs/model.md §8), the
    // baselines on the others, the soil change at 17 s included.
    let pid = "{ kind = \"pid\" }";
    let lqi = "{ kind = \"lqi\" }";
    let cases: &[(&str, &[(&str, &str)])] = &[
        ("field-slope", &[("steps", "1000")]),
        ("field-sand", &[("steps", "5000"), ("controller", pid)]),
        (
            "field-soil-change",
            &[("steps", "20000"), ("controller", pid)],
        ),
        ("field-lunar", &[("steps", "3000"), ("controller", lqi)]),
        (
            "field-sand",
            &[
                ("steps", "3000"),
                ("controller", pid),
                ("plant.fixed_slip", "0.1"),
            ],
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
}
