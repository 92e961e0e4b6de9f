//! The range checks of settings written as code (a key declared with
//! [`settings!`](crate::settings) states its range there instead): each error names the
//! dotted key, the value and what is allowed.

use crate::Real;
use crate::error::ConfigError;
use nalgebra::DMatrix;

/// `v` is finite.
pub fn finite(key: &str, v: Real) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number"))
    }
}

/// `v` is finite and > 0.
pub fn positive(key: &str, v: Real) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number > 0"))
    }
}

/// The half-width `a` of a uniform draw on [−a, a]: a finite number > 0 whose span 2a is finite
/// too (a = 1.7e308 passes `positive`, and its draw overflowed to ∞ and panicked).
pub fn half_width(key: &str, a: Real) -> Result<(), ConfigError> {
    positive(key, a)?;
    if a > Real::MAX / 2.0 {
        return Err(ConfigError::invalid(
            key,
            a,
            "a finite number > 0 whose double is finite (≤ 8.9e307)",
        ));
    }
    Ok(())
}

/// `v` is finite and ≥ 0.
pub fn non_negative(key: &str, v: Real) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a finite number ≥ 0"))
    }
}

/// `v` is a learning rate in (0, 1).
pub fn rate(key: &str, v: Real) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(ConfigError::invalid(key, v, "a learning rate in (0, 1)"))
    }
}

/// Every entry of `v` is finite (errors name `key[i]`).
pub fn all_finite(key: &str, v: &[Real]) -> Result<(), ConfigError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *x)?;
    }
    Ok(())
}

/// `v` has `n` finite entries (one per state or input).
pub fn check_vector(key: &str, v: &[Real], n: usize) -> Result<(), ConfigError> {
    if v.len() == n {
        all_finite(key, v)
    } else {
        Err(ConfigError::invalid(
            key,
            format!("{} values", v.len()),
            format!("{n} values (one per state or input)"),
        ))
    }
}

/// An integer setting in `1 ..= max`.
pub fn count(key: &str, v: usize, max: usize) -> Result<(), ConfigError> {
    if v == 0 || v > max {
        Err(ConfigError::invalid(
            key,
            v,
            format!("an integer in 1 ..= {max}"),
        ))
    } else {
        Ok(())
    }
}

/// A nested array is an `rows × cols` matrix (cols = None: any width, but rectangular) of
/// finite numbers.
pub fn check_matrix(
    key: &str,
    a: &[Vec<Real>],
    rows: usize,
    cols: Option<usize>,
) -> Result<(), ConfigError> {
    let width = cols.unwrap_or_else(|| a.first().map_or(0, |r| r.len()));
    let shape_ok = a.len() == rows && width > 0 && a.iter().all(|r| r.len() == width);
    if !shape_ok {
        let want = match cols {
            Some(c) if c == rows => {
                format!("a square {rows} × {rows} matrix ({rows} rows of {rows} values)")
            }
            Some(c) => format!("a {rows} × {c} matrix given as {rows} rows"),
            None => format!("a matrix with {rows} rows of equal length"),
        };
        let given = format!(
            "{} rows of {:?} values",
            a.len(),
            a.iter().map(Vec::len).collect::<Vec<_>>()
        );
        return Err(ConfigError::invalid(key, given, want));
    }
    for (i, r) in a.iter().enumerate() {
        for (j, x) in r.iter().enumerate() {
            finite(&format!("{key}[{i}][{j}]"), *x)?;
        }
    }
    Ok(())
}

/// A row-major nested array as a matrix (shape already checked).
pub fn matrix(rows: &[Vec<Real>]) -> DMatrix<Real> {
    let n = rows.len();
    let m = rows.first().map_or(0, |r| r.len());
    DMatrix::from_fn(n, m, |i, j| rows[i][j])
}

/// Symmetric within rounding, and its smallest eigenvalue ≥ 0 (`strict`: > 0).
pub fn check_definite(key: &str, m: &DMatrix<Real>, strict: bool) -> Result<(), ConfigError> {
    let scale = m.norm();
    if !scale.is_finite() {
        return Err(ConfigError::invalid(
            key,
            format!("a matrix of norm {scale:e}"),
            "entries whose squares sum to a finite number (below about 1e154 each)",
        ));
    }
    let scale = scale.max(1.0);
    if (m - m.transpose()).norm() > 1e-12 * scale {
        return Err(ConfigError::invalid(
            key,
            "not symmetric",
            "a symmetric matrix",
        ));
    }
    let lambda = m
        .clone()
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .fold(Real::INFINITY, Real::min);
    let ok = if strict {
        lambda > 1e-12 * scale
    } else {
        lambda >= -1e-12 * scale
    };
    if ok {
        Ok(())
    } else {
        let what = if strict {
            "positive definite"
        } else {
            "positive semidefinite"
        };
        Err(ConfigError::invalid(
            key,
            format!("smallest eigenvalue {lambda:.3e}"),
            format!("a {what} matrix"),
        ))
    }
}

/// One value per channel: `v` has `n` entries.
pub fn per_channel<T>(key: &str, v: &[T], n: usize) -> Result<(), ConfigError> {
    if v.len() == n {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            key,
            format!("{} values", v.len()),
            format!("{n} values, one per state channel"),
        ))
    }
}
