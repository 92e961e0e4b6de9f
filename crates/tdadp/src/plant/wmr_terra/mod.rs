//! `wmr-terra`: the seed's wheeled mobile robot with wheel-spin dynamics on Wong–Reece
//! terramechanics, a truth plant that the controllers' two-state nominal model does not
//! contain (docs/model.md, "The field plant").
//!
//! The body is the seed's (eq. (70), β̇ = 0, the Euler step of eq. (72)); the soil term
//! `B T_De` of eq. (70) is replaced by the drawbar pull of the wheels, and each side gets one
//! spin state ω_w,i (both wheels of a side turn together, skid steering):
//!
//! ```text
//! m cos β v̇ = F_1 + F_2 − c_v v − m g sin θ cos ψ − m d2 ω ω(t − μ1)
//! I ω̇       = d (F_2 − F_1) − c_ω ω
//! I_w ω̇_w,i = τ_i(t − μ2) − T_i
//! F_i = n_w W · sgn_ε(x_i) · DP/W (s_i^dir)           x_i = r_s ω_w,i + v_i,  v_1,2 = v ∓ d ω
//! T_i = n_w W r_s · sgn_ε(x_i) · T/(W r_s)(s_i^dir) + n_w W r_s A_lug cos(N_lug (ϑ_i − ξ0,i))
//! W   = m g cos θ / (2 n_w)                          load per wheel
//! s_i = (r_s ω_w,i − v_i) / √(max(|r_s ω_w,i|, |v_i|)² + ε²),  clipped to [−1, 1]
//! ```
//!
//! `sgn_ε(x) = tanh(x / 2ε)`, and `s^dir = s` when x ≥ 0, `−s` when the wheel runs backwards
//! (the forces are odd in the direction of travel). Away from rest the slip is the textbook
//! one: driving `1 − v/(r_s ω_w)`, braking `r_s ω_w / v − 1`; ε keeps it finite at rest, and
//! sgn_ε lets the soil forces vanish there (a resting wheel is not pushed by rolling
//! resistance). DP/W and T/(W r_s) are read from a [`ForceTable`] of the Wong–Reece
//! integrals ([`super::terramechanics`]). The spin is advanced linearly implicitly,
//! `ω_w⁺ = ω_w + T_s (τ − T) / (I_w + T_s ∂T/∂ω_w)`, the change limited to half the wheel's
//! speed scale (|ω_w| + |v_i|/r_s)/2 + ε/r_s per step, so that a small I_w (a stiff wheel)
//! stays stable at the 1 ms sample.
//!
//! With `fixed_slip = s0` the spin is not simulated: the wheels are massless and held at slip
//! s0, and `F_i = τ_i / r_s − n_w W R_C(s0) sgn_ε(v_i)` with the Wong–Reece
//! `R_C = T/(W r_s) − DP/W` — the seed's eq. (70) with its linear `R_C0 + k_RC s` replaced by
//! the soil's own coefficient (the limit the issue names: I_w → 0, slip fixed).

use super::terrain::Slope;
use super::terramechanics::{Contact, ForceTable, SinksThrough, TerraSoil, read_soil};
use super::wmr::WmrModelConfig;
use super::{ModelSettings, Plant, PlantInput, PlantKind, PlantNames, PlantSettings};
use crate::Real;
use crate::config::{Rule, Setting, check_vector, from_value};
use crate::error::{ConfigError, Warning};
use crate::reference::ReferenceConfig;
use std::sync::{Arc, Mutex, OnceLock};

settings! {
    /// `[plant.soil_change]`: from `time_s` on, the wheels are on `soil`.
    pub struct TerraSoilChange required {
        /// `soil_change`: when the soil changes.
        time_s: Real; "s"; Rule::NON_NEGATIVE,
        /// `soil_change`: the soil from then on, a table like `[plant.soil]` (optionally
        /// starting from `preset = "NAME"`).
        #[serde(deserialize_with = "crate::config::table")]
        soil: TerraSoil; "–"; Rule::ANY,
    }
}

settings! {
    /// Physical parameters of the field robot (SI units). The body's defaults are the seed's
    /// parameter table; the wheel is 0.09 m × 0.11 m.
    pub struct WmrTerraParams {
        /// m, total mass.
        mass_kg: Real = 26.4; "kg"; Rule::POSITIVE,
        /// I, yaw moment of inertia.
        inertia_kg_m2: Real = 1.0; "kg·m²"; Rule::POSITIVE,
        /// r, wheel radius.
        wheel_radius_m: Real = 0.09; "m"; Rule::POSITIVE,
        /// b, wheel width.
        wheel_width_m: Real = 0.11; "m"; Rule::POSITIVE,
        /// h, lug height.
        lug_height_m: Real = 0.01; "m"; Rule::NON_NEGATIVE,
        /// λ_s, lug effectiveness in the shearing radius r_s = r + λ_s h.
        lug_ratio: Real = 0.5; "–"; Rule::NON_NEGATIVE,
        /// d, half track.
        half_track_m: Real = 0.20; "m"; Rule::POSITIVE,
        /// d2, offset of the centre of mass from the axle.
        com_offset_m: Real = 0.05; "m"; Rule::FINITE,
        /// g, gravitational acceleration.
        gravity_m_s2: Real = 9.81; "m/s²"; Rule::POSITIVE,
        /// β, body pitch, \|β\| < 90.
        body_pitch_deg: Real = 0.0; "deg"; Rule::FINITE,
        /// c_v, viscous loss on v.
        viscous_v_n_s_m: Real = 0.5; "N·s/m"; Rule::NON_NEGATIVE,
        /// c_ω, viscous loss on ω.
        viscous_omega_n_m_s: Real = 0.05; "N·m·s"; Rule::NON_NEGATIVE,
        /// n_w, wheels per side, turning together (the load per wheel is m g cos θ / (2 n_w)).
        wheels_per_side: u32 = 2; "wheels"; Rule::count(usize::MAX).says("an integer ≥ 1"),
        /// I_w, spin inertia of one side (its wheels and the drive reflected to them).
        wheel_inertia_kg_m2: Real = 0.05; "kg·m²"; Rule::POSITIVE,
        /// ε of the slip's regularization and of sgn_ε.
        speed_epsilon_m_s: Real = 0.01; "m/s"; Rule::POSITIVE,
        /// A_lug, amplitude of the lug ripple on the wheel torque as a fraction of W r_s (the
        /// seed's A_RC).
        lug_ripple: Real = 0.01; "–"; Rule::NON_NEGATIVE,
        /// N_lug, lugs per wheel.
        lug_count: u32 = 15; "lugs"; Rule::ANY,
        /// ξ0, the lug phase offsets of the left and right wheels.
        lug_phase_offset_rad: [Real; 2] = [0.0, std::f64::consts::PI / 15.0]; shown "[0, π/15]"; "rad"; Rule::FINITE,
        /// s0: massless wheels held at slip s0 instead of the spin state (the seed's structure
        /// with the Wong–Reece R_C(s0); absent: the spin is simulated).
        #[serde(skip_serializing_if = "Option::is_none")]
        fixed_slip: Option<Real> = None; "–"; Rule::closed_open(-1.0, 1.0).says("−1 ≤ s0 < 1"),
        /// The soil, `[plant.soil]` (see its own table below).
        #[serde(deserialize_with = "crate::config::table")]
        soil: TerraSoil = TerraSoil::default(); shown "`toyoura-sand`"; "–"; Rule::ANY,
        /// A change of soil during the run, `{ time_s, soil = { … } }` (absent: none); its keys:
        #[serde(
            skip_serializing_if = "Option::is_none",
            deserialize_with = "crate::config::optional_table"
        )]
        soil_change: Option<TerraSoilChange> = None; "–"; Rule::ANY,
        /// The slope profile, `[plant.slope]`, as the `wmr` plant's.
        slope: Slope = Slope::default(); shown "`\"flat\"`"; "–"; Rule::ANY,
    }
}

/// The largest spacing of a table's loads, as a fraction of the flat-ground load (the
/// spacing at which the table's error bound is tested).
pub const LOAD_SPACING: Real = 0.025;

impl WmrTerraParams {
    /// r_s = r + λ_s h, m.
    pub fn shear_radius_m(&self) -> Real {
        self.wheel_radius_m + self.lug_ratio * self.lug_height_m
    }

    /// The flat-ground load per wheel W0 = m g / (2 n_w), N.
    pub fn wheel_load_n(&self) -> Real {
        self.mass_kg * self.gravity_m_s2 / (2.0 * Real::from(self.wheels_per_side))
    }

    /// The wheel on `soil`.
    pub fn contact(&self, soil: &TerraSoil) -> Contact {
        Contact {
            soil: soil.clone(),
            radius_m: self.wheel_radius_m,
            width_m: self.wheel_width_m,
            shear_radius_m: self.shear_radius_m(),
            gravity_m_s2: self.gravity_m_s2,
        }
    }

    /// The range of the load per wheel over the slope profile, N.
    fn load_range_n(&self) -> (Real, Real) {
        let w0 = self.wheel_load_n();
        let worst = match &self.slope {
            Slope::Flat(_) => 0.0,
            Slope::Constant(c) => c.angle_deg.to_radians(),
            Slope::Sine(s) => s.amplitude_deg.to_radians().abs(),
        };
        match self.slope {
            Slope::Sine(_) => (w0 * worst.cos(), w0),
            _ => (w0 * worst.cos(), w0 * worst.cos()),
        }
    }

    /// The force table of `soil` over this robot's load range (cached: the same wheel, soil
    /// and loads give the same table, built once per process).
    pub fn table(&self, soil: &TerraSoil) -> Result<Arc<ForceTable>, SinksThrough> {
        let (lo, hi) = self.load_range_n();
        let nodes = 1 + ((hi - lo) / (LOAD_SPACING * self.wheel_load_n())).ceil() as usize;
        cached_table(&self.contact(soil), lo, hi, nodes)
    }

    /// Checks every parameter (`prefix`: the plant's dotted key); a soil that cannot carry
    /// the wheel is an error saying so.
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}.{k}");
        self.check_value(prefix, Rule::ANY)?;
        if self.body_pitch_deg.abs() >= 90.0 {
            return Err(ConfigError::invalid(
                key("body_pitch_deg"),
                self.body_pitch_deg,
                "|β| < 90",
            ));
        }
        let mut soils = vec![(key("soil"), &self.soil)];
        if let Some(c) = &self.soil_change {
            soils.push((key("soil_change.soil"), &c.soil));
        }
        for (k, soil) in soils {
            soil.check(&k)?;
            if let Err(e) = self.table(soil) {
                return Err(ConfigError::invalid(
                    k,
                    format!("a soil carrying at most {:.3} N per wheel", e.capacity_n),
                    format!(
                        "a soil that carries the wheel: at {:.3} N per wheel and slip {:.3} the wheel sinks through (z = r)",
                        self.load_range_n().1,
                        e.slip
                    ),
                ));
            }
        }
        Ok(())
    }
}

type TableCache = Mutex<Vec<(String, Arc<ForceTable>)>>;

/// The process-wide table cache (tables are pure functions of their inputs).
fn cached_table(
    contact: &Contact,
    lo: Real,
    hi: Real,
    nodes: usize,
) -> Result<Arc<ForceTable>, SinksThrough> {
    static CACHE: OnceLock<TableCache> = OnceLock::new();
    let key = format!("{contact:?} {lo:e} {hi:e} {nodes}");
    let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
    if let Some((_, t)) = cache
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .iter()
        .find(|(k, _)| *k == key)
    {
        return Ok(t.clone());
    }
    let table = Arc::new(ForceTable::build(contact, lo, hi, nodes)?);
    let mut guard = cache.lock().unwrap_or_else(|p| p.into_inner());
    if guard.len() >= 64 {
        guard.remove(0);
    }
    guard.push((key, table.clone()));
    Ok(table)
}

/// The `wmr-terra` plant: the parameters, their force tables and the sampling period.
#[derive(Debug, Clone)]
pub struct WmrTerra {
    /// Physical parameters.
    pub params: WmrTerraParams,
    /// T, s.
    pub dt_s: Real,
    /// ξ(0) = [v, ω].
    pub initial_state: [Real; 2],
    /// The first soil's table, and the changed soil's (if any).
    tables: [Arc<ForceTable>; 2],
}

/// What one side's wheel does at one step.
#[derive(Debug, Clone, Copy, Default)]
struct SideForces {
    slip: Real,
    sinkage_m: Real,
    /// F_i on the body, N.
    force_n: Real,
    /// T_i on the wheel, N·m.
    torque_nm: Real,
    /// ∂T_i/∂ω_w,i, N·m·s (≥ 0).
    torque_stiffness: Real,
}

impl WmrTerra {
    /// The signals this plant reports, in [`Plant::signal_names`] order.
    pub const SIGNALS: [&'static str; 9] = [
        "resistance_1_nm",
        "resistance_2_nm",
        "slope_rad",
        "slip_1",
        "slip_2",
        "sinkage_1_m",
        "sinkage_2_m",
        "wheel_speed_1_rad_s",
        "wheel_speed_2_rad_s",
    ];

    /// The plant, its tables built (or taken from the cache).
    pub fn new(
        params: WmrTerraParams,
        dt_s: Real,
        initial_state: [Real; 2],
    ) -> Result<WmrTerra, SinksThrough> {
        let first = params.table(&params.soil)?;
        let second = match &params.soil_change {
            Some(c) => params.table(&c.soil)?,
            None => first.clone(),
        };
        Ok(WmrTerra {
            params,
            dt_s,
            initial_state,
            tables: [first, second],
        })
    }

    /// The slip (clipped to [−1, 1]) of a wheel whose rim speed is `rim` = r_s ω_w and whose
    /// ground speed is `ground`, and ∂s/∂rim.
    #[inline]
    pub fn slip(&self, rim: Real, ground: Real) -> (Real, Real) {
        let eps = self.params.speed_epsilon_m_s;
        let big = rim.abs().max(ground.abs());
        let denom = (big * big + eps * eps).sqrt();
        let s = (rim - ground) / denom;
        // The slope of the unclipped slip even where it is clipped: the spin update's
        // stiffness must not vanish at full slip (a Newton step would run away there).
        let ds = if rim.abs() >= ground.abs() {
            1.0 / denom - (rim - ground) * rim / (denom * denom * denom)
        } else {
            1.0 / denom
        };
        (s.clamp(-1.0, 1.0), ds.max(0.0))
    }

    /// One side's forces with the spin simulated.
    #[inline]
    fn free_side(
        &self,
        table: &ForceTable,
        load: Real,
        wheel_speed: Real,
        ground: Real,
    ) -> SideForces {
        let p = &self.params;
        let rs = p.shear_radius_m();
        let eps = p.speed_epsilon_m_s;
        let rim = rs * wheel_speed;
        let (s, ds_drim) = self.slip(rim, ground);
        let travel = rim + ground;
        let dir = if travel >= 0.0 { 1.0 } else { -1.0 };
        let sgn = (travel / (2.0 * eps)).tanh();
        let dsgn_drim = (1.0 - sgn * sgn) / (2.0 * eps);
        let reading = table.read(dir * s, load);
        let side_load = Real::from(p.wheels_per_side) * load;
        let torque = side_load * rs * sgn * reading.torque_per_load_radius;
        let stiffness = side_load
            * rs
            * rs
            * (sgn * reading.torque_slope * dir * ds_drim
                + reading.torque_per_load_radius * dsgn_drim);
        SideForces {
            slip: s,
            sinkage_m: reading.sinkage_m,
            force_n: side_load * sgn * reading.drawbar_per_load,
            torque_nm: torque,
            torque_stiffness: stiffness.max(0.0),
        }
    }

    /// One side's forces with the slip held at `slip` (massless wheels).
    #[inline]
    fn fixed_side(
        &self,
        table: &ForceTable,
        load: Real,
        slip: Real,
        tau: Real,
        ground: Real,
    ) -> SideForces {
        let p = &self.params;
        let rs = p.shear_radius_m();
        let reading = table.read(slip, load);
        let side_load = Real::from(p.wheels_per_side) * load;
        let sgn = (ground / p.speed_epsilon_m_s).tanh();
        let resistance =
            rs * side_load * super::terramechanics::resistance_coefficient(&reading) * sgn;
        SideForces {
            slip,
            sinkage_m: reading.sinkage_m,
            force_n: (tau - resistance) / rs,
            torque_nm: resistance,
            torque_stiffness: 0.0,
        }
    }
}

impl Plant for WmrTerra {
    super::wmr::robot_plant_names!();
    fn dt_s(&self) -> Real {
        self.dt_s
    }
    fn initial_state(&self) -> Vec<Real> {
        self.initial_state.to_vec()
    }
    /// [ϑ_1, ϑ_2, ω_w,1, ω_w,2]: the wheel angles (rad) and spins (rad/s).
    fn aux_dim(&self) -> usize {
        4
    }
    /// The wheels start rolling without slip at the initial speed.
    fn initial_aux(&self) -> Vec<Real> {
        let [v, w] = self.initial_state;
        let rs = self.params.shear_radius_m();
        let d = self.params.half_track_m;
        vec![0.0, 0.0, (v - d * w) / rs, (v + d * w) / rs]
    }
    /// The wheel angles ϑ_1, ϑ_2 as the encoders give them, rad (the lug phases the `wmr`
    /// plant declares).
    fn measure(&self, _step: usize, _state: &[Real], aux: &[Real], out: &mut [Real]) {
        out.copy_from_slice(&aux[..2]);
    }

    fn step(
        &self,
        input: &PlantInput<'_>,
        aux: &mut [Real],
        next: &mut [Real],
        signals: &mut [Real],
    ) {
        let p = &self.params;
        let dt = self.dt_s;
        let t = input.step as Real * dt;
        let (v, w) = (input.state[0], input.state[1]);
        let w_delayed = input.delayed_state[1];
        let tau = [input.applied_input[0], input.applied_input[1]];
        let theta = p.slope.angle_rad(t);
        let load = p.wheel_load_n() * theta.cos();
        let table = match &p.soil_change {
            Some(c) if t >= c.time_s => &self.tables[1],
            _ => &self.tables[0],
        };
        let rs = p.shear_radius_m();
        let ground = [v - p.half_track_m * w, v + p.half_track_m * w];
        let ripple_scale = Real::from(p.wheels_per_side) * load * rs * p.lug_ripple;
        let mut sides = [SideForces::default(); 2];
        for i in 0..2 {
            let ripple = ripple_scale
                * (Real::from(p.lug_count) * (aux[i] - p.lug_phase_offset_rad[i])).cos();
            sides[i] = match p.fixed_slip {
                Some(s0) => {
                    let mut f = self.fixed_side(table, load, s0, tau[i], ground[i]);
                    let sgn = (ground[i] / p.speed_epsilon_m_s).tanh();
                    f.force_n -= ripple * sgn / rs;
                    f.torque_nm += ripple * sgn;
                    f
                }
                None => {
                    let mut f = self.free_side(table, load, aux[2 + i], ground[i]);
                    f.torque_nm += ripple * (rs * aux[2 + i] + ground[i]).signum().min(1.0);
                    f
                }
            };
        }
        // The body: eq. (70) with B T_De replaced by the drawbar pull of each side.
        let mass = p.mass_kg * p.body_pitch_deg.to_radians().cos();
        let gravity = p.mass_kg * p.gravity_m_s2 * theta.sin() * p.slope.heading_rad().cos();
        let coupling = p.mass_kg * p.com_offset_m * w * w_delayed;
        let v_rate =
            (sides[0].force_n + sides[1].force_n - p.viscous_v_n_s_m * v - gravity - coupling)
                / mass;
        let w_rate = (p.half_track_m * (sides[1].force_n - sides[0].force_n)
            - p.viscous_omega_n_m_s * w)
            / p.inertia_kg_m2;
        next[0] = v + dt * v_rate;
        next[1] = w + dt * w_rate;
        for i in 0..2 {
            let spin = aux[2 + i];
            match p.fixed_slip {
                Some(s0) => {
                    // Massless wheels held at s0: the spin follows the ground speed.
                    let spin_now = ground[i] / (rs * (1.0 - s0));
                    aux[i] += dt * spin_now;
                    aux[2 + i] = spin_now;
                }
                None => {
                    aux[i] += dt * spin;
                    // A trust region for the stiff limit: one step changes the rim speed by
                    // at most half the wheel's speed scale (plus ε), so the Newton-like step
                    // of a nearly massless wheel cannot jump across the sgn_ε switch at rest.
                    let limit =
                        0.5 * (spin.abs() + ground[i].abs() / rs) + p.speed_epsilon_m_s / rs;
                    let change = dt * (tau[i] - sides[i].torque_nm)
                        / (p.wheel_inertia_kg_m2 + dt * sides[i].torque_stiffness);
                    // max/min, not clamp: a diverged (NaN) state must reach the divergence check,
                    // not panic here.
                    aux[2 + i] = spin + change.max(-limit).min(limit);
                }
            }
        }
        signals[0] = sides[0].torque_nm;
        signals[1] = sides[1].torque_nm;
        signals[2] = theta;
        signals[3] = sides[0].slip;
        signals[4] = sides[1].slip;
        signals[5] = sides[0].sinkage_m;
        signals[6] = sides[1].sinkage_m;
        signals[7] = aux[2];
        signals[8] = aux[3];
    }
}

mod config;

pub use config::{KIND, WmrTerraConfig};
