//! Small dense factorizations on row-major slices, allocation-free: Cholesky (the Newton
//! critic's solve, the Lyapunov certificate) and the symmetric eigen-decomposition (the
//! actor's curvature).

use crate::Real;

/// Cholesky factorization `a = C Cᵀ` of the symmetric `n × n` matrix `a` in place (row-major,
/// C in the lower triangle); false (a partly overwritten) if `a` is not positive definite or
/// holds NaN.
pub(super) fn cholesky_in_place(a: &mut [Real], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        // `d > 0` fails for NaN too.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in (j + 1)..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / d;
        }
    }
    true
}

/// Solves `C Cᵀ x = v` in place with the factor of [`cholesky_in_place`].
pub(super) fn cholesky_solve(c: &[Real], n: usize, v: &mut [Real]) {
    for i in 0..n {
        let mut s = v[i];
        for k in 0..i {
            s -= c[i * n + k] * v[k];
        }
        v[i] = s / c[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = v[i];
        for k in (i + 1)..n {
            s -= c[k * n + i] * v[k];
        }
        v[i] = s / c[i * n + i];
    }
}

/// Whether the symmetric `n × n` matrix `a` (row-major, overwritten by its Cholesky factor)
/// is positive definite: the Lyapunov certificate of a critic's value (a quadratic value with
/// `P ≻ 0` that satisfies the Bellman equation `xᵀPx = r + x⁺ᵀPx⁺` with `r > 0` proves the
/// policy that produced the transitions stabilizing). No allocation.
pub fn is_positive_definite(a: &mut [Real], n: usize) -> bool {
    cholesky_in_place(a, n)
}

/// Eigen-decomposition of the symmetric `m × m` matrix `a` (row-major, overwritten) by cyclic
/// Jacobi rotations: `a = V diag(values) Vᵀ`, V's columns in `vectors` (row-major).
pub(super) fn symmetric_eigen(a: &mut [Real], vectors: &mut [Real], values: &mut [Real], m: usize) {
    crate::learning::jacobi_diagonalize(a, m, 1e-30, Some(vectors));
    for i in 0..m {
        values[i] = a[i * m + i];
    }
}
