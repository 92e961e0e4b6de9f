//! Typed, data-carrying errors of the library.
//!
//! Configuration problems are [`ConfigError`]s: each names the offending key, the value that was
//! given and what is allowed, in one line, so the command line can print it as it is and exit
//! with code 2. Numerical divergence during a run is not an error of this kind: it is a
//! [`crate::sim::Termination`] recorded with the run.

/// A scenario or parameter that cannot be used, found before anything runs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The text is not valid TOML, or a value has the wrong type or an unknown key.
    #[error("{message}")]
    Parse {
        /// Dotted path of the key the message is about (`plant.soil.k_rcc`), or `None` where
        /// it names none (a TOML syntax error).
        key: Option<String>,
        /// One line naming the key (as a dotted path) and what went wrong.
        message: String,
    },
    /// A value of the right type outside its allowed range or inconsistent with another value.
    #[error("invalid value for `{key}`: {value} (allowed: {allowed})")]
    Invalid {
        /// Dotted path of the key, e.g. `plant.mass_kg`.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed, e.g. `a finite number > 0`.
        allowed: String,
    },
    /// The work was cancelled ([`crate::experiment::cancel`], Ctrl-C in Python) before it
    /// finished; nothing of it is kept.
    #[error("interrupted before the work finished")]
    Interrupted,
}

impl ConfigError {
    /// Shorthand for [`ConfigError::Invalid`].
    pub fn invalid(
        key: impl Into<String>,
        value: impl ToString,
        allowed: impl Into<String>,
    ) -> Self {
        ConfigError::Invalid {
            key: truncated(&key.into()),
            value: truncated(&value.to_string()),
            allowed: allowed.into(),
        }
    }

    /// A [`ConfigError::Parse`] about `key`, reading `` `key`: what ``.
    pub fn parse(key: impl Into<String>, what: impl std::fmt::Display) -> Self {
        let key = key.into();
        ConfigError::Parse {
            message: format!("`{key}`: {what}"),
            key: Some(key),
        }
    }

    /// The same error about another key (a constructor names its parameter; the scenario
    /// layer knows the key it came from).
    pub fn for_key(self, key: impl Into<String>) -> Self {
        match self {
            ConfigError::Invalid { value, allowed, .. } => ConfigError::Invalid {
                key: key.into(),
                value,
                allowed,
            },
            other => other,
        }
    }

    /// The same error, said to come from the variant `name` of a comparison.
    pub fn in_variant(self, name: &str) -> Self {
        match self {
            ConfigError::Invalid {
                key,
                value,
                allowed,
            } => ConfigError::Invalid {
                key: format!("{name}: {key}"),
                value,
                allowed,
            },
            ConfigError::Parse { key, message } => ConfigError::Parse {
                key,
                message: format!("{name}: {message}"),
            },
            ConfigError::Interrupted => ConfigError::Interrupted,
        }
    }

    /// The dotted key this error is about, where it names one.
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigError::Invalid { key, .. } => Some(key),
            ConfigError::Parse { key, .. } => key.as_deref(),
            ConfigError::Interrupted => None,
        }
    }
}

/// A setting that is allowed but violates one of the theorems' sufficient conditions, or is
/// otherwise worth telling the user about. Printed and recorded in `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Warning {
    /// Dotted path of the key the warning is about.
    pub key: String,
    /// What is wrong and why it matters.
    pub message: String,
}

/// A value as text for an error message, cut to 60 characters.
pub fn truncated(text: &str) -> String {
    truncated_to(text, 60)
}

/// `text` cut to `max` (≥ 1) characters, the last one `…` if anything was cut, with control
/// characters escaped (`\n`, `\u{1b}`): a message stays one line and prints no escape
/// sequence.
pub fn truncated_to(text: &str, max: usize) -> String {
    let max = max.max(1);
    let cut = text.chars().nth(max).is_some();
    let escaped: String = text
        .chars()
        .take(if cut { max - 1 } else { max })
        .flat_map(|c| {
            let s: String = if c.is_control() {
                c.escape_debug().collect()
            } else {
                c.into()
            };
            s.chars().collect::<Vec<_>>()
        })
        .collect();
    if cut {
        format!("{escaped}…")
    } else {
        escaped
    }
}
