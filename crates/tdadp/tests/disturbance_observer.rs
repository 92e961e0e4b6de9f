//! The shared disturbance observer (`control/disturbance`) of the `-dob` baselines: its
//! settings are checked under its own key. (What it buys, with the tuned gains of `paper`, is
//! tested in crates/tdadp-output/tests/results.rs, beside the stored tunings.)

#[test]
fn a_baseline_observer_needs_the_lug_phases_and_names_its_keys() {
    // Out-of-range observer settings are refused under the observer's key.
    let bad = |controller: &str| -> String {
        tdadp::scenario::presets::find("paper-pid")
            .unwrap()
            .checked_with(&[("controller", controller)])
            .unwrap_err()
            .key()
            .unwrap_or_default()
            .to_string()
    };
    assert_eq!(
        bad("{ kind = \"lqi\", disturbance_observer = { ripple_harmonics = 4 } }"),
        "controller.disturbance_observer.ripple_harmonics"
    );
    assert_eq!(
        bad("{ kind = \"smith-pi\", disturbance_observer = { bias_prior_std = 0.0 } }"),
        "controller.disturbance_observer.bias_prior_std"
    );
    assert_eq!(
        bad("{ kind = \"pid\", disturbance_observer = { lug_count = 0 } }"),
        "controller.disturbance_observer.lug_count"
    );
}
