//! Small dense algebra of the learning steps, allocation-free: the Cholesky factorization
//! shared by the Newton critic's solve, the Lyapunov certificate and the Q-function's policy
//! improvement, and the symmetric eigen-decomposition (the actor's curvature).
//!
//! The factorization and the triangular solves are written here, on a borrowed
//! nalgebra matrix or view: nalgebra's `Cholesky::new` takes its matrix by value (and drops it
//! when the matrix is not positive definite, so a reused buffer would be freed on that path),
//! while the regulator's certificate factors a borrowed slice; one routine on a view serves
//! every caller without allocating. It reads the entries in the order nalgebra's own
//! factorization does (the same products, subtracted in the same order), so its factor is
//! that of `Cholesky::new` to the bit (tested).

use crate::Real;
use nalgebra::{DMatrixViewMut, DVectorViewMut, Dim, Dyn, Matrix, Storage, StorageMut};

/// Factors the symmetric matrix `a` as `L Lᵀ` in place: L in the lower triangle (only the
/// lower triangle is read; the strict upper triangle is left as it was). False (a partly
/// overwritten) if `a` is not positive definite or holds NaN.
pub(crate) fn cholesky_in_place<S>(a: &mut Matrix<Real, Dyn, Dyn, S>) -> bool
where
    S: StorageMut<Real, Dyn, Dyn>,
{
    let n = a.nrows();
    debug_assert_eq!(a.ncols(), n);
    for j in 0..n {
        // Column j below the diagonal less the projections on the columns already factored.
        for k in 0..j {
            let l_jk = a[(j, k)];
            for i in j..n {
                let l_ik = a[(i, k)];
                a[(i, j)] -= l_jk * l_ik;
            }
        }
        let pivot = a[(j, j)];
        // `pivot > 0` fails for NaN too.
        if pivot.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let l_jj = pivot.sqrt();
        a[(j, j)] = l_jj;
        for i in (j + 1)..n {
            a[(i, j)] /= l_jj;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place for every column of `b`, L the factor of
/// [`cholesky_in_place`]: forward, then backward substitution, each entry's dot product
/// subtracted term by term in ascending order. Written out rather than nalgebra's triangular
/// solves, which sum the dot product in several accumulators: a different rounding, which
/// changed the last digits of the regulator's diagnostics (`lq-check`) when they were used.
pub(crate) fn cholesky_solve<S, C, SB>(
    factor: &Matrix<Real, Dyn, Dyn, S>,
    b: &mut Matrix<Real, Dyn, C, SB>,
) where
    S: Storage<Real, Dyn, Dyn>,
    C: Dim,
    SB: StorageMut<Real, Dyn, C>,
{
    let n = factor.nrows();
    debug_assert_eq!(b.nrows(), n);
    for col in 0..b.ncols() {
        for i in 0..n {
            let mut v = b[(i, col)];
            for k in 0..i {
                v -= factor[(i, k)] * b[(k, col)];
            }
            b[(i, col)] = v / factor[(i, i)];
        }
        for i in (0..n).rev() {
            let mut v = b[(i, col)];
            for k in (i + 1)..n {
                v -= factor[(k, i)] * b[(k, col)];
            }
            b[(i, col)] = v / factor[(i, i)];
        }
    }
}

/// The `n × n` row-major slice `a` as a matrix view (entry `(i, j)` at `a[i n + j]`).
pub(super) fn row_major_view(a: &mut [Real], n: usize) -> DMatrixViewMut<'_, Real, Dyn, Dyn> {
    DMatrixViewMut::from_slice_with_strides_mut(a, n, n, n, 1)
}

/// The slice `v` as a column vector view.
pub(super) fn column_view(v: &mut [Real]) -> DVectorViewMut<'_, Real> {
    let n = v.len();
    DVectorViewMut::from_slice(v, n)
}

/// Whether the symmetric `n × n` matrix `a` (row-major, overwritten by its Cholesky factor)
/// is positive definite: the Lyapunov certificate of a critic's value (a quadratic value with
/// `P ≻ 0` that satisfies the Bellman equation `xᵀPx = r + x⁺ᵀPx⁺` with `r > 0` proves the
/// policy that produced the transitions stabilizing). No allocation.
pub fn is_positive_definite(a: &mut [Real], n: usize) -> bool {
    cholesky_in_place(&mut row_major_view(a, n))
}

/// Eigen-decomposition of the symmetric `m × m` matrix `a` (row-major, overwritten) by cyclic
/// Jacobi rotations: `a = V diag(values) Vᵀ`, V's columns in `vectors` (row-major).
pub(super) fn symmetric_eigen(a: &mut [Real], vectors: &mut [Real], values: &mut [Real], m: usize) {
    crate::learning::jacobi_diagonalize(a, m, 1e-30, Some(vectors));
    for i in 0..m {
        values[i] = a[i * m + i];
    }
}
