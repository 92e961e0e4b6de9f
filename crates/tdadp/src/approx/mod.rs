//! Function approximators: linear-in-the-weights bases `φ(x)` with analytic Jacobians.
//!
//! A network of the paper is `ŷ = Wᵀ φ(x)` (eq. (16)–(18), 26, 34, 49–51): a fixed basis and
//! learned output weights. The [`Basis`] trait is the seam; the bases are
//!
//! - [`GaussianRbf`]: `φ_j(x) = exp(−‖x − c_j‖² / w²)` with centres on a Halton set (or given),
//!   and its zero-shifted variant `φ_j(x) − φ_j(0)` so that `φ(0) = 0` (RESOLVED-7.7);
//! - [`Quadratic`]: all monomials `x_i x_j`, `i ≤ j` (the LQ critic: `J = xᵀ P x`);
//! - [`Linear`]: `φ(x) = x` (the LQ action: `u = Wᵀ x`);
//! - [`Stacked`]: several bases side by side (e.g. quadratic + Gaussian).

mod choice;
mod halton;

pub use crate::kernels::exp_poly;
pub use choice::BasisChoice;
pub use halton::halton_points;

use crate::Real;
use crate::kernels;

/// A basis `φ: ℝⁿ → ℝᴸ` with its Jacobian. Evaluation must not allocate.
pub trait Basis: Send + Sync + std::fmt::Debug {
    /// Input dimension n.
    fn input_dim(&self) -> usize;
    /// Number of basis functions L.
    fn len(&self) -> usize;
    /// Whether the basis is empty.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Writes φ(x) (length L).
    fn eval(&self, x: &[Real], out: &mut [Real]);
    /// Writes the Jacobian ∂φ/∂x, row-major L × n: `out[j * n + i] = ∂φ_j/∂x_i`.
    fn jacobian(&self, x: &[Real], out: &mut [Real]);
    /// φ(x) and its Jacobian together (a basis may share work between them, e.g. the
    /// exponentials of Gaussians); the same values as [`Basis::eval`] and [`Basis::jacobian`].
    fn eval_with_jacobian(&self, x: &[Real], out: &mut [Real], jac: &mut [Real]) {
        self.eval(x, out);
        self.jacobian(x, jac);
    }
}

/// Gaussian radial basis functions, optionally shifted so that φ(0) = 0.
///
/// The exponentials of all nodes are taken in one batch ([`exp_poly`] in a loop compiled for
/// the CPU's widest vector unit, chosen at run time). [`GaussianRbf::with_reference_loops`]
/// evaluates node by node instead (the reference the batch is tested against), and
/// [`GaussianRbf::with_library_exp`] node by node with the C library's `exp`.
#[derive(Debug, Clone)]
pub struct GaussianRbf {
    dim: usize,
    /// Row-major `count × dim`.
    centres: Vec<Real>,
    /// The same centres dimension-major, each dimension padded to whole batches of nodes
    /// (`dim × padded count`): the batch loop runs over nodes.
    centres_by_dim: Vec<Real>,
    inv_width2: Real,
    /// φ_j(0) when shifted, else zeros.
    offsets: Vec<Real>,
    shifted: bool,
    /// ∇φ_j(0) (row-major `count × dim`) when flat at zero, else empty.
    slopes: Vec<Real>,
    reference_loops: bool,
    library_exp: bool,
}

impl GaussianRbf {
    /// RBFs with the given centres (row-major, `count × dim`) and width w. With `shifted`,
    /// each function is `φ_j(x) − φ_j(0)` (RESOLVED-7.7), so φ(0) = 0 exactly.
    pub fn new(dim: usize, centres: Vec<Real>, width: Real, shifted: bool) -> Self {
        assert!(
            dim > 0 && centres.len().is_multiple_of(dim),
            "centres must be count × dim"
        );
        let count = centres.len() / dim;
        let padded = kernels::padded(count, kernels::GAUSSIAN_BATCH);
        let mut centres_by_dim = vec![0.0; dim * padded];
        for j in 0..count {
            for i in 0..dim {
                centres_by_dim[i * padded + j] = centres[j * dim + i];
            }
        }
        let mut rbf = GaussianRbf {
            dim,
            centres,
            centres_by_dim,
            inv_width2: 1.0 / (width * width),
            offsets: vec![0.0; count],
            shifted,
            slopes: Vec::new(),
            reference_loops: false,
            library_exp: false,
        };
        if shifted {
            rbf.set_offsets();
        }
        rbf
    }

    /// Evaluates node by node (the straightforward loop) instead of in vector batches; the
    /// same [`exp_poly`], so the values agree to the last bit.
    pub fn with_reference_loops(mut self, on: bool) -> Self {
        self.reference_loops = on;
        self.refresh_shift();
        self
    }

    /// Takes the exponentials with the C library's `exp`, node by node, instead of
    /// [`exp_poly`] (the two differ by at most one ulp; offsets and slopes are recomputed).
    pub fn with_library_exp(mut self, on: bool) -> Self {
        self.library_exp = on;
        self.refresh_shift();
        self
    }

    /// Recomputes the shift φ(0) and the slope at 0 (if any) with the current evaluation.
    fn refresh_shift(&mut self) {
        if self.shifted {
            self.set_offsets();
        }
        if !self.slopes.is_empty() {
            self.set_slopes();
        }
    }

    /// Also subtracts the slope at 0, `φ_j(x) − φ_j(0) − ∇φ_j(0)ᵀx`, so that both φ(0) = 0 and
    /// ∇φ(0) = 0 (TDADP-6: a value function with its minimum at e = 0 has no slope there).
    pub fn flat_at_zero(mut self) -> Self {
        self.set_slopes();
        if !self.shifted {
            self.shifted = true;
            self.set_offsets();
        }
        self
    }

    fn set_offsets(&mut self) {
        let zero = vec![0.0; self.dim];
        let mut phi0 = vec![0.0; self.len()];
        self.offsets.fill(0.0);
        let slopes = std::mem::take(&mut self.slopes);
        self.eval(&zero, &mut phi0);
        self.slopes = slopes;
        self.offsets = phi0;
    }

    fn set_slopes(&mut self) {
        let zero = vec![0.0; self.dim];
        let mut jac = vec![0.0; self.len() * self.dim];
        self.slopes = Vec::new();
        self.jacobian(&zero, &mut jac);
        self.slopes = jac;
    }

    /// `count` RBFs with centres on the Halton set scaled into the box `[lo_i, hi_i]`.
    pub fn on_halton(count: usize, lo: &[Real], hi: &[Real], width: Real, shifted: bool) -> Self {
        let centres = halton_points(count, lo, hi);
        Self::new(lo.len(), centres, width, shifted)
    }

    fn centre(&self, j: usize) -> &[Real] {
        &self.centres[j * self.dim..(j + 1) * self.dim]
    }

    /// The unshifted Gaussian of node j, alone (the same arithmetic as the batch: the squared
    /// distance summed in order with fused steps `(x_i − c_i)² + s`).
    fn gaussian(&self, j: usize, x: &[Real]) -> Real {
        let d2 = x.iter().zip(self.centre(j)).fold(-0.0, |s: Real, (a, b)| {
            let d = a - b;
            d.mul_add(d, s)
        });
        if self.library_exp {
            (-d2 * self.inv_width2).exp()
        } else {
            exp_poly(-d2 * self.inv_width2)
        }
    }

    /// The unshifted Gaussians `exp(−‖x − c_j‖² / w²)` of all nodes, into `out`.
    fn gaussians(&self, x: &[Real], out: &mut [Real]) {
        let out = &mut out[..self.len()];
        if self.reference_loops || self.library_exp {
            for (j, o) in out.iter_mut().enumerate() {
                *o = self.gaussian(j, x);
            }
        } else {
            kernels::gaussians(&self.centres_by_dim, x, self.inv_width2, out);
        }
    }
}

impl Basis for GaussianRbf {
    fn input_dim(&self) -> usize {
        self.dim
    }
    fn len(&self) -> usize {
        self.offsets.len()
    }
    fn eval(&self, x: &[Real], out: &mut [Real]) {
        let (n, l) = (self.dim, self.len());
        self.gaussians(x, out);
        let values = out[..l].iter_mut().zip(&self.offsets);
        if self.slopes.is_empty() {
            for (o, off) in values {
                *o -= off;
            }
        } else {
            for ((o, off), s) in values.zip(self.slopes.chunks_exact(n)) {
                *o -= off;
                *o -= s.iter().zip(x).map(|(a, b)| a * b).sum::<Real>();
            }
        }
    }
    /// `∂φ_j/∂x = −(2/w²)(x − c_j) exp(−‖x − c_j‖²/w²)` (minus the slope at 0 when flat at
    /// zero); the shift does not change it.
    fn jacobian(&self, x: &[Real], out: &mut [Real]) {
        let (n, l) = (self.dim, self.len());
        // The Gaussians first, into the first L entries; then the rows from the last one: row j
        // fills j·n … j·n + n − 1, never below j, so it covers no Gaussian still to be used.
        self.gaussians(x, &mut out[..l]);
        let scale = -2.0 * self.inv_width2;
        for j in (0..l).rev() {
            let g = out[j];
            let c = self.centre(j);
            for i in 0..n {
                out[j * n + i] = scale * (x[i] - c[i]) * g;
                if !self.slopes.is_empty() {
                    out[j * n + i] -= self.slopes[j * n + i];
                }
            }
        }
    }
    fn eval_with_jacobian(&self, x: &[Real], out: &mut [Real], jac: &mut [Real]) {
        let (n, l) = (self.dim, self.len());
        self.gaussians(x, out);
        let scale = -2.0 * self.inv_width2;
        let nodes = jac[..l * n]
            .chunks_exact_mut(n)
            .zip(self.centres.chunks_exact(n))
            .zip(out[..l].iter_mut().zip(&self.offsets));
        if self.slopes.is_empty() {
            for ((row, c), (o, off)) in nodes {
                let g = *o;
                for ((d, xi), ci) in row.iter_mut().zip(x).zip(c) {
                    *d = scale * (xi - ci) * g;
                }
                *o = g - off;
            }
        } else {
            for (((row, c), (o, off)), s) in nodes.zip(self.slopes.chunks_exact(n)) {
                let g = *o;
                for (((d, xi), ci), si) in row.iter_mut().zip(x).zip(c).zip(s) {
                    *d = scale * (xi - ci) * g - si;
                }
                *o = (g - off) - s.iter().zip(x).map(|(a, b)| a * b).sum::<Real>();
            }
        }
    }
}

/// All monomials `x_i x_j` with `i ≤ j`, ordered (0,0), (0,1), …, (0,n−1), (1,1), …
///
/// With `J = wᵀ φ(x)`, the matrix of the quadratic form `J = xᵀ P x` is `P_ii = w_(ii)` and
/// `P_ij = P_ji = w_(ij) / 2` ([`Quadratic::to_matrix`]).
#[derive(Debug, Clone)]
pub struct Quadratic {
    n: usize,
}

impl Quadratic {
    /// The quadratic basis of ℝⁿ (n(n+1)/2 functions).
    pub fn new(n: usize) -> Self {
        Quadratic { n }
    }

    /// The symmetric P (row-major n × n) with `wᵀ φ(x) = xᵀ P x`.
    pub fn to_matrix(&self, w: &[Real]) -> Vec<Real> {
        let n = self.n;
        let mut p = vec![0.0; n * n];
        let mut idx = 0;
        for i in 0..n {
            for j in i..n {
                if i == j {
                    p[i * n + i] = w[idx];
                } else {
                    p[i * n + j] = 0.5 * w[idx];
                    p[j * n + i] = 0.5 * w[idx];
                }
                idx += 1;
            }
        }
        p
    }

    /// The weights representing the symmetric P (row-major n × n): the inverse of
    /// [`Quadratic::to_matrix`].
    pub fn from_matrix(&self, p: &[Real]) -> Vec<Real> {
        let n = self.n;
        let mut w = Vec::with_capacity(self.len());
        for i in 0..n {
            for j in i..n {
                w.push(if i == j {
                    p[i * n + i]
                } else {
                    p[i * n + j] + p[j * n + i]
                });
            }
        }
        w
    }
}

impl Basis for Quadratic {
    fn input_dim(&self) -> usize {
        self.n
    }
    fn len(&self) -> usize {
        self.n * (self.n + 1) / 2
    }
    fn eval(&self, x: &[Real], out: &mut [Real]) {
        let mut idx = 0;
        for i in 0..self.n {
            for j in i..self.n {
                out[idx] = x[i] * x[j];
                idx += 1;
            }
        }
    }
    fn jacobian(&self, x: &[Real], out: &mut [Real]) {
        let n = self.n;
        out[..self.len() * n].fill(0.0);
        let mut idx = 0;
        for i in 0..n {
            for j in i..n {
                out[idx * n + i] += x[j];
                out[idx * n + j] += x[i];
                idx += 1;
            }
        }
    }
}

/// The identity basis φ(x) = x.
#[derive(Debug, Clone)]
pub struct Linear {
    n: usize,
}

impl Linear {
    /// The linear basis of ℝⁿ.
    pub fn new(n: usize) -> Self {
        Linear { n }
    }
}

impl Basis for Linear {
    fn input_dim(&self) -> usize {
        self.n
    }
    fn len(&self) -> usize {
        self.n
    }
    fn eval(&self, x: &[Real], out: &mut [Real]) {
        out[..self.n].copy_from_slice(&x[..self.n]);
    }
    fn jacobian(&self, _x: &[Real], out: &mut [Real]) {
        let n = self.n;
        out[..n * n].fill(0.0);
        for i in 0..n {
            out[i * n + i] = 1.0;
        }
    }
}

/// Several bases on the same input, side by side: φ = [φ_1; φ_2; …].
#[derive(Debug)]
pub struct Stacked {
    parts: Vec<Box<dyn Basis>>,
}

impl Stacked {
    /// Stacks `parts` (all with the same input dimension).
    pub fn new(parts: Vec<Box<dyn Basis>>) -> Self {
        assert!(!parts.is_empty() && parts.iter().all(|p| p.input_dim() == parts[0].input_dim()));
        Stacked { parts }
    }
}

impl Basis for Stacked {
    fn input_dim(&self) -> usize {
        self.parts[0].input_dim()
    }
    fn len(&self) -> usize {
        self.parts.iter().map(|p| p.len()).sum()
    }
    fn eval(&self, x: &[Real], out: &mut [Real]) {
        let mut at = 0;
        for p in &self.parts {
            p.eval(x, &mut out[at..at + p.len()]);
            at += p.len();
        }
    }
    fn jacobian(&self, x: &[Real], out: &mut [Real]) {
        let n = self.input_dim();
        let mut at = 0;
        for p in &self.parts {
            p.jacobian(x, &mut out[at * n..(at + p.len()) * n]);
            at += p.len();
        }
    }
    fn eval_with_jacobian(&self, x: &[Real], out: &mut [Real], jac: &mut [Real]) {
        let n = self.input_dim();
        let mut at = 0;
        for p in &self.parts {
            p.eval_with_jacobian(
                x,
                &mut out[at..at + p.len()],
                &mut jac[at * n..(at + p.len()) * n],
            );
            at += p.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences with step h have error O(h²)·|φ'''|; for these smooth bases with
    /// derivatives of order 1/w³ ≈ 2 (w = 0.8), h = 1e-5 gives ≈ 1e-10 truncation and
    /// ≈ 1e-16/1e-5 = 1e-11 rounding: 1e-7 is a safe bound.
    fn check_jacobian(b: &dyn Basis, x: &[Real]) {
        let (n, l) = (b.input_dim(), b.len());
        let mut jac = vec![0.0; l * n];
        b.jacobian(x, &mut jac);
        let h = 1e-5;
        let (mut plus, mut minus) = (vec![0.0; l], vec![0.0; l]);
        for i in 0..n {
            let mut xp = x.to_vec();
            let mut xm = x.to_vec();
            xp[i] += h;
            xm[i] -= h;
            b.eval(&xp, &mut plus);
            b.eval(&xm, &mut minus);
            for j in 0..l {
                let fd = (plus[j] - minus[j]) / (2.0 * h);
                assert!(
                    (fd - jac[j * n + i]).abs() < 1e-7,
                    "{b:?}: ∂φ_{j}/∂x_{i}: analytic {} vs fd {fd}",
                    jac[j * n + i]
                );
            }
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let rbf = GaussianRbf::on_halton(
            27,
            &[-0.5, -1.5, -0.5, -1.5],
            &[2.0, 1.5, 2.0, 1.5],
            0.8,
            false,
        );
        let shifted = GaussianRbf::on_halton(23, &[-1.5, -1.5], &[1.5, 1.5], 1.0, true);
        let stacked = Stacked::new(vec![Box::new(Quadratic::new(2)), Box::new(shifted.clone())]);
        let flat = shifted.clone().flat_at_zero();
        for x in [
            [0.3, -0.7, 1.1, 0.2],
            [1.9, 1.2, -0.4, 0.0],
            [0.0, 0.0, 0.0, 0.0],
        ] {
            check_jacobian(&rbf, &x);
            check_jacobian(&Quadratic::new(4), &x);
            check_jacobian(&Linear::new(4), &x);
            check_jacobian(&shifted, &x[..2]);
            check_jacobian(&stacked, &x[..2]);
            check_jacobian(&flat, &x[..2]);
            for b in [&rbf as &dyn Basis, &stacked, &flat] {
                // The fused evaluation gives exactly the separate ones.
                let (l, n) = (b.len(), b.input_dim());
                let (mut p1, mut j1, mut p2, mut j2) = (
                    vec![0.0; l],
                    vec![0.0; l * n],
                    vec![0.0; l],
                    vec![0.0; l * n],
                );
                b.eval(&x[..n], &mut p1);
                b.jacobian(&x[..n], &mut j1);
                b.eval_with_jacobian(&x[..n], &mut p2, &mut j2);
                assert_eq!((p1, j1), (p2, j2));
            }
        }
    }

    #[test]
    fn batched_gaussians_equal_the_node_by_node_loop_bit_for_bit() {
        // The vector kernel and the scalar loop do the same operations in the same order
        // (fused where the source says mul_add), so the values are identical. With the C
        // library's exp every exponential moves by at most one ulp (relative 2.2e-16), in
        // φ_j(x), in φ_j(0) and in the slope ∇φ_j(0) (proportional to φ_j(0)); so φ_j moves by
        // at most 2.2e-16 (g(x) + φ_j(0) + Σ_i |∂φ_j(0)/∂x_i · x_i|) plus the rounding of
        // those few operations: twice that bound.
        for (dim, count, flat) in [(2usize, 23usize, true), (4, 27, false), (4, 9, false)] {
            let (lo, hi) = (vec![-1.5; dim], vec![1.5; dim]);
            let make = || {
                let g = GaussianRbf::on_halton(count, &lo, &hi, 0.8, flat);
                if flat { g.flat_at_zero() } else { g }
            };
            let (batched, looped) = (make(), make().with_reference_loops(true));
            let libm = make().with_library_exp(true);
            let pts = halton_points(50, &lo, &hi);
            for x in pts.chunks_exact(dim) {
                let (mut a, mut b, mut c) = (vec![0.0; count], vec![0.0; count], vec![0.0; count]);
                let (mut ja, mut jb) = (vec![0.0; count * dim], vec![0.0; count * dim]);
                batched.eval_with_jacobian(x, &mut a, &mut ja);
                looped.eval_with_jacobian(x, &mut b, &mut jb);
                libm.eval(x, &mut c);
                let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b));
                assert_eq!(bits(&ja), bits(&jb));
                let mut jc = vec![0.0; count * dim];
                batched.jacobian(x, &mut jc);
                assert_eq!(bits(&ja), bits(&jc), "jacobian alone = with the values");
                for j in 0..count {
                    let slope: Real = (0..dim)
                        .map(|i| {
                            batched
                                .slopes
                                .get(j * dim + i)
                                .map_or(0.0, |s| (s * x[i]).abs())
                        })
                        .sum();
                    let bound = 2.0 * 2.2e-16 * (1.0 + batched.offsets[j] + slope);
                    assert!((a[j] - c[j]).abs() <= bound, "{} vs {}", a[j], c[j]);
                }
            }
        }
    }

    #[test]
    fn flat_rbf_has_no_value_and_no_slope_at_zero() {
        let b = GaussianRbf::on_halton(30, &[-1.5, -1.5], &[1.5, 1.5], 1.0, true).flat_at_zero();
        let mut out = vec![1.0; 30];
        b.eval(&[0.0, 0.0], &mut out);
        assert!(out.iter().all(|v| v.abs() <= 1e-12));
        let mut jac = vec![1.0; 60];
        b.jacobian(&[0.0, 0.0], &mut jac);
        assert!(jac.iter().all(|v| v.abs() <= 1e-12));
    }

    #[test]
    fn shifted_rbf_vanishes_at_zero() {
        let b = GaussianRbf::on_halton(30, &[-1.5, -1.5], &[1.5, 1.5], 1.0, true);
        let mut out = vec![1.0; 30];
        b.eval(&[0.0, 0.0], &mut out);
        assert!(out.iter().all(|v| v.abs() <= 1e-12));
    }

    #[test]
    fn quadratic_weights_and_matrix_round_trip() {
        let q = Quadratic::new(3);
        let p = [2.0, 0.5, -1.0, 0.5, 3.0, 0.25, -1.0, 0.25, 1.5];
        let w = q.from_matrix(&p);
        assert_eq!(q.to_matrix(&w), p.to_vec());
        let x = [0.3, -1.2, 0.8];
        let mut phi = vec![0.0; q.len()];
        q.eval(&x, &mut phi);
        let j: Real = w.iter().zip(&phi).map(|(a, b)| a * b).sum();
        let mut xpx = 0.0;
        for i in 0..3 {
            for k in 0..3 {
                xpx += x[i] * p[i * 3 + k] * x[k];
            }
        }
        assert!((j - xpx).abs() < 1e-12);
    }
}
