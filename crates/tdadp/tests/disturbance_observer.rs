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

#[test]
fn the_wheel_fourier_basis_names_its_keys() {
    // The Fourier basis's ranges, under the observer's key and under the servo's.
    let bad = |preset: &str, key: &str, value: &str| -> String {
        tdadp::scenario::presets::find(preset)
            .unwrap()
            .checked_with(&[(key, value)])
            .unwrap_err()
            .key()
            .unwrap_or_default()
            .to_string()
    };
    let observer = |basis: &str| {
        format!("{{ kind = \"lqi\", disturbance_observer = {{ ripple_basis = {basis} }} }}")
    };
    for (basis, key) in [
        ("{ kind = \"wheel-fourier\", min_order = 0 }", "min_order"),
        // 10 ..= 42 is 33 orders, one more than a regressor holds.
        ("{ kind = \"wheel-fourier\", max_order = 42 }", "max_order"),
        ("{ kind = \"wheel-fourier\", max_order = 9 }", "max_order"),
        ("{ kind = \"wheel-fourier\", harmonics = 4 }", "harmonics"),
        // 10 ..= 25 and its doubles 26 ..= 50 (even): 16 + 13 = 29 orders, with the triples
        // 33 … 75 beyond 32.
        (
            "{ kind = \"wheel-fourier\", max_order = 25, harmonics = 3 }",
            "harmonics",
        ),
    ] {
        assert_eq!(
            bad("paper-pid", "controller", &observer(basis)),
            format!("controller.disturbance_observer.ripple_basis.{key}"),
            "{basis}"
        );
        assert_eq!(
            bad("paper-servo", "controller.ripple_basis", basis),
            format!("controller.ripple_basis.{key}"),
            "{basis}"
        );
    }
    // An unknown basis is named by its key.
    let unknown = tdadp::scenario::presets::find("paper-servo")
        .unwrap()
        .checked_with(&[("controller.ripple_basis", "\"fourier\"")])
        .unwrap_err()
        .to_string();
    assert!(
        unknown.contains("controller.ripple_basis.kind") && unknown.contains("wheel-fourier"),
        "{unknown}"
    );
    // The default basis covers 11 orders; J = 3 on 10 ..= 20 covers 30 and is accepted.
    for basis in [
        "\"lug-model\"",
        "{ kind = \"wheel-fourier\", harmonics = 3 }",
    ] {
        tdadp::scenario::presets::find("paper-servo-wheel")
            .unwrap()
            .checked_with(&[("controller.ripple_basis", basis)])
            .unwrap();
    }
}
