//! A rigid wheel on the soil: the contact geometry and the normal and shear stresses integrated
//! over the contact arc (Wong–Reece), by Gauss–Legendre quadrature.

use super::*;

/// A rigid wheel on a soil: the geometry the stresses need.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The soil.
    pub soil: TerraSoil,
    /// r: wheel radius, m.
    pub radius_m: Real,
    /// b: wheel width, m.
    pub width_m: Real,
    /// r_s = r + λ_s h: the shearing radius, m (= r for a smooth wheel).
    pub shear_radius_m: Real,
    /// g, m/s² (the Reece form's ρ g).
    pub gravity_m_s2: Real,
}

/// The forces on one wheel at one slip.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelForces {
    /// θ1, rad.
    pub entry_angle_rad: Real,
    /// z = r (1 − cos θ1), m.
    pub sinkage_m: Real,
    /// W: vertical load carried, N.
    pub load_n: Real,
    /// DP: drawbar pull, N.
    pub drawbar_pull_n: Real,
    /// T: resisting torque, N·m.
    pub torque_nm: Real,
}

/// The wheel sinks through: at z = r the soil carries less than the load.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinksThrough {
    /// The slip at which it happened.
    pub slip: Real,
    /// The most the soil carries (at z = r), N.
    pub capacity_n: Real,
}

/// Nodes and weights of the 8-point Gauss–Legendre rule on [−1, 1], found once by Newton's
/// iteration on P_8 (no table copied in).
fn gauss_legendre_8() -> &'static [(Real, Real); 8] {
    static RULE: std::sync::OnceLock<[(Real, Real); 8]> = std::sync::OnceLock::new();
    RULE.get_or_init(|| {
        const N: usize = 8;
        let mut out = [(0.0, 0.0); N];
        for (i, slot) in out.iter_mut().enumerate() {
            // Chebyshev-like start, then Newton on P_N.
            let mut x = (std::f64::consts::PI * (i as Real + 0.75) / (N as Real + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=N {
                    let k = k as Real;
                    let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                    p0 = p1;
                    p1 = p2;
                }
                dp = N as Real * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            *slot = (x, 2.0 / ((1.0 - x * x) * dp * dp));
        }
        out
    })
}

/// Composite 8-point Gauss–Legendre quadrature of the three integrands `f` over [a, b] in
/// `panels` equal panels.
pub(super) fn integrate3(
    a: Real,
    b: Real,
    panels: usize,
    mut f: impl FnMut(Real) -> [Real; 3],
) -> [Real; 3] {
    let mut sum = [0.0; 3];
    if b <= a {
        return sum;
    }
    let h = (b - a) / panels as Real;
    for p in 0..panels {
        let mid = a + (p as Real + 0.5) * h;
        for &(x, w) in gauss_legendre_8() {
            let v = f(mid + 0.5 * h * x);
            for k in 0..3 {
                sum[k] += 0.5 * h * w * v[k];
            }
        }
    }
    sum
}

impl Contact {
    /// n = n0 + n1 |s|.
    pub fn exponent(&self, slip: Real) -> Real {
        self.soil.sinkage_exponent + self.soil.sinkage_exponent_slip * slip.abs()
    }

    /// The front normal stress σ at angle `theta` for entry angle `theta1`, Pa.
    pub fn front_normal_stress(&self, theta: Real, theta1: Real, slip: Real) -> Real {
        let zeta = (self.radius_m * (theta.cos() - theta1.cos())).max(0.0);
        let n = self.exponent(slip);
        let s = &self.soil;
        match s.pressure_form {
            PressureForm::Bekker => (s.k_c / self.width_m + s.k_phi) * zeta.powf(n),
            PressureForm::Reece => {
                (s.cohesion_pa * s.k_c_reece
                    + s.density_kg_m3 * self.gravity_m_s2 * self.width_m * s.k_phi_reece)
                    * (zeta / self.width_m).powf(n)
            }
        }
    }

    /// Janosi–Hanamoto shear stress for normal stress `sigma` and shear displacement `j`, Pa.
    pub fn shear_stress(&self, sigma: Real, j: Real) -> Real {
        let s = &self.soil;
        let strength = s.cohesion_pa + sigma * s.friction_angle_deg.to_radians().tan();
        strength * (1.0 - (-j.abs() / s.shear_modulus_m).exp()) * j.signum()
    }

    /// The maximum-stress angle θ_m and the exit angle θ2 for entry angle `theta1`, rad.
    pub fn angles(&self, theta1: Real, slip: Real) -> (Real, Real) {
        let theta2 = -(1.0 - self.soil.exit_ratio * (1.0 - theta1.cos()))
            .clamp(-1.0, 1.0)
            .acos();
        let ratio = (self.soil.max_stress_a0 + self.soil.max_stress_a1 * slip).clamp(0.0, 1.0);
        (theta2 + ratio * (theta1 - theta2), theta2)
    }

    /// W, DP and T of one wheel at entry angle `theta1` and slip `slip`, by composite
    /// Gauss–Legendre quadrature with `panels` panels on each side of θ_m.
    pub fn integrals(&self, theta1: Real, slip: Real, panels: usize) -> [Real; 3] {
        let (theta_m, theta2) = self.angles(theta1, slip);
        let r = self.radius_m;
        let rs = self.shear_radius_m;
        let integrand = |theta: Real, sigma: Real| {
            let j = rs * ((theta1 - theta) - (1.0 - slip) * (theta1.sin() - theta.sin()));
            let tau = self.shear_stress(sigma, j);
            let (sin, cos) = theta.sin_cos();
            [sigma * cos + tau * sin, tau * cos - sigma * sin, tau]
        };
        let front = integrate3(theta_m, theta1, panels, |theta| {
            integrand(theta, self.front_normal_stress(theta, theta1, slip))
        });
        let rear = integrate3(theta2, theta_m, panels, |theta| {
            let equivalent = theta1 - (theta - theta2) * (theta1 - theta_m) / (theta_m - theta2);
            integrand(theta, self.front_normal_stress(equivalent, theta1, slip))
        });
        let b = self.width_m;
        [
            r * b * (front[0] + rear[0]),
            r * b * (front[1] + rear[1]),
            rs * r * b * (front[2] + rear[2]),
        ]
    }

    /// The forces at slip `slip` under vertical load `load_n`: θ1 solved from W(θ1) = load
    /// to a relative 1e-10 (Illinois regula falsi, W increasing in θ1), with `panels`
    /// quadrature panels per side.
    pub fn solve(
        &self,
        load_n: Real,
        slip: Real,
        panels: usize,
    ) -> Result<WheelForces, SinksThrough> {
        let w_of = |theta1: Real| self.integrals(theta1, slip, panels)[0] - load_n;
        let (mut lo, mut hi) = (1e-9, std::f64::consts::FRAC_PI_2);
        let (mut f_lo, mut f_hi) = (w_of(lo), w_of(hi));
        if f_hi < 0.0 {
            return Err(SinksThrough {
                slip,
                capacity_n: f_hi + load_n,
            });
        }
        let tol = 1e-10 * load_n.abs().max(Real::MIN_POSITIVE);
        let mut theta1 = hi;
        let mut side = 0i8;
        for _ in 0..200 {
            theta1 = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
            if !(theta1 > lo && theta1 < hi) {
                theta1 = 0.5 * (lo + hi);
            }
            let f = w_of(theta1);
            if f.abs() <= tol || hi - lo < 1e-15 {
                break;
            }
            if f < 0.0 {
                lo = theta1;
                f_lo = f;
                if side == -1 {
                    f_hi *= 0.5;
                }
                side = -1;
            } else {
                hi = theta1;
                f_hi = f;
                if side == 1 {
                    f_lo *= 0.5;
                }
                side = 1;
            }
        }
        let [w, dp, t] = self.integrals(theta1, slip, panels);
        Ok(WheelForces {
            entry_angle_rad: theta1,
            sinkage_m: self.radius_m * (1.0 - theta1.cos()),
            load_n: w,
            drawbar_pull_n: dp,
            torque_nm: t,
        })
    }
}
