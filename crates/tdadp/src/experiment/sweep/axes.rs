//! Reading a sweep file: its `[parameters]` and `[zip.NAME]` axes (grids, ranges, random
//! draws, keys that vary together) and its `[controllers]`.

use crate::config::truncated;
use crate::error::ConfigError;
use crate::scenario::Scenario;
use toml::{Table, Value};

/// One axis of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Axis {
    /// One key over a list of values.
    Grid(Vec<Value>),
    /// One key, a uniform random draw in [lo, hi] per run.
    Uniform(f64, f64),
    /// Several keys that vary together, one list of values each (equal lengths).
    Zip(Vec<Vec<Value>>),
}

impl Axis {
    pub(super) fn len(&self) -> usize {
        match self {
            Axis::Grid(v) => v.len(),
            Axis::Uniform(..) => 1,
            Axis::Zip(v) => v.first().map_or(1, Vec::len),
        }
    }
}

pub(super) fn bad(key: &str, msg: impl std::fmt::Display) -> ConfigError {
    ConfigError::Parse {
        key: Some(key.to_string()),
        message: format!("sweep: `{}`: {msg}", truncated(key)),
    }
}

/// A list of values, or a random draw / integer range given as a table.
pub(super) fn read_axis(key: &str, value: &Value) -> Result<Option<Axis>, ConfigError> {
    Ok(Some(match value {
        Value::Array(values) if !values.is_empty() => Axis::Grid(values.clone()),
        Value::Array(_) => return Err(bad(key, "an empty list of values")),
        Value::Table(t) if t.contains_key("uniform") || t.contains_key("range") => {
            if t.len() != 1 {
                return Err(bad(
                    key,
                    "exactly one of { uniform = [a, b] } or { range = [a, b] }",
                ));
            }
            let name = if t.contains_key("uniform") {
                "uniform"
            } else {
                "range"
            };
            let pair = t[name]
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| bad(key, format!("{name} = [low, high]")))?;
            let num = |v: &Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
            let (a, b) = match (num(&pair[0]), num(&pair[1])) {
                (Some(a), Some(b))
                    if a.is_finite() && b.is_finite() && a < b && (b - a).is_finite() =>
                {
                    (a, b)
                }
                _ => {
                    return Err(bad(
                        key,
                        format!("{name} = [low, high] with finite low < high (and a finite span)"),
                    ));
                }
            };
            if name == "uniform" {
                Axis::Uniform(a, b)
            } else {
                // Integers beyond 2^53 are not exact in the file's numbers (and beyond i64
                // the range was cut to nothing: an empty sweep).
                const EXACT: f64 = (1u64 << 53) as f64;
                if a.fract() != 0.0
                    || b.fract() != 0.0
                    || b - a > 1e6
                    || a.abs() > EXACT
                    || b.abs() > EXACT
                {
                    return Err(bad(
                        key,
                        "range = [a, b] with integers a < b (b excluded) within ±2^53, at most 1e6 values",
                    ));
                }
                Axis::Grid((a as i64..b as i64).map(Value::Integer).collect())
            }
        }
        Value::Table(_) => return Ok(None),
        other => {
            return Err(bad(
                key,
                format!(
                    "a list of values, {{ uniform = [a, b] }} or {{ range = [a, b] }}, not {}",
                    other.type_str()
                ),
            ));
        }
    }))
}

/// Collects the axes of `[parameters]` (nested tables are dotted keys).
pub(super) fn collect_axes(
    prefix: &str,
    table: &Table,
    out: &mut Vec<(Vec<String>, Axis)>,
) -> Result<(), ConfigError> {
    for (k, value) in table {
        let key = crate::config::join(prefix, k);
        match read_axis(&key, value)? {
            Some(axis) => out.push((vec![key], axis)),
            None => collect_axes(&key, value.as_table().expect("a table"), out)?,
        }
    }
    Ok(())
}

/// The zipped axes of `[zip.NAME]` tables.
pub(super) fn collect_zips(
    table: &Table,
    out: &mut Vec<(Vec<String>, Axis)>,
) -> Result<(), ConfigError> {
    for (name, group) in table {
        let group = group.as_table().ok_or_else(|| {
            bad(
                &format!("zip.{name}"),
                "a table of keys with lists of values",
            )
        })?;
        let mut keys = Vec::new();
        let mut lists = Vec::new();
        for (k, values) in group {
            let key = format!("zip.{name}.{k}");
            match values {
                Value::Array(v) if !v.is_empty() => {
                    keys.push(k.clone());
                    lists.push(v.clone());
                }
                _ => return Err(bad(&key, "a non-empty list of values")),
            }
        }
        if lists.is_empty() {
            return Err(bad(&format!("zip.{name}"), "at least one key"));
        }
        if lists.iter().any(|l| l.len() != lists[0].len()) {
            return Err(bad(
                &format!("zip.{name}"),
                format!(
                    "lists of equal length (the keys vary together), not {:?}",
                    lists.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            ));
        }
        out.push((keys, Axis::Zip(lists)));
    }
    Ok(())
}

/// The `[controllers]` of a sweep (name → the `[controller]` table of a preset or file), or the
/// base scenario's own controller.
pub(super) fn read_controllers(
    value: Option<Value>,
    base: &Scenario,
    load: &dyn Fn(&str) -> Result<Scenario, ConfigError>,
) -> Result<Vec<(String, Value)>, ConfigError> {
    let mut controllers = Vec::new();
    match value {
        Some(Value::Table(c)) => {
            for (name, v) in c {
                let source = v.as_str().ok_or_else(|| {
                    bad(
                        &format!("controllers.{name}"),
                        "a preset name or scenario file",
                    )
                })?;
                let table = load(source)?.to_table();
                controllers.push((name, table["controller"].clone()));
            }
        }
        None => {}
        Some(_) => return Err(bad("controllers", "a table of name = preset or file")),
    }
    if controllers.is_empty() {
        controllers.push((
            base.controller.kind().to_string(),
            base.to_table()["controller"].clone(),
        ));
    }
    Ok(controllers)
}
