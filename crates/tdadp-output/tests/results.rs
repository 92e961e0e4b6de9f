//! docs/results.md cannot go stale: its headline rows are run again here and must come out
//! digit for digit as printed, and the tuned baselines it reports hold inside the delay bounds
//! they were tuned for.
//!
//! Both tests reuse the tunings stored in docs/results/tunings (`tdadp results` writes them);
//! a stored tuning that no longer matches its bench (a changed plant, protocol or search) is a
//! failure here, not a silent re-tuning: regenerate with `tdadp results`.

use std::path::PathBuf;
use tdadp::experiment::compare::{self, CompareOptions, Comparison};
use tdadp::experiment::tuning::{Bench, constant_delay};
use tdadp::experiment::{ControllerSource, RunOptions, run};
use tdadp::scenario::presets;
use tdadp_output::results::{HEADLINE, row, section};

fn docs() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs"))
}

/// The section of `name` in docs/results.md, its number of evaluation seeds and the steps of
/// its runs (read from the command printed under its heading).
fn printed(name: &str) -> (String, usize, Option<usize>) {
    let doc = std::fs::read_to_string(docs().join("results.md")).unwrap();
    let s = section(&doc, name)
        .unwrap_or_else(|| panic!("no section `{name}` in docs/results.md"))
        .to_string();
    let flag = |f: &str| -> Option<usize> {
        s.split(f)
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .and_then(|n| n.parse().ok())
    };
    let seeds = flag("--seeds ").expect("the section's command names --seeds");
    let steps = flag("--steps ");
    (s, seeds, steps)
}

/// `name` compared again on the variants `only`, with the stored tunings (all reused).
fn compared(name: &str, seeds: usize, steps: Option<usize>, only: Vec<String>) -> Comparison {
    let known = tdadp_output::tunings::read_tunings(&docs().join("results/tunings")).unwrap();
    let checked = presets::find(name).unwrap().checked_with(&[]).unwrap();
    let options = CompareOptions {
        seeds,
        known,
        only: Some(only),
        steps,
        ..CompareOptions::default()
    };
    let c = compare::compare(&checked, &options).unwrap();
    for r in &c.tuning {
        assert!(
            r.reused,
            "{name}: no stored tuning of {} matches (fingerprint {}): run `tdadp results`",
            r.tuned.name, r.tuned.fingerprint
        );
    }
    c
}

fn headline_rows_reproduce(name: &str) {
    let (section, seeds, steps) = printed(name);
    let only: Vec<String> = HEADLINE
        .iter()
        .filter(|v| row(&section, v).is_some())
        .map(|v| v.to_string())
        .collect();
    assert!(
        only.len() >= 5,
        "{name}: headline rows missing from docs/results.md: {only:?}"
    );
    let c = compared(name, seeds, steps, only.clone());
    let table = c.markdown();
    for v in &only {
        assert_eq!(
            row(&table, v),
            row(&section, v),
            "{name}: the row of {v} no longer reproduces docs/results.md (run `tdadp results`)"
        );
    }
}

#[test]
fn the_headline_rows_of_paper_reproduce_docs_results() {
    headline_rows_reproduce("paper");
}

#[test]
fn the_headline_rows_of_paper_hill_reproduce_docs_results() {
    headline_rows_reproduce("paper-hill");
}

/// The benchmark issue's check: the tuned baselines of `paper`, run at every constant delay
/// inside its declared bounds (T1 ∈ 16..=20, T2 ∈ 10..=14), stay within 2× of their headline
/// tail RMS (the mean over the evaluation seeds under the scenario's own profile). The tuning's
/// objective is the worst over the four corners and the profile, so a baseline fragile inside
/// the bounds (a limit cycle at T2 = 13, say) fails here even if its corners are fine.
#[test]
fn tuned_baselines_stay_within_twice_their_headline_at_every_constant_delay_of_paper() {
    let (_, seeds, steps) = printed("paper");
    let baselines = ["pid", "pid-preview", "smith-pi", "lqi"];
    let c = compared(
        "paper",
        seeds,
        steps,
        baselines.iter().map(|b| b.to_string()).collect(),
    );
    let base = presets::load("paper").unwrap();
    let mut failures = Vec::new();
    for record in &c.tuning {
        let t = &record.tuned;
        let headline = c
            .variants
            .iter()
            .find(|v| v.name == t.name)
            .unwrap_or_else(|| panic!("no row of {}", t.name));
        let bound: Vec<f64> = (0..2)
            .map(|ch| 2.0 * headline.mean_tail_rms(ch).expect("headline diverged"))
            .collect();
        let settings = Bench::new(&t.protocol, &base).controller_settings(&t.family, t.a, t.rho);
        for t1 in 16..=20 {
            for t2 in 10..=14 {
                // A constant delay and no sensor noise: nothing random is left in a baseline's
                // run, so one seed stands for all.
                let mut s = base.clone();
                s.delay = constant_delay(&base.delay, t1, t2);
                // The headline's run length (its tail window).
                s.steps = steps.unwrap_or(base.steps);
                let checked = tdadp::experiment::with_controller(&s, settings.clone())
                    .and_then(|s| s.check())
                    .unwrap();
                let out = run(
                    &checked,
                    &ControllerSource::Scenario,
                    &RunOptions::default(),
                )
                .unwrap();
                for (ch, limit) in bound.iter().enumerate() {
                    let rms = out.summary.tail_rms[ch].unwrap_or(f64::INFINITY);
                    if rms > *limit {
                        failures.push(format!(
                            "{} at T1={t1}, T2={t2}: channel {ch} tail RMS {rms:.3e} > 2 × headline {:.3e}",
                            t.name,
                            limit / 2.0
                        ));
                    }
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The tuned `lqi` and `lqi-dob` of `paper-servo` (stored tunings; `paper`'s bench) on
/// `paper`'s plant with the lug ripple as it is (A_RC = 0.01) or switched off: tail RMS
/// [e_v, e_ω] per variant.
fn lqi_with_and_without_the_observer(ripple: &str) -> Vec<(String, [f64; 2])> {
    let (_, _, steps) = printed("paper-servo");
    let c = compared(
        "paper-servo",
        1,
        steps,
        vec!["lqi".into(), "lqi-dob".into()],
    );
    let base = presets::load("paper").unwrap();
    c.tuning
        .iter()
        .map(|record| {
            let t = &record.tuned;
            let settings =
                Bench::new(&t.protocol, &base).controller_settings(&t.family, t.a, t.rho);
            let mut s = base.clone();
            s.steps = steps.unwrap_or(base.steps);
            let checked = s
                .with_overrides(&[(
                    "plant.soil.lug_ripple".into(),
                    tdadp::scenario::parse_override_value(ripple),
                )])
                .and_then(|s| tdadp::experiment::with_controller(&s, settings))
                .and_then(|s| s.check())
                .unwrap();
            let out = run(
                &checked,
                &ControllerSource::Scenario,
                &RunOptions::default(),
            )
            .unwrap();
            let tail = |ch: usize| out.summary.tail_rms[ch].expect("diverged");
            (t.name.clone(), [tail(0), tail(1)])
        })
        .collect()
}

/// The fair-tables issue's check of the shared observer: with the ripple off, `lqi-dob`'s ω is
/// within 2× of `lqi`'s (the observer costs little when there is nothing to observe); with the
/// ripple on, at most 0.1× (told N and the lug phases, it cancels the ripple `lqi` cannot see).
#[test]
fn the_observer_costs_little_without_a_ripple_and_cancels_it_when_there_is_one() {
    let omega =
        |rows: &[(String, [f64; 2])], name: &str| rows.iter().find(|r| r.0 == name).unwrap().1[1];
    let off = lqi_with_and_without_the_observer("0.0");
    assert!(
        omega(&off, "lqi-dob") <= 2.0 * omega(&off, "lqi"),
        "ripple off: {off:?}"
    );
    let on = lqi_with_and_without_the_observer("0.01");
    assert!(
        omega(&on, "lqi-dob") <= 0.1 * omega(&on, "lqi"),
        "ripple on: {on:?}"
    );
}
