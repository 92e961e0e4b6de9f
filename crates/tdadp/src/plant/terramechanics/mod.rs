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
use crate::config::{Rule, positive};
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

settings! {
    /// A soil's terramechanics parameters (`[plant.soil]` of a `wmr-terra` plant), SI units.
    /// The defaults are the `toyoura-sand` preset.
    pub struct TerraSoil {
        /// The pressure–sinkage form: `"bekker"` (k_c, k_phi) or `"reece"` (k_c_reece,
        /// k_phi_reece, density).
        pressure_form: PressureForm = PressureForm::Bekker; shown "`\"bekker\"`"; "–"; Rule::ANY,
        /// n0, the sinkage exponent at zero slip.
        sinkage_exponent: Real = 1.0; shown "1.0"; "–"; Rule::POSITIVE,
        /// n1 in n = n0 + n1 \|s\| (slip-sinkage).
        sinkage_exponent_slip: Real = 0.0; "–"; Rule::NON_NEGATIVE,
        /// Bekker cohesive modulus k_c.
        k_c: Real = 1.37e3; "N/m^(n+1)"; Rule::NON_NEGATIVE,
        /// Bekker frictional modulus k_φ (k_c + k_phi > 0 in the Bekker form).
        k_phi: Real = 8.14e5; "N/m^(n+2)"; Rule::NON_NEGATIVE,
        /// Reece k_c', dimensionless.
        k_c_reece: Real = 0.0; "–"; Rule::NON_NEGATIVE,
        /// Reece k_φ', dimensionless.
        k_phi_reece: Real = 0.0; "–"; Rule::NON_NEGATIVE,
        /// ρ, the bulk density of the Reece form (> 0 with it).
        density_kg_m3: Real = 0.0; "kg/m³"; Rule::NON_NEGATIVE,
        /// c, cohesion.
        cohesion_pa: Real = 800.0; "Pa"; Rule::NON_NEGATIVE,
        /// φ, the internal friction angle.
        friction_angle_deg: Real = 37.2; "deg"; Rule::closed_open(0.0, 90.0).says("0 ≤ φ < 90 degrees"),
        /// K, the shear deformation modulus.
        shear_modulus_m: Real = 0.036; "m"; Rule::POSITIVE,
        /// a0 in θ_m = (a0 + a1 s) θ1.
        max_stress_a0: Real = 0.40; "–"; Rule::closed(0.0, 1.0).says("0 ≤ a0 ≤ 1 (θ_m inside the contact)"),
        /// a1 in θ_m = (a0 + a1 s) θ1.
        max_stress_a1: Real = 0.15; "–"; Rule::FINITE,
        /// λ, the exit ratio (rebound): θ2 = −arccos(1 − λ z / r).
        exit_ratio: Real = 0.0; "–"; Rule::closed_open(0.0, 1.0).says("0 ≤ λ < 1"),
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
            SoilPreset::ToyouraSand => TerraSoil::default(),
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
    /// The rules of one pressure form its declaration cannot state (`prefix`: the soil's
    /// dotted key, e.g. `plant.soil`; each key's range is checked with the section holding
    /// the soil).
    pub fn check(&self, prefix: &str) -> Result<(), ConfigError> {
        match self.pressure_form {
            PressureForm::Bekker if self.k_c + self.k_phi <= 0.0 => Err(ConfigError::invalid(
                format!("{prefix}.k_phi"),
                self.k_phi,
                "k_c + k_φ > 0 (a soil with no stiffness carries nothing)",
            )),
            PressureForm::Reece => positive(&format!("{prefix}.density_kg_m3"), self.density_kg_m3),
            PressureForm::Bekker => Ok(()),
        }
    }
}

plain_setting!(PressureForm);

mod contact;
mod table;
#[cfg(test)]
mod tests;

pub use contact::*;
pub use table::*;
