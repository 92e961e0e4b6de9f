//! The plant checks of the WMR model (docs/model.md §6): rest without reversing, the analytic
//! steady speed, and delays that are exact to the sample.

use tdadp::Real;
use tdadp::control::Built;
use tdadp::control::open_loop::OpenLoop;
use tdadp::delay::{DelaySchedule, DelayShape};
use tdadp::plant::Plant;
use tdadp::plant::linear::LinearPlant;
use tdadp::plant::wmr::{Discretization, Wmr, WmrParams};
use tdadp::reference::Sinusoid;
use tdadp::sim::{DelayedPlant, PlantSetup, RunResult, Simulation, Trajectory};

fn wmr(params: WmrParams, x0: [Real; 2]) -> Wmr {
    Wmr {
        params,
        dt_s: 0.001,
        discretization: Discretization::Euler,
        initial_state: x0,
    }
}

fn setup(plant: &dyn Plant, state_delay: DelaySchedule, input_delay: DelaySchedule) -> PlantSetup {
    PlantSetup {
        state_delay,
        input_delay,
        state_history: plant.initial_state(),
        input_history: vec![0.0; plant.input_dim()],
        input_limit: None,
        state_abs_max: 1e3,
        command_abs_max: 1e4,
        measurement_noise: None,
    }
}

/// Runs `plant` under a torque schedule with the given true delays.
fn run_open_loop(
    plant: Box<dyn Plant>,
    times_s: Vec<Real>,
    torques: Vec<Vec<Real>>,
    state_delay: DelaySchedule,
    input_delay: DelaySchedule,
    steps: usize,
) -> RunResult {
    let n = plant.state_dim();
    let dt = plant.dt_s();
    let s = setup(plant.as_ref(), state_delay, input_delay);
    let controller = Box::new(OpenLoop {
        dt_s: dt,
        times_s,
        torques,
    });
    let reference = Box::new(Sinusoid::constant(dt, vec![0.0; n]));
    let plant = DelayedPlant::new(plant, s);
    let mut sim =
        Simulation::new(plant, Built::new(controller), reference, steps, 1e8).record(1, false);
    sim.run();
    let r = sim.finish();
    assert!(!r.termination.diverged(), "{:?}", r.termination);
    r
}

fn column(t: &Trajectory, name: &str) -> Vec<Real> {
    t.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn zero_torque_decelerates_to_rest_without_reversing() {
    let plant = Box::new(wmr(WmrParams::default(), [1.2, 0.0]));
    let r = run_open_loop(
        plant,
        vec![],
        vec![],
        DelaySchedule::constant(0),
        DelaySchedule::constant(0),
        10_000,
    );
    let v = column(r.trajectory.as_ref().unwrap(), "v");
    // Resistance alone: every step must lower v or keep it (no chattering), never below 0.
    // Near rest the smooth sign makes the decay geometric with factor 1 − T·c/ε ≈ 0.91 > 0.
    for w in v.windows(2) {
        assert!(w[1] <= w[0] + 1e-15, "v rose from {} to {}", w[0], w[1]);
    }
    assert!(v.iter().all(|&x| x >= 0.0), "the robot reversed");
    // Soil deceleration ≈ 2·1.11 N·m / (r_s m) ≈ 0.89 m/s²: at rest well before 10 s.
    assert!(
        *v.last().unwrap() < 1e-6,
        "still moving: {}",
        v.last().unwrap()
    );
    // The lug ripples of the two sides are out of phase (ξ0 = [0, π/15]), so they exert a yaw
    // moment of at most 2 A_RC F_N d ≈ 0.52 N·m at 15 rad/s: |ω| ≲ 0.52 / (I · 15) ≈ 0.035.
    let omega = column(r.trajectory.as_ref().unwrap(), "omega");
    assert!(
        omega.iter().all(|w| w.abs() < 0.05),
        "max |ω| = {}",
        omega.iter().fold(0.0_f64, |m, w| m.max(w.abs()))
    );
}

#[test]
fn constant_torque_reaches_the_analytic_steady_speed() {
    // Without lug ripple the steady state solves (τ1 + τ2)/r_s = 2 T_De/r_s + c_v v with
    // T_De = r_s F_N (R_C0 + k_RC s) tanh(v/ε). A larger c_v (5 N·s/m) shortens the time
    // constant m/c_v to 5.3 s so that 60 s settle the transient.
    let mut p = WmrParams {
        viscous_v_n_s_m: 5.0,
        ..WmrParams::default()
    };
    p.soil.lug_ripple = 0.0;
    let tau = 1.2;
    let rs = p.shear_radius_m();
    let normal = p.mass_kg * p.gravity_m_s2 / 2.0;
    let rc = p.soil.rc0 + p.soil.k_rc * p.soil.slip;
    let v_star = (2.0 * tau / rs - 2.0 * normal * rc) / p.viscous_v_n_s_m;
    let plant = Box::new(wmr(p, [0.0, 0.0]));
    let r = run_open_loop(
        plant,
        vec![0.0],
        vec![vec![tau, tau]],
        DelaySchedule::constant(0),
        DelaySchedule::constant(0),
        60_000,
    );
    let v = column(r.trajectory.as_ref().unwrap(), "v");
    // Tolerance: the Euler map has exactly the equilibria of the ODE, so the step error adds
    // nothing at steady state; what is left is the transient e^{−60/5.28} · v* ≈ 4e-6 m/s and
    // tanh(v*/ε) ≈ 1 − 2e^{−74} (nothing). 1e-5 m/s covers the transient.
    let last = *v.last().unwrap();
    assert!(
        (last - v_star).abs() < 1e-5,
        "steady speed {last}, analytic {v_star}"
    );
    assert!(
        v_star > 0.3,
        "the test needs a clearly positive speed, got {v_star}"
    );
}

/// Index of the first recorded state that differs between two runs.
fn first_difference(a: &RunResult, b: &RunResult, state: &str) -> Option<usize> {
    let (a, b) = (
        column(a.trajectory.as_ref().unwrap(), state),
        column(b.trajectory.as_ref().unwrap(), state),
    );
    a.iter()
        .zip(&b)
        .position(|(x, y)| x.to_bits() != y.to_bits())
}

#[test]
fn input_step_reaches_the_wmr_state_exactly_t2_samples_later() {
    // The robot cruises under 1.2 N·m per side; at k0 = 50 the left torque steps up.
    // Docs §6: the first changed sample is ξ(k0 + T2 + 1).
    let k0 = 50;
    for t2 in [0usize, 1, 12, 18, 40] {
        for t1 in [0usize, 18] {
            let run = |step: bool| {
                let torques = if step {
                    vec![vec![1.2, 1.2], vec![3.0, 1.2]]
                } else {
                    vec![vec![1.2, 1.2], vec![1.2, 1.2]]
                };
                run_open_loop(
                    Box::new(wmr(WmrParams::default(), [1.0, 0.1])),
                    vec![0.0, k0 as Real * 0.001],
                    torques,
                    DelaySchedule::constant(t1),
                    DelaySchedule::constant(t2),
                    200,
                )
            };
            let (base, stepped) = (run(false), run(true));
            assert_eq!(
                first_difference(&base, &stepped, "v"),
                Some(k0 + t2 + 1),
                "T1 = {t1}, T2 = {t2}"
            );
        }
    }
}

#[test]
fn input_and_state_delays_are_exact_on_a_linear_plant() {
    // x(k+1) = 0.5 x(k − T1) + u(k − T2) with an impulse u(k0) = 1 and zero history:
    // the impulse reaches x at k0 + T2 + 1 and echoes through the state delay every T1 + 1
    // samples, halving each time.
    let k0 = 5;
    for t1 in [0usize, 1, 12, 18, 40] {
        for t2 in [0usize, 1, 12, 18, 40] {
            let plant = Box::new(LinearPlant {
                a: nalgebra::DMatrix::from_element(1, 1, 0.5),
                b: nalgebra::DMatrix::from_element(1, 1, 1.0),
                x0: nalgebra::DVector::from_element(1, 0.0),
                dt_s: 1.0,
            });
            let r = run_open_loop(
                plant,
                vec![k0 as Real, k0 as Real + 1.0],
                vec![vec![1.0], vec![0.0]],
                DelaySchedule::constant(t1),
                DelaySchedule::constant(t2),
                200,
            );
            let x = column(r.trajectory.as_ref().unwrap(), "x1");
            for (k, &xk) in x.iter().enumerate() {
                let first = k0 + t2 + 1;
                let expected = if k >= first && (k - first) % (t1 + 1) == 0 {
                    0.5_f64.powi(((k - first) / (t1 + 1)) as i32)
                } else {
                    0.0
                };
                // Bit-exact: the echo is a product of exact powers of two.
                assert_eq!(
                    xk.to_bits(),
                    expected.to_bits(),
                    "T1 = {t1}, T2 = {t2}, k = {k}: {xk} vs {expected}"
                );
            }
        }
    }
}

#[test]
fn time_varying_input_delay_applies_the_command_of_k_minus_t2_k() {
    // A ramp of commands makes every command distinct, so the applied value identifies the
    // delay used at each step; it must equal cmd(k − T2(k)) with T2(k) inside its bounds.
    let dt = 0.001;
    let steps = 3000;
    let times: Vec<Real> = (0..steps).map(|k| k as Real * dt).collect();
    let torques: Vec<Vec<Real>> = (0..steps).map(|k| vec![0.001 * k as Real, 0.0]).collect();
    for profile in [DelayShape::Jump, DelayShape::RandomWalk, DelayShape::Sine] {
        let r = run_open_loop(
            Box::new(wmr(WmrParams::default(), [1.0, 0.0])),
            times.clone(),
            torques.clone(),
            DelaySchedule::new(16, 20, profile, 3, 11),
            DelaySchedule::new(10, 14, profile, 3, 12),
            steps,
        );
        let t = r.trajectory.as_ref().unwrap();
        let (cmd, applied, d2, d1) = (
            column(t, "tau1_cmd"),
            column(t, "tau1_applied"),
            column(t, "input_delay"),
            column(t, "state_delay"),
        );
        for k in 0..steps {
            let d = d2[k] as usize;
            assert!((10..=14).contains(&d) && (16..=20).contains(&(d1[k] as usize)));
            let expected = if k >= d { cmd[k - d] } else { 0.0 };
            // Bit-exact: a delay line copies values, it never computes them.
            assert_eq!(
                applied[k].to_bits(),
                expected.to_bits(),
                "{profile:?} at k = {k}"
            );
        }
    }
}
