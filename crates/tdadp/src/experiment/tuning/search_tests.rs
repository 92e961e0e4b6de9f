//! The search: grids, ties to the first candidate, results independent of the thread count.

use super::*;
use crate::experiment::NoProgress;

fn paper(overrides: &[(&str, &str)]) -> Scenario {
    let mut o: Vec<(String, Value)> = vec![("steps".into(), Value::Integer(4000))];
    o.extend(
        overrides
            .iter()
            .map(|(k, v)| (k.to_string(), crate::config::parse_override_value(v))),
    );
    crate::scenario::presets::load("paper")
        .unwrap()
        .with_overrides(&o)
        .unwrap()
}

#[test]
fn the_fingerprint_follows_what_the_bench_runs_and_nothing_else() {
    let p = Protocol::default();
    let f = Family::Pid { preview_steps: 0 };
    let space = SearchSpace::quick();
    let of = |s: &Scenario| Bench::new(&p, s).fingerprint(&f, START, &space);
    let base = of(&paper(&[]));
    // With the delays declared, the true delays are not run by the bench (undeclared,
    // the truth is the declaration); nor are the seed and the name.
    let declared = "{ state_min = 16, state_max = 20, input_min = 10, input_max = 14, profile = { kind = \"random-walk\", hold_steps = 500 } }";
    assert_eq!(base, of(&paper(&[("tuning.declared_delay", declared)])));
    assert_eq!(
        base,
        of(&paper(&[
            ("tuning.declared_delay", declared),
            ("plant.delay.input_max", "13"),
            ("seed", "7")
        ]))
    );
    assert_ne!(base, of(&paper(&[("plant.delay.input_max", "13")])));
    assert_eq!(base, of(&paper(&[("name", "\"other\"")])));
    // The plant, the declared delays, the tuning seeds and the search are.
    assert_ne!(base, of(&paper(&[("plant.mass_kg", "30.0")])));
    assert_ne!(base, of(&paper(&[("tuning.seeds", "[1001, 1002]")])));
    let declared = paper(&[(
        "tuning.declared_delay",
        "{ state_min = 16, state_max = 20, input_min = 10, input_max = 13 }",
    )]);
    assert_ne!(base, of(&declared));
    let s = paper(&[]);
    assert_ne!(
        base,
        Bench::new(&p, &s).fingerprint(&f, START, &SearchSpace::default())
    );
}

#[test]
fn a_family_without_an_observer_keeps_its_stored_fingerprint() {
    // The text the fingerprints of docs/results/tunings were made from (the derived
    // `Debug` of the families before they had an observer).
    let plain = Family::SmithPi {
        input_delay_estimate: 12,
        observer: None,
    };
    assert_eq!(
        plain.fingerprint_text(),
        "SmithPi { input_delay_estimate: 12 }"
    );
    let lqi = Family::Lqi {
        input_delay_estimate: 12,
        observer: None,
    };
    assert_eq!(lqi.fingerprint_text(), "Lqi { input_delay_estimate: 12 }");
    // The observer is part of what a `-dob` tuning depends on.
    let observed = Family::Lqi {
        input_delay_estimate: 12,
        observer: Some(ObserverConfig::default()),
    };
    let s = paper(&[]);
    let bench = Bench::new(&Protocol::default(), &s);
    let space = SearchSpace::quick();
    assert_ne!(
        bench.fingerprint(&lqi, START, &space),
        bench.fingerprint(&observed, START, &space)
    );
}

#[test]
fn a_tuning_is_the_same_whatever_the_thread_count() {
    let s = paper(&[]);
    let bench = Bench::new(&Protocol::default(), &s);
    let f = Family::Pid { preview_steps: 0 };
    let tune_on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| tune(&bench, "pid", &f, START, &SearchSpace::quick(), &NoProgress))
    };
    let (one, two) = (tune_on(1), tune_on(2));
    assert_eq!(one, two);
    // Every candidate of the quick space is scored once: the start and 2 passes of
    // 4 exponents × 2 ratios; each costs the 4 corners once (constant delays, no noise,
    // deterministic) plus the profile on the 5 tuning seeds.
    assert_eq!(one.candidates, SearchSpace::quick().planned_candidates());
    assert_eq!(one.runs, one.candidates * (4 + 5));
    assert!(one.score.objective.is_finite() && one.score.objective < 1.0);
}
