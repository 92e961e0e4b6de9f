//! The conditions of the objective: constant delays at the corners of the declared bounds and
//! the declared time-varying profile itself, duplicates dropped.

use crate::delay::{DelayConfig, DelayProfile};
use serde::Serialize;

/// One condition of the objective.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// E.g. `T1=16,T2=14` or `profile random-walk`.
    pub label: String,
    /// The delays of this condition.
    pub delay: DelayConfig,
}

/// A constant delay (T1, T2) on top of `declared` (its histories kept).
pub fn constant_delay(declared: &DelayConfig, t1: usize, t2: usize) -> DelayConfig {
    DelayConfig {
        state_nominal: declared.state_nominal.min(t1),
        state_min: t1,
        state_max: t1,
        input_nominal: declared.input_nominal.min(t2),
        input_min: t2,
        input_max: t2,
        profile: DelayProfile::constant(),
        ..declared.clone()
    }
}

/// The conditions of the declared uncertainty: the four corners and the profile, deduplicated.
pub fn conditions(declared: &DelayConfig) -> Vec<Condition> {
    let mut out: Vec<Condition> = Vec::new();
    for t1 in [declared.state_min, declared.state_max] {
        for t2 in [declared.input_min, declared.input_max] {
            let delay = constant_delay(declared, t1, t2);
            if !out.iter().any(|c| c.delay == delay) {
                out.push(Condition {
                    label: format!("T1={t1},T2={t2}"),
                    delay,
                });
            }
        }
    }
    let varying = !declared.profile.is_constant()
        && (declared.state_min != declared.state_max || declared.input_min != declared.input_max);
    if varying {
        out.push(Condition {
            label: format!("profile {}", declared.profile.kind()),
            delay: declared.clone(),
        });
    }
    out
}

/// Samples the square declared condition holds each corner (0.5 s at 1 kHz: after each jump
/// the loop has time to settle, and a 25 s tail sees 12 cycles).
pub const SQUARE_HOLD_STEPS: usize = 500;

/// Whether the true delays `truth` lie inside the declared bounds `declared` (both delays,
/// every value they can take).
pub fn inside(truth: &DelayConfig, declared: &DelayConfig) -> bool {
    truth.state_min >= declared.state_min
        && truth.state_max <= declared.state_max
        && truth.input_min >= declared.input_min
        && truth.input_max <= declared.input_max
}

/// Delay bounds in words: `T1 ∈ [16, 20], T2 ∈ [10, 14] samples, random-walk`.
pub fn describe(d: &DelayConfig) -> String {
    format!(
        "T1 ∈ [{}, {}], T2 ∈ [{}, {}] samples, {}",
        d.state_min,
        d.state_max,
        d.input_min,
        d.input_max,
        d.profile.kind()
    )
}
