//! The forces tabulated over slip once per soil (what the plant reads every step), the
//! resistance coefficient R_C(s) and its straight-line fit, and the soil curves of the figure.

use super::*;
use crate::config::non_negative;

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
