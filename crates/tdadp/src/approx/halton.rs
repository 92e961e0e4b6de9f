//! Halton low-discrepancy points, for RBF centres (bases 2, 3, 5, 7, 11, …).

use crate::Real;

const PRIMES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

fn radical_inverse(mut i: u64, base: u64) -> Real {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= base as Real;
        r += f * (i % base) as Real;
        i /= base;
    }
    r
}

/// `count` Halton points (index 0 skipped) scaled into the box `[lo_d, hi_d]`, row-major
/// `count × dim`.
///
/// ```
/// let p = tdadp::approx::halton_points(3, &[0.0, 0.0], &[1.0, 1.0]);
/// assert_eq!(&p[..2], &[0.5, 1.0 / 3.0]);
/// ```
pub fn halton_points(count: usize, lo: &[Real], hi: &[Real]) -> Vec<Real> {
    let dim = lo.len();
    assert!(dim <= PRIMES.len(), "at most {} dimensions", PRIMES.len());
    let mut out = Vec::with_capacity(count * dim);
    for i in 1..=count as u64 {
        for d in 0..dim {
            out.push(lo[d] + (hi[d] - lo[d]) * radical_inverse(i, PRIMES[d]));
        }
    }
    out
}
