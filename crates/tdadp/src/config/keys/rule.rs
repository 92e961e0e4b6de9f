//! What a key allows ([`Rule`]): the bound of its values, checked with the key's dotted name,
//! and the words its error and its key-table row use.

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

    /// A number in [lo, hi).
    pub const fn closed_open(lo: Real, hi: Real) -> Rule {
        Rule::of(Bound::Between {
            lo,
            hi,
            closed: [true, false],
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
    pub(super) fn short(self) -> Option<String> {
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

    pub(super) fn real(self, key: &str, v: Real) -> Result<(), ConfigError> {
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

    pub(super) fn integer(self, key: &str, v: usize) -> Result<(), ConfigError> {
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
