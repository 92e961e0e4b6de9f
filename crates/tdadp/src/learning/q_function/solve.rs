//! The policy evaluation's least squares, in place on preallocated buffers: a triangular
//! factor updated one row at a time by Givens rotations, and its back substitution. (The
//! policy improvement's `H_uu⁻¹ H_us` is the shared Cholesky of
//! [`crate::learning::curvature`].)

use crate::Real;

/// Why an in-place solve gave no answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SolveFailure {
    /// A pivot fell below the rounding level of the matrix: the system is singular.
    Singular,
}

/// Adds the row `(row, target)` to the least-squares problem `min ‖Ψ θ − c‖` held as its
/// triangular factor: `r` (`n × n` upper triangle, row-major) and `rhs` (`Qᵀ c`, length n),
/// by one Givens rotation per nonzero entry of `row` (destroyed). The factor of the stacked
/// rows is updated in place, never forming ΨᵀΨ: the solve sees κ(Ψ), not its square.
pub(super) fn givens_add_row(
    r: &mut [Real],
    rhs: &mut [Real],
    row: &mut [Real],
    mut target: Real,
    n: usize,
) {
    debug_assert_eq!(r.len(), n * n);
    for i in 0..n {
        let x = row[i];
        if x == 0.0 {
            continue;
        }
        let r_i = &mut r[i * n..(i + 1) * n];
        let d = r_i[i];
        // √(d² + x²) rather than hypot (several times slower): the critic's divergence bound
        // keeps the features far from overflow (|y|, |u| ≤ 1e12 give entries ≤ 1e24; the
        // factor's entries grow only by √rows over a window).
        let h = (d * d + x * x).sqrt();
        let (c, s) = (d / h, x / h);
        r_i[i] = h;
        row[i] = 0.0;
        for (rij, xj) in r_i[i + 1..].iter_mut().zip(row[i + 1..].iter_mut()) {
            let (a, b) = (*rij, *xj);
            *rij = c * a + s * b;
            *xj = c * b - s * a;
        }
        let (a, b) = (rhs[i], target);
        rhs[i] = c * a + s * b;
        target = c * b - s * a;
    }
}

/// Solves `r θ = rhs` by back substitution (`r` as kept by [`givens_add_row`]; `rhs` becomes
/// θ). A diagonal entry of at most `n ε max|r_ii|` is taken as singular (a direction no row
/// excited). Returns min|r_ii| / max|r_ii|, a lower estimate of 1/κ(Ψ).
pub(super) fn back_substitute(
    r: &[Real],
    rhs: &mut [Real],
    n: usize,
) -> Result<Real, SolveFailure> {
    let (mut smallest, mut largest) = (Real::INFINITY, 0.0 as Real);
    for i in 0..n {
        let d = r[i * n + i].abs();
        smallest = smallest.min(d);
        largest = largest.max(d);
    }
    if largest == 0.0 || !largest.is_finite() || smallest <= n as Real * Real::EPSILON * largest {
        return Err(SolveFailure::Singular);
    }
    for i in (0..n).rev() {
        let r_i = &r[i * n..(i + 1) * n];
        let mut v = rhs[i];
        for j in (i + 1)..n {
            v -= r_i[j] * rhs[j];
        }
        rhs[i] = v / r_i[i];
    }
    Ok(smallest / largest)
}
