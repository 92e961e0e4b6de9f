//! Every preset parses, checks and round-trips; the servo, wheel and harmonics variants change
//! only what they say; the soil-change presets change inside the tail.

use super::*;

#[test]
fn every_preset_parses_checks_and_round_trips_through_its_printed_form() {
    for p in PRESETS {
        let s = load(p.name).unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert_eq!(s.name, p.name, "a preset's name key must match its name");
        let printed = s.to_toml();
        let again = Scenario::from_toml(&printed, "printed", &[])
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert_eq!(
            s, again,
            "{}: the resolved TOML must parse back to the same scenario",
            p.name
        );
        let shown = Scenario::from_toml(&p.text(), "shown", &[])
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert_eq!(
            s, shown,
            "{}: `scenario show` must print this scenario",
            p.name
        );
        s.check().unwrap_or_else(|e| panic!("{}: {e}", p.name));
    }
}

#[test]
fn every_servo_preset_has_a_wheel_variant_that_changes_only_the_lug_phase() {
    for name in std::iter::once(&"paper").chain(ROBUSTNESS) {
        let servo = servo_variant(name).unwrap().load().unwrap();
        let p =
            servo_wheel_variant(name).unwrap_or_else(|| panic!("no servo-wheel variant of {name}"));
        assert_eq!(p.name, format!("{}-wheel", servo.name));
        let mut wheel = p.load().unwrap();
        assert_eq!(wheel.name, p.name);
        let soil = |s: &Scenario| s.plant.to_table()["soil"]["lug_phase"].clone();
        assert_eq!(soil(&servo).as_str(), Some("paper"), "{name}");
        assert_eq!(soil(&wheel).as_str(), Some("wheel"), "{name}");
        // Put the paper phase back (and the name): nothing else may differ.
        wheel = p
            .load_with(&[
                ("name".into(), toml::Value::String(servo.name.clone())),
                (
                    "plant.soil.lug_phase".into(),
                    toml::Value::String("paper".into()),
                ),
            ])
            .unwrap();
        assert_eq!(wheel, servo, "{name}");
    }
}

#[test]
fn the_harmonics_preset_is_paper_servo_wheel_with_two_harmonics() {
    let wheel = load("paper-servo-wheel").unwrap();
    let harmonics = load("paper-servo-wheel-harmonics").unwrap();
    assert_eq!(
        harmonics.plant.to_table()["soil"]["lug_harmonics"],
        toml::Value::try_from([0.3, 0.15]).unwrap()
    );
    let back = find("paper-servo-wheel-harmonics")
        .unwrap()
        .load_with(&[
            ("name".into(), toml::Value::String(wheel.name.clone())),
            (
                "plant.soil.lug_harmonics".into(),
                toml::Value::Array(vec![]),
            ),
        ])
        .unwrap();
    assert_eq!(back, wheel);
}

#[test]
fn no_preset_without_harmonics_prints_the_key() {
    // Tuning fingerprints hash the resolved scenario: an empty list must leave it as it was.
    for p in PRESETS
        .iter()
        .filter(|p| p.name != "paper-servo-wheel-harmonics")
    {
        let text = load(p.name).unwrap().to_toml();
        assert!(!text.contains("lug_harmonics"), "{}", p.name);
    }
}

#[test]
fn the_soil_changes_inside_the_tail_of_the_soil_change_presets() {
    for name in [
        "paper-soil-change",
        "paper-soil-change-servo",
        "paper-soil-change-servo-wheel",
    ] {
        let s = load(name).unwrap();
        let soil = s.plant.to_table()["soil"].clone();
        let change = soil["change"]["time_s"].as_float().unwrap();
        let length = s.steps as f64 * s.dt_s;
        // The tail of the run metrics (the last 25 %), as the metrics compute it.
        let tail_start = crate::metrics::tail_start(s.steps) as f64 * s.dt_s;
        assert!(
            change > tail_start && change < length,
            "{name}: the change at {change} s is outside the tail [{tail_start}, {length}] s"
        );
    }
}

#[test]
fn every_robustness_preset_has_a_servo_variant_with_the_same_plant_and_delays() {
    let servo = load(SERVO_BASE).unwrap();
    for name in ROBUSTNESS {
        let p = servo_variant(name).unwrap_or_else(|| panic!("no servo variant of {name}"));
        assert_eq!(p.name, format!("{name}-servo"));
        let (of, with) = (load(name).unwrap(), p.load().unwrap());
        assert_eq!(with.controller.kind(), "adp-servo", "{name}");
        // Everything but the controller and the name is the robustness preset's.
        assert_eq!(of.plant.to_table(), with.plant.to_table(), "{name}");
        assert_eq!(of.delay, with.delay, "{name}");
        assert_eq!(of.tuning, with.tuning, "{name}");
        assert_eq!(of.sensor, with.sensor, "{name}");
        assert_eq!((of.steps, of.seed), (with.steps, with.seed), "{name}");
        // And the servo is paper-servo's, but for the delay estimates of 2× and 3×.
        let t = with.controller.to_table();
        for (k, v) in servo.controller.to_table() {
            if !k.ends_with("delay_estimate") {
                assert_eq!(t.get(&k), Some(&v), "{name}: controller.{k}");
            }
        }
    }
}
