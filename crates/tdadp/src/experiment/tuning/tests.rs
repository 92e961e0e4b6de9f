//! The conditions, the score and the protocol's bench.

use super::*;

#[test]
fn the_paper_declaration_gives_four_corners_and_the_profile() {
    let s = crate::scenario::presets::load("paper").unwrap();
    let c = conditions(&s.delay);
    let labels: Vec<&str> = c.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "T1=16,T2=10",
            "T1=16,T2=14",
            "T1=20,T2=10",
            "T1=20,T2=14",
            "profile random-walk"
        ]
    );
    // A constant declaration collapses to one condition.
    assert_eq!(conditions(&constant_delay(&s.delay, 20, 13)).len(), 1);
}

#[test]
fn a_diverged_run_scores_finite_and_worse_the_earlier_it_diverged() {
    let p = Protocol::default();
    let diverged_at = |step: usize| RunSummary {
        termination: crate::sim::Termination::Diverged {
            step,
            signal: "state v".into(),
            value: "NaN".into(),
            bound: 1e3,
        },
        channels: vec!["v".into(), "omega".into()],
        tail_rms: vec![None, None],
        tail_max: vec![None, None],
        rms: vec![0.0; 2],
        iae: vec![0.0; 2],
        peak_input: 0.0,
        rms_input: 0.0,
    };
    let (late, early) = (
        score(&diverged_at(9000), &p, 10_000),
        score(&diverged_at(1000), &p, 10_000),
    );
    assert!(late[0].is_finite() && early[0] > late[0] && late[0] > 1e6);
}
