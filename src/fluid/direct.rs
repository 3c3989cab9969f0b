//! The pressure Schur complement S = B H⁻¹ Bᵀ of the (quasi-)Stokes saddle
//! system, factorised once by Fourier transforms and solved exactly (docs/method.md
//! Appendix B.1): the `Direct` solver.
//!
//! With x periodic, H = αM + νA is invariant under a shift by one fine
//! column and B, Bᵀ under a shift by one coarse column, so S is
//! block-circulant over the coarse columns: S_{(I',J'),(I,J)} = s_{J'J}(I' − I).
//! A DFT over I splits S p = r into one dense Hermitian problem per coarse
//! wavenumber K, Ŝ_K p̂_K = r̂_K, of the size of a coarse column. With y
//! periodic too, S is circulant in both directions and each (K, L) mode is a
//! scalar. Nothing is derived by hand: the blocks are the DFT of one block
//! column of S, obtained by applying the very operators the Uzawa iteration
//! applies (gradient, fast velocity solve, divergence) to a unit pressure at
//! each node of the coarse column I = 0, so S here is the iteration's S to
//! round-off, and its solution is the Uzawa solution at zero tolerance.
//!
//! The factorisation is made once per (Δt, ρ, µ, grid): a column's worth of
//! velocity solves (one with y periodic), the DFTs and a complex Cholesky
//! factor per K. A solve is one real FFT per coarse row, two triangular
//! solves per K and the inverse FFTs. The constant pressure is in the null
//! space of S whenever x is periodic (Bᵀ1 = 0): the K = 0 block is
//! regularised by τ 11ᵀ (its null vector is the constant column), the (0, 0)
//! mode of the doubly periodic case is set to zero, and the caller fixes the
//! gauge as the Uzawa solve does.
//!
//! Rows and modes are independent and each is computed by one task in a
//! fixed order, so the result is the same to the bit for any thread count.
//!
//! Non-periodic ends (Dirichlet, do-nothing) break the circulant structure;
//! [`SchurFactor::new`] refuses them, and `super::capacitance` solves them
//! as a low-rank change of the x-periodic problem of a padded period.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::fourier::{forward_rows, inverse_rows, transpose_into};

type C64 = Complex<f64>;

/// Why a Schur factorisation could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum FactorError {
    /// Neither x periodic nor (for non-periodic ends) walls in y.
    NotPeriodic,
    /// A block Ŝ_K was not positive definite (K given).
    NotPositiveDefinite(usize),
    /// The probed operators are not what the factorisation assumes.
    Probe(String),
}

impl std::fmt::Display for FactorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FactorError::NotPeriodic => write!(
                f,
                "the Direct solver needs a periodic x direction, or walls in y to embed non-periodic ends between"
            ),
            FactorError::NotPositiveDefinite(k) => write!(
                f,
                "the Schur block of x-wavenumber {k} is not positive definite"
            ),
            FactorError::Probe(m) => write!(f, "{m}"),
        }
    }
}

/// The factorised S of one mesh and one (α, ν).
pub struct SchurFactor {
    /// Coarse nodes per direction (row-major storage, index J n₀ + I).
    n: [usize; 2],
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    kind: Kind,
    /// τ of the K = 0 block's τ11ᵀ (0 with y periodic).
    tau: f64,
    /// r̂ by row (J, K), then by mode (K, J): scratch of a solve.
    rows: Vec<C64>,
    modes: Vec<C64>,
}

enum Kind {
    /// x periodic, y walled: per K = 0..=n₀/2 the lower Cholesky factor of
    /// Ŝ_K (+ τ11ᵀ at K = 0), n₁ × n₁ row-major.
    Blocks(Vec<Vec<C64>>),
    /// Both periodic: the eigenvalue of each mode (K, L), K = 0..=n₀/2,
    /// stored by K then L (zero at (0, 0)), and the complex FFTs along y.
    Diagonal {
        eigen: Vec<f64>,
        forward: Arc<dyn Fft<f64>>,
        inverse: Arc<dyn Fft<f64>>,
    },
}

impl SchurFactor {
    /// Factorises the S that `apply` applies (`apply(w, out)`: out = S w on
    /// the coarse grid of `n` nodes, row-major), for a grid periodic in x
    /// and periodic in y or not.
    pub fn new(
        n: [usize; 2],
        periodic: [bool; 2],
        mut apply: impl FnMut(&[f64], &mut [f64]),
    ) -> Result<Self, FactorError> {
        if !periodic[0] {
            return Err(FactorError::NotPeriodic);
        }
        let [n0, n1] = n;
        let nk = n0 / 2 + 1;
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(n0);
        let inverse = planner.plan_fft_inverse(n0);
        let mut w = vec![0.0; n0 * n1];
        let mut column = vec![0.0; n0 * n1];
        let mut tau = 0.0;
        let kind = if periodic[1] {
            // one column of S, transformed in both directions: its eigenvalues
            w[0] = 1.0;
            apply(&w, &mut column);
            let mut c = Vec::new();
            let (f, i) = (&forward, &mut FftPlanner::<f64>::new());
            let (yf, yi) = (i.plan_fft_forward(n1), i.plan_fft_inverse(n1));
            forward_rows(f, &column, n[0], &mut c);
            let mut m = transpose(&c, n1, nk);
            m.chunks_mut(n1).for_each(|col| yf.process(col));
            let mut eigen: Vec<f64> = m.iter().map(|z| z.re).collect();
            eigen[0] = 0.0;
            Kind::Diagonal {
                eigen,
                forward: yf,
                inverse: yi,
            }
        } else {
            // a block column: S applied to a unit pressure at (0, J), each J
            let mut blocks = vec![vec![C64::default(); n1 * n1]; nk];
            let mut c = Vec::new();
            for jc in 0..n1 {
                w.iter_mut().for_each(|x| *x = 0.0);
                w[jc * n0] = 1.0;
                apply(&w, &mut column);
                forward_rows(&forward, &column, n[0], &mut c);
                for (k, b) in blocks.iter_mut().enumerate() {
                    for jr in 0..n1 {
                        b[jr * n1 + jc] = c[jr * nk + k];
                    }
                }
            }
            // τ 11ᵀ at K = 0, τ of the size of the block's diagonal
            tau = (0..n1).map(|j| blocks[0][j * n1 + j].re).sum::<f64>() / (n1 * n1) as f64;
            blocks[0].iter_mut().for_each(|z| *z += tau);
            for (k, b) in blocks.iter_mut().enumerate() {
                hermitian_part(b, n1);
                cholesky(b, n1).map_err(|_| FactorError::NotPositiveDefinite(k))?;
            }
            Kind::Blocks(blocks)
        };
        Ok(SchurFactor {
            n,
            forward,
            inverse,
            kind,
            tau,
            rows: Vec::new(),
            modes: Vec::new(),
        })
    }

    /// c of the regularisation c 11ᵀ (over every coarse node) that makes S
    /// invertible, where it has the constant mode (x periodic, y walled):
    /// τ 11ᵀ added to the K = 0 block is c = τ/n₀ in the nodes' basis.
    /// Zero with y periodic (the constant mode is dropped instead).
    pub fn regularisation(&self) -> f64 {
        self.tau / self.n[0] as f64
    }

    /// x ← Ŝ_K⁻¹ x for the x-wavenumber `k` (walled grids: the blocks).
    pub fn block_solve(&self, k: usize, x: &mut [C64]) {
        match &self.kind {
            Kind::Blocks(factors) => cholesky_solve(&factors[k], self.n[1], x),
            Kind::Diagonal { .. } => unreachable!("block_solve is for walled grids"),
        }
    }

    /// Bytes held by the factorisation.
    pub fn memory(&self) -> usize {
        let nk = self.n[0] / 2 + 1;
        let scratch = 2 * nk * self.n[1] * std::mem::size_of::<C64>();
        scratch
            + match &self.kind {
                Kind::Blocks(b) => b.len() * self.n[1] * self.n[1] * std::mem::size_of::<C64>(),
                Kind::Diagonal { eigen, .. } => eigen.len() * 8,
            }
    }

    /// The bytes a factorisation of a coarse grid of `n` nodes will hold.
    pub fn memory_estimate(n: [usize; 2], periodic: [bool; 2]) -> usize {
        let nk = n[0] / 2 + 1;
        let c = std::mem::size_of::<C64>();
        2 * nk * n[1] * c
            + if periodic[1] {
                nk * n[1] * 8
            } else {
                nk * n[1] * n[1] * c
            }
    }

    /// p = S⁻¹ r (on the K = 0 block, of the regularised S; with y periodic,
    /// without the constant mode).
    pub fn solve(&mut self, r: &[f64], p: &mut [f64]) {
        let [n0, n1] = self.n;
        let nk = n0 / 2 + 1;
        forward_rows(&self.forward, r, n0, &mut self.rows);
        self.modes.resize(nk * n1, C64::default());
        transpose_into(&self.rows, n1, nk, &mut self.modes);
        match &self.kind {
            Kind::Blocks(factors) => {
                self.modes
                    .par_chunks_mut(n1)
                    .zip(factors)
                    .for_each(|(x, l)| cholesky_solve(l, n1, x));
            }
            Kind::Diagonal {
                eigen,
                forward,
                inverse,
            } => {
                let scale = 1.0 / n1 as f64;
                self.modes
                    .par_chunks_mut(n1)
                    .zip(eigen.par_chunks(n1))
                    .for_each(|(x, e)| {
                        forward.process(x);
                        for (z, l) in x.iter_mut().zip(e) {
                            *z = if *l == 0.0 {
                                C64::default()
                            } else {
                                *z * (scale / l)
                            };
                        }
                        inverse.process(x);
                    });
            }
        }
        transpose_into(&self.modes, nk, n1, &mut self.rows);
        inverse_rows(&self.inverse, &mut self.rows, n0, 1.0 / n0 as f64, p);
    }
}

/// `x` (rows × cols, row-major) transposed.
fn transpose(x: &[C64], rows: usize, cols: usize) -> Vec<C64> {
    let mut out = vec![C64::default(); rows * cols];
    transpose_into(x, rows, cols, &mut out);
    out
}

/// A ← (A + Aᴴ)/2 (the probed block is Hermitian up to round-off).
fn hermitian_part(a: &mut [C64], n: usize) {
    for i in 0..n {
        a[i * n + i].im = 0.0;
        for j in 0..i {
            let m = (a[i * n + j] + a[j * n + i].conj()) * 0.5;
            a[i * n + j] = m;
            a[j * n + i] = m.conj();
        }
    }
}

/// In place, the lower factor L of A = L Lᴴ (the upper triangle is left as is).
fn cholesky(a: &mut [C64], n: usize) -> Result<(), ()> {
    for j in 0..n {
        let mut d = a[j * n + j].re;
        for k in 0..j {
            d -= a[j * n + k].norm_sqr();
        }
        if !(d > 0.0) {
            return Err(());
        }
        let d = d.sqrt();
        a[j * n + j] = C64::new(d, 0.0);
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k].conj();
            }
            a[i * n + j] = s / d;
        }
    }
    Ok(())
}

/// x ← (L Lᴴ)⁻¹ x. The forward sums run in [`LANES`] interleaved partial
/// sums (in a fixed order), so that the multiply-adds pipeline instead of
/// each waiting on the last; the back substitution goes by rows of L
/// (x_k −= conj(L_ik) x_i once x_i is known), contiguous and independent.
fn cholesky_solve(l: &[C64], n: usize, x: &mut [C64]) {
    for i in 0..n {
        let s = lanes(i, |k| l[i * n + k] * x[k]);
        x[i] = (x[i] - s) / l[i * n + i].re;
    }
    for i in (0..n).rev() {
        x[i] /= l[i * n + i].re;
        let xi = x[i];
        for (xk, lik) in x[..i].iter_mut().zip(&l[i * n..i * n + i]) {
            *xk -= lik.conj() * xi;
        }
    }
}

/// Partial sums of [`cholesky_solve`].
const LANES: usize = 4;

/// Σ_{k < len} term(k), term k added to partial sum k mod [`LANES`].
#[inline]
fn lanes(len: usize, term: impl Fn(usize) -> C64) -> C64 {
    let mut acc = [C64::default(); LANES];
    let whole = len - len % LANES;
    for k0 in (0..whole).step_by(LANES) {
        for (j, a) in acc.iter_mut().enumerate() {
            *a += term(k0 + j);
        }
    }
    for (j, a) in acc.iter_mut().enumerate().take(len - whole) {
        *a += term(whole + j);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block-circulant graph Laplacian (null vector: the constant), with
    /// diagonal links (i, j)–(i+1, j+1) that make the blocks complex.
    fn operator(n: [usize; 2], periodic_y: bool) -> impl Fn(&[f64], &mut [f64]) {
        move |w: &[f64], out: &mut [f64]| {
            let [n0, n1] = n;
            for j in 0..n1 {
                for i in 0..n0 {
                    let c = w[j * n0 + i];
                    let mut s = 0.0;
                    let mut link =
                        |i: usize, j: usize, weight: f64| s += weight * (c - w[j * n0 + i]);
                    link((i + 1) % n0, j, 1.0);
                    link((i + n0 - 1) % n0, j, 1.0);
                    let up = (j + 1 < n1 || periodic_y).then(|| (j + 1) % n1);
                    let down = (j > 0 || periodic_y).then(|| (j + n1 - 1) % n1);
                    if let Some(u) = up {
                        link(i, u, 2.0);
                        link((i + 1) % n0, u, 0.5);
                    }
                    if let Some(d) = down {
                        link(i, d, 2.0);
                        link((i + n0 - 1) % n0, d, 0.5);
                    }
                    out[j * n0 + i] = s;
                }
            }
        }
    }

    /// S⁻¹ applied after S gives back a mean-free field, to round-off (1e-12
    /// absolute on O(1) values: the operator's condition is O(100)); a wrong
    /// transform sign, a transposed block or a regularisation that is not
    /// of the null vector fails at O(1).
    #[test]
    fn the_factor_inverts_a_block_circulant_operator() {
        for periodic_y in [false, true] {
            let n = [8, 6];
            let s = operator(n, periodic_y);
            let mut f = SchurFactor::new(n, [true, periodic_y], &s).unwrap();
            let mut x: Vec<f64> = (0..48).map(|k| ((k * 37 % 11) as f64).sin()).collect();
            let mean = x.iter().sum::<f64>() / 48.0;
            x.iter_mut().for_each(|v| *v -= mean);
            let mut r = vec![0.0; 48];
            s(&x, &mut r);
            let mut y = vec![0.0; 48];
            f.solve(&r, &mut y);
            let err = x
                .iter()
                .zip(&y)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-12, "periodic y {periodic_y}: {err}");
        }
    }
}
