//! Tests of the terramechanics: the stresses' limits, the table against direct integration,
//! the presets.

use super::contact::integrate3;
use super::*;

/// The seed robot's wheel (0.09 m × 0.11 m, r_s = 0.095 m) at its 64.7 N on `preset`.
fn wheel(preset: SoilPreset) -> Contact {
    Contact {
        soil: preset.soil(),
        radius_m: 0.09,
        width_m: 0.11,
        shear_radius_m: 0.095,
        gravity_m_s2: 9.81,
    }
}

const LOAD: Real = 64.7;

#[test]
fn the_gauss_rule_is_exact_to_degree_15() {
    // An n-point Gauss–Legendre rule integrates polynomials of degree ≤ 2n − 1 exactly:
    // ∫_{−1}^{1} x^14 dx = 2/15, ∫ x^15 = 0; x^16 is not exact.
    let int = |p: i32| integrate3(-1.0, 1.0, 1, |x| [x.powi(p), 0.0, 0.0])[0];
    assert!((int(14) - 2.0 / 15.0).abs() < 1e-14);
    assert!(int(15).abs() < 1e-14);
    assert!((int(16) - 2.0 / 17.0).abs() > 1e-8);
}

#[test]
fn the_sinkage_meets_the_vertical_balance_to_1e_6_on_every_soil() {
    for p in SoilPreset::ALL {
        let c = wheel(p);
        for i in 0..=28 {
            let s = -0.5 + 0.05 * i as Real;
            for load in [0.5 * LOAD, LOAD] {
                let f = c.solve(load, s, DIRECT_PANELS).unwrap();
                let rel = (f.load_n - load).abs() / load;
                assert!(rel <= 1e-6, "{p:?} s = {s}: W = {} vs {load}", f.load_n);
                assert!(
                    f.sinkage_m > 0.0 && f.sinkage_m < c.radius_m,
                    "{p:?} s = {s}"
                );
            }
        }
    }
}

#[test]
fn the_tabulated_forces_are_within_half_a_percent_of_the_direct_integrals() {
    // Over s ∈ [−0.5, 0.9] at points between the nodes and over a tabulated load range
    // of 20 % in 9 loads (the node spacing of 2.5 % of W the plant uses, LOAD_SPACING),
    // at its ends and between nodes, every tabulated quantity is
    // within 0.5 % of the direct solve (512 Gauss points per side); a normalized force
    // within 1 % of W of zero (DP/W crosses zero near s ≈ 0.05) is held to 0.5 % of
    // 1 % of W instead, the same absolute accuracy as at |DP/W| = 0.01.
    for p in SoilPreset::ALL {
        let c = wheel(p);
        let table = ForceTable::build(&c, 0.8 * LOAD, LOAD, 9).unwrap();
        let mut worst: Real = 0.0;
        for i in 0..=117 {
            let s = -0.5 + 1.4 * i as Real / 117.0;
            for load in [0.8 * LOAD, 0.9 * LOAD, 0.93 * LOAD, 0.987 * LOAD, LOAD] {
                let d = c.solve(load, s, DIRECT_PANELS).unwrap();
                let t = table.read(s, load);
                let pairs = [
                    (t.sinkage_m / c.radius_m, d.sinkage_m / c.radius_m),
                    (t.drawbar_per_load, d.drawbar_pull_n / load),
                    (
                        t.torque_per_load_radius,
                        d.torque_nm / (load * c.shear_radius_m),
                    ),
                ];
                for (k, (got, want)) in pairs.into_iter().enumerate() {
                    let scale = want.abs().max(0.01);
                    let rel = (got - want).abs() / scale;
                    worst = worst.max(rel);
                    assert!(
                        rel <= 0.005,
                        "{p:?} s = {s:.4} W = {load:.2} quantity {k}: table {got} vs direct {want}"
                    );
                }
            }
        }
        eprintln!("{p:?}: worst table error {:.2e} (bound 5e-3)", worst);
    }
}

#[test]
fn drawbar_pull_grows_with_driving_slip_on_every_soil() {
    // Over the whole driving range s ∈ 0…0.9 on the Bekker soils. The Mars-like regolith
    // has slip-sinkage (n = 1.4 + 0.354 s): its sinkage triples from s = 0 to 0.9 and the
    // compaction it adds makes DP peak near s ≈ 0.62 (the drop Ding et al. 2010 report
    // for lugged wheels at high slip), so there the range is the fit's, 0…0.6.
    for p in SoilPreset::ALL {
        let c = wheel(p);
        let top = if c.soil.sinkage_exponent_slip > 0.0 {
            0.6
        } else {
            0.9
        };
        let curve = soil_curve(&c, LOAD, [0.0, top], 31).unwrap();
        for pair in curve.windows(2) {
            assert!(
                pair[1].drawbar_per_load > pair[0].drawbar_per_load,
                "{p:?}: DP/W {} at s = {} then {} at s = {}",
                pair[0].drawbar_per_load,
                pair[0].slip,
                pair[1].drawbar_per_load,
                pair[1].slip
            );
        }
        // A driving wheel pulls at high slip on every one of these soils.
        assert!(curve[30].drawbar_per_load > 0.0, "{p:?}");
    }
}

#[test]
fn a_freely_rolling_wheel_meets_rolling_resistance() {
    // At s = 0 the compaction of the soil ahead resists: DP < 0 and R_C = T/(W r_s) −
    // DP/W > 0 on every soil.
    for p in SoilPreset::ALL {
        let f = soil_curve(&wheel(p), LOAD, [0.0, 0.0], 1).unwrap()[0];
        assert!(
            f.drawbar_per_load < 0.0,
            "{p:?}: DP/W = {}",
            f.drawbar_per_load
        );
        assert!(
            f.resistance_coefficient > 0.0,
            "{p:?}: R_C(0) = {}",
            f.resistance_coefficient
        );
    }
}

#[test]
fn the_resistance_line_is_the_least_squares_line_of_the_solved_curve() {
    // The fit's line must leave residuals with zero mean and no correlation with s (the
    // normal equations of least squares), and its largest residual must be what it
    // reports. Printed: the fit of the seed's wheel on the Toyoura-like sand
    // (docs/model.md §8 lists these numbers against the seed's 0.084, 0.064).
    let c = wheel(SoilPreset::ToyouraSand);
    let (rc0, k_rc, worst) = fit_resistance_line(&c, LOAD, [0.0, 0.6], 61, DIRECT_PANELS).unwrap();
    eprintln!("toyoura fit: R_C0 = {rc0:.4}, k_RC = {k_rc:.4}, largest residual {worst:.4}");
    let curve = soil_curve(&c, LOAD, [0.0, 0.6], 61).unwrap();
    let res: Vec<(Real, Real)> = curve
        .iter()
        .map(|p| (p.slip, p.resistance_coefficient - rc0 - k_rc * p.slip))
        .collect();
    let mean = res.iter().map(|r| r.1).sum::<Real>() / 61.0;
    let corr = res.iter().map(|r| r.0 * r.1).sum::<Real>() / 61.0;
    assert!(mean.abs() < 1e-12 && corr.abs() < 1e-12, "{mean} {corr}");
    let largest = res.iter().map(|r| r.1.abs()).fold(0.0, Real::max);
    assert!((largest - worst).abs() < 1e-12);
    for p in SoilPreset::ALL {
        let (r0, k, w) =
            fit_resistance_line(&wheel(p), LOAD, [0.0, 0.6], 61, DIRECT_PANELS).unwrap();
        eprintln!("{p:?}: R_C0 = {r0:.4}, k_RC = {k:.4}, largest residual {w:.4}");
    }
}

#[test]
fn a_soil_too_soft_for_the_load_says_the_wheel_sinks_through() {
    let mut c = wheel(SoilPreset::ToyouraSand);
    c.soil.k_c = 1.0;
    c.soil.k_phi = 1.0;
    let e = c.solve(LOAD, 0.1, 8).unwrap_err();
    assert!(e.capacity_n < LOAD);
    assert!(ForceTable::build(&c, LOAD, LOAD, 1).is_err());
}
