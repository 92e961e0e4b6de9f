//! The predictor-based baselines `smith-pi` and `lqi` through the scenario layer: their model
//! is the declared `[controller.model]`, not the true plant; they track `paper-pid`'s plant
//! with the tuned `paper` gains of the baselines study; they need a WMR plant; settings of
//! the older version are rejected by name.

mod common;

use tdadp::Real;
use tdadp::control::lqi::LqiConfig;
use tdadp::plant::wmr::WmrModelConfig;
use tdadp::scenario::presets;

/// The commanded torques of the first step of `paper-pid` with the given overrides.
fn first_command(overrides: &[(&str, &str)]) -> Vec<Real> {
    let mut o = vec![("steps", "10")];
    o.extend_from_slice(overrides);
    let checked = presets::find("paper-pid")
        .unwrap()
        .checked_with(&o)
        .unwrap();
    let mut sim = checked.build(true).unwrap();
    sim.run_for(1);
    let t = sim.finish().trajectory.unwrap();
    ["tau1_cmd", "tau2_cmd"]
        .iter()
        .map(|c| t.column(c).unwrap()[0])
        .collect()
}

/// The paper robot 30 % heavier (mass and yaw inertia) on softer soil (k_RC ×3).
const HEAVIER_ON_SOFTER_SOIL: [(&str, &str); 3] = [
    ("plant.mass_kg", "34.32"),
    ("plant.inertia_kg_m2", "1.3"),
    ("plant.soil.k_rc", "0.192"),
];

#[test]
fn the_new_baselines_do_not_follow_the_true_plant() {
    for controller in [
        "{ kind = \"smith-pi\" }",
        "{ kind = \"smith-pi\", feedforward = \"reference\" }",
        "{ kind = \"lqi\" }",
        "{ kind = \"lqi\", feedforward = \"none\" }",
    ] {
        // The first command depends on the measurement ξ(0) = 0 (the same in both plants), the
        // reference and the controller's model only.
        let paper = first_command(&[("controller", controller)]);
        let mut o = vec![("controller", controller)];
        o.extend_from_slice(&HEAVIER_ON_SOFTER_SOIL);
        let heavier = first_command(&o);
        assert!(
            paper.iter().all(|u| u.abs() > 1e-3),
            "{controller}: {paper:?}"
        );
        assert_eq!(
            paper.iter().map(|u| u.to_bits()).collect::<Vec<_>>(),
            heavier.iter().map(|u| u.to_bits()).collect::<Vec<_>>(),
            "{controller}: the controller's model moved with the plant ({paper:?} vs {heavier:?})"
        );
        // A declared model does change it: the table is where the knowledge comes from.
        let mut o = vec![
            ("controller", controller),
            ("controller.model.mass_kg", "34.32"),
        ];
        o.extend_from_slice(&HEAVIER_ON_SOFTER_SOIL);
        assert_ne!(
            first_command(&o)
                .iter()
                .map(|u| u.to_bits())
                .collect::<Vec<_>>(),
            paper.iter().map(|u| u.to_bits()).collect::<Vec<_>>(),
            "{controller}: the declared model is not used"
        );
    }
}

/// The LQ servo with the weights of bandwidths ω_p, ω_I on the default (paper) model, as a
/// `controller` override.
fn lqi_of_bandwidths(omega_p: [Real; 2], omega_i: [Real; 2]) -> String {
    let c = LqiConfig::from_bandwidths(&WmrModelConfig::default().params(), omega_p, omega_i);
    format!(
        "{{ kind = \"lqi\", q_e = [{:?}, {:?}], q_sigma = [{:?}, {:?}] }}",
        c.q_e[0], c.q_e[1], c.q_sigma[0], c.q_sigma[1]
    )
}

#[test]
fn smith_pi_and_lqi_track_the_paper_pid_plant_with_the_tuned_gains() {
    // The gains the baselines study tuned on `paper` (seeds 1001–1005, the four delay corners
    // and the random walk): Smith PI Kp = 107.6 1/s, Ki = 18643 1/s²; LQ servo
    // ω_p = [22.6, 45.3] 1/s, ω_I = [20365, 23515] 1/s².
    let smith = "{ kind = \"smith-pi\", kp = [107.6, 107.6], ki = [18643.0, 18643.0] }".to_string();
    let lqi = lqi_of_bandwidths([22.6, 45.3], [20365.0, 23515.0]);
    for controller in [smith, lqi] {
        let r = common::run_preset("paper-pid", &[("controller", &controller)], false);
        assert!(
            !r.termination.diverged(),
            "{controller}: {:?}",
            r.termination
        );
        let m = &r.metrics;
        // Theorem 2's "the error enters a small set" (docs/method.md §6), as for the PID: the
        // tail max of ‖e‖ is at most 5 % of ‖e(0)‖ = 1.2·√2.
        let tail_max = m.tail_max_error_norm.unwrap();
        assert!(
            tail_max < 0.05 * m.initial_error_norm,
            "{controller}: tail max {tail_max} vs ‖e(0)‖ {}",
            m.initial_error_norm
        );
    }
}

#[test]
fn the_new_baselines_need_a_wmr_plant() {
    for kind in ["smith-pi", "lqi"] {
        let controller = format!("{{ kind = \"{kind}\" }}");
        let err = presets::find("lq-check")
            .unwrap()
            .checked_with(&[("controller", &controller)])
            .unwrap_err();
        assert_eq!(err.key(), Some("controller.kind"), "{kind}: {err}");
        assert!(err.to_string().contains("\"wmr\""), "{err}");
    }
}

#[test]
fn bad_settings_name_their_key_in_a_scenario() {
    let paper_pid = presets::find("paper-pid").unwrap();
    for (controller, key) in [
        (
            "{ kind = \"smith-pi\", kp = [-1.0, 1.0] }",
            "controller.kp[0]",
        ),
        (
            "{ kind = \"smith-pi\", anti_windup = { kind = \"back-calculation\", time_s = 0.0 } }",
            "controller.anti_windup.time_s",
        ),
        ("{ kind = \"lqi\", r = -1.0 }", "controller.r"),
        ("{ kind = \"lqi\", q_e = [1e300, 1e300] }", "controller.q_e"),
    ] {
        let err = paper_pid
            .checked_with(&[("controller", controller)])
            .unwrap_err();
        assert_eq!(err.key(), Some(key), "{controller}: {err}");
    }
    // The older version's own model keys are gone: the model is `[controller.model]`.
    for (controller, key) in [
        (
            "{ kind = \"smith-pi\", model_source = \"exact\" }",
            "controller.model_source",
        ),
        (
            "{ kind = \"smith-pi\", anti_windup_time_s = 0.02 }",
            "controller.anti_windup_time_s",
        ),
        (
            "{ kind = \"lqi\", anti_windup = \"back-calculation\" }",
            "controller.anti_windup.kind",
        ),
        (
            "{ kind = \"lqi\", feedforward = \"exact\" }",
            "controller.feedforward",
        ),
    ] {
        let err = paper_pid
            .checked_with(&[("controller", controller)])
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("`{key}`")), "{controller}: {err}");
    }
}
