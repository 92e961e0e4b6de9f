//! Version 1 → version 2 of the scenario format (`tdadp scenario upgrade FILE`).
//!
//! What changed (CHANGELOG.md): a `schema` key; settings that belong to one kind of something
//! moved under it, so that a key of another kind is an error —
//!
//! | version 1 | version 2 |
//! |---|---|
//! | `plant.soil.k_rc_step_time_s`, `k_rc_after_step` | `plant.soil.change = { time_s, k_rc }` |
//! | `plant.slope.kind` and all slope keys | only the chosen kind's keys |
//! | `plant.delay.profile`, `hold_steps` | `profile = "constant"` or `{ kind, hold_steps }` (`period_steps` for `sine`) |
//! | `reference.*` | only the chosen kind's keys |
//! | `controller.kind` (inside every controller) | unchanged |
//! | pid `anti_windup`, `anti_windup_time_s` | `anti_windup = "none"` or `{ kind = "back-calculation", time_s }` |
//! | regulator `q0`, `resistance_basis`, `resistance_rate`, `disturbance_inputs` | `resistance = { q0, basis, rate, disturbance_inputs }` |
//! | tracker `critic_law`, `ls_forgetting`, `ls_initial_covariance` | `critic_law = "gradient"` or `{ kind = "least-squares", forgetting, initial_covariance }` |
//! | tracker `initial_policy`, `critic_from_design`, `initial_critic`, `initial_action` | `initial_policy = { kind = "paper", critic, action }` or `{ kind = "lqr", critic = "design" \| [..] }` |
//! | tracker `p0`, `p0_auto` | `p0 = number` or `"auto"` |
//! | tracker `window = 0` | `window` left out |
//!
//! Keys a version-1 file gave for another kind than the chosen one (which version 1 ignored)
//! are dropped. Values are kept as given; defaults are not filled in.

use super::SCHEMA_VERSION;
use crate::error::ConfigError;
use toml::{Table, Value};

/// The version-2 form of a version-1 scenario table (see the module docs).
pub fn upgrade(mut t: Table) -> Result<Table, ConfigError> {
    if let Some(v) = t.get("schema") {
        return Err(ConfigError::invalid(
            "schema",
            v.to_string(),
            "absent: only a version-1 file (without `schema`) can be upgraded",
        ));
    }
    if let Some(Value::Table(plant)) = t.get_mut("plant") {
        upgrade_plant(plant);
    }
    if let Some(Value::Table(reference)) = t.get_mut("reference") {
        let kind = kind(reference).unwrap_or_else(|| "paper".into());
        let keep: &[&str] = match kind.as_str() {
            "constant" => &["value"],
            "sinusoid" => &["offset", "amplitude", "frequency_rad_s", "phase_rad"],
            "figure-eight" => &["size_m", "period_s"],
            _ => &[],
        };
        retain(reference, keep);
    }
    if let Some(Value::Table(controller)) = t.get_mut("controller") {
        match kind(controller).as_deref() {
            Some("pid") => upgrade_pid(controller),
            Some("adp-regulator") => upgrade_regulator(controller),
            Some("adp-tracker") => upgrade_tracker(controller),
            _ => {}
        }
    }
    let mut out = Table::new();
    out.insert("schema".into(), Value::Integer(i64::from(SCHEMA_VERSION)));
    out.extend(t);
    Ok(out)
}

fn kind(t: &Table) -> Option<String> {
    t.get("kind").and_then(Value::as_str).map(str::to_string)
}

/// Keeps `kind` and the keys in `keep`.
fn retain(t: &mut Table, keep: &[&str]) {
    t.retain(|k, _| k == "kind" || keep.contains(&k));
}

fn upgrade_plant(plant: &mut Table) {
    if let Some(Value::Table(soil)) = plant.get_mut("soil") {
        let time = soil.remove("k_rc_step_time_s");
        let after = soil.remove("k_rc_after_step");
        if let (Some(time_s), Some(k_rc)) = (time, after) {
            let mut change = Table::new();
            change.insert("time_s".into(), time_s);
            change.insert("k_rc".into(), k_rc);
            soil.insert("change".into(), Value::Table(change));
        }
    }
    if let Some(Value::Table(slope)) = plant.get_mut("slope") {
        let keep: &[&str] = match kind(slope).as_deref() {
            Some("constant") => &["angle_deg", "heading_to_fall_line_deg"],
            Some("sine") => &["amplitude_deg", "period_s", "heading_to_fall_line_deg"],
            _ => &[],
        };
        retain(slope, keep);
        if slope.len() == 1 {
            let flat = slope.remove("kind").unwrap_or(Value::String("flat".into()));
            plant.insert("slope".into(), flat);
        }
    }
    if let Some(Value::Table(delay)) = plant.get_mut("delay") {
        let profile = delay
            .remove("profile")
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_else(|| "constant".into());
        let hold = delay.remove("hold_steps");
        let value = match (profile.as_str(), hold) {
            ("constant", _) | (_, None) => Value::String(profile),
            (other, Some(h)) => {
                let mut p = Table::new();
                p.insert("kind".into(), Value::String(other.into()));
                let key = if other == "sine" {
                    "period_steps"
                } else {
                    "hold_steps"
                };
                p.insert(key.into(), h);
                Value::Table(p)
            }
        };
        delay.insert("profile".into(), value);
    }
}

fn upgrade_pid(c: &mut Table) {
    let scheme = c
        .remove("anti_windup")
        .and_then(|v| v.as_str().map(str::to_string));
    let time = c.remove("anti_windup_time_s");
    let value = match (scheme.as_deref(), time) {
        (Some("none"), _) => Some(Value::String("none".into())),
        (_, Some(t)) => {
            let mut b = Table::new();
            b.insert("kind".into(), Value::String("back-calculation".into()));
            b.insert("time_s".into(), t);
            Some(Value::Table(b))
        }
        (Some(s), None) => Some(Value::String(s.into())),
        (None, None) => None,
    };
    if let Some(v) = value {
        c.insert("anti_windup".into(), v);
    }
}

fn upgrade_regulator(c: &mut Table) {
    let q0 = c.remove("q0");
    let moved: Vec<(&str, Option<Value>)> = [
        ("basis", "resistance_basis"),
        ("rate", "resistance_rate"),
        ("disturbance_inputs", "disturbance_inputs"),
    ]
    .into_iter()
    .map(|(new, old)| (new, c.remove(old)))
    .collect();
    if let Some(q0) = q0 {
        let mut r = Table::new();
        r.insert("q0".into(), q0);
        for (key, v) in moved {
            if let Some(v) = v {
                r.insert(key.into(), v);
            }
        }
        c.insert("resistance".into(), Value::Table(r));
    }
}

fn upgrade_tracker(c: &mut Table) {
    let law = c
        .remove("critic_law")
        .and_then(|v| v.as_str().map(str::to_string));
    let forgetting = c.remove("ls_forgetting");
    let covariance = c.remove("ls_initial_covariance");
    if let Some(law) = law {
        let value = if law == "least-squares" {
            let mut t = Table::new();
            t.insert("kind".into(), Value::String(law));
            if let Some(f) = forgetting {
                t.insert("forgetting".into(), f);
            }
            if let Some(p) = covariance {
                t.insert("initial_covariance".into(), p);
            }
            Value::Table(t)
        } else {
            Value::String(law)
        };
        c.insert("critic_law".into(), value);
    }
    let policy = c
        .remove("initial_policy")
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| "paper".into());
    let from_design = c
        .remove("critic_from_design")
        .and_then(|v| v.as_bool())
        .unwrap_or(true);
    let critic = c.remove("initial_critic");
    let action = c.remove("initial_action");
    let mut start = Table::new();
    start.insert("kind".into(), Value::String(policy.clone()));
    if policy == "lqr" {
        if !from_design {
            start.insert(
                "critic".into(),
                critic.unwrap_or_else(|| Value::Array(vec![Value::Float(0.02); 2])),
            );
        }
    } else {
        if let Some(v) = critic {
            start.insert("critic".into(), v);
        }
        if let Some(v) = action {
            start.insert("action".into(), v);
        }
    }
    c.insert(
        "initial_policy".into(),
        if start.len() == 1 {
            Value::String(policy)
        } else {
            Value::Table(start)
        },
    );
    let auto = c
        .remove("p0_auto")
        .and_then(|v| v.as_bool())
        .unwrap_or(false);
    if auto {
        c.insert("p0".into(), Value::String("auto".into()));
    }
    if c.get("window").and_then(Value::as_integer) == Some(0) {
        c.remove("window");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_version_1_tracker_file_upgrades_to_the_same_settings_in_version_2() {
        let v1: Table = r#"
name = "old"
[plant]
kind = "wmr"
[plant.soil]
k_rc_step_time_s = 10.0
k_rc_after_step = 0.2
[plant.slope]
kind = "flat"
amplitude_deg = 10.0
[plant.delay]
state_min = 16
state_max = 20
state_nominal = 15
profile = "random-walk"
hold_steps = 500
[controller]
kind = "adp-tracker"
critic_law = "least-squares"
ls_forgetting = 0.99
initial_policy = "lqr"
critic_from_design = false
initial_critic = [0.0, 0.0]
p0_auto = true
window = 0
"#
        .parse()
        .unwrap();
        let v2 = upgrade(v1).unwrap();
        let s = crate::scenario::Scenario::from_table(v2).unwrap();
        let table = s.to_table();
        let c = table["controller"].as_table().unwrap();
        assert_eq!(c["critic_law"]["kind"].as_str(), Some("least-squares"));
        assert_eq!(c["critic_law"]["forgetting"].as_float(), Some(0.99));
        assert_eq!(c["initial_policy"]["kind"].as_str(), Some("lqr"));
        assert_eq!(c["p0"].as_str(), Some("auto"));
        assert!(c.get("window").is_none());
        let p = table["plant"].as_table().unwrap();
        assert_eq!(p["soil"]["change"]["k_rc"].as_float(), Some(0.2));
        assert_eq!(p["slope"].as_str(), Some("flat"));
        assert_eq!(p["delay"]["profile"]["hold_steps"].as_integer(), Some(500));
    }

    #[test]
    fn a_version_2_file_is_not_upgraded_again() {
        let t: Table = "schema = 2".parse().unwrap();
        assert!(upgrade(t).is_err());
    }
}
