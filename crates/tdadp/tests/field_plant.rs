//! The field plant `wmr-terra` against the seed's two-state plant: a different plant under a
//! torque step, the seed's plant as its limit (massless wheels, slip held, the fitted
//! R_C0, k_RC), and bad input as errors that name the key.

use tdadp::Real;
use tdadp::plant::terrain::Soil;
use tdadp::plant::terramechanics::{DIRECT_PANELS, fit_resistance_line};
use tdadp::plant::wmr::{Discretization, Wmr, WmrParams};
use tdadp::plant::wmr_terra::{WmrTerra, WmrTerraParams};
use tdadp::plant::{Plant, PlantInput};
use tdadp::scenario::presets;

const DT: Real = 0.001;

/// Steps `plant` from ξ(0) = 0 under the constant torque `tau` for `steps` samples without
/// delays; returns ξ at every step.
fn run(plant: &dyn Plant, tau: [Real; 2], steps: usize) -> Vec<[Real; 2]> {
    let mut x = [0.0, 0.0];
    let mut aux = plant.initial_aux();
    let mut signals = vec![0.0; plant.signal_names().len()];
    let mut out = Vec::with_capacity(steps + 1);
    out.push(x);
    for k in 0..steps {
        let mut next = [0.0; 2];
        plant.step(
            &PlantInput {
                step: k,
                state: &x,
                delayed_state: &x,
                applied_input: &tau,
            },
            &mut aux,
            &mut next,
            &mut signals,
        );
        x = next;
        out.push(x);
    }
    out
}

fn field(params: WmrTerraParams) -> WmrTerra {
    WmrTerra::new(params, DT, [0.0, 0.0]).unwrap()
}

fn seed(rc0: Real, k_rc: Real) -> Wmr {
    Wmr {
        params: WmrParams {
            soil: Soil {
                rc0,
                k_rc,
                lug_ripple: 0.0,
                ..Soil::default()
            },
            ..WmrParams::default()
        },
        dt_s: DT,
        discretization: Discretization::Euler,
        initial_state: [0.0, 0.0],
    }
}

fn no_ripple() -> WmrTerraParams {
    WmrTerraParams {
        lug_ripple: 0.0,
        ..WmrTerraParams::default()
    }
}

#[test]
fn a_torque_step_moves_the_field_plant_as_its_own_slip_says_not_as_the_seed_plant() {
    // τ = 5 N·m per side from rest, 4 s, no delays, no lug ripple, a stiff wheel (I_w → 0:
    // 1e-6 kg·m², which the linearly implicit spin update must keep stable at 1 ms). The
    // wheel then sits at every step at the slip s* where the soil's torque
    // takes the whole drive torque, n_w W r_s T/(W r_s)(s*) = τ; the body then feels
    // F = 2 n_w W DP/W(s*), so v(t) = (F / c_v)(1 − e^{−c_v t / m}). The seed's plant instead
    // feels F = 2 (τ / r_s − F_N (R_C0 + k_RC · 0.1)) whatever the slip.
    let mut p = no_ripple();
    p.wheel_inertia_kg_m2 = 1e-6;
    let plant = field(p.clone());
    let tau = 5.0;
    let steps = 4000;
    let w = p.wheel_load_n();
    let n_w = Real::from(p.wheels_per_side);
    let rs = p.shear_radius_m();
    let table = p.table(&p.soil).unwrap();
    // s* by bisection on the tabulated torque (increasing in driving slip).
    let (mut lo, mut hi) = (0.0, 0.99);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if n_w * w * rs * table.read(mid, w).torque_per_load_radius < tau {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s_star = 0.5 * (lo + hi);
    assert!(s_star > 0.0 && s_star < 0.9, "s* = {s_star}");
    let force = 2.0 * n_w * w * table.read(s_star, w).drawbar_per_load;
    let t_end = steps as Real * DT;
    let predicted =
        force / p.viscous_v_n_s_m * (1.0 - (-p.viscous_v_n_s_m * t_end / p.mass_kg).exp());
    let v_field = run(&plant, [tau, tau], steps)[steps][0];
    // What is left is the start from rest (ε-regularized slip, sgn_ε switching on) and the
    // Euler step: allow a lag of 0.1 s at the acceleration F / m, |v − v_qs| ≤ 0.1 s · F / m.
    let lag_bound = 0.1 * force / p.mass_kg;
    assert!(
        (v_field - predicted).abs() <= lag_bound,
        "field plant v(4 s) = {v_field}, quasi-static prediction {predicted} ± {lag_bound}"
    );
    let seed_plant = seed(0.084, 0.064);
    let v_seed = run(&seed_plant, [tau, tau], steps)[steps][0];
    // A different plant: the two speeds differ by far more than the field plant's own
    // uncertainty band.
    assert!(
        (v_seed - v_field).abs() > 5.0 * lag_bound,
        "seed plant v = {v_seed}, field plant v = {v_field} (band {lag_bound})"
    );
}

#[test]
fn with_massless_wheels_and_the_slip_held_the_field_plant_is_the_seed_plant_with_the_fitted_line() {
    // fixed_slip = 0.1: F_i = τ_i / r_s − F_N R_C(0.1) sgn_ε(v_i) with the Wong–Reece R_C,
    // the seed's eq. (70) exactly but for R_C. With R_C0, k_RC fitted to the same wheel and
    // soil over s ∈ 0…0.6, the two plants differ only by δ = |R_C(0.1) − (R_C0 + 0.1 k_RC)|
    // per side, so |Δv̇| ≤ 2 F_N δ / m (the viscous term only contracts Δv, the d2 ω² term
    // is of second order: 5 % margin for it), |Δv(t)| ≤ 1.05 t 2 F_N δ / m.
    let mut p = no_ripple();
    p.fixed_slip = Some(0.1);
    let plant = field(p.clone());
    let contact = p.contact(&p.soil);
    let w = p.wheel_load_n();
    let (rc0, k_rc, _) = fit_resistance_line(&contact, w, [0.0, 0.6], 61, DIRECT_PANELS).unwrap();
    let table = p.table(&p.soil).unwrap();
    let r = table.read(0.1, w);
    let delta = (r.torque_per_load_radius - r.drawbar_per_load - (rc0 + 0.1 * k_rc)).abs();
    let f_n = p.mass_kg * p.gravity_m_s2 / 2.0;
    let steps = 3000;
    let tau = [1.6, 1.9];
    let a = run(&plant, tau, steps);
    let b = run(&seed(rc0, k_rc), tau, steps);
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        let t = k as Real * DT;
        let bound_v = 1.05 * t * 2.0 * f_n * delta / p.mass_kg + 1e-12;
        assert!(
            (x[0] - y[0]).abs() <= bound_v,
            "step {k}: v {} vs {} (bound {bound_v})",
            x[0],
            y[0]
        );
    }
    // And the limit is a real one: the same run with the seed's own line differs from the
    // field plant by the soil's own mismatch, which the fit removes.
    let c = run(&seed(0.084, 0.064), tau, steps);
    let fitted = (a[steps][0] - b[steps][0]).abs();
    let seeds = (a[steps][0] - c[steps][0]).abs();
    assert!(
        fitted <= seeds,
        "fitted line {fitted} vs seed's line {seeds}"
    );
}

#[test]
fn bad_field_input_is_an_error_naming_the_key() {
    let field_sand = presets::find("field-sand").unwrap();
    let cases: &[(&str, &str, &str)] = &[
        ("plant.mass_kg", "-26.4", "plant.mass_kg"),
        (
            "plant.soil.friction_angle_deg",
            "90.0",
            "plant.soil.friction_angle_deg",
        ),
        (
            "plant.soil.sinkage_exponent",
            "0.0",
            "plant.soil.sinkage_exponent",
        ),
        ("plant.soil.preset", "\"mud\"", "plant.soil.preset"),
        ("plant.wheel_width_m", "0.0", "plant.wheel_width_m"),
        ("plant.soil.k_phi", "1.0", "sinks through"),
    ];
    for (key, value, expected) in cases {
        let err = field_sand
            .checked_with(&[
                (key, value),
                (
                    "plant.soil.k_c",
                    if *key == "plant.soil.k_phi" {
                        "1.0"
                    } else {
                        "1370.0"
                    },
                ),
            ])
            .err()
            .unwrap_or_else(|| panic!("{key} = {value} was accepted"));
        let msg = err.to_string();
        assert!(msg.contains(expected), "{key} = {value}: {msg}");
        if *expected == "sinks through" {
            assert!(msg.contains("plant.soil"), "{msg}");
        }
    }
}

#[test]
fn every_field_preset_runs_the_baselines_without_diverging_for_a_second() {
    // The PID and the LQ servo (each with the seed's nominal model) must hold every field
    // plant for a second. The ADP tracker with paper's settings is run too and its
    // termination printed: on field-sand, field-lunar and field-soil-change it diverges
    // (its command passes the 1e4 bound at about 0.5 s), a finding, not a failure of the
    // plant, and what `tdadp compare` reports.
    for name in presets::FIELD {
        for controller in [None, Some("{ kind = \"pid\" }"), Some("{ kind = \"lqi\" }")] {
            let mut overrides = vec![("steps", "1000")];
            if let Some(c) = controller {
                overrides.push(("controller", c));
            }
            let checked = presets::find(name)
                .unwrap()
                .checked_with(&overrides)
                .unwrap_or_else(|e| panic!("{name} {controller:?}: {e}"));
            let mut sim = checked.build(false).unwrap();
            sim.run();
            let t = sim.finish().termination;
            eprintln!("{name} {controller:?}: {t:?}");
            if controller.is_some() {
                assert!(!t.diverged(), "{name} {controller:?} diverged: {t:?}");
            }
        }
    }
}
