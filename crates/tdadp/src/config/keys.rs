//! One declaration per key: [`settings!`](crate::settings) writes a settings struct from a list
//! of keys, each given once with its type, default, unit, allowed range and doc.
//!
//! From that one list come the struct (serde, `deny_unknown_fields`, defaults), its `Default`,
//! the range checks with dotted keys ([`Setting::check_value`]), and the rows of its key table in
//! docs/scenario.md ([`Setting::key_rows`], written by [`key_table`]; a test fails when the file
//! is stale). Cross-field rules stay code beside the struct.
//!
//! ```
//! use tdadp::config::{Rule, Setting};
//!
//! tdadp::settings! {
//!     /// A toy section.
//!     pub struct Toy {
//!         /// Gain per channel.
//!         gain: [f64; 2] = [1.0, 2.0]; "1/s"; Rule::NON_NEGATIVE,
//!         /// Samples to wait.
//!         wait: usize = 3; "samples"; Rule::samples(10),
//!     }
//! }
//!
//! let mut toy = Toy::default();
//! assert_eq!(toy.wait, 3);
//! toy.gain[1] = -1.0;
//! let err = toy.check_value("controller", Rule::ANY).unwrap_err();
//! assert!(err.to_string().contains("controller.gain[1]"), "{err}");
//! assert_eq!(Toy::key_rows("").len(), 2);
//! ```

use crate::Real;
use crate::error::ConfigError;

mod rule;

pub use rule::Rule;

/// One row of a key table: a key of a section, or of one kind of a kinded key inside it.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyRow {
    /// The kind this key belongs to (`back-calculation`), or empty for the section's own.
    pub kind: String,
    /// The key's name.
    pub key: &'static str,
    /// Its unit (`–` for none).
    pub unit: &'static str,
    /// Its default, as written in the declaration.
    pub default: String,
    /// What it means (the declaration's doc comment, one line).
    pub doc: String,
    /// What it allows.
    pub rule: Rule,
}

/// A value that can stand at a key of a settings section: checked against the key's rule, and
/// documented with the rows of its own keys when it is a section.
pub trait Setting {
    /// Checks the value at dotted key `key` against `rule`; a section checks its own keys
    /// under `key` (errors name the full dotted key).
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError>;

    /// Checks that every list at or under `key` has `n` entries, one per state channel (for a
    /// section whose lists all are per channel; a plain value has nothing to check).
    fn check_lengths(&self, _key: &str, _n: usize) -> Result<(), ConfigError> {
        Ok(())
    }

    /// The rows of a section's keys (`kind`: the kind they belong to, or empty); a plain value
    /// has none.
    fn key_rows(_kind: &str) -> Vec<KeyRow> {
        Vec::new()
    }
}

impl Setting for Real {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        rule.real(key, *self)
    }
}

impl Setting for usize {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        rule.integer(key, *self)
    }
}

impl Setting for u32 {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        rule.integer(key, *self as usize)
    }
}

impl Setting for bool {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        debug_assert_eq!(rule, Rule::ANY, "a rule on the switch `{key}`");
        Ok(())
    }
}

impl Setting for String {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        debug_assert_eq!(rule, Rule::ANY, "a rule on the name `{key}`");
        Ok(())
    }
}

/// Every entry (errors name `key[i]`).
impl<T: Setting, const N: usize> Setting for [T; N] {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        self.as_slice().check_value(key, rule)
    }
}

/// Every entry (errors name `key[i]`).
impl<T: Setting> Setting for Vec<T> {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        self.as_slice().check_value(key, rule)
    }
    fn check_lengths(&self, key: &str, n: usize) -> Result<(), ConfigError> {
        super::per_channel(key, &self[..], n)
    }
    fn key_rows(kind: &str) -> Vec<KeyRow> {
        T::key_rows(kind)
    }
}

impl<T: Setting> Setting for [T] {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        for (i, x) in self.iter().enumerate() {
            x.check_value(&format!("{key}[{i}]"), rule)?;
        }
        Ok(())
    }
}

/// The value when given; nothing when absent.
impl<T: Setting> Setting for Option<T> {
    fn check_value(&self, key: &str, rule: Rule) -> Result<(), ConfigError> {
        self.as_ref().map_or(Ok(()), |v| v.check_value(key, rule))
    }
    fn check_lengths(&self, key: &str, n: usize) -> Result<(), ConfigError> {
        self.as_ref().map_or(Ok(()), |v| v.check_lengths(key, n))
    }
    fn key_rows(kind: &str) -> Vec<KeyRow> {
        T::key_rows(kind)
    }
}

impl Setting for super::NoSettings {
    fn check_value(&self, _key: &str, _rule: Rule) -> Result<(), ConfigError> {
        Ok(())
    }
}

/// The markdown key table of `rows` (key, unit, default, meaning with the allowed range).
pub fn key_table(rows: &[KeyRow]) -> String {
    let mut out = String::from("| key | unit | default | meaning |\n|---|---|---|---|\n");
    for r in rows {
        let mut meaning = String::new();
        if !r.kind.is_empty() {
            meaning.push_str(&format!("`{}`: ", r.kind));
        }
        meaning.push_str(&lower_first(r.doc.trim_end_matches('.')));
        if let Some(short) = r.rule.short() {
            // "… (0 = none)" becomes "… (0 = none; ≥ 0)".
            match meaning.strip_suffix(')') {
                Some(open) => meaning = format!("{open}; {short})"),
                None => meaning.push_str(&format!(" ({short})")),
            }
        }
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            r.key, r.unit, r.default, meaning
        ));
    }
    out
}

/// A sentence as a table cell starts it: a capitalized word in lower case, a symbol
/// (`P(0)`, `K_d`, `T̂1`) as it is.
fn lower_first(text: &str) -> String {
    let mut chars = text.chars();
    match (chars.next(), chars.next()) {
        (Some(first), Some(second)) if first.is_ascii_uppercase() && second.is_lowercase() => {
            first.to_ascii_lowercase().to_string() + &text[1..]
        }
        _ => text.to_string(),
    }
}

/// A doc comment's lines as one line (trimmed, joined by spaces).
#[doc(hidden)]
pub fn doc_line(lines: &[&str]) -> String {
    lines
        .iter()
        .map(|l| l.trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// The default column of a key row: the `shown` text when the declaration gives one, else
/// the declared default as [`shown_default`] writes it.
#[doc(hidden)]
pub fn default_text(shown: &[&str], declared: &str) -> String {
    shown
        .first()
        .map_or_else(|| shown_default(declared), |s| s.to_string())
}

/// A default as a key table shows it: the declaration's text, with `.0` dropped from whole
/// numbers (`[40.0, 40.0]` → `[40, 40]`).
#[doc(hidden)]
pub fn shown_default(text: &str) -> String {
    if text == "None" {
        return "none".into();
    }
    let text = text.strip_prefix("vec!").unwrap_or(text);
    let mut out = String::with_capacity(text.len());
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let whole = i > 0 && chars[i - 1].is_ascii_digit() && chars[i] == '.';
        let zero = whole && chars.get(i + 1) == Some(&'0');
        let ends = !chars
            .get(i + 2)
            .is_some_and(|c| c.is_ascii_alphanumeric() || *c == '.');
        if zero && ends {
            i += 2;
            continue;
        }
        out.push(chars[i]);
        i += 1;
    }
    out
}

/// Declares a settings section from one line per key; see the [module docs](crate::config::keys).
///
/// Each key: its doc comment, `name: Type = default; "unit"; rule,` with an optional
/// `#[serde(...)]` attribute before the name and an optional `shown "text";` after the
/// default (how the key table shows a default that is not a literal).
///
/// For keys two sections share: an entry `use GROUP::CHUNK,` splices the keys the macro `GROUP`
/// declares as `CHUNK` (its arm `(CHUNK, $($next:tt)*)` gives them back with
/// `settings!(@splice [KEYS] $($next)*)`), each section in its own key order; a leading
/// `manual Debug, Setting;` leaves `Debug` and `Setting` to hand-written impls (the checks and
/// rows are then inherent methods).
///
/// A section whose keys must all be given (a change of soil: when, and to what) is declared
/// `struct Name required { … }` with `name: Type; "unit"; rule,` per key: no `Default`, a
/// missing key is a parse error, and the key table shows `required`.
#[macro_export]
macro_rules! settings {
    // A section whose keys must all be given: no defaults.
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident required {
            $(
                $(#[doc = $doc:literal])*
                $(#[serde($($serde:tt)*)])*
                $field:ident : $ty:ty ; $unit:literal ; $rule:expr
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                #[doc = concat!("\n\nUnit: ", $unit, "; required.")]
                $(#[serde($($serde)*)])*
                pub $field: $ty,
            )+
        }

        $crate::settings!(@impl [impl $crate::config::Setting for $name] [] {
            $( [$($doc),*] $field: $ty; String::from("required"); $unit; $rule ),+
        });
    };
    // A group's keys, given back by the group's macro: into the list, then the next entries.
    (@splice [$($keys:tt)*] $derive:tt $head:tt [$($done:tt)*] $($rest:tt)*) => {
        $crate::settings!(@munch $derive $head [$($done)* $($keys)*] $($rest)*);
    };
    // The entries one by one: a group's chunk, asked of the group's macro ...
    (@munch $derive:tt $head:tt [$($done:tt)*] use $group:ident :: $chunk:ident $(, $($rest:tt)*)?) => {
        $group!($chunk, $derive $head [$($done)*] $($($rest)*)?);
    };
    // ... or a key of the section's own, as it is.
    (
        @munch $derive:tt $head:tt [$($done:tt)*]
        $(#[$($attr:tt)*])*
        $field:ident : $ty:ty = $default:expr ; $(shown $shown:literal ;)? $unit:literal ; $rule:expr
        $(, $($rest:tt)*)?
    ) => {
        $crate::settings!(@munch $derive $head
            [$($done)* $(#[$($attr)*])* $field : $ty = $default ; $(shown $shown ;)? $unit ; $rule ,]
            $($($rest)*)?);
    };
    // Every entry read: the section.
    (@munch [$($mode:tt)*] [$(#[$meta:meta])* $vis:vis struct $name:ident] [$($done:tt)*]) => {
        $crate::settings!(@emit [$($mode)*] $(#[$meta])* $vis struct $name { $($done)* });
    };
    (manual Debug, Setting; $(#[$meta:meta])* $vis:vis struct $name:ident { $($body:tt)* }) => {
        $crate::settings!(@munch [[] [impl $name] [pub]] [$(#[$meta])* $vis struct $name] [] $($body)*);
    };
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $(#[serde($($serde:tt)*)])*
                $field:ident : $ty:ty = $default:expr ; $(shown $shown:literal ;)? $unit:literal ; $rule:expr
            ),+ $(,)?
        }
    ) => {
        $crate::settings!(@emit [[Debug,] [impl $crate::config::Setting for $name] []]
            $(#[$meta])* $vis struct $name { $(
                $(#[doc = $doc])* $(#[serde($($serde)*)])*
                $field : $ty = $default ; $(shown $shown ;)? $unit ; $rule,
            )+ });
    };
    // A section with a chunk of a group: read entry by entry.
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $($body:tt)* }) => {
        $crate::settings!(@munch [[Debug,] [impl $crate::config::Setting for $name] []]
            [$(#[$meta])* $vis struct $name] [] $($body)*);
    };
    (
        @emit [[$($derive:tt)*] [$($setting:tt)*] [$($fn_vis:tt)*]]
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $(#[serde($($serde:tt)*)])*
                $field:ident : $ty:ty = $default:expr ; $(shown $shown:literal ;)? $unit:literal ; $rule:expr
            ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive($($derive)* Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        $vis struct $name {
            $(
                $(#[doc = $doc])*
                #[doc = concat!("\n\nUnit: ", $unit, "; default: `", stringify!($default), "`.")]
                $(#[serde($($serde)*)])*
                pub $field: $ty,
            )+
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default ),+ }
            }
        }

        $crate::settings!(@impl [$($setting)*] [$($fn_vis)*] {
            $(
                [$($doc),*] $field: $ty;
                $crate::config::keys::default_text(&[$($shown)?], stringify!($default));
                $unit; $rule
            ),+
        });
    };
    // The checks and the key rows of a section: each key's docs, field, type, default text,
    // unit and rule.
    (
        @impl [$($setting:tt)*] [$($fn_vis:tt)*] {
            $( [$($doc:literal),*] $field:ident : $ty:ty ; $shown:expr ; $unit:literal ; $rule:expr ),+
        }
    ) => {
        $($setting)* {
            /// Checks every key of the section under `key` against its rule.
            $($fn_vis)* fn check_value(
                &self,
                key: &str,
                _rule: $crate::config::Rule,
            ) -> Result<(), $crate::error::ConfigError> {
                $(
                    $crate::config::Setting::check_value(
                        &self.$field,
                        &$crate::config::join(key, stringify!($field)),
                        $rule,
                    )?;
                )+
                Ok(())
            }

            /// Checks the length of every per-channel list of the section.
            $($fn_vis)* fn check_lengths(
                &self,
                key: &str,
                n: usize,
            ) -> Result<(), $crate::error::ConfigError> {
                $(
                    $crate::config::Setting::check_lengths(
                        &self.$field,
                        &$crate::config::join(key, stringify!($field)),
                        n,
                    )?;
                )+
                Ok(())
            }

            /// The rows of the section's key table.
            $($fn_vis)* fn key_rows(kind: &str) -> Vec<$crate::config::KeyRow> {
                let mut rows = Vec::new();
                $(
                    rows.push($crate::config::KeyRow {
                        kind: kind.to_string(),
                        key: stringify!($field),
                        unit: $unit,
                        default: $shown,
                        doc: $crate::config::keys::doc_line(&[$($doc),*]),
                        rule: $rule,
                    });
                    rows.extend(<$ty as $crate::config::Setting>::key_rows(kind));
                )+
                rows
            }
        }
    };
}

/// Values with no rule and no key table of their own: the name of a choice (a plain enum), or
/// a section not declared with [`settings!`](crate::settings), whose keys the section holding it
/// checks in code.
#[macro_export]
#[doc(hidden)]
macro_rules! plain_setting {
    ($($t:ty),+ $(,)?) => {
        $(
            impl $crate::config::Setting for $t {
                fn check_value(
                    &self,
                    _key: &str,
                    _rule: $crate::config::Rule,
                ) -> Result<(), $crate::error::ConfigError> {
                    Ok(())
                }
            }
        )+
    };
}

#[cfg(test)]
mod tests;
