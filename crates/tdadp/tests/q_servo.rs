//! The servo's Q-function critic law (`critic_law = { kind = "q" }`, docs/servo.md §5b) on
//! whole runs: its start is the design policy exactly, at the nominal delay the critic learns
//! from measured data that the design is already optimal, beyond the declared delay its guards
//! keep the learning from hurting, and every new key's error names it.
//!
//! Checked by breaking the code once on purpose (each break made, the test run, the code
//! restored): with the Bellman regressor's successor term dropped (ψ = φ(z) instead of
//! φ(z) − φ(z')) `at_the_nominal_delay_the_learned_gain_is_the_design_optimum` fails; with the
//! register's design gain replaced by zeros on the register `the_frozen_q_law_is_the_design_policy`
//! fails; with both guards removed from `QCritic::close_window`/`improve`
//! `beyond_the_declared_delay_the_guards_keep_learning_from_hurting` fails.
//!
//! The measured values quoted are seed 1 (the report of the branch that added the law).

mod common;

use serde_json::Value;
use tdadp::Real;
use tdadp::scenario::{Scenario, parse_override_value, presets};
use tdadp::sim::RunResult;

fn run(overrides: &[(&str, &str)]) -> RunResult {
    let r = common::run_preset("paper-servo", overrides, false);
    assert!(!r.termination.diverged(), "{overrides:?} diverged");
    r
}

fn tail(r: &RunResult, c: usize) -> Real {
    r.metrics.tracking[c].tail.as_ref().unwrap().rms
}

fn q_report<'a>(r: &'a RunResult, key: &str) -> &'a Value {
    let q = r
        .report
        .0
        .get("q_critic")
        .expect("the q law reports its critic");
    q.get(key).unwrap_or_else(|| panic!("q_critic.{key}"))
}

/// paper-servo at constant delays T1 = 18, T2 = `t2` for `steps` steps, plus `extra`.
fn constant_delay<'a>(t2: &'a str, steps: &'a str, extra: &[(&'a str, &'a str)]) -> RunResult {
    let mut o = vec![
        ("steps", steps),
        ("plant.delay.profile", "\"constant\""),
        ("plant.delay.state_min", "18"),
        ("plant.delay.state_max", "18"),
        ("plant.delay.input_min", t2),
        ("plant.delay.input_max", t2),
    ];
    o.extend_from_slice(extra);
    run(&o)
}

#[test]
fn the_frozen_q_law_is_the_design_policy() {
    // With learning off the q law's feedback is −(K M) y_aug, the design gain K composed with
    // the reduction's linear map M (docs/servo.md §5b), and the default servo's is −K s with
    // s = M y_aug computed by the recursion (S3): the same linear function evaluated in two
    // orders. Rounding differs by ~1e-16 per step and a stable loop keeps the sum bounded, so
    // the runs agree far below 1e-9 relative (measured: identical to ~1e-14). A start with
    // zeros on the register (K on [e; σ] only) differs at order one.
    let steps = ("steps", "6000");
    let design = run(&[steps, ("controller.learning", "false")]);
    let q = run(&[
        steps,
        ("controller.learning", "false"),
        ("controller.critic_law", "{ kind = \"q\" }"),
    ]);
    for c in 0..2 {
        let (a, b) = (&design.metrics.tracking[c], &q.metrics.tracking[c]);
        for (x, y, what) in [
            (a.whole.rms, b.whole.rms, "rms"),
            (a.whole.iae, b.whole.iae, "iae"),
            (tail(&design, c), tail(&q, c), "tail rms"),
        ] {
            assert!(
                (x - y).abs() <= 1e-9 * x.abs(),
                "channel {c} {what}: design {x:e}, frozen q law {y:e}"
            );
        }
    }
    assert_eq!(q_report(&q, "evaluations").as_u64(), Some(0));
}

#[test]
fn at_the_nominal_delay_the_learned_gain_is_the_design_optimum() {
    // At T2 = T̂2 constant the design gain is the LQ optimum of the nominal reduced model for
    // the very cost the critic is given, and the plant differs from that model only by the
    // linearization and the unmodelled state delay. The critic, learning from measured
    // transitions with its guards off, must find that the policy cannot be improved: every
    // window evaluated and improved without rejection, and the gain within 1 % of its start
    // (1 %: the accuracy target for a learned gain; measured 0.1 % over 3 windows).
    let r = constant_delay(
        "12",
        "12000",
        &[(
            "controller.critic_law",
            "{ kind = \"q\", max_gain_change = inf, cost_guard = inf }",
        )],
    );
    let evaluations = q_report(&r, "evaluations").as_u64().unwrap();
    // Learning over steps 2000 .. 6000 at N = 1192: 3 windows.
    assert!(evaluations >= 3, "{evaluations} evaluations");
    assert_eq!(
        q_report(&r, "rejections").as_u64(),
        Some(0),
        "last rejection {}",
        q_report(&r, "last_rejection")
    );
    let change = q_report(&r, "gain_change_from_initial").as_f64().unwrap();
    assert!(change > 0.0, "the gain was never improved");
    assert!(
        change < 0.01,
        "the learned gain moved {change} from the design"
    );
}

#[test]
fn beyond_the_declared_delay_the_guards_keep_learning_from_hurting() {
    // At T2 = T̂2 + 3 (outside the declared ±2 and beyond D̄ = 14) the loop's data are not
    // those of a linear plant in the critic's state: the identifier's bias estimate feeds the
    // feedforward (a loop the register does not hold) and u(k − 15) is not in the register.
    // The improved gains are wrong (measured with both guards off: a first step of 78 % that
    // destabilizes the loop, tail v 0.59 against 9.6e-5 frozen). The trust region (25 %) rejects such steps
    // and the cost guard restores the old gain after one window; either way the tail must be
    // that of the frozen twin within the "learning must not hurt" factor 1.1.
    let steps = "10000";
    let guarded = constant_delay(
        "15",
        steps,
        &[("controller.critic_law", "{ kind = \"q\" }")],
    );
    let frozen = constant_delay(
        "15",
        steps,
        &[("controller.critic_law", "{ kind = \"q\", improve = false }")],
    );
    let cost_guard_only = constant_delay(
        "15",
        steps,
        &[(
            "controller.critic_law",
            "{ kind = \"q\", max_gain_change = inf }",
        )],
    );
    for (name, r) in [("guarded", &guarded), ("cost guard only", &cost_guard_only)] {
        for c in 0..2 {
            assert!(
                tail(r, c) <= 1.1 * tail(&frozen, c),
                "{name}: channel {c} tail {:e} against the frozen twin's {:e}",
                tail(r, c),
                tail(&frozen, c)
            );
        }
        assert!(
            q_report(r, "rejections").as_u64().unwrap() >= 1,
            "{name}: no improvement was refused"
        );
    }
}

/// paper-servo with `key = value` set, checked; the error message.
fn error_with(key: &str, value: &str) -> String {
    let base = presets::find("paper-servo").unwrap().text();
    let overrides = [(key.to_string(), parse_override_value(value))];
    match Scenario::from_toml(&base, "test", &overrides).and_then(Scenario::check) {
        Ok(_) => panic!("{key} = {value} was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn every_bad_q_law_setting_names_its_key() {
    let law = "controller.critic_law";
    for (value, key, words) in [
        (
            "{ kind = \"q\", probing_std_nm = -0.1 }",
            "probing_std_nm",
            "≥ 0",
        ),
        (
            "{ kind = \"q\", learn_fraction = 1.5 }",
            "learn_fraction",
            "[0, 1]",
        ),
        (
            "{ kind = \"q\", input_delay_bound = 5 }",
            "input_delay_bound",
            "input_delay_estimate",
        ),
        (
            "{ kind = \"q\", input_delay_bound = 40 }",
            "input_delay_bound",
            "64",
        ),
        ("{ kind = \"q\", window = 10 }", "window", "unknowns"),
        (
            "{ kind = \"q\", max_gain_change = 0.0 }",
            "max_gain_change",
            "> 0",
        ),
        (
            "{ kind = \"q\", max_gain_change = nan }",
            "max_gain_change",
            "> 0",
        ),
        ("{ kind = \"q\", cost_guard = -1.0 }", "cost_guard", "≥ 0"),
        (
            "{ kind = \"q\", divergence_bound = 1e13 }",
            "divergence_bound",
            "1e12",
        ),
        ("{ kind = \"q\", ridge = 1.0 }", "ridge", "ridge"),
    ] {
        let msg = error_with(law, value);
        assert!(
            msg.contains(&format!("{law}.{key}")) || (key == "ridge" && msg.contains("`ridge`")),
            "{value}: {msg}"
        );
        assert!(msg.contains(words), "{value}: {msg}");
        assert!(!msg.contains('\n'), "{value}: a one-line message: {msg}");
    }
    // The q law starts from the design and refuses a weights file.
    let base = presets::find("paper-servo").unwrap().text();
    let overrides = [
        (law.to_string(), parse_override_value("{ kind = \"q\" }")),
        (
            "controller.initial_weights".to_string(),
            parse_override_value("\"w.json\""),
        ),
    ];
    let err = Scenario::from_toml(&base, "test", &overrides)
        .and_then(Scenario::check)
        .unwrap_err()
        .to_string();
    assert!(err.contains("controller.initial_weights"), "{err}");
}
