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

/// What a key allows: a bound, and the words an error and the key table use for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rule {
    bound: Bound,
    says: Option<&'static str>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Bound {
    Any,
    Finite,
    Positive,
    NonNegative,
    /// lo < v < hi, lo ≤ v ≤ hi or a mix (`closed`: [lo side, hi side]).
    Between {
        lo: Real,
        hi: Real,
        closed: [bool; 2],
    },
    /// An integer in 1 ..= max.
    Count(usize),
    /// An integer ≤ max (0 included).
    Samples(usize),
}

impl Rule {
    /// Anything the type can hold (a section, a switch, a name).
    pub const ANY: Rule = Rule::of(Bound::Any);
    /// A finite number.
    pub const FINITE: Rule = Rule::of(Bound::Finite);
    /// A finite number > 0.
    pub const POSITIVE: Rule = Rule::of(Bound::Positive);
    /// A finite number ≥ 0.
    pub const NON_NEGATIVE: Rule = Rule::of(Bound::NonNegative);
    /// A learning rate in (0, 1).
    pub const RATE: Rule = Rule::open(0.0, 1.0).says("a learning rate in (0, 1)");

    const fn of(bound: Bound) -> Rule {
        Rule { bound, says: None }
    }

    /// An integer in 1 ..= max.
    pub const fn count(max: usize) -> Rule {
        Rule::of(Bound::Count(max))
    }

    /// A number of samples ≤ max (0 included).
    pub const fn samples(max: usize) -> Rule {
        Rule::of(Bound::Samples(max))
    }

    /// A number in the open interval (lo, hi).
    pub const fn open(lo: Real, hi: Real) -> Rule {
        Rule::of(Bound::Between {
            lo,
            hi,
            closed: [false, false],
        })
    }

    /// A number in (lo, hi].
    pub const fn open_closed(lo: Real, hi: Real) -> Rule {
        Rule::of(Bound::Between {
            lo,
            hi,
            closed: [false, true],
        })
    }

    /// A number in [lo, hi].
    pub const fn closed(lo: Real, hi: Real) -> Rule {
        Rule::of(Bound::Between {
            lo,
            hi,
            closed: [true, true],
        })
    }

    /// The same bound, stated in these words (an error's `allowed`, the key table's range).
    pub const fn says(self, words: &'static str) -> Rule {
        Rule {
            bound: self.bound,
            says: Some(words),
        }
    }

    /// The allowed values, as an error or a key table states them (None: anything).
    pub fn allowed(self) -> Option<String> {
        if let Some(words) = self.says {
            return Some(words.into());
        }
        Some(match self.bound {
            Bound::Any => return None,
            Bound::Finite => "a finite number".into(),
            Bound::Positive => "a finite number > 0".into(),
            Bound::NonNegative => "a finite number ≥ 0".into(),
            Bound::Between { lo, hi, closed } => format!(
                "a number in {}{lo}, {hi}{}",
                if closed[0] { '[' } else { '(' },
                if closed[1] { ']' } else { ')' }
            ),
            Bound::Count(max) => format!("an integer in 1 ..= {max}"),
            Bound::Samples(max) => format!("≤ {max} samples"),
        })
    }

    /// The short form of a key table (`≥ 0`, `(0, 1)`).
    fn short(self) -> Option<String> {
        if let Some(words) = self.says {
            return Some(words.into());
        }
        Some(match self.bound {
            Bound::Any => return None,
            Bound::Finite => "finite".into(),
            Bound::Positive => "> 0".into(),
            Bound::NonNegative => "≥ 0".into(),
            Bound::Between { .. } => return self.allowed(),
            Bound::Count(max) => format!("1 ..= {max}"),
            Bound::Samples(max) => format!("≤ {max}"),
        })
    }

    fn real(self, key: &str, v: Real) -> Result<(), ConfigError> {
        let ok = match self.bound {
            Bound::Any => true,
            Bound::Finite => v.is_finite(),
            Bound::Positive => v.is_finite() && v > 0.0,
            Bound::NonNegative => v.is_finite() && v >= 0.0,
            Bound::Between { lo, hi, closed } => {
                (if closed[0] { v >= lo } else { v > lo })
                    && (if closed[1] { v <= hi } else { v < hi })
            }
            Bound::Count(_) | Bound::Samples(_) => {
                unreachable!("an integer rule on the number key `{key}`")
            }
        };
        self.verdict(key, ok, v)
    }

    fn integer(self, key: &str, v: usize) -> Result<(), ConfigError> {
        let ok = match self.bound {
            Bound::Any => true,
            Bound::Count(max) => (1..=max).contains(&v),
            Bound::Samples(max) => v <= max,
            _ => unreachable!("a number rule on the integer key `{key}`"),
        };
        self.verdict(key, ok, v)
    }

    fn verdict(self, key: &str, ok: bool, v: impl ToString) -> Result<(), ConfigError> {
        match (ok, self.allowed()) {
            (false, Some(allowed)) => Err(ConfigError::invalid(key, v, allowed)),
            _ => Ok(()),
        }
    }
}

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
#[macro_export]
macro_rules! settings {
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
                    let shown: &[&str] = &[$($shown)?];
                    rows.push($crate::config::KeyRow {
                        kind: kind.to_string(),
                        key: stringify!($field),
                        unit: $unit,
                        default: shown.first().map_or_else(
                            || $crate::config::keys::shown_default(stringify!($default)),
                            |s| s.to_string(),
                        ),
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
mod tests {
    use super::*;

    #[test]
    fn a_default_is_shown_without_the_trailing_zero_of_whole_numbers() {
        assert_eq!(shown_default("[40.0, 400.0]"), "[40, 400]");
        assert_eq!(shown_default("0.005"), "0.005");
        assert_eq!(shown_default("1.0e-3"), "1.0e-3");
        assert_eq!(shown_default("12"), "12");
        assert_eq!(shown_default("2.05"), "2.05");
        assert_eq!(shown_default("vec![2.0, 1.5]"), "[2, 1.5]");
        assert_eq!(shown_default("None"), "none");
    }

    #[test]
    fn a_table_cell_starts_a_word_in_lower_case_and_a_symbol_as_it_is() {
        assert_eq!(lower_first("Proportional gain"), "proportional gain");
        assert_eq!(lower_first("P(0) = p·I"), "P(0) = p·I");
        assert_eq!(
            lower_first("K_d of the identifier"),
            "K_d of the identifier"
        );
        assert_eq!(lower_first("T̂1"), "T̂1");
    }

    #[test]
    fn each_rule_refuses_what_it_names_and_says_so() {
        assert!(Rule::POSITIVE.real("k", 0.0).is_err());
        assert!(Rule::POSITIVE.real("k", 1e-300).is_ok());
        assert!(Rule::NON_NEGATIVE.real("k", 0.0).is_ok());
        assert!(Rule::NON_NEGATIVE.real("k", Real::NAN).is_err());
        assert!(Rule::RATE.real("k", 1.0).is_err());
        assert!(Rule::RATE.real("k", Real::NAN).is_err());
        assert!(Rule::open_closed(0.0, 1.0).real("k", 1.0).is_ok());
        assert!(Rule::open_closed(0.0, 1.0).real("k", 0.0).is_err());
        assert!(Rule::closed(0.0, 1.0).real("k", 0.0).is_ok());
        assert!(Rule::count(5).integer("k", 0).is_err());
        assert!(Rule::count(5).integer("k", 5).is_ok());
        assert!(Rule::samples(5).integer("k", 0).is_ok());
        let err = Rule::samples(5).integer("controller.d", 6).unwrap_err();
        assert_eq!(
            err.to_string(),
            ConfigError::invalid("controller.d", 6, "≤ 5 samples").to_string()
        );
        let err = Rule::open(0.0, 1.0).says("K_d in (0, 1)").real("c.k", 2.0);
        assert!(err.unwrap_err().to_string().contains("K_d in (0, 1)"));
    }
}
