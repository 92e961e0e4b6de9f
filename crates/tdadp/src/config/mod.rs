//! Reading the scenario format: typed values from TOML whose errors name the dotted key, the
//! value and what is allowed, in one line.
//!
//! Every component's settings are plain serde structs (`deny_unknown_fields`, defaults from
//! `Default`). Three helpers keep the messages exact where serde alone would not:
//!
//! - [`from_value`] deserializes a section and names the full dotted key of any error;
//! - [`table`] (for `#[serde(deserialize_with)]`) accepts a nested section only as a table,
//!   never as an array read by position, and keeps the error's location inside it;
//! - `kinded!` declares an enum whose variants are chosen by a `kind` key (`kind = "sine"` with
//!   the variant's own keys, or just the kind's name as a string): a key that belongs to another
//!   kind is an error naming it, and the resolved form holds only the chosen kind's keys.
//!
//! The unknown-key message lists the keys valid at that level.

mod checks;
#[macro_use]
pub mod keys;

pub use checks::*;
pub use keys::{KeyRow, Rule, Setting, key_table};

use crate::error::ConfigError;
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use toml::{Table, Value};

/// Marks an error raised inside a nested section: `MARK sub-path MARK message`, so that the
/// section's own location and the location inside it join into one dotted key.
const MARK: char = '\u{1}';

/// `a.b`, leaving out empty parts.
pub fn join(a: &str, b: &str) -> String {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.to_string(),
        (_, true) => a.to_string(),
        _ => format!("{a}.{b}"),
    }
}

/// The keys of a serde "expected" list (`` `a`, `b` ``, `` `a` or `b` ``), plain.
fn listed_keys(expected: &str) -> String {
    expected
        .replace(" or ", ", ")
        .replace('`', "")
        .trim()
        .to_string()
}

/// One line, without the toml crate's own location suffix, with serde's unknown-field
/// message in the project's words.
fn clean(raw: &str) -> String {
    let raw = raw.split("\nin `").next().unwrap_or(raw);
    let line = raw.split_whitespace().collect::<Vec<_>>().join(" ");
    if let Some(rest) = line.strip_prefix("unknown field `") {
        let valid = match rest.split_once("`, ") {
            Some((_, tail)) if tail.starts_with("there are no fields") => "none".to_string(),
            Some((_, tail)) => listed_keys(
                tail.strip_prefix("expected one of ")
                    .or_else(|| tail.strip_prefix("expected "))
                    .unwrap_or(tail),
            ),
            None => String::new(),
        };
        return format!("unknown key (keys valid here: {valid})");
    }
    clip_quoted(&line)
}

/// The message with every quoted value (`"…"` or `` `…` ``) longer than 60 characters cut to
/// 60 (serde echoes values whole: a 50 MB string would make a 50 MB line).
pub(crate) fn clip_quoted(line: &str) -> String {
    let mut out = String::with_capacity(line.len().min(4096));
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        out.push(c);
        if c != '"' && c != '`' {
            continue;
        }
        let mut inner = String::new();
        let mut closed = false;
        let mut escaped = false;
        for d in chars.by_ref() {
            if d == c && !escaped {
                closed = true;
                break;
            }
            escaped = c == '"' && d == '\\' && !escaped;
            if inner.len() < 1024 {
                inner.push(d);
            }
        }
        out.push_str(&truncated(&inner));
        if closed {
            out.push(c);
        }
    }
    out
}

/// (location relative to the deserialized value, message) of an error found at `path`.
fn locate(path: &str, raw: &str) -> (String, String) {
    let path = if path == "." { "" } else { path };
    if let Some((sub, message)) = raw
        .strip_prefix(MARK)
        .and_then(|rest| rest.split_once(MARK))
    {
        return (join(path, sub), clean(message));
    }
    (path.to_string(), clean(raw))
}

fn marked<E: serde::de::Error>(sub: &str, message: impl std::fmt::Display) -> E {
    E::custom(format!("{MARK}{sub}{MARK}{message}"))
}

/// Deserializes `value` (the section at dotted path `prefix`) into `T`; an error names the
/// full dotted key.
pub fn from_value<T: DeserializeOwned>(value: Value, prefix: &str) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let (key, message) = locate(&e.path().to_string(), &e.inner().to_string());
        ConfigError::parse(join(prefix, &key), message)
    })
}

/// A built-in kind's settings from its table without `kind` (as a registry's `read` gets it):
/// `kind` put back and the whole read as the built-ins' `kinded!` enum `E`, so that its
/// messages name the kind as they always did. Shared by the reference and delay-profile
/// registries.
pub(crate) fn read_builtin<E: DeserializeOwned>(
    value: Value,
    path: &str,
    kind: &str,
) -> Result<E, ConfigError> {
    let mut table = Table::new();
    table.insert("kind".into(), Value::String(kind.into()));
    if let Value::Table(rest) = value {
        table.extend(rest);
    }
    from_value(Value::Table(table), path)
}

/// Deserializes a nested value, keeping the location of an error inside it.
fn nested<T: DeserializeOwned, E: serde::de::Error>(value: Value) -> Result<T, E> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let (sub, message) = locate(&e.path().to_string(), &e.inner().to_string());
        marked(&sub, message)
    })
}

/// For `#[serde(deserialize_with = "crate::config::table")]` on a field whose value is a
/// section: only a table is accepted (serde would read an array into a struct by position).
pub fn table<'de, D: Deserializer<'de>, T: DeserializeOwned>(d: D) -> Result<T, D::Error> {
    let value = Value::deserialize(d)?;
    if !value.is_table() {
        return Err(D::Error::custom(format!(
            "expected a table, found {}",
            value.type_str()
        )));
    }
    nested(value)
}

/// The same for an optional section.
pub fn optional_table<'de, D: Deserializer<'de>, T: DeserializeOwned>(
    d: D,
) -> Result<Option<T>, D::Error> {
    table(d).map(Some)
}

/// A kinded value's kind and its other keys (see the module docs); `kinds` are the allowed
/// kinds.
#[doc(hidden)]
pub fn kind_and_rest<'de, D: Deserializer<'de>>(
    d: D,
    kinds: &[&str],
) -> Result<(String, Table), D::Error> {
    let allowed = || {
        kinds
            .iter()
            .map(|k| format!("\"{k}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (kind, rest) = match Value::deserialize(d)? {
        Value::String(s) => (s, Table::new()),
        Value::Table(mut t) => match t.remove("kind") {
            Some(Value::String(s)) => (s, t),
            Some(other) => {
                return Err(marked(
                    "kind",
                    format!("expected a string, found {}", other.type_str()),
                ));
            }
            None => return Err(marked("kind", format!("missing (one of {})", allowed()))),
        },
        other => {
            return Err(D::Error::custom(format!(
                "expected a kind name or a table with a `kind`, found {}",
                other.type_str()
            )));
        }
    };
    if !kinds.contains(&kind.as_str()) {
        return Err(marked(
            "kind",
            format!(
                "unknown kind \"{}\" (expected one of {})",
                truncated(&kind),
                allowed()
            ),
        ));
    }
    Ok((kind, rest))
}

/// A kinded value's own keys, as the variant's settings; a key of another kind is named.
#[doc(hidden)]
pub fn nested_kind<T: DeserializeOwned, E: serde::de::Error>(
    rest: Table,
    kind: &str,
) -> Result<T, E> {
    nested::<T, E>(Value::Table(rest)).map_err(|e: E| E::custom(kind_wording(&e.to_string(), kind)))
}

/// An unknown-key message inside a kinded value, in the words that name the kind.
fn kind_wording(text: &str, kind: &str) -> String {
    let text = text.replace(
        "unknown key (keys valid here: none)",
        &format!("unknown key for kind \"{kind}\" (it takes no other keys)"),
    );
    text.replace(
        "unknown key (keys valid here:",
        &format!("unknown key for kind \"{kind}\" (keys valid here: kind,"),
    )
}

/// The kind and the other keys of a kinded value at dotted path `path` whose kinds are an open
/// list (a registry's `kinds`), with the messages a `kinded!` value gives.
pub fn read_kind(value: Value, path: &str, kinds: &[&str]) -> Result<(String, Table), ConfigError> {
    kind_and_rest::<Value>(value, kinds).map_err(|e| {
        let (key, message) = locate("", &e.to_string());
        ConfigError::parse(join(path, &key), message)
    })
}

/// An error reading the settings of kind `kind` (after [`read_kind`]), in the words a
/// `kinded!` value's error uses: an unknown key names the kind.
pub fn for_kind(error: ConfigError, kind: &str) -> ConfigError {
    match error {
        ConfigError::Parse { key, message } => ConfigError::Parse {
            key,
            message: kind_wording(&message, kind),
        },
        other => other,
    }
}

/// Serializes a kinded value: just its kind when it has no settings, else a table with `kind`
/// first.
#[doc(hidden)]
pub fn serialize_kinded<S: Serializer, T: Serialize>(
    kind: &str,
    settings: &T,
    s: S,
) -> Result<S::Ok, S::Error> {
    use serde::ser::Error as _;
    let value = Value::try_from(settings).map_err(S::Error::custom)?;
    match value {
        Value::Table(t) if t.is_empty() => s.serialize_str(kind),
        Value::Table(t) => {
            let mut out = Table::new();
            out.insert("kind".into(), Value::String(kind.into()));
            out.extend(t);
            out.serialize(s)
        }
        _ => Err(S::Error::custom("kinded settings must be a struct")),
    }
}

/// The settings of a kind that has none.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoSettings {}

/// Declares the object trait `$object` of a boxed settings trait `$settings` (its TOML keys, a
/// boxed copy, `Any`) with one blanket implementation for every `Clone + Serialize + 'static`
/// settings type, and `Clone` for `Box<dyn $settings>`: plants, models and controllers get
/// these from their derives, none writes them by hand. (`$settings: $object` is declared by
/// the settings trait; a generic object trait cannot be, the supertrait would name itself.)
macro_rules! settings_object {
    ($(#[$meta:meta])* $vis:vis trait $object:ident for dyn $settings:ident) => {
        $(#[$meta])*
        $vis trait $object {
            /// The settings as TOML keys (the resolved scenario: every key that applies).
            fn to_table(&self) -> toml::Table;
            /// A boxed copy.
            fn clone_box(&self) -> Box<dyn $settings>;
            /// The settings as `Any`, to read a particular kind's settings.
            fn as_any(&self) -> &dyn std::any::Any;
        }

        impl<T: $settings + Clone + serde::Serialize + 'static> $object for T {
            fn to_table(&self) -> toml::Table {
                match toml::Value::try_from(self) {
                    Ok(toml::Value::Table(t)) => t,
                    _ => toml::Table::new(),
                }
            }
            fn clone_box(&self) -> Box<dyn $settings> {
                Box::new(self.clone())
            }
            fn as_any(&self) -> &dyn std::any::Any {
                self
            }
        }

        impl Clone for Box<dyn $settings> {
            fn clone(&self) -> Self {
                self.clone_box()
            }
        }
    };
}

/// Declares an enum chosen by a `kind` key; see the module docs. Every variant holds its
/// settings struct (`NoSettings` for none).
macro_rules! kinded {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $kind:literal => $variant:ident($settings:ty) ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant($settings) ),+
        }

        impl $name {
            /// The kinds, as a scenario names them.
            pub const KINDS: &'static [&'static str] = &[$($kind),+];

            /// This value's kind.
            pub fn kind(&self) -> &'static str {
                match self {
                    $( $name::$variant(_) => $kind ),+
                }
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                match self {
                    $( $name::$variant(settings) => {
                        $crate::config::serialize_kinded($kind, settings, s)
                    } ),+
                }
            }
        }

        impl $crate::config::Setting for $name {
            fn check_value(
                &self,
                key: &str,
                rule: $crate::config::Rule,
            ) -> Result<(), $crate::error::ConfigError> {
                match self {
                    $( $name::$variant(settings) => {
                        $crate::config::Setting::check_value(settings, key, rule)
                    } ),+
                }
            }

            fn check_lengths(
                &self,
                key: &str,
                n: usize,
            ) -> Result<(), $crate::error::ConfigError> {
                match self {
                    $( $name::$variant(settings) => {
                        $crate::config::Setting::check_lengths(settings, key, n)
                    } ),+
                }
            }

            fn key_rows(_kind: &str) -> Vec<$crate::config::KeyRow> {
                let mut rows = Vec::new();
                $( rows.extend(<$settings as $crate::config::Setting>::key_rows($kind)); )+
                rows
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let (kind, rest) = $crate::config::kind_and_rest(d, Self::KINDS)?;
                $( if kind == $kind {
                    return $crate::config::nested_kind(rest, $kind).map($name::$variant);
                } )+
                unreachable!("kind_and_rest accepts only the listed kinds")
            }
        }
    };
}

pub use crate::error::{truncated, truncated_to};

/// How a kind (of plant, of controller) reads its settings from the table at a dotted path.
pub type ReadSettings<T> = fn(toml::Value, &str) -> Result<Box<T>, ConfigError>;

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
                    .map_or(before.chars().count(), |p| before[p + 1..].chars().count())
                    + 1;
                format!(" at line {line}, column {col}")
            })
            .unwrap_or_default();
        ConfigError::Parse {
            key: None,
            message: format!(
                "{}: TOML syntax error{position}: {}",
                truncated(origin),
                clean(e.message())
            ),
        }
    })
}

/// Parses the value of a `--set key=value` override: a TOML value if it is one (`1.5`, `[1, 2]`,
/// `"text"`, `true`), otherwise the bare text as a string (`--set controller.kind=pid`).
pub fn parse_override_value(text: &str) -> Value {
    match format!("v = {text}").parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| Value::String(text.into())),
        Err(_) => Value::String(text.into()),
    }
}

/// The longest dotted key an override may name (deeper than any scenario key by far).
const MAX_KEY_PARTS: usize = 16;

/// Sets `key` (dotted path) in `table` to `value`, creating intermediate tables. A kind given
/// as a plain string (`profile = "jump"`) becomes a table with that kind when a key below it is
/// set, so `--set plant.delay.profile.hold_steps=5` works on either form.
pub fn set_dotted(table: &mut Table, key: &str, value: Value) -> Result<(), ConfigError> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.trim().is_empty()) || parts.len() > MAX_KEY_PARTS {
        return Err(ConfigError::invalid(
            "--set",
            key,
            format!("a dotted key such as plant.mass_kg (at most {MAX_KEY_PARTS} parts)"),
        ));
    }
    let mut current = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = current
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        if let Value::String(kind) = entry {
            let mut t = Table::new();
            t.insert("kind".into(), Value::String(std::mem::take(kind)));
            *entry = Value::Table(t);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The span 2a of a uniform draw on [−a, a] is finite exactly when a ≤ f64::MAX / 2
    /// (≈ 8.99e307): 8e307 passes; 1.7e308 (finite, but 2a = ∞), 0 and NaN are refused by key.
    #[test]
    fn a_half_width_is_refused_when_its_span_overflows() {
        assert!(half_width("k", 8e307).is_ok());
        for bad in [1.7e308, 0.0, f64::NAN] {
            let e = half_width("controller.reset_amplitude", bad).unwrap_err();
            assert_eq!(e.key(), Some("controller.reset_amplitude"), "{bad}: {e}");
        }
    }

    settings! {
        /// A test section.
        struct Wave {
            /// Its period.
            period_s: f64 = 0.0; "s"; Rule::NON_NEGATIVE,
        }
    }

    kinded! {
        /// A test enum.
        enum Shape {
            "flat" => Flat(NoSettings),
            "wave" => Wave(Wave),
        }
    }

    #[derive(Debug, Deserialize, Serialize)]
    #[serde(deny_unknown_fields)]
    struct Holder {
        shape: Shape,
        #[serde(deserialize_with = "table")]
        inner: Wave,
    }

    fn parse(text: &str) -> Result<Holder, ConfigError> {
        from_value(Value::Table(text.parse::<Table>().unwrap()), "top")
    }

    #[test]
    fn kinded_values_read_a_kind_name_or_a_table_and_name_stray_keys() {
        let h = parse("shape = \"flat\"\n[inner]\nperiod_s = 1.0").unwrap();
        assert_eq!(h.shape, Shape::Flat(NoSettings {}));
        assert_eq!(h.shape.kind(), "flat");
        let h = parse("shape = { kind = \"wave\", period_s = 2.0 }\ninner = { period_s = 1.0 }")
            .unwrap();
        assert_eq!(h.shape, Shape::Wave(Wave { period_s: 2.0 }));
        let err = parse("shape = { kind = \"flat\", period_s = 2.0 }\ninner = {}")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`top.shape.period_s`") && err.contains("unknown key for kind \"flat\""),
            "{err}"
        );
        let err = parse("shape = \"round\"\ninner = {}")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`top.shape.kind`") && err.contains("\"wave\""),
            "{err}"
        );
        let err = parse("shape = { kind = \"wave\", period_s = \"x\" }\ninner = {}")
            .unwrap_err()
            .to_string();
        assert!(err.contains("`top.shape.period_s`: invalid type"), "{err}");
    }

    #[test]
    fn a_section_given_as_an_array_is_refused_not_read_by_position() {
        let err = parse("shape = \"flat\"\ninner = [1.0]")
            .unwrap_err()
            .to_string();
        assert!(err.contains("`top.inner`: expected a table"), "{err}");
        let err = parse("shape = \"flat\"\n[inner]\ncolour = 1")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`top.inner.colour`: unknown key (keys valid here: period_s)"),
            "{err}"
        );
    }

    #[test]
    fn kinded_values_serialize_to_what_they_were_read_from() {
        let h = parse("shape = { kind = \"wave\", period_s = 2.0 }\ninner = { period_s = 1.0 }")
            .unwrap();
        let text = toml::to_string(&h).unwrap();
        assert!(text.contains("kind = \"wave\""), "{text}");
        let again = parse(&text).unwrap();
        assert_eq!(again.shape, h.shape);
        let flat = toml::to_string(&parse("shape = \"flat\"\ninner = {}").unwrap()).unwrap();
        assert!(flat.contains("shape = \"flat\""), "{flat}");
    }

    #[test]
    fn set_dotted_turns_a_kind_name_into_a_table_below_it() {
        let mut t: Table = "shape = \"wave\"".parse().unwrap();
        set_dotted(&mut t, "shape.period_s", Value::Float(3.0)).unwrap();
        let h: Holder = {
            t.insert("inner".into(), Value::Table(Table::new()));
            from_value(Value::Table(t), "").unwrap()
        };
        assert_eq!(h.shape, Shape::Wave(Wave { period_s: 3.0 }));
        let deep = vec!["a"; 70_000].join(".");
        assert!(set_dotted(&mut Table::new(), &deep, Value::Integer(1)).is_err());
    }
}
