//! The servo's design from the nominal model: the model knowledge it uses, the linearized error
//! model, the delay-compensated (finite-spectrum) reduced model, the LQ weights derived from the
//! delay estimate by a rule, and the LQI (Riccati) design that starts the critic and the actor.
//!
//! ```text
//! error model      e(k+1) = A e(k) + G u(k − D) + ε(k),    σ(k+1) = σ(k) + T e(k)
//! reduced state    s(k) = [ê(k+D|k); σ̂(k+D|k)]              (D = T̂2)
//! reduced model    s(k+1) = Ā s(k) + B̄ u(k) + Ē ε(k+1),   Ā = [[A, 0], [T I, I]],  B̄ = [G; 0]
//! cost             Σ sᵀ Q̄ s + uᵀ R u,   Q̄ = diag(q_e,v, q_e,ω, q_σ,v, q_σ,ω),  R = r I
//! weights (rule)   ω_n,c = min(ω_max,c, κ / (T̂2 T)),  q_σ,c = r_c ω_n⁴ / b_c²,
//!                  q_e,c = r_c (4ζ² − 2) ω_n² / b_c²
//! ```
//!
//! `b_c` is the acceleration of channel c per unit of its modal torque (common mode [1, 1] for
//! v, differential [−1, 1] for ω) and `r_c = 2 r` its cost; the formulas place the poles of the
//! continuous double integrator `σ̇ = e, ė = b_c u` at natural frequency ω_n and damping ζ
//! (the LQR of that system has `s² + √(b²q_e/r + 2ω_n²) s + ω_n²` with `ω_n² = b √(q_σ/r)`).

use crate::Real;
use crate::lq;
use crate::plant::wmr::WmrParams;
use nalgebra::DMatrix;

/// What the servo knows of the plant besides the input gain g.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Knowledge {
    /// The nominal model: the drift f of the paper table on flat ground with the nominal soil
    /// and no lug ripple (eq. 70–72), and g. Used by the feedforward, the identifier's
    /// prediction and the linearization.
    Nominal,
    /// Only the input gain g = T M⁻¹ B: no drift model (f̂ = 0, A = I); the identifier must
    /// learn everything else.
    GOnly,
}

/// The model the servo knows (the nominal WMR, or g alone), sampled at T.
#[derive(Debug, Clone)]
pub struct NominalWmr {
    /// The nominal parameters (the paper table unless a model-error study says otherwise).
    pub params: WmrParams,
    /// T, s.
    pub dt_s: Real,
    /// What of it the servo uses.
    pub knowledge: Knowledge,
    /// g = T M⁻¹ B, row-major.
    pub g: [[Real; 2]; 2],
    /// g⁻¹.
    pub g_inv: [[Real; 2]; 2],
}

impl NominalWmr {
    /// The model of `params` sampled at `dt_s`.
    pub fn new(params: WmrParams, dt_s: Real, knowledge: Knowledge) -> Self {
        let g = params.input_gain(dt_s);
        let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
        let g_inv = [
            [g[1][1] / det, -g[0][1] / det],
            [-g[1][0] / det, g[0][0] / det],
        ];
        NominalWmr {
            params,
            dt_s,
            knowledge,
            g,
            g_inv,
        }
    }

    /// The nominal drift acceleration f̂(ξ, ξ(k − T̂1)) = Υ(ω) ξ_del + Ω (no input): flat
    /// ground, the nominal soil without the lug term, viscous losses; zero under `g-only`.
    /// The same arithmetic as the plant's eq. (71)–(72) (tested against it).
    pub fn drift(&self, xi: [Real; 2], xi_del: [Real; 2]) -> [Real; 2] {
        if self.knowledge == Knowledge::GOnly {
            return [0.0; 2];
        }
        let p = &self.params;
        let m0 = p.mass_kg * p.body_pitch_deg.to_radians().cos();
        let t_de = p.resistance_torque(0.0, xi, 0.0, [0.0; 2], false);
        let b_tde = p.input_force(t_de);
        let upsilon = -p.mass_kg * p.com_offset_m * xi[1] * xi_del[1] / m0;
        [
            upsilon - (b_tde[0] + p.viscous_v_n_s_m * xi[0]) / m0,
            -(b_tde[1] + p.viscous_omega_n_m_s * xi[1]) / p.inertia_kg_m2,
        ]
    }

    /// g x.
    pub fn g_times(&self, x: [Real; 2]) -> [Real; 2] {
        mat2_vec(&self.g, x)
    }

    /// g⁻¹ x.
    pub fn g_inv_times(&self, x: [Real; 2]) -> [Real; 2] {
        mat2_vec(&self.g_inv, x)
    }

    /// A = I + T ∂f̂/∂ξ at `xi` (the delayed state set equal to the current one: the Jacobian
    /// of the steady operating point), by central differences.
    pub fn linearize(&self, xi: [Real; 2]) -> [[Real; 2]; 2] {
        let mut a = [[1.0, 0.0], [0.0, 1.0]];
        if self.knowledge == Knowledge::GOnly {
            return a;
        }
        let h = 1e-6;
        for j in 0..2 {
            let (mut plus, mut minus) = (xi, xi);
            plus[j] += h;
            minus[j] -= h;
            let (fp, fm) = (self.drift(plus, plus), self.drift(minus, minus));
            for i in 0..2 {
                a[i][j] += self.dt_s * (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        a
    }

    /// Acceleration of channel c (v, ω) per unit of its modal torque: common mode [1, 1] for v,
    /// differential [−1, 1] for ω.
    pub fn modal_gains(&self) -> [Real; 2] {
        let p = &self.params;
        [
            p.input_accel([1.0, 1.0])[0].abs(),
            p.input_accel([-1.0, 1.0])[1].abs(),
        ]
    }
}

/// 2 × 2 matrix times vector.
pub fn mat2_vec(m: &[[Real; 2]; 2], x: [Real; 2]) -> [Real; 2] {
    [
        m[0][0] * x[0] + m[0][1] * x[1],
        m[1][0] * x[0] + m[1][1] * x[1],
    ]
}

/// The LQ weights of the reduced model, derived by the bandwidth rule.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoWeights {
    /// Natural frequency per channel [v, ω], rad/s.
    pub omega_n: [Real; 2],
    /// q_e per channel.
    pub q_e: [Real; 2],
    /// q_σ per channel.
    pub q_sigma: [Real; 2],
    /// r per wheel torque.
    pub r: Real,
}

/// The bandwidth rule's settings (docs/servo.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bandwidth {
    /// κ of ω_n = κ / (T̂2 T).
    pub kappa: Real,
    /// Whether ω_n follows the delay estimate (false: ω_n = ω_max).
    pub from_delay: bool,
    /// ω_max per channel, rad/s.
    pub omega_max: [Real; 2],
    /// ζ of the designed poles.
    pub damping: Real,
}

/// The bandwidth rule: `ω_n,c = min(ω_max,c, κ / (T̂2 T))` (no cap from the delay when T̂2 = 0
/// or the rule is off), then the weights that place the double integrator's poles at ω_n
/// with damping ζ, eq. (S5).
pub fn weights_by_rule(
    model: &NominalWmr,
    input_delay_estimate: usize,
    bandwidth: Bandwidth,
    r: Real,
) -> ServoWeights {
    let b = model.modal_gains();
    let mut w = ServoWeights {
        omega_n: [0.0; 2],
        q_e: [0.0; 2],
        q_sigma: [0.0; 2],
        r,
    };
    let damping = bandwidth.damping;
    for c in 0..2 {
        let by_delay = if input_delay_estimate > 0 && bandwidth.from_delay {
            bandwidth.kappa / (input_delay_estimate as Real * model.dt_s)
        } else {
            Real::INFINITY
        };
        let wn = bandwidth.omega_max[c].min(by_delay);
        let rc = 2.0 * r;
        w.omega_n[c] = wn;
        w.q_sigma[c] = rc * wn.powi(4) / (b[c] * b[c]);
        w.q_e[c] = (rc * (4.0 * damping * damping - 2.0) * wn * wn / (b[c] * b[c])).max(0.0);
    }
    w
}

/// The reduced (delay-free) model and its LQI design.
#[derive(Debug, Clone)]
pub struct ServoDesign {
    /// A of the error model (2 × 2).
    pub a: [[Real; 2]; 2],
    /// Ā (4 × 4, row-major), the reduced model's state matrix.
    pub a_bar: [[Real; 4]; 4],
    /// B̄ (4 × 2).
    pub b_bar: [[Real; 2]; 4],
    /// Q̄ diagonal.
    pub q_bar: [Real; 4],
    /// r (R = r I).
    pub r: Real,
    /// The Riccati value matrix P of the reduced model (J = sᵀ P s).
    pub p: [[Real; 4]; 4],
    /// The LQR gain K (u = −K s), 2 × 4.
    pub k: [[Real; 4]; 2],
    /// The weights and the rule's natural frequencies.
    pub weights: ServoWeights,
    /// Spectral radius of Ā − B̄K.
    pub closed_loop_radius: Real,
}

fn to_dm<const R: usize, const C: usize>(m: &[[Real; C]; R]) -> DMatrix<Real> {
    DMatrix::from_fn(R, C, |i, j| m[i][j])
}

/// Solves the LQI design of the reduced model: `Ā = [[A, 0], [T I, I]]`, `B̄ = [G; 0]`,
/// `Q̄ = diag(q_e, q_σ)`, `R = r I`. With `integral = false` the σ rows are dropped (q_σ = 0,
/// K has zeros on σ).
pub fn lqi_design(
    a: [[Real; 2]; 2],
    g: [[Real; 2]; 2],
    dt_s: Real,
    weights: ServoWeights,
    integral: bool,
) -> Result<ServoDesign, String> {
    let mut a_bar = [[0.0; 4]; 4];
    let mut b_bar = [[0.0; 2]; 4];
    for i in 0..2 {
        for j in 0..2 {
            a_bar[i][j] = a[i][j];
            b_bar[i][j] = g[i][j];
        }
        a_bar[2 + i][i] = dt_s;
        a_bar[2 + i][2 + i] = 1.0;
    }
    let q_bar = [
        weights.q_e[0],
        weights.q_e[1],
        if integral { weights.q_sigma[0] } else { 0.0 },
        if integral { weights.q_sigma[1] } else { 0.0 },
    ];
    let nx = if integral { 4 } else { 2 };
    let am = to_dm(&a_bar).view((0, 0), (nx, nx)).into_owned();
    let bm = to_dm(&b_bar).view((0, 0), (nx, 2)).into_owned();
    let qm = DMatrix::from_fn(nx, nx, |i, j| if i == j { q_bar[i] } else { 0.0 });
    let rm = DMatrix::identity(2, 2) * weights.r;
    let sol = lq::dare(&am, &bm, &qm, &rm).map_err(|e| format!("the LQI Riccati equation: {e}"))?;
    let mut p = [[0.0; 4]; 4];
    let mut k = [[0.0; 4]; 2];
    for i in 0..nx {
        for j in 0..nx {
            p[i][j] = sol.p[(i, j)];
        }
        for c in 0..2 {
            k[c][i] = sol.k[(c, i)];
        }
    }
    let cl = to_dm(&a_bar) - to_dm(&b_bar) * to_dm(&k);
    let closed_loop_radius = if integral {
        lq::spectral_radius(&cl)
    } else {
        lq::spectral_radius(&cl.view((0, 0), (2, 2)).into_owned())
    };
    Ok(ServoDesign {
        a,
        a_bar,
        b_bar,
        q_bar,
        r: weights.r,
        p,
        k,
        weights,
        closed_loop_radius,
    })
}

/// Coefficients of the characteristic polynomial det(zI − M) of a 4 × 4 matrix, lowest degree
/// first (c[4] = 1), by Faddeev–LeVerrier.
pub fn char_poly4(m: &[[Real; 4]; 4]) -> [Real; 5] {
    let mut c = [0.0; 5];
    c[4] = 1.0;
    let mut mk = *m; // M_1 = M
    for step in 1..=4usize {
        let tr: Real = (0..4).map(|i| mk[i][i]).sum();
        let ck = -tr / step as Real;
        c[4 - step] = ck;
        if step == 4 {
            break;
        }
        // M_{k+1} = M (M_k + c_k I)
        let mut shifted = mk;
        for i in 0..4 {
            shifted[i][i] += ck;
        }
        let mut next = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                next[i][j] = (0..4).map(|l| m[i][l] * shifted[l][j]).sum();
            }
        }
        mk = next;
    }
    c
}

/// Whether every root of the real polynomial `c` (lowest degree first, degree ≤ 4) lies
/// strictly inside the unit circle (Schur–Cohn–Jury reduction).
pub fn schur_stable(c: &[Real; 5]) -> bool {
    let mut a = *c;
    let mut n = 4;
    while n > 0 {
        let (an, a0) = (a[n], a[0]);
        if a0.abs() >= an.abs() || !an.is_finite() {
            return false;
        }
        let mut q = [0.0; 5];
        for i in 0..n {
            q[i] = an * a[i + 1] - a0 * a[n - 1 - i];
        }
        a = q;
        n -= 1;
    }
    true
}

/// The spectral radius of Ā − B̄K from the library's eigenvalues (the reference of
/// [`closed_loop_stable`]).
pub fn closed_loop_radius(
    a_bar: &[[Real; 4]; 4],
    b_bar: &[[Real; 2]; 4],
    k: &[[Real; 4]; 2],
) -> Real {
    let cl = nalgebra::Matrix4::from_fn(|i, j| {
        a_bar[i][j] - (b_bar[i][0] * k[0][j] + b_bar[i][1] * k[1][j])
    });
    if !cl.iter().all(|x| x.is_finite()) {
        return Real::INFINITY;
    }
    cl.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, Real::max)
}

/// Whether Ā − B̄K is Schur stable.
pub fn closed_loop_stable(
    a_bar: &[[Real; 4]; 4],
    b_bar: &[[Real; 2]; 4],
    k: &[[Real; 4]; 2],
) -> bool {
    let mut cl = *a_bar;
    for i in 0..4 {
        for j in 0..4 {
            cl[i][j] -= b_bar[i][0] * k[0][j] + b_bar[i][1] * k[1][j];
        }
    }
    schur_stable(&char_poly4(&cl))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drift_is_the_plants_nominal_acceleration() {
        let p = WmrParams::default();
        let m = NominalWmr::new(p.clone(), 0.001, Knowledge::Nominal);
        for xi in [[1.2, 0.3], [0.4, -1.0], [1.5, 0.0]] {
            let f = m.drift(xi, xi);
            let want = p.nominal_accel(xi, [0.0; 2]);
            for i in 0..2 {
                assert!((f[i] - want[i]).abs() < 1e-12, "{f:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn schur_test_agrees_with_known_roots() {
        // (z − 0.5)(z + 0.9)(z − 0.2)(z + 0.99): stable; replace 0.99 by 1.01: not.
        let poly = |r: [Real; 4]| {
            let mut c = [1.0, 0.0, 0.0, 0.0, 0.0];
            for (deg, root) in r.into_iter().enumerate() {
                let mut next = [0.0; 5];
                for i in 0..=deg {
                    next[i + 1] += c[i];
                    next[i] -= root * c[i];
                }
                c = next;
            }
            c
        };
        assert!(schur_stable(&poly([0.5, -0.9, 0.2, -0.99])));
        assert!(!schur_stable(&poly([0.5, -0.9, 0.2, -1.01])));
        assert!(!schur_stable(&poly([0.5, 1.0001, 0.2, 0.1])));
        let m = [
            [0.5, 1.0, 0.0, 0.0],
            [0.0, -0.9, 2.0, 0.0],
            [0.0, 0.0, 0.2, 3.0],
            [0.0, 0.0, 0.0, -0.99],
        ];
        let c = char_poly4(&m);
        let want = poly([0.5, -0.9, 0.2, -0.99]);
        for i in 0..5 {
            assert!((c[i] - want[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_lqi_design_places_the_poles_near_the_rule() {
        let m = NominalWmr::new(WmrParams::default(), 0.001, Knowledge::Nominal);
        let bandwidth = Bandwidth {
            kappa: 1.7,
            from_delay: true,
            omega_max: [1e9, 1e9],
            damping: 1.0,
        };
        let w = weights_by_rule(&m, 12, bandwidth, 0.002);
        let a = m.linearize([1.2, 0.0]);
        let d = lqi_design(a, m.g, 0.001, w.clone(), true).unwrap();
        assert!(closed_loop_stable(&d.a_bar, &d.b_bar, &d.k));
        // ζ = 1 double poles at e^{−ω_n T}: the radius is close to it.
        let want = (-w.omega_n[0] * 0.001).exp();
        assert!(
            (d.closed_loop_radius - want).abs() < 0.02,
            "{} vs {want}",
            d.closed_loop_radius
        );
    }
}
