//! Unit tests of the servo's parts without the plant: the design, the critics on the exact
//! reduced model, the actor's checks against the library's eigenvalues, the settings' errors.

use super::config::LUG_PHASES;
use super::design::{closed_loop_radius, closed_loop_stable};
use super::learning::{LstdCritic, positive_definite, quad_features, value_matrix};
use super::*;
use crate::control::{ControllerContext, ControllerSettings};
use crate::plant::wmr::{WmrModel, WmrParams};
use crate::reference::Sinusoid;
use rand::{RngExt, SeedableRng};

/// The servo of `config` on the paper's nominal model, reference and torque limit.
fn servo(config: ServoConfig) -> AdpServo {
    let model = WmrModel {
        params: WmrParams::default(),
        dt_s: 0.001,
    };
    let reference = Sinusoid::paper(0.001);
    let ctx = ControllerContext {
        plant_kind: "wmr",
        state_dim: 2,
        input_dim: 2,
        dt_s: 0.001,
        steps: 20_000,
        seed: 1,
        input_limit: Some(10.0),
        reference: &reference,
        model: Some(&model),
        measurement_names: LUG_PHASES.iter().map(|s| s.to_string()).collect(),
        plant_has_delays: true,
    };
    config.check(&ctx).unwrap();
    config.assemble(&ctx).unwrap()
}

/// Worst relative error of critic weights (scaled coordinates) against the design's P:
/// max_ij |P_ij − P0_ij| / √(P0_ii P0_jj).
fn value_error(servo: &AdpServo, w: &[Real; CRITIC_LEN]) -> Real {
    let pt = value_matrix(w);
    let d = servo.design();
    let mut worst: Real = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            let p = pt[i][j] * servo.scale[i] * servo.scale[j];
            worst = worst.max((p - d.p[i][j]).abs() / (d.p[i][i] * d.p[j][j]).sqrt());
        }
    }
    worst
}

#[test]
fn the_bandwidth_rule_follows_the_delay_estimate() {
    // ω_n = κ / (T̂2 T) with κ = 1.3: 108.3, 54.2, 36.1 rad/s at 1×, 2×, 3× (below ω_max).
    for (d, want) in [(12, 1.3 / 0.012), (24, 1.3 / 0.024), (36, 1.3 / 0.036)] {
        let s = servo(ServoConfig {
            input_delay_estimate: d,
            ..ServoConfig::default()
        });
        for c in 0..2 {
            assert!((s.design().weights.omega_n[c] - want).abs() < 1e-9 * want);
        }
    }
    // The 1× design (docs/servo.md §3): K_v,e = 257.4, K_v,σ = 1.321e4, radius 0.898.
    let s = servo(ServoConfig::default());
    let d = s.design();
    assert!((d.k[0][0] - 257.37).abs() < 0.01, "{:?}", d.k);
    assert!((d.k[0][2] - 13207.6).abs() < 0.1, "{:?}", d.k);
    assert!((d.closed_loop_radius - 0.8980).abs() < 1e-4);
    // Off, the rule leaves ω_n at ω_max.
    let fixed = servo(ServoConfig {
        initial_policy: InitialPolicy::Lqi(LqiStart {
            bandwidth_from_delay: false,
            ..LqiStart::default()
        }),
        ..ServoConfig::default()
    });
    let omega_n = fixed.design().weights.omega_n;
    assert!(
        omega_n.iter().all(|w| (w - 150.0).abs() < 1e-12),
        "{omega_n:?}"
    );
}

/// The LSTD critic on the exact reduced model under the design policy plus white probing
/// recovers the Riccati value (the design's K is the LQR, so its value is P) given enough
/// data: 200 000 steps (with 20 000, 35–56 % remain in the σ block, docs/servo.md §10).
#[test]
fn lstd_on_the_linear_reduced_model_recovers_the_riccati_value() {
    let servo = servo(ServoConfig::default());
    let d = servo.design().clone();
    let scale = servo.scale;
    let mut critic = LstdCritic::new([0.0; CRITIC_LEN], 1e-12);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut gauss = || {
        let u1: Real = 1.0 - rng.random::<Real>();
        let u2: Real = rng.random::<Real>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let mut s = [0.0; 4];
    let scaled = |s: &[Real; 4]| {
        let mut z = [0.0; CRITIC_LEN];
        quad_features(&[0, 1, 2, 3].map(|i| s[i] * scale[i]), &mut z);
        z
    };
    for _ in 0..200_000 {
        let z0 = scaled(&s);
        let mut u = [0.0; 2];
        for c in 0..2 {
            u[c] = -(0..4).map(|j| d.k[c][j] * s[j]).sum::<Real>() + 0.5 * gauss();
        }
        let cost = (0..4).map(|i| d.q_bar[i] * s[i] * s[i]).sum::<Real>()
            + d.r * (u[0] * u[0] + u[1] * u[1]);
        let mut next = [0.0; 4];
        for i in 0..4 {
            next[i] = (0..4).map(|j| d.a_bar[i][j] * s[j]).sum::<Real>()
                + d.b_bar[i][0] * u[0]
                + d.b_bar[i][1] * u[1];
        }
        s = next;
        critic.push(&z0, &scaled(&s), cost, 1);
    }
    assert!(critic.solve());
    // An unbiased estimator whose variance falls as 1/n: 5 % after 200 000 steps.
    let err = value_error(&servo, &critic.w);
    assert!(err < 0.05, "worst relative error {err}");
}

/// The model critic (HDP on virtual states) started ±50 % off converges to the Riccati value
/// of the nominal reduced model under the design policy.
#[test]
fn the_model_critic_converges_from_a_perturbed_start() {
    let mut servo = servo(ServoConfig {
        initial_policy: InitialPolicy::Lqi(LqiStart {
            critic_scale: 1.5,
            critic_perturbation: 0.5,
            ..LqiStart::default()
        }),
        ..ServoConfig::default()
    });
    let start = value_error(&servo, &servo.model_critic.w);
    assert!(start > 0.3, "the start is off: {start}");
    let (b_id, bt_id) = servo.identified_input();
    // 10 000 updates (5 s of a run): the regression is exact, so the error falls to the
    // prior's remaining weight, λ^n p0⁻¹ against the data's; 1e-5 is the clone's measured
    // bound with a margin (docs/servo.md §8).
    for k in 0..10_000 {
        let v = servo.virtual_states[k % 64];
        servo.model_update(&v, &b_id, &bt_id, false);
    }
    let end = value_error(&servo, &servo.model_critic.w);
    assert!(end < 1e-5, "relative error after 10 000 updates: {end}");
}

#[test]
fn the_closed_form_checks_agree_with_the_library() {
    // The Schur–Cohn test of the characteristic polynomial against the spectral radius from
    // nalgebra, on the design loop with its gain scaled across the stability boundary, and
    // the positive-definiteness test against the smallest eigenvalue.
    let s = servo(ServoConfig::default());
    let d = s.design();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut stable, mut unstable) = (0, 0);
    for _ in 0..2000 {
        let f: Real = rng.random_range(0.0..30.0);
        let mut k = d.k;
        for row in &mut k {
            for x in row.iter_mut() {
                *x *= f * (1.0 + 0.3 * rng.random_range(-1.0..1.0));
            }
        }
        let radius = closed_loop_radius(&d.a_bar, &d.b_bar, &k);
        // Away from the boundary (where rounding may decide either way) they must agree.
        if (radius - 1.0).abs() > 1e-9 {
            assert_eq!(closed_loop_stable(&d.a_bar, &d.b_bar, &k), radius < 1.0);
            if radius < 1.0 {
                stable += 1;
            } else {
                unstable += 1;
            }
        }
    }
    assert!(
        stable > 100 && unstable > 100,
        "{stable} stable, {unstable} unstable"
    );
    for _ in 0..2000 {
        let mut p = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..=i {
                let x = rng.random_range(-1.0..1.0);
                p[i][j] = x;
                p[j][i] = x;
            }
            p[i][i] += 1.0;
        }
        let m: nalgebra::Matrix4<Real> = nalgebra::Matrix4::from_fn(|i, j| p[i][j]);
        let lambda = m.symmetric_eigenvalues().min();
        if lambda.abs() > 1e-9 {
            assert_eq!(positive_definite(&p), lambda > 0.0);
        }
    }
}

#[test]
fn settings_errors_name_the_key() {
    let model = WmrModel {
        params: WmrParams::default(),
        dt_s: 0.001,
    };
    let reference = Sinusoid::paper(0.001);
    let ctx = |names: Vec<String>| ControllerContext {
        plant_kind: "wmr",
        state_dim: 2,
        input_dim: 2,
        dt_s: 0.001,
        steps: 1000,
        seed: 1,
        input_limit: None,
        reference: &reference,
        model: Some(&model),
        measurement_names: names,
        plant_has_delays: true,
    };
    let lug: Vec<String> = LUG_PHASES.iter().map(|s| s.to_string()).collect();
    let err = |c: ServoConfig, names: Vec<String>| c.check(&ctx(names)).unwrap_err().to_string();
    let e = err(
        ServoConfig {
            critic_law: ServoCriticLaw::Model(ModelCriticSettings {
                forgetting: 1.5,
                ..ModelCriticSettings::default()
            }),
            ..ServoConfig::default()
        },
        lug.clone(),
    );
    assert!(e.contains("controller.critic_law.forgetting"), "{e}");
    let e = err(
        ServoConfig {
            actor_rate: 0.0,
            ..ServoConfig::default()
        },
        lug.clone(),
    );
    assert!(e.contains("controller.actor_rate"), "{e}");
    // The resistance network needs the lug phases; without it, none are needed.
    let e = err(ServoConfig::default(), Vec::new());
    assert!(e.contains("lug_phase_1_rad"), "{e}");
    let no_ripple = ServoConfig {
        learn_resistance: false,
        ..ServoConfig::default()
    };
    assert!(no_ripple.check(&ctx(Vec::new())).is_ok());
    // A plant without a WMR model is refused by name.
    let mut no_model = ctx(lug);
    no_model.model = None;
    no_model.plant_kind = "linear";
    let e = ServoConfig::default()
        .check(&no_model)
        .unwrap_err()
        .to_string();
    assert!(e.contains("adp-servo") && e.contains("linear"), "{e}");
    // Unknown keys list the valid ones.
    let e = crate::config::from_value::<ServoConfig>(
        toml::Value::Table("learn_everything = true".parse().unwrap()),
        "controller",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("learn_critic"), "{e}");
}

#[test]
fn the_frozen_servo_has_no_identifier_or_resistance_weights() {
    let frozen = servo(ServoConfig {
        learning: false,
        ..ServoConfig::default()
    });
    let w = crate::control::weights_of(&frozen).unwrap();
    assert_eq!(w.0["critic"][0].len(), 16);
    assert_eq!(w.0["actor"][1].len(), 4);
    assert!(w.0["identifier"].iter().all(Vec::is_empty));
    assert!(w.0["resistance"].iter().all(Vec::is_empty));
    let learning = servo(ServoConfig::default());
    let w = crate::control::weights_of(&learning).unwrap();
    assert_eq!(w.0["identifier"][0].len(), 1);
    assert_eq!(w.0["resistance"][0].len(), 4);
    // The exported critic is the Riccati matrix in raw coordinates.
    for i in 0..4 {
        for j in 0..4 {
            let (a, b) = (w.0["critic"][0][4 * i + j], learning.design().p[i][j]);
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "P[{i}][{j}]: {a} vs {b}"
            );
        }
    }
}

#[test]
fn the_servo_and_the_observer_hold_one_declaration_of_the_observer_keys() {
    use crate::config::{Rule, Setting};
    use crate::control::disturbance::ObserverConfig;
    // One declaration: the same defaults, and every observer row (name, unit, default, doc,
    // rule) is a row of the servo's table.
    assert_eq!(
        ServoConfig::default().observer_config(),
        ObserverConfig::default()
    );
    let servo_rows = ServoConfig::key_rows("");
    for row in ObserverConfig::key_rows("") {
        assert!(servo_rows.contains(&row), "`{}` differs", row.key);
    }
    // The copy carries a key of each end of the list (the first chunk and the last).
    let servo = ServoConfig {
        state_delay_estimate: 7,
        saturation_holdoff: Some(40),
        ..ServoConfig::default()
    };
    let observer = servo.observer_config();
    assert_eq!((observer.state_delay_estimate, observer.holdoff()), (7, 40));
    // A rule declared once refuses the value in both sections, each naming its own key:
    // noise_smoothing is a rate in (0, 1].
    let servo = ServoConfig {
        noise_smoothing: 0.0,
        ..ServoConfig::default()
    };
    let err = servo.check_value("controller", Rule::ANY).unwrap_err();
    assert!(
        err.to_string()
            .contains("`controller.noise_smoothing`: 0 (allowed: a rate in (0, 1])"),
        "{err}"
    );
    let observer = ObserverConfig {
        noise_smoothing: 0.0,
        ..ObserverConfig::default()
    };
    let err = observer
        .check("controller.disturbance_observer")
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("`controller.disturbance_observer.noise_smoothing`: 0"),
        "{err}"
    );
    // The servo's stricter bound (≤ 1 per step) is its own: a prior std of 2 the observer
    // takes, the servo refuses.
    let observer = ObserverConfig {
        bias_prior_std: 2.0,
        ..ObserverConfig::default()
    };
    assert!(observer.check("controller.disturbance_observer").is_ok());
    let servo = ServoConfig {
        bias_prior_std: 2.0,
        ..ServoConfig::default()
    };
    let err = servo.check_identifier_bounds().unwrap_err();
    assert!(
        err.to_string().contains("`controller.bias_prior_std`: 2"),
        "{err}"
    );
}
