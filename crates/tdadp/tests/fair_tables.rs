//! The comparison tables are honest about the declared set: a scenario whose true delays lie
//! outside its declared set never prints a number for the declared set, one inside does, and
//! the square declared condition is among those it runs.

use tdadp::experiment::compare::{self, CompareOptions};
use tdadp::scenario::presets;

/// `name` compared on the untuned `feedforward-only` variant alone (no tuning), short runs.
fn compared(name: &str) -> compare::Comparison {
    let checked = presets::find(name).unwrap().checked_with(&[]).unwrap();
    let options = CompareOptions {
        seeds: 2,
        only: Some(vec!["feedforward-only".into()]),
        steps: Some(2_000),
        ..CompareOptions::default()
    };
    compare::compare(&checked, &options).unwrap()
}

#[test]
fn true_delays_outside_the_declared_set_print_no_declared_worst_case() {
    // paper-delay-over: T2 = 18 constant against the declared 10 ..= 14.
    let c = compared("paper-delay-over");
    assert!(c.outside_declared);
    assert!(c.corners.is_empty(), "{:?}", c.corners);
    let md = c.markdown();
    let row = md
        .lines()
        .find(|l| l.starts_with("| feedforward-only |"))
        .unwrap();
    assert!(
        row.contains("true delays outside the declared set"),
        "{row}"
    );
    for v in &c.variants {
        assert!(v.worst_declared(0).is_none(), "{}", v.name);
    }
}

#[test]
fn true_delays_inside_the_declared_set_print_the_worst_declared_condition() {
    let c = compared("paper");
    assert!(!c.outside_declared);
    // The four corners and the square profile between them.
    assert_eq!(c.corners.len(), 5, "{:?}", c.corners);
    assert!(c.corners[4].starts_with("square"), "{:?}", c.corners);
    let v = &c.variants[0];
    let worst = v.worst_declared(0).unwrap();
    // The worst declared condition covers the scenario's own runs and every condition.
    assert!(worst >= v.mean_tail_rms(0).unwrap());
    for runs in &v.corner_runs {
        let mean = runs.iter().map(|r| r.tail_rms[0].unwrap()).sum::<f64>() / runs.len() as f64;
        assert!(worst >= mean);
    }
    // Constant corners and the square profile are deterministic for the feedforward: one run
    // each, not two; the random walk of the scenario's own delays runs on both seeds.
    for runs in &v.corner_runs {
        assert_eq!(runs.len(), 1);
    }
    assert_eq!(v.runs.len(), 2);
}
