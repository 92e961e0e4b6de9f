//! Wong–Reece wheel–soil contact: the normal and shear stress under a rigid driven wheel, the
//! forces they integrate to, the sinkage that carries the load, and a table of those forces
//! that the [`super::wmr_terra`] plant reads in its step.
//!
//! Angles θ are measured from the vertical under the axle, positive towards the front; the
//! wheel touches the soil on [θ2, θ1] (entry angle θ1, exit angle θ2 ≤ 0). Per wheel of radius
//! r, width b and shearing radius r_s = r + λ_s h (lug height h), with the slip s:
//!
//! ```text
//! θ1 = arccos(1 − z/r)                         z: sinkage
//! θ2 = −arccos(1 − λ z/r)                      λ: exit ratio (0: the soil does not rebound)
//! θ_m = (a0 + a1 s) θ1                         maximum-stress angle (Wong & Reece 1967)
//! σ(θ) = (k_c/b + k_φ) [r (cos θ − cos θ1)]^n                    θ_m ≤ θ ≤ θ1 (Bekker form)
//! σ(θ) = (c k_c' + ρ g b k_φ') [r (cos θ − cos θ1) / b]^n          (Reece form)
//! σ(θ) = σ_front(θ1 − (θ − θ2)(θ1 − θ_m)/(θ_m − θ2))              θ2 ≤ θ < θ_m (rear)
//! n = n0 + n1 |s|                               slip-sinkage (Ding et al. 2010; n1 = 0: none)
//! j(θ) = r_s [(θ1 − θ) − (1 − s)(sin θ1 − sin θ)]                shear displacement
//! τ(θ) = (c + σ tan φ)(1 − e^{−|j|/K}) sgn j                      Janosi–Hanamoto
//! W  = r b ∫ (σ cos θ + τ sin θ) dθ             vertical load carried
//! DP = r b ∫ (τ cos θ − σ sin θ) dθ             drawbar pull
//! T  = r_s r b ∫ τ dθ                           resisting torque (the shear acts at r_s)
//! ```
//!
//! The sinkage z solves W(z, s) = load ([`Contact::solve`]); a soil whose W at z = r stays
//! below the load cannot carry the wheel (it sinks through). The integrals are Gauss–Legendre
//! quadratures over each side of θ_m ([`Contact::integrals`]); [`ForceTable`] tabulates the
//! solved forces once over slip and load so that a plant step reads them by interpolation.

use crate::Real;
use crate::config::{finite, non_negative, positive};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// How the normal stress grows with the sinkage below the rim.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureForm {
    /// Bekker: σ = (k_c/b + k_φ) ζ^n, k_c in N/m^(n+1), k_φ in N/m^(n+2).
    #[default]
    Bekker,
    /// Reece: σ = (c k_c' + ρ g b k_φ') (ζ/b)^n with dimensionless k_c', k_φ'.
    Reece,
}

/// A soil's terramechanics parameters (`[plant.soil]` of a `wmr-terra` plant). SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerraSoil {
    /// The pressure–sinkage form: `bekker` or `reece`.
    pub pressure_form: PressureForm,
    /// n0: sinkage exponent at zero slip, dimensionless (> 0).
    pub sinkage_exponent: Real,
    /// n1: growth of the sinkage exponent with |s| (slip-sinkage), dimensionless (≥ 0).
    pub sinkage_exponent_slip: Real,
    /// k_c: cohesive modulus, N/m^(n+1) (Bekker form).
    pub k_c: Real,
    /// k_φ: frictional modulus, N/m^(n+2) (Bekker form).
    pub k_phi: Real,
    /// k_c': cohesive modulus, dimensionless (Reece form).
    pub k_c_reece: Real,
    /// k_φ': frictional modulus, dimensionless (Reece form).
    pub k_phi_reece: Real,
    /// ρ: bulk density, kg/m³ (Reece form).
    pub density_kg_m3: Real,
    /// c: cohesion, Pa.
    pub cohesion_pa: Real,
    /// φ: internal friction angle, degrees (0 ≤ φ < 90).
    pub friction_angle_deg: Real,
    /// K: shear deformation modulus, m (> 0).
    pub shear_modulus_m: Real,
    /// a0 in θ_m = (a0 + a1 s) θ1, dimensionless.
    pub max_stress_a0: Real,
    /// a1 in θ_m = (a0 + a1 s) θ1, dimensionless.
    pub max_stress_a1: Real,
    /// λ: exit ratio, the rebound depth over the sinkage, dimensionless in [0, 1).
    pub exit_ratio: Real,
}

impl Default for TerraSoil {
    fn default() -> Self {
        SoilPreset::ToyouraSand.soil()
    }
}

/// The built-in soils, each with where its numbers come from (docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SoilPreset {
    /// Toyoura-like sand as used in Ishigami's single-wheel work.
    ToyouraSand,
    /// Lunar soil (Bekker / Wong's lunar regolith simulant values).
    Lunar,
    /// A dry sand of a planetary-rover test bed (Li & Wang 2014, Table 2).
    DrySand,
    /// A Mars-like regolith in the Reece form, with slip-sinkage.
    MarsRegolith,
}

impl SoilPreset {
    /// Every preset.
    pub const ALL: [SoilPreset; 4] = [
        SoilPreset::ToyouraSand,
        SoilPreset::Lunar,
        SoilPreset::DrySand,
        SoilPreset::MarsRegolith,
    ];

    /// Its name in a scenario (`preset = "…"`) and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SoilPreset::ToyouraSand => "toyoura-sand",
            SoilPreset::Lunar => "lunar",
            SoilPreset::DrySand => "dry-sand",
            SoilPreset::MarsRegolith => "mars-regolith",
        }
    }

    /// The preset called `name`.
    pub fn find(name: &str) -> Option<SoilPreset> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The names of every preset, comma separated (for error messages).
    pub fn names() -> String {
        Self::ALL.map(|p| p.name()).join(", ")
    }

    /// The parameters.
    pub fn soil(self) -> TerraSoil {
        let bekker = |n: Real, k_c: Real, k_phi: Real, c: Real, phi: Real, k: Real| TerraSoil {
            pressure_form: PressureForm::Bekker,
            sinkage_exponent: n,
            sinkage_exponent_slip: 0.0,
            k_c,
            k_phi,
            k_c_reece: 0.0,
            k_phi_reece: 0.0,
            density_kg_m3: 0.0,
            cohesion_pa: c,
            friction_angle_deg: phi,
            shear_modulus_m: k,
            max_stress_a0: 0.40,
            max_stress_a1: 0.15,
            exit_ratio: 0.0,
        };
        match self {
            SoilPreset::ToyouraSand => bekker(1.0, 1.37e3, 8.14e5, 800.0, 37.2, 0.036),
            SoilPreset::Lunar => bekker(1.0, 1.4e3, 8.2e5, 170.0, 35.0, 0.0178),
            SoilPreset::DrySand => bekker(1.10, 0.99e3, 1.528e6, 1040.0, 28.0, 0.0254),
            SoilPreset::MarsRegolith => TerraSoil {
                pressure_form: PressureForm::Reece,
                sinkage_exponent: 1.4,
                sinkage_exponent_slip: 0.354,
                k_c: 0.0,
                k_phi: 0.0,
                k_c_reece: 212.2,
                k_phi_reece: 677.5,
                density_kg_m3: 1550.0,
                cohesion_pa: 600.0,
                friction_angle_deg: 35.0,
                shear_modulus_m: 0.0146,
                max_stress_a0: 0.365,
                max_stress_a1: 0.503,
                exit_ratio: 0.07,
            },
        }
    }
}

/// Reads a soil table: an optional `preset = "NAME"` gives the starting values, every other
/// key overrides one of them (`prefix`: the table's dotted key, for errors).
pub fn read_soil(value: toml::Value, prefix: &str) -> Result<TerraSoil, ConfigError> {
    let toml::Value::Table(mut t) = value else {
        return Err(ConfigError::parse(prefix, "expected a table"));
    };
    let base = match t.remove("preset") {
        None => TerraSoil::default(),
        Some(toml::Value::String(name)) => SoilPreset::find(&name)
            .ok_or_else(|| {
                ConfigError::invalid(format!("{prefix}.preset"), &name, SoilPreset::names())
            })?
            .soil(),
        Some(other) => {
            return Err(ConfigError::invalid(
                format!("{prefix}.preset"),
                other,
                format!("a soil name: {}", SoilPreset::names()),
            ));
        }
    };
    let mut full = match toml::Value::try_from(&base) {
        Ok(toml::Value::Table(full)) => full,
        _ => unreachable!("a soil serializes to a table"),
    };
    full.extend(t);
    crate::config::from_value(toml::Value::Table(full), prefix)
}

impl TerraSoil {
    /// Checks every parameter (`prefix`: the soil's dotted key, e.g. `plant.soil`).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        positive(&key("sinkage_exponent"), self.sinkage_exponent)?;
        non_negative(&key("sinkage_exponent_slip"), self.sinkage_exponent_slip)?;
        match self.pressure_form {
            PressureForm::Bekker => {
                non_negative(&key("k_c"), self.k_c)?;
                non_negative(&key("k_phi"), self.k_phi)?;
                if self.k_c + self.k_phi <= 0.0 {
                    return Err(ConfigError::invalid(
                        key("k_phi"),
                        self.k_phi,
                        "k_c + k_φ > 0 (a soil with no stiffness carries nothing)",
                    ));
                }
            }
            PressureForm::Reece => {
                non_negative(&key("k_c_reece"), self.k_c_reece)?;
                non_negative(&key("k_phi_reece"), self.k_phi_reece)?;
                positive(&key("density_kg_m3"), self.density_kg_m3)?;
            }
        }
        non_negative(&key("cohesion_pa"), self.cohesion_pa)?;
        finite(&key("friction_angle_deg"), self.friction_angle_deg)?;
        if !(0.0..90.0).contains(&self.friction_angle_deg) {
            return Err(ConfigError::invalid(
                key("friction_angle_deg"),
                self.friction_angle_deg,
                "0 ≤ φ < 90 degrees",
            ));
        }
        positive(&key("shear_modulus_m"), self.shear_modulus_m)?;
        finite(&key("max_stress_a0"), self.max_stress_a0)?;
        finite(&key("max_stress_a1"), self.max_stress_a1)?;
        if !(0.0..=1.0).contains(&self.max_stress_a0) {
            return Err(ConfigError::invalid(
                key("max_stress_a0"),
                self.max_stress_a0,
                "0 ≤ a0 ≤ 1 (θ_m inside the contact)",
            ));
        }
        non_negative(&key("exit_ratio"), self.exit_ratio)?;
        if self.exit_ratio >= 1.0 {
            return Err(ConfigError::invalid(
                key("exit_ratio"),
                self.exit_ratio,
                "0 ≤ λ < 1",
            ));
        }
        Ok(())
    }
}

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
fn integrate3(a: Real, b: Real, panels: usize, mut f: impl FnMut(Real) -> [Real; 3]) -> [Real; 3] {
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

/// Quadrature panels per side of θ_m for the table's nodes (8 Gauss points each).
pub const TABLE_PANELS: usize = 16;

/// The slip range the table covers; slip is clipped to it.
pub const SLIP_RANGE: [Real; 2] = [-1.0, 1.0];

/// Slip nodes of the table (uniform over [`SLIP_RANGE`]).
pub const SLIP_NODES: usize = 801;

/// One interpolated reading of the table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TableReading {
    /// z, m.
    pub sinkage_m: Real,
    /// DP / W.
    pub drawbar_per_load: Real,
    /// T / (W r_s).
    pub torque_per_load_radius: Real,
    /// d(T / (W r_s)) / ds.
    pub torque_slope: Real,
}

/// The solved forces of one wheel on one soil, tabulated over slip ∈ [−1, 1] (uniform, cubic
/// Catmull–Rom interpolation) and over the load range the plant can see (linear
/// interpolation between equally spaced loads). Normalized as z, DP/W and T/(W r_s).
#[derive(Debug, Clone, PartialEq)]
pub struct ForceTable {
    loads_n: Vec<Real>,
    shear_radius_m: Real,
    /// Per load, per slip node: [z, DP/W, T/(W r_s)].
    nodes: Vec<[Real; 3]>,
}

impl ForceTable {
    /// Tabulates `contact` for loads in [`load_min_n`, `load_max_n`] (`load_nodes` equally
    /// spaced loads, at least 1; 1 for a single load).
    pub fn build(
        contact: &Contact,
        load_min_n: Real,
        load_max_n: Real,
        load_nodes: usize,
    ) -> Result<ForceTable, SinksThrough> {
        let load_nodes = if load_max_n > load_min_n {
            load_nodes.max(2)
        } else {
            1
        };
        let loads_n: Vec<Real> = (0..load_nodes)
            .map(|i| {
                if load_nodes == 1 {
                    load_max_n
                } else {
                    load_min_n + (load_max_n - load_min_n) * i as Real / (load_nodes - 1) as Real
                }
            })
            .collect();
        let mut nodes = Vec::with_capacity(load_nodes * SLIP_NODES);
        for &w in &loads_n {
            for i in 0..SLIP_NODES {
                let s = Self::slip_at(i);
                let f = contact.solve(w, s, TABLE_PANELS)?;
                nodes.push([
                    f.sinkage_m,
                    f.drawbar_pull_n / w,
                    f.torque_nm / (w * contact.shear_radius_m),
                ]);
            }
        }
        Ok(ForceTable {
            loads_n,
            shear_radius_m: contact.shear_radius_m,
            nodes,
        })
    }

    fn slip_step() -> Real {
        (SLIP_RANGE[1] - SLIP_RANGE[0]) / (SLIP_NODES - 1) as Real
    }

    fn slip_at(i: usize) -> Real {
        SLIP_RANGE[0] + i as Real * Self::slip_step()
    }

    /// The interpolated reading at slip `slip` (clipped to [−1, 1]) and load `load_n`
    /// (clipped to the tabulated range). Does not allocate.
    #[inline]
    pub fn read(&self, slip: Real, load_n: Real) -> TableReading {
        let (row, frac) = if self.loads_n.len() == 1 {
            (0, 0.0)
        } else {
            let lo = self.loads_n[0];
            let step = self.loads_n[1] - lo;
            let x = ((load_n - lo) / step).clamp(0.0, (self.loads_n.len() - 1) as Real);
            let row = (x as usize).min(self.loads_n.len() - 2);
            (row, x - row as Real)
        };
        let a = self.read_row(row, slip);
        if frac == 0.0 {
            return a;
        }
        let b = self.read_row(row + 1, slip);
        let mix = |x: Real, y: Real| x + frac * (y - x);
        TableReading {
            sinkage_m: mix(a.sinkage_m, b.sinkage_m),
            drawbar_per_load: mix(a.drawbar_per_load, b.drawbar_per_load),
            torque_per_load_radius: mix(a.torque_per_load_radius, b.torque_per_load_radius),
            torque_slope: mix(a.torque_slope, b.torque_slope),
        }
    }

    #[inline]
    fn read_row(&self, row: usize, slip: Real) -> TableReading {
        let h = Self::slip_step();
        let x = ((slip.clamp(SLIP_RANGE[0], SLIP_RANGE[1]) - SLIP_RANGE[0]) / h)
            .clamp(0.0, (SLIP_NODES - 1) as Real);
        let i = (x as usize).min(SLIP_NODES - 2);
        let t = x - i as Real;
        let base = row * SLIP_NODES;
        let at = |k: isize| {
            let k = (i as isize + k).clamp(0, SLIP_NODES as isize - 1) as usize;
            &self.nodes[base + k]
        };
        let (p0, p1, p2, p3) = (at(-1), at(0), at(1), at(2));
        // Catmull–Rom: the cubic through p1, p2 with slopes (p2 − p0)/2 and (p3 − p1)/2 per
        // node step; at the ends of the range the missing node repeats the last (one-sided).
        let t2 = t * t;
        let t3 = t2 * t;
        let value = |k: usize| {
            let m1 = 0.5 * (p2[k] - p0[k]);
            let m2 = 0.5 * (p3[k] - p1[k]);
            (2.0 * t3 - 3.0 * t2 + 1.0) * p1[k]
                + (t3 - 2.0 * t2 + t) * m1
                + (-2.0 * t3 + 3.0 * t2) * p2[k]
                + (t3 - t2) * m2
        };
        let slope = {
            let m1 = 0.5 * (p2[2] - p0[2]);
            let m2 = 0.5 * (p3[2] - p1[2]);
            ((6.0 * t2 - 6.0 * t) * p1[2]
                + (3.0 * t2 - 4.0 * t + 1.0) * m1
                + (-6.0 * t2 + 6.0 * t) * p2[2]
                + (3.0 * t2 - 2.0 * t) * m2)
                / h
        };
        TableReading {
            sinkage_m: value(0),
            drawbar_per_load: value(1),
            torque_per_load_radius: value(2),
            torque_slope: slope,
        }
    }

    /// The loads tabulated, N.
    pub fn loads_n(&self) -> &[Real] {
        &self.loads_n
    }

    /// r_s of the tabulated wheel, m.
    pub fn shear_radius_m(&self) -> Real {
        self.shear_radius_m
    }
}

/// The seed's resistance coefficient R_C = T/(W r_s) − DP/W of a massless wheel (the torque
/// that does not reach the body as drawbar pull), at one reading.
pub fn resistance_coefficient(reading: &TableReading) -> Real {
    reading.torque_per_load_radius - reading.drawbar_per_load
}

/// The least-squares line R_C ≈ R_C0 + k_RC s of the solved wheel on `contact` under `load_n`
/// over `points` equally spaced slips in [s_min, s_max]: returns (R_C0, k_RC, the largest
/// residual). Direct quadrature with `panels` panels per side.
pub fn fit_resistance_line(
    contact: &Contact,
    load_n: Real,
    slip_range: [Real; 2],
    points: usize,
    panels: usize,
) -> Result<(Real, Real, Real), SinksThrough> {
    let mut pts = Vec::with_capacity(points);
    for i in 0..points {
        let s = slip_range[0] + (slip_range[1] - slip_range[0]) * i as Real / (points - 1) as Real;
        let f = contact.solve(load_n, s, panels)?;
        let rc = f.torque_nm / (load_n * contact.shear_radius_m) - f.drawbar_pull_n / load_n;
        pts.push((s, rc));
    }
    let n = points as Real;
    let (sx, sy) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |(a, b), &(x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    let k = sxy / sxx;
    let r0 = my - k * mx;
    let worst = pts
        .iter()
        .map(|&(x, y)| (y - r0 - k * x).abs())
        .fold(0.0, Real::max);
    Ok((r0, k, worst))
}

/// One point of a wheel–soil curve (the single-wheel test-bed plot).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    /// s.
    pub slip: Real,
    /// z, m.
    pub sinkage_m: Real,
    /// DP / W.
    pub drawbar_per_load: Real,
    /// T / (W r_s).
    pub torque_per_load_radius: Real,
    /// T / (W r_s) − DP / W: the seed's resistance coefficient R_C.
    pub resistance_coefficient: Real,
}

/// Panels per side of θ_m of the direct quadrature that curves, fits and tests use
/// (8 × 64 = 512 Gauss points per side).
pub const DIRECT_PANELS: usize = 64;

/// The wheel–soil curve of `contact` under `load_n` at `points` equally spaced slips over
/// `slip_range`, by direct quadrature.
pub fn soil_curve(
    contact: &Contact,
    load_n: Real,
    slip_range: [Real; 2],
    points: usize,
) -> Result<Vec<CurvePoint>, SinksThrough> {
    (0..points)
        .map(|i| {
            let s = if points == 1 {
                slip_range[0]
            } else {
                slip_range[0] + (slip_range[1] - slip_range[0]) * i as Real / (points - 1) as Real
            };
            let f = contact.solve(load_n, s, DIRECT_PANELS)?;
            let dp = f.drawbar_pull_n / load_n;
            let t = f.torque_nm / (load_n * contact.shear_radius_m);
            Ok(CurvePoint {
                slip: s,
                sinkage_m: f.sinkage_m,
                drawbar_per_load: dp,
                torque_per_load_radius: t,
                resistance_coefficient: t - dp,
            })
        })
        .collect()
}

/// What `tdadp soil curve` and `tdadp.soil_curve` draw: a preset soil under one wheel.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSettings {
    /// The soil preset's name ([`SoilPreset::name`]).
    pub soil: String,
    /// r, m (default 0.09).
    pub radius_m: Real,
    /// b, m (default 0.11).
    pub width_m: Real,
    /// W, N (default 64.7).
    pub load_n: Real,
    /// h, m (default 0.01).
    pub lug_height_m: Real,
    /// λ_s (default 0.5).
    pub lug_ratio: Real,
    /// g, m/s² (default 9.81; used by the Reece form).
    pub gravity_m_s2: Real,
    /// Slips from 0 to 0.9 (default 91, 2 ≤ points ≤ 10001).
    pub points: usize,
}

impl Default for CurveSettings {
    fn default() -> Self {
        CurveSettings {
            soil: SoilPreset::ToyouraSand.name().into(),
            radius_m: 0.09,
            width_m: 0.11,
            load_n: 64.7,
            lug_height_m: 0.01,
            lug_ratio: 0.5,
            gravity_m_s2: 9.81,
            points: 91,
        }
    }
}

/// The slip range of a wheel–soil curve.
pub const CURVE_SLIPS: [Real; 2] = [0.0, 0.9];

impl CurveSettings {
    /// Checks the settings (errors name the key) and computes the curve over
    /// [`CURVE_SLIPS`] by direct quadrature; a soil that cannot carry the load says the
    /// wheel sinks through.
    pub fn curve(&self) -> Result<Vec<CurvePoint>, ConfigError> {
        let preset = SoilPreset::find(&self.soil).ok_or_else(|| {
            ConfigError::invalid(
                "soil",
                &self.soil,
                format!("a soil: {}", SoilPreset::names()),
            )
        })?;
        positive("radius_m", self.radius_m)?;
        positive("width_m", self.width_m)?;
        positive("load_n", self.load_n)?;
        non_negative("lug_height_m", self.lug_height_m)?;
        non_negative("lug_ratio", self.lug_ratio)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        if !(2..=10_001).contains(&self.points) {
            return Err(ConfigError::invalid(
                "points",
                self.points,
                "2 ≤ points ≤ 10001",
            ));
        }
        let contact = Contact {
            soil: preset.soil(),
            radius_m: self.radius_m,
            width_m: self.width_m,
            shear_radius_m: self.radius_m + self.lug_ratio * self.lug_height_m,
            gravity_m_s2: self.gravity_m_s2,
        };
        soil_curve(&contact, self.load_n, CURVE_SLIPS, self.points).map_err(|e| {
            ConfigError::invalid(
                "load_n",
                self.load_n,
                format!(
                    "a load the soil carries: on {} the wheel sinks through (z = r) at slip {:.3}, carrying at most {:.3} N",
                    self.soil, e.slip, e.capacity_n
                ),
            )
        })
    }
}

#[cfg(test)]
mod tests {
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
        let (rc0, k_rc, worst) =
            fit_resistance_line(&c, LOAD, [0.0, 0.6], 61, DIRECT_PANELS).unwrap();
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
}
