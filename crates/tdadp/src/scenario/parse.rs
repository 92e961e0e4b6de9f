//! From TOML text (plus `--set key=value` overrides) to typed values, with errors that name the
//! dotted key.

use crate::error::ConfigError;
use serde::de::DeserializeOwned;
use toml::{Table, Value};

/// Parses TOML text into a table; a syntax error names the line and column.
pub fn parse_table(text: &str, origin: &str) -> Result<Table, ConfigError> {
    text.parse::<Table>().map_err(|e| {
        let position = e
            .span()
            .map(|span| {
                let before = &text[..span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before
                    .rfind('\n')
                    .map_or(before.len(), |p| before.len() - p - 1)
                    + 1;
                format!(" at line {line}, column {col}")
            })
            .unwrap_or_default();
        ConfigError::Parse {
            message: format!(
                "{origin}: TOML syntax error{position}: {}",
                one_line(e.message())
            ),
        }
    })
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Parses the value of a `--set key=value` override: a TOML value if it is one (`1.5`, `[1, 2]`,
/// `"text"`, `true`), otherwise the bare text as a string (`--set controller.kind=pid`).
pub fn parse_override_value(text: &str) -> Value {
    match format!("v = {text}").parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| Value::String(text.into())),
        Err(_) => Value::String(text.into()),
    }
}

/// Sets `key` (dotted path) in `table` to `value`, creating intermediate tables.
pub fn set_dotted(table: &mut Table, key: &str, value: Value) -> Result<(), ConfigError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ConfigError::invalid(
            "--set",
            key,
            "a dotted key such as plant.mass_kg",
        ));
    }
    let mut current = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = current
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        current = match entry {
            Value::Table(t) => t,
            _ => {
                return Err(ConfigError::invalid(
                    parts[..=i].join("."),
                    key,
                    "a table (this key holds a value, so it has no sub-keys)",
                ));
            }
        };
    }
    current.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Deserializes `value` into `T`; an error names the dotted key under `prefix`.
pub fn from_value<T: DeserializeOwned>(value: Value, prefix: &str) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let inner = one_line(&e.inner().to_string());
        let path = e.path().to_string();
        let key = match (prefix.is_empty(), path == ".") {
            (true, _) => path,
            (false, true) => prefix.to_string(),
            (false, false) => format!("{prefix}.{path}"),
        };
        ConfigError::Parse {
            message: format!("`{key}`: {inner}"),
        }
    })
}

/// The `kind` string of a table section (with a default when absent).
pub fn kind_of(
    section: &Value,
    prefix: &str,
    default: Option<&str>,
) -> Result<String, ConfigError> {
    match section.get("kind") {
        Some(Value::String(s)) => Ok(s.clone()),
        Some(other) => Err(ConfigError::Parse {
            message: format!(
                "`{prefix}.kind`: expected a string, found {}",
                other.type_str()
            ),
        }),
        None => default
            .map(str::to_string)
            .ok_or_else(|| ConfigError::Parse {
                message: format!("`{prefix}.kind`: missing (every [{prefix}] needs a kind)"),
            }),
    }
}

/// Removes `key` from a table section and deserializes it (None if absent).
pub fn take<T: DeserializeOwned>(
    section: &mut Table,
    key: &str,
    prefix: &str,
) -> Result<Option<T>, ConfigError> {
    section
        .remove(key)
        .map(|v| from_value(v, &format!("{prefix}.{key}")))
        .transpose()
}
