//! Issue 21, in the library. No panic from any scenario `check` accepts: every numeric key of every preset
//! (the servo's included) set to the edges of its type and far beyond its default, each case
//! either refused by `check` with a one-line error naming a key, or built and run for 200
//! steps without a panic (a divergence is a recorded termination, not a panic).
//!
//! The servo's learning normally starts at step 500 (critic) and 2000 (actor); on the servo
//! presets the cases also run (with `TDADP_EXTREMES=full`) with learning from the first steps, so that the identifier,
//! critic and actor see the extreme settings within the 200 steps.

use std::panic::{AssertUnwindSafe, catch_unwind};
use tdadp::scenario::{Scenario, presets};
use toml::Value;

/// Steps each accepted case runs (the issue's property).
const STEPS: usize = 200;

/// Every numeric leaf of `v` (arrays element by element): (dotted key, path into arrays, value).
fn numeric_keys(v: &Value, prefix: &str, out: &mut Vec<(String, Vec<usize>, Value)>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match x {
                    Value::Array(_) => numeric_elements(x, &key, &mut Vec::new(), out),
                    _ => numeric_keys(x, &key, out),
                }
            }
        }
        Value::Integer(_) | Value::Float(_) => out.push((prefix.into(), Vec::new(), v.clone())),
        _ => {}
    }
}

fn numeric_elements(
    v: &Value,
    key: &str,
    at: &mut Vec<usize>,
    out: &mut Vec<(String, Vec<usize>, Value)>,
) {
    match v {
        Value::Array(a) => {
            // Long arrays (tables of nodes, schedules): their first and last elements.
            let n = a.len();
            let picks: Vec<usize> = if n <= 4 {
                (0..n).collect()
            } else {
                vec![0, n - 1]
            };
            for i in picks {
                at.push(i);
                numeric_elements(&a[i], key, at, out);
                at.pop();
            }
        }
        Value::Integer(_) | Value::Float(_) => out.push((key.into(), at.clone(), v.clone())),
        _ => {}
    }
}

/// The value at `key` of `table` with the element at `at` replaced by `x` (the whole array
/// is the override).
fn replaced(table: &toml::Table, key: &str, at: &[usize], x: Value) -> Value {
    if at.is_empty() {
        return x;
    }
    let mut v = Value::Table(table.clone());
    for part in key.split('.') {
        v = v
            .get(part)
            .cloned()
            .expect("the key was collected from this table");
    }
    let mut slot = &mut v;
    for &i in at {
        slot = &mut slot.as_array_mut().expect("collected as an array")[i];
    }
    *slot = x;
    v
}

/// Whether the whole campaign runs (`TDADP_EXTREMES=full`: every extreme below and the
/// servo's early-learning repeats, ≈ 17,000 cases, 15 minutes on 2 shared cores); by default
/// the edges that found defects (0, −1, the smallest subnormal, the largest double, NaN, ∞ and
/// the value × 1e6; for integers 0, −1, i64::MAX and × 1000), ≈ half of it.
fn full() -> bool {
    std::env::var("TDADP_EXTREMES").is_ok_and(|v| v == "full")
}

/// The extremes a numeric key is tried at: the edges of its type, zero, negative, and its
/// value scaled far up and down.
fn extremes(v: &Value) -> Vec<Value> {
    let all = extremes_all(v);
    if full() {
        return all;
    }
    let keep: &[usize] = match v {
        Value::Integer(_) => &[0, 2, 3, 6],
        _ => &[0, 2, 4, 6, 7, 8, 10],
    };
    keep.iter().filter_map(|&i| all.get(i).cloned()).collect()
}

fn extremes_all(v: &Value) -> Vec<Value> {
    match v {
        Value::Integer(i) => {
            let mut x = vec![0, 1, -1, i64::MAX, i64::MIN, 1 << 40];
            x.push(i.saturating_mul(1000));
            x.into_iter().map(Value::Integer).collect()
        }
        Value::Float(f) => {
            let mut x = vec![
                0.0,
                -0.0,
                -1.0,
                1e-300,
                5e-324,
                1e300,
                f64::MAX,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ];
            x.extend([f * 1e6, f * 1e-6, -f]);
            x.into_iter().map(Value::Float).collect()
        }
        _ => Vec::new(),
    }
}

/// Overrides that make the servo learn from its first steps.
fn early_learning(key: &str) -> Vec<(String, Value)> {
    [
        ("controller.critic_start_step", 20),
        ("controller.actor_start_step", 40),
        ("controller.identifier_calibration_steps", 5),
    ]
    .into_iter()
    .filter(|(k, _)| *k != key)
    .map(|(k, v)| (k.to_string(), Value::Integer(v)))
    .collect()
}

/// One case: refused cleanly, or built and run for [`STEPS`] steps. Returns whether it ran;
/// a panic (or a build refused after `check` accepted) is added to `failures`.
fn case(
    preset: &str,
    base: &str,
    overrides: &[(String, Value)],
    failures: &mut Vec<String>,
) -> bool {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        match Scenario::from_toml(base, "extremes", overrides).and_then(Scenario::check) {
            Ok(checked) => {
                if checked.scenario().controller.initial_weights().is_some() {
                    return false;
                }
                let mut sim = checked
                    .build(false)
                    .unwrap_or_else(|e| panic!("check accepted, build refused: {e}"));
                sim.run_for(STEPS);
                true
            }
            Err(e) => {
                let text = e.to_string();
                assert!(
                    !text.contains('\n') && text.len() < 4000,
                    "not a one-line error: {text:?}"
                );
                false
            }
        }
    }));
    match outcome {
        Ok(ran) => ran,
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{preset}: {overrides:?}: {what}"));
            false
        }
    }
}

#[test]
fn every_numeric_key_of_every_preset_at_its_extremes_is_refused_or_runs_200_steps() {
    let mut ran = 0;
    let mut cases = 0;
    let mut failures = Vec::new();
    // The presets that vary `paper` (soil, hill, delays, noise) share its keys: each set of
    // numeric keys (plant, controller and settings alike) is tried on the first preset that
    // has it, so that every numeric key of every preset is tried at its extremes once.
    let mut tried = std::collections::BTreeSet::new();
    for p in presets::PRESETS {
        let text = p.text();
        let table = p.load().unwrap().to_table();
        let mut keys = Vec::new();
        numeric_keys(&Value::Table(table.clone()), "", &mut keys);
        assert!(!keys.is_empty(), "{}: no numeric key", p.name);
        let names: Vec<(String, Vec<usize>)> = keys
            .iter()
            .map(|(k, at, _)| (k.clone(), at.clone()))
            .collect();
        if !tried.insert(names) {
            continue;
        }
        let servo = p.load().unwrap().controller.kind() == "adp-servo";
        for (key, at, value) in &keys {
            // `steps` at its extremes only bounds the run: 200 steps are run regardless.
            for x in extremes(value) {
                let o = vec![(key.clone(), replaced(&table, key, at, x))];
                let ran_here = case(p.name, &text, &o, &mut failures);
                ran += ran_here as usize;
                cases += 1;
                if servo && ran_here && full() {
                    let mut o = o.clone();
                    o.extend(early_learning(key));
                    case(p.name, &text, &o, &mut failures);
                    cases += 1;
                }
            }
        }
    }
    eprintln!("{cases} cases, {ran} accepted and run for {STEPS} steps");
    assert!(
        failures.is_empty(),
        "{} failing cases:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // The property is vacuous if nothing is accepted: most extremes of a scale (×1e-6,
    // ×1e6 of a gain or a mass) are within range.
    assert!(ran > cases / 10, "only {ran} of {cases} cases ran");
}

/// Issue 21, defect 4: these servo keys passed `check` and panicked in the identifier
/// (`clamp` with a NaN bound) at steps ≈ 2,500–3,000: exit 101 instead of a refusal.
#[test]
fn the_servo_keys_that_panicked_are_refused_by_check() {
    let text = presets::find("paper-servo").unwrap().text();
    for (key, value) in [
        ("controller.ripple_prior_std", Value::Float(1000.0)),
        ("controller.bias_jump_sigmas", Value::Float(1e-100)),
        ("controller.bias_jump_sigmas", Value::Float(0.5)),
    ] {
        let o = vec![(key.to_string(), value.clone())];
        let e = Scenario::from_toml(&text, "t", &o)
            .and_then(Scenario::check)
            .expect_err(&format!("{key} = {value} was accepted"));
        assert_eq!(e.key(), Some(key), "{e}");
    }
}

fn sweep_of(text: &str) -> Result<tdadp::experiment::sweep::Sweep, tdadp::error::ConfigError> {
    tdadp::experiment::sweep::Sweep::from_toml(text, "s.toml", &|name| {
        presets::find(name).expect("a preset").load()
    })
}

/// Issue 21: a key on two axes was accepted and its rows labelled by the axis that lost.
#[test]
fn a_key_swept_on_two_axes_is_refused() {
    let head = "base = \"open-loop\"\n[controllers]\na = \"open-loop\"\n";
    for axes in [
        "[parameters]\n\"plant.mass_kg\" = [20.0, 30.0]\n[zip.z]\n\"plant.mass_kg\" = [21.0, 31.0]\nseed = [1, 2]\n",
        "[zip.a]\n\"plant.mass_kg\" = [20.0, 30.0]\nseed = [1, 2]\n[zip.b]\n\"plant.mass_kg\" = [21.0, 31.0]\nsteps = [10, 20]\n",
    ] {
        let e = sweep_of(&format!("{head}{axes}")).unwrap_err().to_string();
        assert!(e.contains("plant.mass_kg") && e.contains("two axes"), "{e}");
    }
    let ok = "[parameters]\n\"plant.mass_kg\" = [20.0, 30.0]\n[zip.z]\nseed = [1, 2]\nsteps = [10, 20]\n";
    assert_eq!(sweep_of(&format!("{head}{ok}")).unwrap().total(), 4);
}

/// Issue 21: a range beyond i64 was cut to nothing, an empty sweep that exited 0.
#[test]
fn a_range_axis_beyond_exact_integers_is_refused() {
    let text = "base = \"open-loop\"\n[parameters]\nseed = { range = [1e19, 1.0000001e19] }\n";
    let e = sweep_of(text).unwrap_err().to_string();
    assert!(e.contains("seed") && e.contains("2^53"), "{e}");
}

/// Issue 21: seeds wrapped past i64 (`seed = 2^63 − 1`, 2 seeds), and only after the whole
/// tuning; now the comparison refuses before anything runs (an instant error).
#[test]
fn comparison_seeds_beyond_i64_are_refused_before_the_tuning() {
    use tdadp::experiment::compare::{self, CompareOptions};
    let checked = presets::find("paper-pid")
        .unwrap()
        .load_with(&[("seed".into(), Value::Integer(i64::MAX))])
        .unwrap()
        .check()
        .unwrap();
    let options = CompareOptions {
        seeds: 2,
        ..CompareOptions::default()
    };
    let e = compare::compare(&checked, &options).unwrap_err();
    assert_eq!(e.key(), Some("seed"), "{e}");
    for seeds in [0, tdadp::budget::MAX_SEEDS + 1, usize::MAX] {
        let options = CompareOptions {
            seeds,
            ..CompareOptions::default()
        };
        let e = compare::compare(&checked, &options).unwrap_err();
        assert_eq!(e.key(), Some("seeds"), "{e}");
    }
}

/// Issue 21, defect 3: no cap on N, and each environment's memory grows with the declared
/// input-delay bound (256 environments at the largest bound aborted).
#[test]
fn vector_environments_are_within_the_budget() {
    use tdadp::experiment::env::EnvOptions;
    use tdadp::experiment::vector_env::VectorEnv;
    let checked = |o: &[(String, Value)]| {
        presets::find("paper-pid")
            .unwrap()
            .load_with(o)
            .unwrap()
            .check()
            .unwrap()
    };
    let plain = checked(&[]);
    let options = EnvOptions::default();
    for n in [0, tdadp::budget::MAX_VECTOR_ENVS + 1, 1_000_000] {
        let e = VectorEnv::new(&plain, n, &options).err().expect("refused");
        assert_eq!(e.key(), Some("num_envs"), "{e}");
    }
    assert_eq!(VectorEnv::new(&plain, 8, &options).unwrap().len(), 8);
    let far = checked(&[(
        "plant.delay.input_max".into(),
        Value::Integer(tdadp::delay::MAX_DELAY_STEPS as i64),
    )]);
    let e = VectorEnv::new(&far, 256, &options).err().expect("refused");
    assert!(e.to_string().contains("budget"), "{e}");
}

/// Issue 21: `weights.json` was parsed to a generic JSON value first (2.4 GB for a file
/// within the 64 MiB cap); now typed, with the number of vectors counted before parsing.
#[test]
fn weights_text_is_parsed_typed_and_limited() {
    use tdadp::control::Weights;
    let v2 = r#"{"schema_version": 2, "tool": {"name": "x"}, "weights": {"critic": [[0.5, 1.0]]}}"#;
    let w = Weights::from_json_text(v2).unwrap();
    assert_eq!(w.0["critic"], vec![vec![0.5, 1.0]]);
    let v1 = r#"{"critic": [[0.5, 1.0]]}"#;
    assert_eq!(Weights::from_json_text(v1).unwrap(), w);
    assert!(Weights::from_json_text(r#"{"schema_version": 2}"#).is_err());
    let many = format!(
        "{{\"critic\": [{}]}}",
        vec!["[]"; Weights::MAX_VECTORS * 2 + 1].join(",")
    );
    let e = Weights::from_json_text(&many).unwrap_err();
    assert!(e.contains("at most"), "{e}");
}

/// Issue 21: warm-starting `paper` from its own weights (the README's round trip) diverged
/// at step 372. A learned critic and actor that would both learn again are refused before
/// anything runs, naming the key; with either frozen the warm start runs the whole scenario
/// without diverging.
#[test]
fn paper_warm_started_from_its_own_weights_is_refused_or_never_diverges() {
    let cold = presets::find("paper")
        .unwrap()
        .load()
        .unwrap()
        .check()
        .unwrap();
    let mut sim = cold.build(false).unwrap();
    sim.run();
    let weights = sim.finish().weights.expect("the tracker has weights");
    let warm = |frozen: &[&str]| {
        let mut o: Vec<(String, Value)> = vec![(
            "controller.initial_weights".into(),
            Value::String("weights.json".into()),
        )];
        o.extend(
            frozen
                .iter()
                .map(|k| (format!("controller.{k}"), Value::Boolean(false))),
        );
        presets::find("paper")
            .unwrap()
            .load_with(&o)
            .unwrap()
            .check()
            .unwrap()
    };
    let e = warm(&[]).check_build(Some(&weights)).unwrap_err();
    assert_eq!(e.key(), Some("controller.initial_weights"), "{e}");
    for frozen in [&["learn_critic"][..], &["learn_action"][..]] {
        let mut sim = warm(frozen)
            .build_with_weights(false, Some(&weights))
            .unwrap();
        sim.run();
        let r = sim.finish();
        assert!(!r.termination.diverged(), "{frozen:?}: {:?}", r.termination);
    }
}
