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

#[test]
fn a_family_makes_the_settings_of_its_parameters_and_keeps_its_observer() {
    use crate::control::{pid::PidConfig, smith_pi::SmithPiConfig};
    let s = crate::scenario::presets::load("paper").unwrap();
    let bench = Bench::new(&Protocol::default(), &s);
    // Kp = a, Ki = ρ a (the module docs): a = [50, 20], ρ = [3, 10] give Ki = [150, 200].
    let (a, rho) = ([50.0, 20.0], [3.0, 10.0]);
    let pid = bench.controller_settings(&Family::Pid { preview_steps: 7 }, a, rho);
    let pid = pid.as_any().downcast_ref::<PidConfig>().unwrap();
    assert_eq!((pid.kp, pid.ki, pid.preview_steps), (a, [150.0, 200.0], 7));
    assert_eq!(pid.anti_windup, PidConfig::default().anti_windup);
    let observer = ObserverConfig {
        input_delay_estimate: 9,
        ..ObserverConfig::default()
    };
    let family = Family::SmithPi {
        input_delay_estimate: 11,
        observer: Some(observer.clone()),
    };
    let smith = bench.controller_settings(&family, a, rho);
    let smith = smith.as_any().downcast_ref::<SmithPiConfig>().unwrap();
    assert_eq!((smith.kp, smith.ki), (a, [150.0, 200.0]));
    assert_eq!(smith.input_delay_estimate, 11);
    assert_eq!(smith.disturbance_observer.as_ref(), Some(&observer));
}
