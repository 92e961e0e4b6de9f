//! The ADP servo (`adp-servo`, docs/servo.md) on whole runs of its presets: tracking against
//! its frozen variant, and for each network (critic, actor, resistance, identifier) a check
//! that fails when that network's update is removed; weights round-trip and warm starts.
//!
//! Checked by breaking each update once on purpose (each removed in turn, the suite run, the
//! code restored): without the critic's RLS step
//! `the_critic_converges_to_the_riccati_value_from_a_start_50_percent_off` fails; without the
//! actor's step `the_actor_returns_to_the_lqr_gain_from_1_5_times_it`; without the identifier's
//! bias step `the_identifier_learns_the_soil_change` (and the warm-start test); without the
//! resistance network's step `the_resistance_network_learns_the_plants_lug_term`,
//! `the_servo_beats_its_frozen_variant_on_paper` and the delay-corner test.
//!
//! Each tolerance says where it comes from. The measured values quoted are seed 1 of the
//! evaluation (docs/servo.md §12).

mod common;

use serde_json::Value;
use tdadp::Real;
use tdadp::sim::RunResult;

fn run(preset: &str, overrides: &[(&str, &str)]) -> RunResult {
    let r = common::run_preset(preset, overrides, false);
    assert!(!r.termination.diverged(), "{preset} {overrides:?} diverged");
    r
}

fn tail(r: &RunResult, c: usize) -> Real {
    r.metrics.tracking[c].tail.as_ref().unwrap().rms
}

fn report<'a>(r: &'a RunResult, path: &[&str]) -> &'a Value {
    let mut v = r
        .report
        .0
        .get(path[0])
        .unwrap_or_else(|| panic!("no {}", path[0]));
    for p in &path[1..] {
        v = &v[*p];
    }
    v
}

fn number(r: &RunResult, path: &[&str]) -> Real {
    report(r, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path:?} is not a number"))
}

fn pair(r: &RunResult, path: &[&str]) -> [Real; 2] {
    serde_json::from_value(report(r, path).clone()).unwrap()
}

#[test]
fn the_servo_beats_its_frozen_variant_on_paper() {
    let servo = run("paper-servo", &[]);
    let frozen = run("paper-servo", &[("controller.learning", "false")]);
    // The frozen servo's ω tail is the uncancelled lug ripple: with the ripple off it is
    // 1.9e-6, with it 2.1e-3. The error is linear in the uncancelled part of the ripple, so a
    // resistance network within 10 % of the plant's lug term (the target) leaves at
    // most 10 % of the frozen ω error. Measured: 1.0e-5 against 2.1e-3.
    assert!(
        tail(&servo, 1) < 0.1 * tail(&frozen, 1),
        "ω tail: servo {:e}, frozen {:e}",
        tail(&servo, 1),
        tail(&frozen, 1)
    );
    // v carries no ripple (the sides' terms cancel at one lug phase); what the frozen servo
    // leaves in v is the ω ripple coupled through −d2 ω ω(k − T1) and the unmodelled delay
    // change, which the bias takes out. Measured: 1.1e-7 against 1.2e-6.
    assert!(
        tail(&servo, 0) < tail(&frozen, 0),
        "v tail: servo {:e}, frozen {:e}",
        tail(&servo, 0),
        tail(&frozen, 0)
    );
    // The frozen variant learns nothing: no critic or actor update, and its identifier and
    // resistance networks are absent.
    for counter in ["critic_model_updates", "actor_updates"] {
        let n = report(&frozen, &["learning", counter]).as_u64();
        assert_eq!(n, Some(0), "{counter}");
    }
    // Learning is visible in the summary: the learning log has every network's tail change,
    // the critic's residual and the identifier's error.
    let learning = servo.learning.as_ref().unwrap();
    for net in [
        "critic_1",
        "actor_1",
        "actor_2",
        "identifier_1",
        "resistance_2",
    ] {
        assert!(
            learning.relative_weight_change_tail.contains_key(net),
            "no {net} in {:?}",
            learning.relative_weight_change_tail
        );
    }
    assert!(learning.bellman_residual_mean_tail.is_some());
    assert!(learning.identifier_error_rms_tail.is_some());
}

/// The plant's lug term in ξ(k+1), ω channel, both sides at one phase (docs/servo.md §6):
/// each side adds T d F_N A_RC / I · cos(N(ϑ − ξ0_i)) with opposite signs on ω, so the sum
/// has amplitude |e^{jNξ0_2} − e^{jNξ0_1}| · T d F_N A_RC / I.
fn plant_lug_term_omega(t: &toml::Table) -> Real {
    let p = &t["plant"];
    let f = |k: &str| p[k].as_float().unwrap();
    let soil = &p["soil"];
    let n = soil["lug_count"].as_integer().unwrap() as Real;
    let offsets: Vec<Real> = soil["lug_phase_offset_rad"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect();
    let dt = t["dt_s"].as_float().unwrap();
    let normal_load = f("mass_kg") * f("gravity_m_s2") / 2.0;
    let per_side = dt * f("half_track_m") * normal_load * soil["lug_ripple"].as_float().unwrap()
        / f("inertia_kg_m2");
    let (re, im) = (
        (n * offsets[1]).cos() - (n * offsets[0]).cos(),
        (n * offsets[1]).sin() - (n * offsets[0]).sin(),
    );
    per_side * (re * re + im * im).sqrt()
}

#[test]
fn the_resistance_network_learns_the_plants_lug_term() {
    let r = run("paper-servo", &[]);
    let table: toml::Table = tdadp::scenario::presets::load("paper-servo")
        .unwrap()
        .to_toml()
        .parse()
        .unwrap();
    let plant = plant_lug_term_omega(&table);
    // summary.json's `plant_facts` carries the same number (the plant's own formula).
    let scenario = tdadp::scenario::presets::load("paper-servo").unwrap();
    let facts = scenario.plant.facts(scenario.dt_s);
    let fact = facts["lug_term_first_harmonic_common_phase"][1]
        .as_f64()
        .unwrap();
    assert!((fact / plant - 1.0).abs() < 1e-12, "{fact:e} vs {plant:e}");
    let learned = pair(&r, &["ripple", "first_harmonic_common_phase"])[1];
    // The target: the first harmonic within 10 % of the plant's lug term (5.18e-4
    // rad/s per step here). Measured 0.9998 of it. Without its update the network stays at
    // its prior, 0.
    assert!(
        (learned / plant - 1.0).abs() < 0.1,
        "learned ω ripple {learned:e}, plant {plant:e}"
    );
}

#[test]
fn the_identifier_learns_the_soil_change() {
    let r = run("paper-soil-change-servo", &[]);
    // After k_RC 0.064 → 0.2 at 10 s each side resists with r_s F_N Δk_RC s more
    // (F_N = m g / 2, sgn ≈ 1 at speed), which decelerates v by 2 F_N Δk_RC s / m = g Δk_RC s:
    // a residual of −T g Δk_RC s per step that the nominal model does not know.
    let want = -0.001 * 9.81 * (0.2 - 0.064) * 0.1;
    let bias = pair(&r, &["learning", "bias"])[0];
    // The bias is a disturbance estimate; on `paper`, with nothing to find, it wanders by
    // ±6e-8 per step (docs/servo.md §12). 1e-6 is 15 times that and 0.75 % of the step.
    // Without its update the bias stays at its prior, 0.
    assert!(
        (bias - want).abs() < 1e-6,
        "learned v bias {bias:e} per step, the soil change adds {want:e}"
    );
}

#[test]
fn the_critic_converges_to_the_riccati_value_from_a_start_50_percent_off() {
    let r = run(
        "paper-servo",
        &[
            ("controller.initial_policy.critic_scale", "1.5"),
            ("controller.initial_policy.critic_perturbation", "0.5"),
        ],
    );
    let start = number(&r, &["critic_test", "start_vs_riccati", "max"]);
    let end = number(&r, &["critic_test", "end_vs_riccati", "max"]);
    // The start is off by the scale alone by 50 % at every point.
    assert!(start > 0.3, "the start is only {start:e} off");
    // The measure: the critic's value on a fixed set of test errors within 5 % of
    // the value the critic reaches from the design start (a second run). The test errors:
    // the 16 corners and 4 axes of the scaled box s̃ ∈ [−1, 1]⁴ (s = s̃ / √P_ii), the value
    // sᵀPs from each run's weights.json critic matrix.
    let design = run("paper-servo", &[]);
    let scale =
        serde_json::from_value::<Vec<Real>>(report(&design, &["design", "scale"]).clone()).unwrap();
    let value = |r: &RunResult, s: &[Real; 4]| -> Real {
        let p = &r.weights.as_ref().unwrap().0["critic"][0];
        (0..16).map(|ij| s[ij / 4] * p[ij] * s[ij % 4]).sum()
    };
    let mut points: Vec<[Real; 4]> = (0..16)
        .map(|m| [0, 1, 2, 3].map(|i| if m >> i & 1 == 1 { 1.0 } else { -1.0 }))
        .collect();
    points.extend((0..4).map(|i| [0, 1, 2, 3].map(|j| if i == j { 1.0 } else { 0.0 })));
    let mut worst: Real = 0.0;
    for p in &points {
        let s = [0, 1, 2, 3].map(|i| p[i] / scale[i]);
        let (a, b) = (value(&r, &s), value(&design, &s));
        worst = worst.max((a / b - 1.0).abs());
    }
    // Measured 5e-14 (both runs evaluate the same policy on the same reduced model); the
    // issue's bound is 5 %. Without the critic's update the perturbed run stays ≥ 30 % off.
    assert!(worst < 0.05, "perturbed vs design-start critic: {worst:e}");
    // The critic's regression is exact for the value of the design policy on the reduced
    // model (the successors come from the model), whose Riccati value it is; the prior's
    // weight decays as λ^n = 0.999^39000 ≈ e^−39 over the run's updates, so what remains is
    // rounding amplified by the conditioning of the 10 quadratic features: measured 5e-14,
    // the design-start critic's 5e-13. 1e-8 is far above both and far below the start.
    assert!(end < 1e-8, "the critic ends {end:e} off the Riccati value");
}

#[test]
fn the_actor_returns_to_the_lqr_gain_from_1_5_times_it() {
    let r = run(
        "paper-servo",
        &[("controller.initial_policy.actor_scale", "1.5")],
    );
    let k: Vec<Vec<Real>> = r.weights.as_ref().unwrap().0["actor"].clone();
    let k0: Vec<Vec<Real>> =
        serde_json::from_value(report(&r, &["design", "lqr_gain"]).clone()).unwrap();
    let (mut diff, mut norm) = (0.0, 0.0);
    for c in 0..2 {
        for j in 0..4 {
            diff += (k[c][j] - k0[c][j]).powi(2);
            norm += k0[c][j].powi(2);
        }
    }
    let error = (diff / norm).sqrt();
    // Policy iteration from 1.5 K*: the critic evaluates each policy exactly on the reduced
    // model (its regressions are model steps), and the actor's step contracts every visited
    // direction by a factor in [1 − α, 1) = [0.5, 1) per update (docs/servo.md §7), over
    // 36 000 updates: the gain converges to K* up to rounding (measured 7e-13 relative). 1e-6
    // allows the rounding of an ill-conditioned 4 × 4 problem (cond(P) ≈ 1e7) and is far
    // below the start, 0.5, where the actor stays without its update.
    assert!(error < 1e-6, "‖K − K*‖/‖K*‖ = {error:e} at the end");
}

#[test]
fn weights_round_trip_and_a_warm_start_equals_the_cold_start() {
    let cold = run("paper-servo", &[]);
    let weights = cold.weights.clone().unwrap();
    for (net, channels) in [
        ("critic", 1),
        ("actor", 2),
        ("identifier", 2),
        ("resistance", 2),
    ] {
        assert_eq!(weights.0[net].len(), channels, "{net}");
    }
    let text = serde_json::to_string(&weights).unwrap();
    let read = tdadp::control::Weights::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
    assert_eq!(read, weights, "weights.json reads back to the same weights");
    let checked = tdadp::scenario::presets::find("paper-servo")
        .unwrap()
        .checked_with(&[])
        .unwrap();
    let mut sim = checked.build_with_weights(false, Some(&read)).unwrap();
    sim.run();
    let warm = sim.finish();
    // The tail does not depend on the start (the ripple's memory is 0.2 s, the bias's less,
    // and the critic and actor start at their fixed point): docs/servo.md §12 measured 80 of
    // 81 warm starts equal to the cold start to four digits, the other 5e-4 off. 1e-3.
    for c in 0..2 {
        let (w, k) = (tail(&warm, c), tail(&cold, c));
        assert!(
            (w / k - 1.0).abs() < 1e-3,
            "channel {c}: warm {w:e}, cold {k:e}"
        );
    }
    // Loading puts the weights in: a one-step run learns nothing (the identifier needs a
    // previous sample, the critic starts at step 500) and hands back what it was given, up to
    // the rounding of the raw ↔ scaled coordinates.
    let one = tdadp::scenario::presets::find("paper-servo")
        .unwrap()
        .checked_with(&[("steps", "1")])
        .unwrap();
    let mut sim = one.build_with_weights(false, Some(&read)).unwrap();
    sim.run();
    let back = sim.finish().weights.unwrap();
    for (net, given) in &read.0 {
        for (c, w) in given.iter().enumerate() {
            for (j, x) in w.iter().enumerate() {
                let y = back.0[net][c][j];
                assert!(
                    (x - y).abs() <= 1e-14 * x.abs().max(1e-300),
                    "{net}[{c}][{j}]: loaded {x:e}, reported {y:e}"
                );
            }
        }
    }
}

#[test]
fn the_identifier_survives_a_constant_delay_two_samples_off_its_estimate() {
    // A corner of the declared delays: T2 = 10 constant against T̂2 = 12. After the start-up
    // saturation the feedback torque moves fast, and the residual w(k−1) carries
    // g (τ(k−1−T2) − τ(k−1−T̂2)), which the filter would otherwise read as bias and ripple
    // (measured: learned ω ripple 1.7e-2 per step against the plant's 5.2e-4, ω tail 6.5e-2).
    // The spread of the buffered commands over T̂2 ± δ enters the residual's variance
    // (eq. (S8a)), so the transient teaches nothing; measured ω tail 5.6e-8.
    let corner = [
        ("plant.delay.profile", "\"constant\""),
        ("plant.delay.state_min", "18"),
        ("plant.delay.state_max", "18"),
        ("plant.delay.input_min", "10"),
        ("plant.delay.input_max", "10"),
    ];
    let servo = run("paper-servo", &corner);
    let mut off = corner.to_vec();
    off.push(("controller.learning", "false"));
    let frozen = run("paper-servo", &off);
    // As on `paper`: a resistance network within 10 % of the lug term leaves ≤ 10 % of the
    // frozen servo's ω error (the uncancelled ripple, 2.1e-3).
    assert!(
        tail(&servo, 1) < 0.1 * tail(&frozen, 1),
        "ω tail: servo {:e}, frozen {:e}",
        tail(&servo, 1),
        tail(&frozen, 1)
    );
    let mut none = corner.to_vec();
    none.push(("controller.identifier_delay_uncertainty", "0"));
    let without = run("paper-servo", &none);
    assert!(
        tail(&without, 1) > tail(&frozen, 1),
        "without the delay spread the identifier should learn the transient: ω tail {:e}",
        tail(&without, 1)
    );
}
