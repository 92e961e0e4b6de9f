//! A branch-free `e^x` that vectorizes, for the Gaussian bases (the hot path evaluates about
//! 200 Gaussians per step; the C library's scalar `exp` was a quarter of the step's time).
//!
//! Method (the textbook reduction, written here for this project):
//!
//! 1. `n = round(x / ln 2)`, taken by adding and subtracting 1.5 · 2⁵² (the sum's low
//!    mantissa bits then hold n as an integer: no float-to-int conversion, so the loop
//!    vectorizes);
//! 2. `r = x − n ln 2` in two parts (`ln 2 = LN2_HI + LN2_LO`, `LN2_HI` with 21 trailing zero
//!    bits so `n · LN2_HI` is exact), `|r| ≤ ln 2 / 2 ≈ 0.347`;
//! 3. `e^r` by its Taylor polynomial of degree 13 (Estrin's scheme): the truncation error is
//!    below `r¹⁴/14! ≤ 0.347¹⁴ / 14! < 5e-18`, far under half an ulp (1.1e-16); `1 + r` is kept
//!    exactly as a sum of two numbers and the smaller terms are added to its low part, so the
//!    result is rounded once, within half an ulp plus about 2⁻⁶⁰ relative;
//! 4. `e^x = 2ⁿ e^r`, with 2ⁿ built from its exponent bits.
//!
//! Multiply-adds are written as `mul_add` (one rounding, exactly defined, so the result is the
//! same number on every machine): one instruction where the CPU has FMA.
//!
//! Inputs are clamped to [−708, 709], where `e^x` is a normal number (a Gaussian's
//! exponent below −708 gives 3.3e-308 instead of a smaller number: an absolute change below
//! 3.3e-308). NaN stays NaN. `tests` checks the error against the C library over the whole range.

use crate::Real;

const SHIFTER: Real = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
/// ln 2 cut to 32 significant bits (≈ 0.693147180369): `n · LN2_HI` is exact for |n| < 2²¹.
const LN2_HI: Real = Real::from_bits(0x3FE6_2E42_FEE0_0000);
/// ln 2 − LN2_HI (≈ 1.9082149292705877e-10).
const LN2_LO: Real = Real::from_bits(0x3DEA_39EF_3579_3C76);

/// 1/k! for k = 2, …, 13 (Taylor coefficients of e^r beyond 1 + r).
const INV_FACTORIAL: [Real; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `e^x` within about half an ulp for `x ∈ [−708, 709]` (clamped outside; NaN → NaN), without
/// branches or table look-ups, so that a loop over a slice vectorizes.
///
/// Fast in batches compiled with FMA (as [`crate::approx::GaussianRbf`] evaluates it, one
/// vector instruction per `mul_add`); called one at a time from code built for the baseline
/// x86-64 target, each `mul_add` becomes a call to the C library's `fma` and the function is
/// slower than `f64::exp`.
///
/// ```
/// use tdadp::approx::exp_poly;
/// for x in [-700.0, -3.5, -1e-9, 0.0, 0.5, 10.0] {
///     let (fast, libm) = (exp_poly(x), f64::exp(x));
///     assert!((fast - libm).abs() <= 4.0 * f64::EPSILON * libm, "{x}");
/// }
/// ```
#[inline(always)]
pub fn exp_poly(x: Real) -> Real {
    // Comparisons are false for NaN, which passes through.
    let x = if x < -708.0 { -708.0 } else { x };
    let x = if x > 709.0 { 709.0 } else { x };
    let t = x.mul_add(std::f64::consts::LOG2_E, SHIFTER);
    let n = t - SHIFTER;
    // r + r_err = x − n ln 2 to about 2⁻¹⁰⁵ (x − n·LN2_HI is exact).
    let r_hi = (-n).mul_add(LN2_HI, x);
    let r_lo = n * LN2_LO;
    let r = r_hi - r_lo;
    let r_err = (r_hi - r) - r_lo;
    // e^r − 1 − r = r² q(r), q = 1/2 + r/6 + … + r¹¹/13!, by Estrin's scheme (pairs, then
    // pairs of pairs with r², r⁴, r⁸): a dependency chain of depth 8 instead of Horner's 24,
    // so that a batch of these runs at the vector unit's throughput.
    let c = &INV_FACTORIAL;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let p0 = c[1].mul_add(r, c[0]);
    let p1 = c[3].mul_add(r, c[2]);
    let p2 = c[5].mul_add(r, c[4]);
    let p3 = c[7].mul_add(r, c[6]);
    let p4 = c[9].mul_add(r, c[8]);
    let p5 = c[11].mul_add(r, c[10]);
    let q0 = p1.mul_add(r2, p0);
    let q1 = p3.mul_add(r2, p2);
    let q2 = p5.mul_add(r2, p4);
    let q = q2.mul_add(r8, q1.mul_add(r4, q0));
    let tail = r2 * q;
    // 1 + r exactly as s + e (|r| < 1), then the small parts, rounded once at the end: the
    // result is within 0.5 ulp plus about 2⁻⁶⁰ relative, i.e. correctly rounded but for
    // values within a few hundredths of an ulp of a rounding boundary.
    let s = 1.0 + r;
    let e = (1.0 - s) + r;
    let p = s + (e + r_err.mul_add(s, tail));
    // t's mantissa ends in n (two's complement, 52 bits): n + 1023 in the exponent field.
    let scale = Real::from_bits(t.to_bits().wrapping_add(1023) << 52);
    p * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: Real, b: Real) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_one_ulp_of_the_c_library_over_the_whole_range() {
        // Both are within half an ulp plus a tiny excess of the exact value, so they differ
        // by at most one ulp, and only near rounding boundaries.
        let (mut worst, mut differ) = (0, 0);
        let steps = 2_000_000;
        for k in 0..=steps {
            let x = -708.0 + 1417.0 * k as Real / steps as Real;
            let d = ulps(exp_poly(x), x.exp());
            worst = worst.max(d);
            differ += usize::from(d > 0);
        }
        // Near-boundary cases are a small share of all inputs at this excess (measured 1.5 %,
        // docs/method.md TDADP-8); over 5 % would mean the polynomial lost accuracy.
        assert!(
            differ * 20 < steps,
            "{differ} of {steps} differ from the C library"
        );
        for x in [0.0, -0.0, 1e-300, -1e-300, 1e-9, -1e-9, -708.0, 709.0] {
            worst = worst.max(ulps(exp_poly(x), x.exp()));
        }
        assert!(worst <= 1, "worst error {worst} ulps");
        assert_eq!(exp_poly(0.0).to_bits(), 1.0_f64.to_bits());
    }

    #[test]
    fn clamps_outside_the_normal_range_and_keeps_nan() {
        assert_eq!(exp_poly(-1e6).to_bits(), exp_poly(-708.0).to_bits());
        assert!(exp_poly(-1e6) > 0.0 && exp_poly(-1e6) < 3.4e-308);
        assert!(exp_poly(Real::NAN).is_nan());
        assert_eq!(
            exp_poly(Real::NEG_INFINITY).to_bits(),
            exp_poly(-708.0).to_bits()
        );
    }
}
