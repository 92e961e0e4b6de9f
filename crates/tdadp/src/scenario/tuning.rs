//! `[tuning]`: what a comparison may use to tune its baselines on this scenario — the seeds of
//! the tuning runs and the delay uncertainty the designer was told (docs/method.md §8).

use crate::delay::{DelayConfig, DelayProfile, DelayProfileSettings};
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};

/// The most tuning seeds a scenario may list (every candidate runs on each).
pub const MAX_TUNING_SEEDS: usize = 100;

/// `[tuning]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TuningConfig {
    /// Seeds of the tuning runs (default 1001–1005); a comparison refuses evaluation seeds
    /// among them.
    pub seeds: Vec<u64>,
    /// The delay bounds and profile the baselines are tuned for (default: the plant's true
    /// `[plant.delay]`). A scenario about a wrong delay estimate declares here what the
    /// designer believed, so that the baselines are not tuned on the truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub declared_delay: Option<DeclaredDelay>,
}

impl Default for TuningConfig {
    fn default() -> Self {
        TuningConfig {
            seeds: (1001..=1005).collect(),
            declared_delay: None,
        }
    }
}

/// `[tuning.declared_delay]`: bounds of the total delays, samples, and how they move.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeclaredDelay {
    /// Lower bound of T1.
    pub state_min: usize,
    /// Upper bound of T1.
    pub state_max: usize,
    /// Lower bound of T2.
    pub input_min: usize,
    /// Upper bound of T2.
    pub input_max: usize,
    /// How the delays move inside the bounds (default `constant`).
    #[serde(default = "constant")]
    pub profile: Box<dyn DelayProfileSettings>,
}

/// Every key equal (written out: a derive cannot compare the profile object).
impl PartialEq for DeclaredDelay {
    fn eq(&self, other: &Self) -> bool {
        let bounds = |d: &Self| [d.state_min, d.state_max, d.input_min, d.input_max];
        bounds(self) == bounds(other) && self.profile.eq(&other.profile)
    }
}

fn constant() -> Box<dyn DelayProfileSettings> {
    DelayProfile::constant()
}

impl TuningConfig {
    /// The declared delays as a delay configuration on top of the true one (its nominal parts
    /// lowered where a declared bound lies below them, its histories kept).
    pub fn declared(&self, truth: &DelayConfig) -> DelayConfig {
        match &self.declared_delay {
            None => truth.clone(),
            Some(d) => DelayConfig {
                state_nominal: truth.state_nominal.min(d.state_min),
                state_min: d.state_min,
                state_max: d.state_max,
                input_nominal: truth.input_nominal.min(d.input_min),
                input_min: d.input_min,
                input_max: d.input_max,
                profile: d.profile.clone(),
                ..truth.clone()
            },
        }
    }

    /// Checks the seeds and the declared bounds.
    pub fn check(&self) -> Result<(), ConfigError> {
        if self.seeds.is_empty() || self.seeds.len() > MAX_TUNING_SEEDS {
            return Err(ConfigError::invalid(
                "tuning.seeds",
                format!("{} seeds", self.seeds.len()),
                format!("1 ..= {MAX_TUNING_SEEDS} seeds"),
            ));
        }
        if let Some(i) = (1..self.seeds.len()).find(|&i| self.seeds[..i].contains(&self.seeds[i])) {
            return Err(ConfigError::invalid(
                format!("tuning.seeds[{i}]"),
                self.seeds[i],
                "distinct seeds (a repeated seed repeats a run)",
            ));
        }
        if let Some(d) = &self.declared_delay {
            for (which, min, max) in [
                ("state", d.state_min, d.state_max),
                ("input", d.input_min, d.input_max),
            ] {
                if max < min || max > crate::delay::MAX_DELAY_STEPS {
                    return Err(ConfigError::invalid(
                        format!("tuning.declared_delay.{which}_max"),
                        max,
                        format!(
                            "≥ tuning.declared_delay.{which}_min = {min} and ≤ {}",
                            crate::delay::MAX_DELAY_STEPS
                        ),
                    ));
                }
            }
            d.profile.check("tuning.declared_delay")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 21: `hold_steps = 0` in the declared profile passed `check`, and `compare`
    /// reported untuned default gains as tuned.
    #[test]
    fn a_declared_profile_without_a_hold_is_refused() {
        for (kind, key) in [
            ("jump", "hold_steps"),
            ("random-walk", "hold_steps"),
            ("sine", "period_steps"),
        ] {
            let text = format!(
                "state_min = 1\nstate_max = 3\ninput_min = 1\ninput_max = 3\n[profile]\nkind = \"{kind}\"\n{key} = 0\n"
            );
            let d: DeclaredDelay = toml::from_str(&text).unwrap();
            let t = TuningConfig {
                declared_delay: Some(d),
                ..TuningConfig::default()
            };
            let e = t.check().unwrap_err();
            assert_eq!(
                e.key(),
                Some(format!("tuning.declared_delay.profile.{key}").as_str())
            );
        }
    }

    #[test]
    fn a_declaration_replaces_the_bounds_and_keeps_the_rest() {
        let truth = crate::scenario::presets::load("paper-mismatch")
            .unwrap()
            .delay;
        let t = TuningConfig {
            declared_delay: Some(DeclaredDelay {
                state_min: 14,
                state_max: 20,
                input_min: 8,
                input_max: 14,
                profile: constant(),
            }),
            ..TuningConfig::default()
        };
        let d = t.declared(&truth);
        assert_eq!(
            (d.state_min, d.state_max, d.input_min, d.input_max),
            (14, 20, 8, 14)
        );
        // paper's nominal parts are 15 and 10: lowered to the declared lower bounds.
        assert_eq!((d.state_nominal, d.input_nominal), (14, 8));
        assert_eq!(TuningConfig::default().declared(&truth), truth);
    }

    #[test]
    fn bad_declarations_name_their_key() {
        let mut t = TuningConfig {
            seeds: vec![1, 2, 1],
            ..TuningConfig::default()
        };
        assert!(
            t.check()
                .unwrap_err()
                .to_string()
                .contains("tuning.seeds[2]")
        );
        t.seeds = vec![1];
        t.declared_delay = Some(DeclaredDelay {
            state_min: 20,
            state_max: 16,
            input_min: 10,
            input_max: 14,
            profile: constant(),
        });
        let e = t.check().unwrap_err().to_string();
        assert!(e.contains("tuning.declared_delay.state_max"), "{e}");
    }
}
