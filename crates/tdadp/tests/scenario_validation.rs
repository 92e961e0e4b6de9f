//! Every validation rule of a scenario: each bad input is rejected with a one-line message
//! that names the offending key.

use tdadp::scenario::{Scenario, parse_override_value, presets};

const LINEAR: &str = r#"
schema = 2
name = "lin"
[plant]
kind = "linear"
a = [[1.0, 0.1], [0.0, 1.0]]
b = [[0.0], [0.1]]
x0 = [1.0, -1.0]
[controller]
kind = "open-loop"
times_s = [0.0]
torques = [[0.0]]
"#;

/// Loads the `paper` preset with `key = value` (TOML value text) set, parses and checks it;
/// returns the error message.
fn error_with(base: &str, key: &str, value: &str) -> String {
    let overrides = [(key.to_string(), parse_override_value(value))];
    match Scenario::from_toml(base, "test", &overrides).and_then(Scenario::check) {
        Ok(_) => panic!("{key} = {value} was accepted"),
        Err(e) => e.to_string(),
    }
}

/// The paper scenario under the PID baseline (the controller keys below are the PID's).
fn paper() -> String {
    presets::find("paper-pid").unwrap().text()
}

#[test]
fn every_out_of_range_or_mistyped_value_names_its_key() {
    // (key, bad value, text the message must contain besides the key)
    let cases: &[(&str, &str, &str)] = &[
        ("dt_s", "0.0", "> 0"),
        ("dt_s", "-0.001", "> 0"),
        ("dt_s", "nan", "finite"),
        ("steps", "0", "1"),
        ("steps", "-5", "usize"),
        ("seed", "\"x\"", "u64"),
        ("name", "\"a/b\"", "slash"),
        ("plant.mass_kg", "0.0", "> 0"),
        ("plant.mass_kg", "-26.4", "> 0"),
        ("plant.mass_kg", "\"heavy\"", "f64"),
        ("plant.inertia_kg_m2", "nan", "finite"),
        ("plant.wheel_radius_m", "inf", "finite"),
        ("plant.half_track_m", "0.0", "> 0"),
        ("plant.gravity_m_s2", "-9.81", "≥ 0"),
        ("plant.body_pitch_deg", "90.0", "90"),
        ("plant.initial_state", "[0.0]", "2"),
        ("plant.initial_state", "[0.0, nan]", "finite"),
        ("plant.discretization", "\"rk4\"", "euler"),
        ("plant.soil.slip", "1.0", "[0, 1)"),
        ("plant.soil.k_rc", "-0.1", "≥ 0"),
        ("plant.soil.sign_epsilon_m_s", "0.0", "> 0"),
        ("plant.soil.lug_phase", "\"moon\"", "paper"),
        ("plant.soil.lug_harmonics", "[0.5, 1.5]", "[−1, 1]"),
        ("plant.soil.lug_harmonics", "[0.1, nan]", "finite"),
        (
            "plant.soil.lug_harmonics",
            "[0, 0, 0, 0, 0, 0, 0, 0, 0]",
            "at most 8",
        ),
        ("plant.soil.lug_harmonics", "0.3", "sequence"),
        ("plant.soil.change", "{ time_s = 10.0 }", "k_rc"),
        ("plant.slope.kind", "\"cliff\"", "flat"),
        ("plant.delay.state_nominal", "-1", "usize"),
        ("plant.delay.input_nominal", "1.5", "usize"),
        ("plant.delay.state_min", "12", "nominal"),
        ("plant.delay.input_min", "9", "nominal"),
        ("plant.delay.state_max", "15", "state_min"),
        ("plant.delay.profile.hold_steps", "0", "≥ 1"),
        ("plant.delay.profile", "\"wobble\"", "random-walk"),
        ("plant.delay.input_history", "[0.0]", "2"),
        ("actuator.torque_limit_nm", "0.0", "> 0"),
        ("actuator.torque_limit_nm", "-10.0", "> 0"),
        ("limits.state_abs_max", "0.0", "> 0"),
        ("output.record_every", "0", "≥ 1"),
        ("reference.kind", "\"circle\"", "paper"),
        ("controller.kind", "\"mpc\"", "pid"),
        ("controller.kp", "[1.0]", "2"),
        ("controller.ki", "[-1.0, 1.0]", "≥ 0"),
        ("controller.anti_windup", "\"magic\"", "back-calculation"),
        ("controller.anti_windup.time_s", "0.0", "> 0"),
        ("plant.kind", "\"boat\"", "wmr"),
    ];
    for (key, value, hint) in cases {
        let msg = error_with(&paper(), key, value);
        assert!(
            msg.contains(key),
            "{key} = {value}: message does not name the key: {msg}"
        );
        assert!(
            msg.contains(hint),
            "{key} = {value}: message lacks `{hint}`: {msg}"
        );
        assert!(
            !msg.contains('\n'),
            "{key} = {value}: message is not one line: {msg}"
        );
    }
}

#[test]
fn bad_square_delay_profiles_name_their_key() {
    // (profile, key the message must name, text it must contain)
    let cases: &[(&str, &str, &str)] = &[
        (
            "{ kind = \"square\", hold_steps = 0 }",
            "plant.delay.profile.hold_steps",
            "≥ 1",
        ),
        (
            "{ kind = \"square\", order = [] }",
            "plant.delay.profile.order",
            "1 ..= 16",
        ),
        (
            "{ kind = \"square\", order = [\"min-max\", \"mid-max\"] }",
            "plant.delay.profile.order",
            "mid-max",
        ),
        (
            "{ kind = \"square\", period_steps = 5 }",
            "plant.delay.profile",
            "period_steps",
        ),
    ];
    for (profile, key, hint) in cases {
        let msg = error_with(&paper(), "plant.delay.profile", profile);
        assert!(
            msg.contains(key) && msg.contains(hint) && !msg.contains('\n'),
            "{profile}: {msg}"
        );
    }
    // The declared delays of [tuning] are checked the same way, under their own key.
    let msg = error_with(
        &paper(),
        "tuning.declared_delay",
        "{ state_min = 16, state_max = 20, input_min = 10, input_max = 14, profile = { kind = \"square\", hold_steps = 0 } }",
    );
    assert!(
        msg.contains("tuning.declared_delay.profile.hold_steps"),
        "{msg}"
    );
}

#[test]
fn constant_delay_profile_needs_equal_bounds() {
    let msg = error_with(&paper(), "plant.delay.profile", "\"constant\"");
    assert!(
        msg.contains("plant.delay.state_max") && msg.contains("constant"),
        "{msg}"
    );
}

#[test]
fn unknown_keys_are_rejected_at_every_level() {
    for key in [
        "colour",
        "plant.colour",
        "plant.soil.colour",
        "plant.slope.colour",
        "plant.delay.colour",
        "actuator.colour",
        "reference.colour",
        "controller.colour",
        "limits.colour",
        "output.colour",
    ] {
        let msg = error_with(&paper(), key, "1");
        assert!(
            msg.contains("colour") && msg.contains("unknown"),
            "{key}: {msg}"
        );
        let section = key.rsplit_once('.').map_or("", |(s, _)| s);
        assert!(
            msg.contains(section),
            "{key}: the message must name the section: {msg}"
        );
    }
}

/// Issue 18 item 2: a parse error (unknown key, wrong type, missing section) carries its
/// dotted key as a field, so that Python's `ScenarioError.key` never reads it out of the text;
/// a TOML syntax error names no key.
#[test]
fn parse_errors_carry_their_key_as_a_field() {
    let key_of = |text: &str, overrides: &[(&str, &str)]| {
        let o: Vec<_> = overrides
            .iter()
            .map(|(k, v)| (k.to_string(), parse_override_value(v)))
            .collect();
        let e = Scenario::from_toml(text, "t", &o)
            .and_then(Scenario::check)
            .expect_err("the scenario was accepted");
        assert!(
            matches!(e, tdadp::error::ConfigError::Parse { .. }),
            "not a parse error: {e}"
        );
        e.key().map(str::to_string)
    };
    let paper = paper();
    for (key, value) in [
        ("colour", "1"),
        ("plant.soil.colour", "1"),
        ("controller.colour", "1"),
        ("plant.mass_kg", "\"heavy\""),
        ("plant.delay", "1"),
        ("controller.kind", "1"),
    ] {
        assert_eq!(
            key_of(&paper, &[(key, value)]).as_deref(),
            Some(key),
            "{key}"
        );
    }
    assert_eq!(key_of("name = \"x\"", &[]).as_deref(), Some("schema"));
    assert_eq!(
        key_of("schema = 2\nname = \"x\"", &[]).as_deref(),
        Some("plant")
    );
    assert_eq!(key_of("name = \"x\"\n[plant\nkind = 1", &[]), None);
}

#[test]
fn malformed_toml_names_the_line() {
    let err = Scenario::from_toml("name = \"x\"\n[plant\nkind = 1", "bad.toml", &[])
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.toml") && err.contains("line 2"), "{err}");
    assert!(!err.contains('\n'), "{err}");
}

#[test]
fn missing_sections_are_named() {
    let err = Scenario::from_toml("schema = 2\nname = \"x\"", "t", &[])
        .unwrap_err()
        .to_string();
    assert!(err.contains("plant"), "{err}");
    let err = Scenario::from_toml(
        "schema = 2\nname = \"x\"\n[plant]\nkind = \"wmr\"",
        "t",
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("controller"), "{err}");
}

#[test]
fn linear_plant_rules() {
    for (key, value, hint) in [
        ("plant.a", "[[1.0, 0.1]]", "square"),
        ("plant.a", "[[1.0, 0.1], [0.0]]", "square"),
        ("plant.b", "[[0.0], [0.1, 1.0]]", "equal length"),
        ("plant.x0", "[1.0]", "2 values"),
        ("plant.a", "[[1.0, nan], [0.0, 1.0]]", "finite"),
        (
            "reference",
            "{ kind = \"constant\", value = [1.0] }",
            "2 values",
        ),
        ("controller.torques", "[[0.0, 1.0]]", "1 values"),
        ("controller.times_s", "[0.0, 1.0]", "one input vector"),
    ] {
        let msg = error_with(LINEAR, key, value);
        assert!(
            msg.contains(key) && msg.contains(hint),
            "{key} = {value}: {msg}"
        );
    }
    let one_state = LINEAR
        .replace("[[1.0, 0.1], [0.0, 1.0]]", "[[0.9]]")
        .replace("[[0.0], [0.1]]", "[[1.0]]")
        .replace("[1.0, -1.0]", "[1.0]");
    for kind in ["paper", "figure-eight"] {
        let msg = error_with(&one_state, "reference.kind", &format!("\"{kind}\""));
        assert!(
            msg.contains("reference.kind") && msg.contains("2 states"),
            "{msg}"
        );
    }
    let msg = error_with(LINEAR, "controller", "{ kind = \"pid\" }");
    assert!(
        msg.contains("controller.kind") && msg.contains("wmr"),
        "{msg}"
    );
}

#[test]
fn overriding_into_a_value_is_an_error_naming_the_key() {
    let msg = error_with(&paper(), "name.first", "1");
    assert!(msg.contains("name"), "{msg}");
}

#[test]
fn valid_scenarios_pass() {
    Scenario::from_toml(LINEAR, "lin", &[])
        .unwrap()
        .check()
        .unwrap();
    Scenario::from_toml(&paper(), "paper", &[])
        .unwrap()
        .check()
        .unwrap();
}

fn lq() -> String {
    presets::find("lq-check").unwrap().text()
}

#[test]
fn regulator_settings_are_checked_with_the_rule_named() {
    let cases: &[(&str, &str, &str)] = &[
        ("controller.critic_rate", "1.0", "(0, 1)"),
        ("controller.critic_rate", "0.0", "(0, 1)"),
        ("controller.action_rate", "1.5", "(0, 1)"),
        (
            "controller.resistance",
            "{ q0 = [[1.0, 0.0], [0.0, 1.0]], rate = -0.1 }",
            "(0, 1)",
        ),
        ("controller.initial_gain", "[[0.0, 0.0]]", "stabilizes"),
        ("controller.initial_gain", "[[0.5, 1.0, 2.0]]", "1 × 2"),
        ("controller.q", "[[1.0, 0.5], [0.0, 1.0]]", "symmetric"),
        ("controller.q", "[[1.0, 0.0], [0.0, -1.0]]", "semidefinite"),
        ("controller.r", "[[0.0]]", "positive definite"),
        ("controller.r", "[[1.0, 0.0], [0.0, 1.0]]", "1 × 1"),
        ("controller.q", "[[1.0]]", "2 × 2"),
        (
            "controller.resistance",
            "{ q0 = [[1.0, 0.0], [0.0, -1.0]] }",
            "positive definite",
        ),
        ("controller.q2", "[[5.0, 0.0], [0.0, 5.0]]", "[[Q1, Q2]"),
        ("controller.initial_critic", "[0.0, 0.0]", "3 values"),
        ("controller.window", "0", "1 ..= 100000"),
        ("controller.window", "100000000", "1 ..= 100000"),
        ("controller.learning_period", "0", "1 ..= 100000"),
        ("controller.input_delay_estimate", "1000000", "100000"),
        ("controller.critic_basis", "\"linear\"", "quadratic"),
        ("controller.action_basis", "\"rbf\"", "linear"),
        ("controller.critic_basis", "\"cubic\"", "quadratic"),
        (
            "controller.resistance",
            "{ q0 = [[1.0]], disturbance_inputs = 1 }",
            "fewer",
        ),
        ("controller.reset_amplitude", "0.0", "> 0"),
    ];
    for (key, value, hint) in cases {
        let msg = error_with(&lq(), key, value);
        assert!(
            msg.contains(key) && msg.contains(hint),
            "{key} = {value}: {msg}"
        );
    }
    let msg = error_with(&paper(), "controller", "{ kind = \"adp-regulator\" }");
    assert!(
        msg.contains("controller.kind") && msg.contains("linear"),
        "{msg}"
    );
}

#[test]
fn the_diagnostic_count_a_check_sizes_the_recording_with_is_what_the_build_reports() {
    // The check sizes the recorded trajectory from `diagnostic_count` without building the
    // controller: it must equal the built controller's diagnostics, or check and run disagree.
    for p in presets::PRESETS {
        let checked = p.load().unwrap().check().unwrap();
        let counted =
            checked.with_context(|ctx| checked.scenario().controller.diagnostic_count(ctx));
        let sim = checked.build(false).unwrap();
        assert_eq!(
            counted,
            Some(sim.layout().diagnostic_names.len()),
            "preset {}",
            p.name
        );
    }
}

#[test]
fn sections_given_as_arrays_are_refused_not_read_by_position() {
    for key in [
        "actuator",
        "sensor",
        "limits",
        "output",
        "tuning",
        "plant.delay",
    ] {
        let e = error_with(&paper(), key, "[30, 31, 40, 10, 10, 14]");
        assert!(
            e.contains(&format!("`{key}`")) && e.contains("expected a table"),
            "{key}: {e}"
        );
    }
    assert!(error_with(&paper(), "actuator", "[]").contains("expected a table"));
}

#[test]
fn an_empty_open_loop_schedule_is_refused() {
    let overrides = [
        ("controller.times_s".to_string(), parse_override_value("[]")),
        ("controller.torques".to_string(), parse_override_value("[]")),
    ];
    let e = Scenario::from_toml(LINEAR, "t", &overrides)
        .and_then(Scenario::check)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`controller.times_s`: []"), "{e}");
}

#[test]
fn control_characters_in_a_value_are_escaped_so_the_message_stays_one_line() {
    // Found by the long fuzz campaign: a kind with a newline made a two-line error.
    let e = error_with(&paper(), "plant.kind", r#""a\nb\u001b[31m""#);
    assert!(!e.contains('\n') && !e.contains('\u{1b}'), "{e:?}");
    assert!(e.contains("plant.kind"), "{e}");
}

#[test]
fn a_recording_over_the_budget_is_refused_by_check_naming_estimate_and_limit() {
    // 40 states (126 columns) × 8e6 steps is 7.5 GiB: refused by check, naming the key, the
    // estimate and the limit (the old guard assumed 64 columns and let it through).
    let n = 40;
    let rows = |f: &dyn Fn(usize, usize) -> &'static str| {
        (0..n)
            .map(|i| {
                format!(
                    "[{}]",
                    (0..n).map(|j| f(i, j)).collect::<Vec<_>>().join(",")
                )
            })
            .collect::<Vec<_>>()
            .join(",")
    };
    let text = format!(
        "schema = 2\nsteps = 8000000\n[plant]\nkind = \"linear\"\na = [{}]\nb = [{}]\nx0 = [{}]\n[controller]\nkind = \"open-loop\"\ntimes_s = [0.0]\ntorques = [[0.0]]\n",
        rows(&|i, j| if i == j { "0.5" } else { "0.0" }),
        vec!["[1.0]"; n].join(","),
        vec!["0.0"; n].join(",")
    );
    let e = Scenario::from_toml(&text, "t", &[])
        .unwrap()
        .check()
        .unwrap_err()
        .to_string();
    assert!(e.contains("`output.record_every`"), "{e}");
    assert!(
        e.contains("126 columns") && e.contains("7.5 GiB") && e.contains("2.0 GiB"),
        "{e}"
    );
    // Without a trajectory the same run is accepted, and so is a coarser recording.
    for set in [("output.trajectory", "false"), ("output.record_every", "4")] {
        let overrides = [(set.0.to_string(), parse_override_value(set.1))];
        Scenario::from_toml(&text, "t", &overrides)
            .unwrap()
            .check()
            .unwrap();
    }
}

#[test]
fn critic_memory_over_the_budget_is_refused_by_check() {
    let paper = presets::find("paper").unwrap().text();
    let e = error_with(&paper, "controller.critic_nodes", "[10000, 10000]");
    assert!(
        e.contains("`controller.critic_nodes`") && e.contains("GiB"),
        "{e}"
    );
    let overrides = [
        (
            "controller.critic_nodes".to_string(),
            parse_override_value("[3000, 3000]"),
        ),
        (
            "controller.window".to_string(),
            parse_override_value("100000"),
        ),
    ];
    let e = Scenario::from_toml(&paper, "t", &overrides)
        .and_then(Scenario::check)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`controller.window`") && e.contains("budget of 2.0 GiB"),
        "{e}"
    );
}

#[test]
fn an_ill_conditioned_model_fails_the_p0_search_in_well_under_a_second() {
    // dt = 1e6 s: the game Riccati iteration sat at the rounding level for 1e6 iterations per
    // candidate (about 40 s of `check`); it now gives up once it stops improving.
    let start = std::time::Instant::now();
    let e = error_with(&presets::find("paper").unwrap().text(), "dt_s", "1e6");
    assert!(e.contains("controller.p0"), "{e}");
    assert!(
        start.elapsed().as_secs_f64() < 10.0,
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_long_value_is_cut_in_the_message() {
    let long = format!("\"{}\"", "x".repeat(100_000));
    let e = error_with(&paper(), "steps", &long);
    assert!(e.contains("`steps`") && e.len() < 300, "{} bytes", e.len());
}

/// The ranges declared once per key (`settings!`) are the ones `check` applies, with the
/// declaration's words, on the keys of the paper's tracker and of the baselines.
#[test]
fn declared_ranges_are_checked_with_the_declared_words() {
    let tracker = presets::find("paper").unwrap().text();
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            &tracker,
            "controller.critic_rate",
            "[0.5, 1.0]",
            "learning rate in (0, 1)",
        ),
        (
            &tracker,
            "controller.action_rate",
            "[0.0, 0.5]",
            "learning rate in (0, 1)",
        ),
        (
            &tracker,
            "controller.critic_rate",
            "[0.5]",
            "one per state channel",
        ),
        (&tracker, "controller.critic_nodes", "[0, 3]", "1 ..= 10000"),
        (&tracker, "controller.error_box", "[1.0, -1.0]", "> 0"),
        (&tracker, "controller.s1", "[0.0, 1.0]", "> 0"),
        (&tracker, "controller.p1", "[1.0, -1.0]", "≥ 0"),
        (&tracker, "controller.p0", "-1.0", "> 0"),
        (
            &tracker,
            "controller.identifier_gain",
            "1.5",
            "K_d in (0, 1)",
        ),
        (&tracker, "controller.noise_fraction", "2.0", "[0, 1]"),
        (&tracker, "controller.window", "0", "1 ..= 100000"),
        (
            &tracker,
            "controller.input_delay_estimate",
            "1000000",
            "samples",
        ),
        (
            &tracker,
            "controller.critic_law",
            "{ kind = \"least-squares\", forgetting = 0.0 }",
            "(0, 1]",
        ),
        (
            &tracker,
            "controller.initial_policy",
            "{ kind = \"paper\", critic = [1.0, nan] }",
            "finite",
        ),
        (&paper(), "controller.kp", "[-1.0, 1.0]", "≥ 0"),
        (
            &paper(),
            "controller",
            "{ kind = \"lqi\", q_e = [0.0, 1.0] }",
            "> 0",
        ),
        (
            &paper(),
            "controller",
            "{ kind = \"smith-pi\", anti_windup = { kind = \"back-calculation\", time_s = 0.0 } }",
            "> 0",
        ),
    ];
    for (base, key, value, hint) in cases {
        let msg = error_with(base, key, value);
        assert!(msg.contains(hint), "{key} = {value}: {msg}");
    }
}
