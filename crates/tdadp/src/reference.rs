//! Desired trajectories ξ_d(k) behind the small [`Reference`] trait.
//!
//! The paper's Section V asks the WMR to track `v_d = 1.2 m/s`, `ω_d = 1.2 cos(kT) rad/s`
//! ([`ReferenceConfig::Paper`]). The reference is known in advance, so a controller may evaluate
//! it at future steps (preview feedforward, RESOLVED-7.15).
//!
//! Like plants and controllers, references are an open list of kinds: [`REFERENCES`] holds the
//! built-in ones (whose settings share one type, [`ReferenceConfig`]), and a program adds its
//! own with `Registry::with_reference` (a [`ReferenceKind`] whose settings implement
//! [`ReferenceSettings`]).

use crate::Real;
use crate::config::NoSettings;
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A desired trajectory of the state.
pub trait Reference: Send + Sync {
    /// Dimension of ξ_d.
    fn dim(&self) -> usize;
    /// Writes ξ_d(k) to `out`. Must not allocate.
    fn desired(&self, step: usize, out: &mut [Real]);
}

/// A kind of reference: its name in a scenario (`[reference] kind = …`), one line about it, and
/// how its settings are read (from the table without `kind`, at the dotted path given).
#[derive(Debug, Clone, Copy)]
pub struct ReferenceKind {
    /// `kind` in `[reference]`.
    pub name: &'static str,
    /// One line for the docs.
    pub summary: &'static str,
    /// Reads the settings.
    pub read: crate::config::ReadSettings<dyn ReferenceSettings>,
}

/// Reads settings of type `T` from a table (the `read` of a [`ReferenceKind`]).
pub fn read_settings<T>(
    value: toml::Value,
    path: &str,
) -> Result<Box<dyn ReferenceSettings>, ConfigError>
where
    T: ReferenceSettings + serde::de::DeserializeOwned + 'static,
{
    Ok(Box::new(crate::config::from_value::<T>(value, path)?))
}

/// The built-in kind `kind`'s settings from its table, read as [`ReferenceConfig`]
/// ([`crate::config::read_builtin`]).
fn read_builtin(
    value: toml::Value,
    path: &str,
    kind: &str,
) -> Result<Box<dyn ReferenceSettings>, ConfigError> {
    let settings: ReferenceConfig = crate::config::read_builtin(value, path, kind)?;
    Ok(Box::new(settings))
}

/// Every built-in kind of reference, in the order an unknown kind's message lists them.
pub const REFERENCES: &[ReferenceKind] = &[
    ReferenceKind {
        name: "paper",
        summary: "the paper's Section V: v_d = 1.2 m/s, ω_d = 1.2 cos(kT) rad/s (2 states)",
        read: |v, path| read_builtin(v, path, "paper"),
    },
    ReferenceKind {
        name: "constant",
        summary: "ξ_d = `value`",
        read: |v, path| read_builtin(v, path, "constant"),
    },
    ReferenceKind {
        name: "sinusoid",
        summary: "ξ_d,i = offset_i + amplitude_i sin(frequency_i t + phase_i)",
        read: |v, path| read_builtin(v, path, "sinusoid"),
    },
    ReferenceKind {
        name: "figure-eight",
        summary: "a closed figure-eight path given as v/ω profiles (2 states)",
        read: |v, path| read_builtin(v, path, "figure-eight"),
    },
    ReferenceKind {
        name: "zero",
        summary: "ξ_d = 0: regulation",
        read: |v, path| read_builtin(v, path, "zero"),
    },
];

settings_object! {
    /// What every reference settings type gets for free from `Clone + Serialize`: its TOML
    /// keys (the resolved scenario), a boxed copy and `Any`.
    pub trait ReferenceObject for dyn ReferenceSettings
}

/// The settings of a reference, as a scenario gives them (`[reference]`): checked, then built.
/// A settings type derives `Clone` and `Serialize` and gets [`ReferenceObject`] from them.
pub trait ReferenceSettings: ReferenceObject + std::fmt::Debug + Send + Sync {
    /// The kind.
    fn kind(&self) -> &'static str;
    /// The states this reference is made for, when it fixes them: how many, and their names
    /// as an error states them (`paper`: `(2, "[v, ω]")`); None: a plant of any size.
    fn fixed_states(&self) -> Option<(usize, &'static str)> {
        None
    }
    /// Checks the settings for a plant of `n` states (errors name keys under `reference.`).
    fn check(&self, n: usize) -> Result<(), ConfigError>;
    /// The reference for an `n`-state plant sampled at `dt_s`.
    fn build(&self, dt_s: Real, n: usize) -> Box<dyn Reference>;
}

/// Checks `reference` for a plant of `n` states: its fixed size first (an error naming
/// `reference.kind`), then its own settings.
pub fn check_reference(reference: &dyn ReferenceSettings, n: usize) -> Result<(), ConfigError> {
    match reference.fixed_states() {
        Some((dim, names)) if dim != n => Err(ConfigError::invalid(
            "reference.kind",
            format!("\"{}\"", reference.kind()),
            format!("a reference for {n} states (this one is for {dim} states {names})"),
        )),
        _ => reference.check(n),
    }
}

/// `[reference]` with `kind = "constant"`: ξ_d = `value`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstantReference {
    /// The desired state, in state units.
    pub value: Vec<Real>,
}

/// `[reference]` with `kind = "sinusoid"`: ξ_d,i = offset_i + amplitude_i sin(frequency_i t +
/// phase_i).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidReference {
    /// Offset per state, in state units.
    pub offset: Vec<Real>,
    /// Amplitude per state, in state units.
    pub amplitude: Vec<Real>,
    /// Angular frequency per state, rad/s.
    pub frequency_rad_s: Vec<Real>,
    /// Phase per state, rad.
    pub phase_rad: Vec<Real>,
}

/// `[reference]` with `kind = "figure-eight"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FigureEightReference {
    /// Half-width of the path, m (default 2).
    pub size_m: Real,
    /// Time for one loop of the path, s (default 20).
    pub period_s: Real,
}

impl Default for FigureEightReference {
    fn default() -> Self {
        FigureEightReference {
            size_m: 2.0,
            period_s: 20.0,
        }
    }
}

kinded! {
    /// The desired trajectory of a scenario (`[reference]`), by `kind`.
    pub enum ReferenceConfig {
        /// The paper's Section V: v_d = 1.2 m/s, ω_d = 1.2 cos(kT) rad/s (2 states).
        "paper" => Paper(NoSettings),
        /// ξ_d = `value`.
        "constant" => Constant(ConstantReference),
        /// ξ_d,i = offset_i + amplitude_i sin(frequency_i t + phase_i).
        "sinusoid" => Sinusoid(SinusoidReference),
        /// A closed figure-eight path (lemniscate of Gerono) given as v/ω profiles (2 states).
        "figure-eight" => FigureEight(FigureEightReference),
        /// ξ_d = 0: regulation.
        "zero" => Zero(NoSettings),
    }
}

/// The built-in kinds.
impl ReferenceSettings for ReferenceConfig {
    fn kind(&self) -> &'static str {
        ReferenceConfig::kind(self)
    }
    fn fixed_states(&self) -> Option<(usize, &'static str)> {
        match self {
            ReferenceConfig::Paper(_) | ReferenceConfig::FigureEight(_) => Some((2, "[v, ω]")),
            _ => None,
        }
    }
    fn check(&self, n: usize) -> Result<(), ConfigError> {
        use crate::config::{check_vector, positive};
        match self {
            ReferenceConfig::FigureEight(f) => {
                positive("reference.size_m", f.size_m)?;
                positive("reference.period_s", f.period_s)
            }
            ReferenceConfig::Constant(c) => check_vector("reference.value", &c.value, n),
            ReferenceConfig::Sinusoid(c) => {
                check_vector("reference.offset", &c.offset, n)?;
                check_vector("reference.amplitude", &c.amplitude, n)?;
                check_vector("reference.frequency_rad_s", &c.frequency_rad_s, n)?;
                check_vector("reference.phase_rad", &c.phase_rad, n)
            }
            ReferenceConfig::Paper(_) | ReferenceConfig::Zero(_) => Ok(()),
        }
    }
    fn build(&self, dt_s: Real, n: usize) -> Box<dyn Reference> {
        ReferenceConfig::build(self, dt_s, n)
    }
}

impl ReferenceConfig {
    /// The reference for an `n`-state plant sampled at `dt_s`.
    pub fn build(&self, dt_s: Real, n: usize) -> Box<dyn Reference> {
        match self {
            ReferenceConfig::Paper(_) => Box::new(Sinusoid::paper(dt_s)),
            ReferenceConfig::Constant(c) => Box::new(Sinusoid::constant(dt_s, c.value.clone())),
            ReferenceConfig::Zero(_) => Box::new(Sinusoid::constant(dt_s, vec![0.0; n])),
            ReferenceConfig::Sinusoid(c) => Box::new(Sinusoid {
                dt_s,
                offset: c.offset.clone(),
                amplitude: c.amplitude.clone(),
                frequency_rad_s: c.frequency_rad_s.clone(),
                phase_rad: c.phase_rad.clone(),
            }),
            ReferenceConfig::FigureEight(f) => Box::new(FigureEight {
                dt_s,
                size_m: f.size_m,
                period_s: f.period_s,
            }),
        }
    }
}

/// The sinusoidal family (the paper's reference is one of them).
#[derive(Debug, Clone)]
pub struct Sinusoid {
    /// Sampling period, s.
    pub dt_s: Real,
    /// Offset per state.
    pub offset: Vec<Real>,
    /// Amplitude per state.
    pub amplitude: Vec<Real>,
    /// Angular frequency per state, rad/s.
    pub frequency_rad_s: Vec<Real>,
    /// Phase per state, rad.
    pub phase_rad: Vec<Real>,
}

impl Sinusoid {
    /// The paper's reference, v_d = 1.2, ω_d = 1.2 cos(kT).
    pub fn paper(dt_s: Real) -> Self {
        Sinusoid {
            dt_s,
            offset: vec![1.2, 0.0],
            amplitude: vec![0.0, 1.2],
            frequency_rad_s: vec![0.0, 1.0],
            phase_rad: vec![0.0, PI / 2.0],
        }
    }

    /// A constant reference.
    pub fn constant(dt_s: Real, value: Vec<Real>) -> Self {
        let n = value.len();
        Sinusoid {
            dt_s,
            offset: value,
            amplitude: vec![0.0; n],
            frequency_rad_s: vec![0.0; n],
            phase_rad: vec![0.0; n],
        }
    }
}

impl Reference for Sinusoid {
    fn dim(&self) -> usize {
        self.offset.len()
    }
    fn desired(&self, step: usize, out: &mut [Real]) {
        let t = step as Real * self.dt_s;
        for (i, o) in out.iter_mut().enumerate() {
            // A constant channel (the paper's v_d) needs no sine: offset + 0 · sin = offset.
            *o = if self.amplitude[i] == 0.0 {
                self.offset[i]
            } else {
                self.offset[i]
                    + self.amplitude[i] * (self.frequency_rad_s[i] * t + self.phase_rad[i]).sin()
            };
        }
    }
}

/// The values of a reference at the steps asked for recently: a controller that reads ξ_d at
/// several nearby steps (now, previewed, delayed) computes each one once. Exact, since a
/// reference depends on the step alone. Allocates only in [`RecentDesired::new`].
#[derive(Debug, Clone)]
pub struct RecentDesired {
    dim: usize,
    steps: Vec<usize>,
    values: Vec<Real>,
}

impl RecentDesired {
    /// Room for the values at `capacity` different steps (a step shares its slot with the
    /// steps `capacity` apart).
    pub fn new(dim: usize, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        RecentDesired {
            dim,
            steps: vec![usize::MAX; capacity],
            values: vec![0.0; dim * capacity],
        }
    }

    /// ξ_d(`step`), from the memo or computed and remembered.
    ///
    /// ```
    /// use tdadp::reference::{RecentDesired, Reference, Sinusoid};
    /// let reference = Sinusoid::paper(0.001);
    /// let mut recent = RecentDesired::new(2, 8);
    /// let mut direct = [0.0; 2];
    /// reference.desired(1234, &mut direct);
    /// assert_eq!(recent.get(&reference, 1234), &direct[..]);
    /// assert_eq!(recent.get(&reference, 1234), &direct[..]);
    /// ```
    pub fn get(&mut self, reference: &dyn Reference, step: usize) -> &[Real] {
        let slot = step % self.steps.len();
        let values = &mut self.values[slot * self.dim..(slot + 1) * self.dim];
        if self.steps[slot] != step {
            reference.desired(step, values);
            self.steps[slot] = step;
        }
        values
    }
}

/// A figure-eight path as speed and yaw-rate profiles: the lemniscate of Gerono
/// `x = a sin(wt)`, `y = (a/2) sin(2wt)`, so `v = |ṗ|` and `ω = (ẋÿ − ẏẍ)/v²`.
/// The speed never vanishes (v ≥ a w), so the path is smooth and closes after one period.
#[derive(Debug, Clone)]
pub struct FigureEight {
    /// Sampling period, s.
    pub dt_s: Real,
    /// Half-width a, m.
    pub size_m: Real,
    /// Period 2π/w, s.
    pub period_s: Real,
}

impl Reference for FigureEight {
    fn dim(&self) -> usize {
        2
    }
    fn desired(&self, step: usize, out: &mut [Real]) {
        let t = step as Real * self.dt_s;
        let w = 2.0 * PI / self.period_s;
        let a = self.size_m;
        let (s1, c1) = (w * t).sin_cos();
        let (s2, c2) = (2.0 * w * t).sin_cos();
        let (dx, dy) = (a * w * c1, a * w * c2);
        let (ddx, ddy) = (-a * w * w * s1, -2.0 * a * w * w * s2);
        let speed2 = dx * dx + dy * dy;
        out[0] = speed2.sqrt();
        out[1] = (dx * ddy - dy * ddx) / speed2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_reference_is_1_2_and_1_2_cos_kt() {
        let r = Sinusoid::paper(0.001);
        let mut out = [0.0; 2];
        for k in [0usize, 1, 500, 12_345] {
            r.desired(k, &mut out);
            let t = k as Real * 0.001;
            assert_relative_eq!(out[0], 1.2, epsilon = 1e-15);
            // sin(t + π/2) = cos t up to one rounding of the phase.
            assert_relative_eq!(out[1], 1.2 * t.cos(), epsilon = 1e-12);
        }
    }

    #[test]
    fn figure_eight_closes_after_one_period() {
        // Integrate the unicycle with the profiles over one period: the pose must return to
        // the start. Euler with T = 1 ms has an O(T) global error: 1e-3 · path length (≈ 25 m)
        // bounds it by a few cm.
        let dt = 0.001;
        let r = FigureEight {
            dt_s: dt,
            size_m: 2.0,
            period_s: 20.0,
        };
        let (mut x, mut y, mut phi) = (0.0, 0.0, 0.0);
        let mut out = [0.0; 2];
        let mut max_dist: Real = 0.0;
        for k in 0..20_000 {
            r.desired(k, &mut out);
            x += dt * out[0] * Real::cos(phi);
            y += dt * out[0] * Real::sin(phi);
            phi += dt * out[1];
            max_dist = max_dist.max((x * x + y * y).sqrt());
        }
        // The lobes reach a = 2 m from the crossing point where the path starts.
        assert!(
            max_dist > 1.9,
            "the path should span the lemniscate, got {max_dist}"
        );
        assert!((x * x + y * y).sqrt() < 0.05, "did not close: ({x}, {y})");
        assert!(phi.abs() < 1e-2, "heading did not return: {phi}");
    }
}

plain_setting!(ConstantReference, SinusoidReference, FigureEightReference);
