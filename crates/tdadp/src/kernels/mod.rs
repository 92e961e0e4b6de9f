//! The hot loops of a control step, written for the vector unit: the Gaussians of a basis and
//! the critic's window sums (eq. (22)). Everything else in the step is small.
//!
//! Each kernel is compiled for AVX-512, AVX2 (both with FMA), NEON and the baseline instruction
//! set, and the best one for the CPU is chosen at run time (the `multiversion` crate; one
//! indirect call). Vectors are padded to whole batches of [`LANES`] numbers so that every loop
//! is a fixed-size batch with no scalar remainder.
//!
//! The same bits from every version on every machine: the order of every sum is fixed by the
//! source, not by the instruction set, and a fused multiply-add appears only where the source
//! writes `mul_add`, which IEEE 754 defines exactly (one rounding). Where the CPU has FMA it is
//! one instruction; on an x86-64 CPU without it (made before 2013) `mul_add` is the C library's
//! exact `fma`, slow but the same result.

mod exp;

pub use exp::exp_poly;

use crate::Real;

/// Numbers per batch: eight f64 fill an AVX-512 register (two AVX2 ones).
pub(crate) const LANES: usize = 8;

/// Gaussians per batch of [`gaussians`]: one AVX-512 register (the polynomial of
/// [`exp_poly`] is short enough in dependent steps that wider batches gain nothing).
pub(crate) const GAUSSIAN_BATCH: usize = LANES;

/// `n` rounded up to whole batches of `batch`.
pub(crate) fn padded(n: usize, batch: usize) -> usize {
    n.div_ceil(batch) * batch
}

/// `out_j = exp(−‖x − c_j‖² · inv_width2)` for the nodes `c_j`, stored dimension-major and
/// padded: `centres_by_dim[i · P + j] = c_j,i` with P a multiple of [`GAUSSIAN_BATCH`]. The
/// squared distances accumulate dimension by dimension, as `(x_i − c_i)² + s` fused, in the
/// order of the node-by-node sum (so they are bitwise the same), then [`exp_poly`] takes the
/// batch.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
pub(crate) fn gaussians(centres_by_dim: &[Real], x: &[Real], inv_width2: Real, out: &mut [Real]) {
    let stride = centres_by_dim.len() / x.len();
    for (b, out) in out.chunks_mut(GAUSSIAN_BATCH).enumerate() {
        let mut acc = [-0.0; GAUSSIAN_BATCH];
        for (i, xi) in x.iter().enumerate() {
            let c = &centres_by_dim[i * stride + b * GAUSSIAN_BATCH..][..GAUSSIAN_BATCH];
            for q in 0..GAUSSIAN_BATCH {
                let d = xi - c[q];
                acc[q] = d.mul_add(d, acc[q]);
            }
        }
        for a in &mut acc {
            *a = exp_poly(-*a * inv_width2);
        }
        for (o, a) in out.iter_mut().zip(&acc) {
            *o = *a;
        }
    }
}

/// `G += d dᵀ − o oᵀ` on the first `rows` rows of the row-major `G` (row stride P = the padded
/// length of `d` and `o`, a multiple of [`LANES`]): the window sum as a column `d` enters and
/// the column `o` leaves. Every entry is `d_i d_j − o_i o_j` from the same products, so G stays
/// exactly symmetric.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
pub(crate) fn rank_two_update(gram: &mut [Real], rows: usize, d: &[Real], o: &[Real]) {
    let stride = d.len();
    for i in 0..rows {
        let (di, oi) = (d[i], o[i]);
        let row = &mut gram[i * stride..(i + 1) * stride];
        for c in (0..stride).step_by(LANES) {
            let g: &mut [Real; LANES] = (&mut row[c..c + LANES]).try_into().unwrap();
            let dc: &[Real; LANES] = d[c..c + LANES].try_into().unwrap();
            let oc: &[Real; LANES] = o[c..c + LANES].try_into().unwrap();
            for q in 0..LANES {
                g[q] = rank_two_entry(g[q], (di, dc[q]), (oi, oc[q]));
            }
        }
    }
}

/// One pass over the window sum G (row-major, `rows` rows, row stride P = the padded length
/// of `d`, `o`, `w` and `y`): `G += d dᵀ − o oᵀ`, then `y = G w + b` and the return value
/// `‖G‖_F²`, both of the updated G. The critic's whole step, eq. (22), in one sweep of G.
///
/// G is symmetric (each entry is `d_i d_j − o_i o_j` from the same products), so `G w` is
/// taken as `Σ_j w_j G_j·`, rows scaled and added: the sums run down columns of [`LANES`]
/// entries held in registers, not across a vector, and over j in row order.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
pub(crate) fn window_pass(
    gram: &mut [Real],
    rows: usize,
    (d, o): (&[Real], &[Real]),
    w: &[Real],
    b: &[Real],
    y: &mut [Real],
) -> Real {
    let stride = d.len();
    let mut squares = [0.0; LANES];
    let mut c = 0;
    while c < stride {
        if stride - c >= 2 * LANES {
            window_block::<2>(gram, rows, c, (d, o), w, y, &mut squares);
            c += 2 * LANES;
        } else {
            window_block::<1>(gram, rows, c, (d, o), w, y, &mut squares);
            c += LANES;
        }
    }
    for (yi, bi) in y.iter_mut().zip(b) {
        *yi += bi;
    }
    lane_sum(&squares)
}

/// [`window_pass`] on the columns `c .. c + N·LANES` of every row.
#[inline(always)]
fn window_block<const N: usize>(
    gram: &mut [Real],
    rows: usize,
    c: usize,
    (d, o): (&[Real], &[Real]),
    w: &[Real],
    y: &mut [Real],
    squares: &mut [Real; LANES],
) {
    let stride = d.len();
    let dv: &[Real] = &d[c..c + N * LANES];
    let ov: &[Real] = &o[c..c + N * LANES];
    let mut yv = [[0.0; LANES]; N];
    let mut sq = [[0.0; LANES]; N];
    for j in 0..rows {
        let (dj, oj, wj) = (d[j], o[j], w[j]);
        let row = &mut gram[j * stride + c..j * stride + c + N * LANES];
        for k in 0..N {
            for q in 0..LANES {
                let i = k * LANES + q;
                let g = rank_two_entry(row[i], (dj, dv[i]), (oj, ov[i]));
                row[i] = g;
                sq[k][q] = g.mul_add(g, sq[k][q]);
                yv[k][q] = wj.mul_add(g, yv[k][q]);
            }
        }
    }
    for k in 0..N {
        y[c + k * LANES..c + (k + 1) * LANES].copy_from_slice(&yv[k]);
        for q in 0..LANES {
            squares[q] += sq[k][q];
        }
    }
}

/// `g + d_i d_j − o_i o_j` in two fused steps. The products are exact inside each step and
/// commute, so entry (i, j) and entry (j, i) are the same number: G stays exactly symmetric.
#[inline(always)]
fn rank_two_entry(g: Real, (di, dj): (Real, Real), (oi, oj): (Real, Real)) -> Real {
    (-oi).mul_add(oj, di.mul_add(dj, g))
}

/// Σ of the lanes, pairwise (a fixed order); kept out of line so that the vectorizer does not
/// fold it into the loops that fill the lanes.
#[inline(never)]
fn lane_sum(a: &[Real; LANES]) -> Real {
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

/// `Σ a_i b_i` in four interleaved partial sums, added pairwise at the end: a fixed order (so
/// the same bits on every machine), with four independent chains of additions instead of one,
/// so a short product (the networks have 20–40 weights) is not bound by the latency of each
/// addition.
#[inline]
pub(crate) fn dot(a: &[Real], b: &[Real]) -> Real {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for q in 0..4 {
            acc[q] += x[q] * y[q];
        }
    }
    for (q, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[q] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `Σ a_i²`, as [`dot`].
#[inline]
pub(crate) fn sum_of_squares(a: &[Real]) -> Real {
    dot(a, a)
}
