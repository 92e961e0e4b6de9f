//! Tests of the WMR plant: the parameter table's scale checks and the lug ripple's spectrum.

use super::*;
use approx::assert_relative_eq;

fn wmr() -> Wmr {
    Wmr {
        params: WmrParams::default(),
        dt_s: 0.001,
        discretization: Discretization::Euler,
        initial_state: [0.0, 0.0],
    }
}

fn step(plant: &Wmr, k: usize, xi: [Real; 2], tau: [Real; 2]) -> [Real; 2] {
    let mut next = [0.0; 2];
    let mut aux = [0.0; 2];
    let mut sig = [0.0; 3];
    plant.step(
        &PlantInput {
            step: k,
            state: &xi,
            delayed_state: &xi,
            applied_input: &tau,
        },
        &mut aux,
        &mut next,
        &mut sig,
    );
    next
}

#[test]
fn resistance_matches_the_scale_check_of_the_parameter_table() {
    // docs/model.md: on flat ground at 1.2 m/s each side resists with about 1.1 N·m:
    // r_s F_N (R_C0 + k_RC s) = 0.095 · 129.49 · 0.0904 = 1.112 N·m (ripple ±0.12 N·m).
    let p = WmrParams::default();
    let t = p.resistance_torque(0.0, [1.2, 0.0], 0.0, [0.0; 2], false);
    assert_relative_eq!(
        t[0],
        0.095 * 26.4 * 9.81 / 2.0 * 0.0904,
        max_relative = 1e-9
    );
    assert_relative_eq!(t[0], t[1], max_relative = 1e-12);
}

/// The Fourier coefficients (cos, sin) of order `n` of side `side`'s resistance torque over
/// one lug period, the lug phase sampled at `m` equidistant points, at v = 1.2 m/s, ω = 0.
fn lug_fourier(p: &WmrParams, side: usize, n: usize, m: usize) -> (Real, Real) {
    let lugs = Real::from(p.soil.lug_count);
    let (mut c, mut s) = (0.0, 0.0);
    for j in 0..m {
        let phase = 2.0 * std::f64::consts::PI * j as Real / (lugs * m as Real);
        let t = p.resistance_torque(0.0, [1.2, 0.0], 0.0, [phase; 2], true)[side];
        let arg = n as Real * lugs * phase;
        c += t * arg.cos();
        s += t * arg.sin();
    }
    (2.0 * c / m as Real, 2.0 * s / m as Real)
}

#[test]
fn lug_harmonics_put_their_stated_amplitudes_on_n_times_the_lug_frequency() {
    // T_De,i = r_s F_N [R_C + A_RC Σ a_n cos(n N (ϑ − ξ0,i))] sgn(v_i), a_1 = 1: over one
    // lug period its Fourier coefficients of order n are r_s F_N A_RC a_n (cos, sin)(n N ξ0,i)
    // (tanh(1.2 / 0.01) is 1 in double precision). 64 samples resolve orders < 32 exactly
    // (discrete orthogonality), so the only error is rounding: 64 terms of ≈ 1.2 N·m at
    // ε = 2.2e-16 sum to < 1e-13; 1e-12 N·m is 1e-10 of the 0.12 N·m first harmonic.
    let mut p = WmrParams::default();
    p.soil.lug_harmonics = vec![0.3, -0.2];
    let amplitude = p.shear_radius_m() * p.mass_kg * p.gravity_m_s2 / 2.0 * p.soil.lug_ripple;
    let lugs = Real::from(p.soil.lug_count);
    for side in 0..2 {
        let offset = p.soil.lug_phase_offset_rad[side];
        for (n, a) in [(1, 1.0), (2, 0.3), (3, -0.2), (4, 0.0), (5, 0.0)] {
            let (c, s) = lug_fourier(&p, side, n, 64);
            let arg = n as Real * lugs * offset;
            let (wc, ws) = (amplitude * a * arg.cos(), amplitude * a * arg.sin());
            assert!(
                (c - wc).abs() < 1e-12 && (s - ws).abs() < 1e-12,
                "side {side}, order {n}: ({c:e}, {s:e}), want ({wc:e}, {ws:e})"
            );
        }
    }
}

#[test]
fn without_lug_harmonics_the_ripple_is_the_papers_cosine_bit_for_bit() {
    // The default (and an explicit list of zeros) must give exactly the coefficient the
    // plant had before harmonics existed: R_C0 + k_RC s + A_RC cos(N (ϑ − ξ0)).
    let before = |soil: &Soil, side: usize, phase: Real| {
        soil.rc0
            + soil.k_rc * soil.slip
            + soil.lug_ripple
                * (Real::from(soil.lug_count) * (phase - soil.lug_phase_offset_rad[side])).cos()
    };
    let default = Soil::default();
    assert!(default.lug_harmonics.is_empty());
    let zeros = Soil {
        lug_harmonics: vec![0.0, 0.0],
        ..Soil::default()
    };
    for k in 0..5000 {
        let phase = 0.00137 * k as Real - 1.0;
        for side in 0..2 {
            let want = before(&default, side, phase).to_bits();
            assert_eq!(default.coefficient(0.0, side, phase).to_bits(), want);
            assert_eq!(zeros.coefficient(0.0, side, phase).to_bits(), want);
        }
    }
}

#[test]
fn inverse_dynamics_inverts_the_nominal_step() {
    // With ripple off and flat ground, the Euler step with the torque from the nominal
    // inverse dynamics must produce exactly the requested acceleration (up to rounding).
    let mut plant = wmr();
    plant.params.soil.lug_ripple = 0.0;
    let xi = [0.8, 0.3];
    let accel = [0.5, -0.2];
    let tau = plant.params.nominal_inverse_dynamics(xi, accel);
    let next = step(&plant, 7, xi, tau);
    assert_relative_eq!((next[0] - xi[0]) / plant.dt_s, accel[0], epsilon = 1e-9);
    assert_relative_eq!((next[1] - xi[1]) / plant.dt_s, accel[1], epsilon = 1e-9);
}

#[test]
fn literal_73_applies_the_identity_to_the_delayed_state() {
    let mut plant = wmr();
    plant.discretization = Discretization::Literal73;
    let xi = [1.0, 0.5];
    let xi_del = [0.4, 0.2];
    let mut next = [0.0; 2];
    plant.step(
        &PlantInput {
            step: 0,
            state: &xi,
            delayed_state: &xi_del,
            applied_input: &[0.0, 0.0],
        },
        &mut [0.0; 2],
        &mut next,
        &mut [0.0; 3],
    );
    // The increment is O(T); the base must be the delayed state.
    assert!((next[0] - xi_del[0]).abs() < 0.05 && (next[1] - xi_del[1]).abs() < 0.05);
}
