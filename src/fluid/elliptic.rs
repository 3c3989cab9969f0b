//! The fast direct elliptic solver (docs/method.md §6, Appendix A).
//!
//! Solves `L u = b` with `L = m W_x ⊗ W_y + s (K_x ⊗ W_y + W_x ⊗ K_y)` on a
//! rectangle of unknowns: the lumped-mass (m = α h²) plus stiffness (s = ν)
//! operator of one velocity component, or the pressure Laplacian (m = 0,
//! s = 1). W is the 1D lumped-mass weight (½ at a natural end), K the 1D
//! stiffness ([−1, 2, −1], row [1, −1] at a natural end).
//!
//! In x the generalised eigenproblem `K_x v = λ W_x v` is diagonalised by a
//! fast transform chosen by the end conditions:
//!
//! | x ends | unknowns | transform | λ_k |
//! |---|---|---|---|
//! | periodic | n | real FFT | 2 − 2 cos(2πk/n) |
//! | Dirichlet, Dirichlet | n interior | DST-I | 2 − 2 cos(π(k+1)/(n+1)) |
//! | natural, Dirichlet | n | DCT-III / DCT-II (quarter wave) | 2 − 2 cos(π(k+½)/n) |
//! | natural, natural | n | DCT-I | 2 − 2 cos(πk/(n−1)) |
//!
//! Each mode k leaves the symmetric tridiagonal system
//! `((m + s λ_k) W_y + s K_y) û_k = (Vᵀb)_k / D_k` in y (cyclic if periodic),
//! factorised once and solved by the Thomas algorithm (Sherman–Morrison for
//! the cyclic case), all modes at once row by row. The cost is O(n log n).
//! A singular operator (m = 0 with no Dirichlet end in either direction) is
//! solved on the right-hand side projected to zero sum, returning the
//! solution of zero mean (weighted by W).
//!
//! The transforms are real FFTs from `realfft`: the DST-I through a
//! half-length FFT, the DCT-II/III through a same-length one, and
//! `rustdct`'s DCT-I (faster than a padded FFT and a scalar split radix;
//! measured in `docs/solver-measurements.md`). The result is the same
//! for any thread count (each row and each mode is computed by one task).

use std::sync::Arc;

use rayon::prelude::*;

use super::parallel::rows_per_task;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustdct::{Dct1, DctPlanner};

/// The end conditions of one direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ends {
    Periodic,
    /// Dirichlet at both ends; the unknowns are the interior nodes.
    Dirichlet,
    /// Natural at the first node, Dirichlet just after the last.
    NaturalDirichlet,
    /// Dirichlet just before the first node, natural at the last.
    DirichletNatural,
    /// Natural at both ends.
    Natural,
}

impl Ends {
    fn natural_first(self) -> bool {
        matches!(self, Ends::NaturalDirichlet | Ends::Natural)
    }
    fn natural_last(self) -> bool {
        matches!(self, Ends::DirichletNatural | Ends::Natural)
    }
    /// Whether the 1D stiffness has a constant null vector.
    fn singular(self) -> bool {
        matches!(self, Ends::Periodic | Ends::Natural)
    }
}

enum Transform {
    Fourier(Arc<dyn RealToComplex<f64>>, Arc<dyn ComplexToReal<f64>>),
    /// DST-I of length n through a real FFT of length n + 1 (see
    /// [`Scratch::dst1`]), with the weights sin(πj/(n + 1)), j = 1..n.
    Sine(Arc<dyn RealToComplex<f64>>, Vec<f64>),
    /// DCT-III (analysis) and DCT-II (synthesis) of length n through real
    /// FFTs of length n (see [`Quarter`]); reversed for Dirichlet-natural.
    Quarter(Quarter, bool),
    Cosine(Arc<dyn Dct1<f64>>),
}

/// The DCT-II `X_k = Σ x_n cos(πk(2n + 1)/(2N))` and its transpose, the
/// DCT-III `X_k = x_0/2 + Σ_{n≥1} x_n cos(πn(2k + 1)/(2N))` (rustdct's
/// unnormalised definitions), each by one real FFT of length N (Makhoul,
/// IEEE Trans. ASSP 28, 1980). The DCT-II reorders `v = [x_0, x_2, …, x_3,
/// x_1]` (even samples up, odd ones down), so that `X_k = Re(e^{−iπk/(2N)}
/// V_k)` with V the FFT of v; the DCT-III runs the same steps backwards.
struct Quarter {
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    /// (cos, sin)(πk/(2N)) for k = 0..=N/2.
    twiddle: Vec<(f64, f64)>,
}

impl Quarter {
    fn new(n: usize) -> Self {
        let mut p = RealFftPlanner::<f64>::new();
        let twiddle = (0..=n / 2)
            .map(|k| {
                let a = std::f64::consts::PI * k as f64 / (2 * n) as f64;
                (a.cos(), a.sin())
            })
            .collect();
        Quarter {
            forward: p.plan_fft_forward(n),
            inverse: p.plan_fft_inverse(n),
            twiddle,
        }
    }

    fn scratch_len(&self) -> usize {
        self.forward
            .get_scratch_len()
            .max(self.inverse.get_scratch_len())
    }

    /// DCT-II of `x` in place.
    fn dct2(&self, x: &mut [f64], buffers: &mut Scratch) {
        let n = x.len();
        let (v, spec) = (&mut buffers.real_scratch, &mut buffers.spec);
        for (m, pair) in x.chunks(2).enumerate() {
            v[m] = pair[0];
            if let Some(odd) = pair.get(1) {
                v[n - 1 - m] = *odd;
            }
        }
        self.forward
            .process_with_scratch(v, spec, &mut buffers.scratch)
            .expect("FFT buffer sizes are fixed at construction");
        x[0] = spec[0].re;
        // X_k = c Re V_k + s Im V_k and X_{N−k} = s Re V_k − c Im V_k (V
        // is Hermitian); for even N, k = N/2 gives both at once
        for k in 1..=n / 2 {
            let (c, s) = self.twiddle[k];
            let z = spec[k];
            x[k] = c * z.re + s * z.im;
            if n - k != k {
                x[n - k] = s * z.re - c * z.im;
            }
        }
    }

    /// DCT-III of `x` in place: the spectrum `Z_k = ½ (x_k − i x_{N−k})
    /// e^{iπk/(2N)}` (x_N = 0, Hermitian), its inverse FFT, and the
    /// reordering back.
    fn dct3(&self, x: &mut [f64], buffers: &mut Scratch) {
        let n = x.len();
        let (v, spec) = (&mut buffers.real_scratch, &mut buffers.spec);
        spec[0] = Complex::new(0.5 * x[0], 0.0);
        for k in 1..=n / 2 {
            let (c, s) = self.twiddle[k];
            let (a, b) = (x[k], x[n - k]);
            spec[k] = Complex::new(0.5 * (a * c + b * s), 0.5 * (a * s - b * c));
        }
        if n.is_multiple_of(2) {
            // real in exact arithmetic (a = b, c = s)
            spec[n / 2].im = 0.0;
        }
        self.inverse
            .process_with_scratch(spec, v, &mut buffers.scratch)
            .expect("FFT buffer sizes are fixed at construction");
        for (m, pair) in x.chunks_mut(2).enumerate() {
            pair[0] = v[m];
            if let Some(odd) = pair.get_mut(1) {
                *odd = v[n - 1 - m];
            }
        }
    }
}

/// Mode columns solved together by one task.
const BLOCK: usize = 32;

/// The Thomas factorisation of a block of mode columns.
struct Block {
    width: usize,
    /// Per (row, column): upper / pivot and 1 / pivot.
    cp: Vec<f64>,
    inv: Vec<f64>,
    /// Cyclic (periodic y): the Sherman–Morrison vector z per (row, column),
    /// and per column a/γ and 1 / (1 + v·z).
    z: Vec<f64>,
    ratio: Vec<f64>,
    denom: Vec<f64>,
    /// Columns whose operator is singular (pinned at row 0, then mean-free).
    pinned: Vec<bool>,
    /// The off-diagonal −s.
    off: f64,
}

/// A fast solver of `L u = b` for fixed m, s and end conditions.
pub struct FastSolver {
    n: [usize; 2],
    ends: [Ends; 2],
    transform: Transform,
    /// Coefficients per row (2 (n/2 + 1) for the FFT, else n).
    m: usize,
    /// Per coefficient: 1 / D_k (the synthesis scale).
    scale: Vec<f64>,
    blocks: Vec<Block>,
    /// Whether L itself is singular (then b is projected to zero sum).
    singular: bool,
    /// Row-major coefficients, n_y × m.
    coeffs: Vec<f64>,
    /// The y weights W_y per row.
    wy: Vec<f64>,
}

/// The x transform for `nx` unknowns with ends `ends`: the transform, the
/// number of modes, the eigenvalues λ_k of `K_x v = λ W_x v` and the scale
/// of the inverse transform (the table of the module docs).
fn x_transform(nx: usize, ends: Ends) -> (Transform, usize, Vec<f64>, Vec<f64>) {
    match ends {
        Ends::Periodic => {
            let mut p = RealFftPlanner::<f64>::new();
            let modes = nx / 2 + 1;
            let lambda = (0..2 * modes)
                .map(|c| {
                    2.0 - 2.0 * (2.0 * std::f64::consts::PI * (c / 2) as f64 / nx as f64).cos()
                })
                .collect();
            (
                Transform::Fourier(p.plan_fft_forward(nx), p.plan_fft_inverse(nx)),
                2 * modes,
                lambda,
                vec![1.0 / nx as f64; 2 * modes],
            )
        }
        Ends::Dirichlet => {
            let lambda = (0..nx)
                .map(|k| {
                    2.0 - 2.0 * (std::f64::consts::PI * (k + 1) as f64 / (nx + 1) as f64).cos()
                })
                .collect();
            let weight = (1..=nx)
                .map(|j| (std::f64::consts::PI * j as f64 / (nx + 1) as f64).sin())
                .collect();
            (
                Transform::Sine(
                    RealFftPlanner::<f64>::new().plan_fft_forward(nx + 1),
                    weight,
                ),
                nx,
                lambda,
                vec![2.0 / (nx + 1) as f64; nx],
            )
        }
        Ends::NaturalDirichlet | Ends::DirichletNatural => {
            let lambda = (0..nx)
                .map(|k| 2.0 - 2.0 * (std::f64::consts::PI * (k as f64 + 0.5) / nx as f64).cos())
                .collect();
            (
                Transform::Quarter(Quarter::new(nx), ends == Ends::DirichletNatural),
                nx,
                lambda,
                vec![2.0 / nx as f64; nx],
            )
        }
        Ends::Natural => {
            let lambda = (0..nx)
                .map(|k| 2.0 - 2.0 * (std::f64::consts::PI * k as f64 / (nx - 1) as f64).cos())
                .collect();
            let mut scale = vec![2.0 / (nx - 1) as f64; nx];
            scale[0] = 1.0 / (nx - 1) as f64;
            scale[nx - 1] = 1.0 / (nx - 1) as f64;
            (
                Transform::Cosine(DctPlanner::new().plan_dct1(nx)),
                nx,
                lambda,
                scale,
            )
        }
    }
}

/// The factorised tridiagonal systems in y of modes `b·BLOCK ..` (at most
/// BLOCK of them): Thomas coefficients, and for a periodic y the
/// Sherman–Morrison correction; a `pinned` mode (the constant mode of a
/// singular operator) has its first value fixed.
#[allow(clippy::too_many_arguments)]
fn factor_block(
    b: usize,
    m: usize,
    ey: Ends,
    lambda: &[f64],
    wy: &[f64],
    ky: &[f64],
    (mass, stiffness): (f64, f64),
    pinned_mode: impl Fn(usize) -> bool,
) -> Block {
    let ny = wy.len();
    let off = -stiffness;
    let c0 = b * BLOCK;
    let width = BLOCK.min(m - c0);
    let mut blk = Block {
        width,
        cp: vec![0.0; ny * width],
        inv: vec![0.0; ny * width],
        z: Vec::new(),
        ratio: vec![0.0; width],
        denom: vec![0.0; width],
        pinned: vec![false; width],
        off,
    };
    if ey == Ends::Periodic {
        blk.z = vec![0.0; ny * width];
    }
    for w in 0..width {
        let c = c0 + w;
        let a = mass + stiffness * lambda[c];
        let diag = |j: usize| a * wy[j] + stiffness * ky[j];
        let pinned = pinned_mode(c);
        blk.pinned[w] = pinned;
        let cyclic = ey == Ends::Periodic && !pinned;
        // Sherman–Morrison: A = T' + u vᵀ, u = (γ, 0.., off), v = (1, 0.., off/γ)
        let gamma = -diag(0);
        let mut d: Vec<f64> = (0..ny).map(diag).collect();
        if cyclic {
            d[0] -= gamma;
            d[ny - 1] -= off * off / gamma;
        }
        let upper = |j: usize| if pinned && j == 0 { 0.0 } else { off };
        if pinned {
            d[0] = 1.0;
        }
        let mut cp_prev = 0.0;
        for j in 0..ny {
            let lower = if j == 0 || (pinned && j == 1) {
                0.0
            } else {
                off
            };
            let den = d[j] - lower * cp_prev;
            let inv = 1.0 / den;
            let cp = upper(j) * inv;
            blk.inv[j * width + w] = inv;
            blk.cp[j * width + w] = cp;
            cp_prev = cp;
        }
        if cyclic {
            // z = T'^{-1} u
            let mut z: Vec<f64> = vec![0.0; ny];
            let mut prev = 0.0;
            for j in 0..ny {
                let rhs = if j == 0 {
                    gamma
                } else if j == ny - 1 {
                    off
                } else {
                    0.0
                };
                let lower = if j == 0 { 0.0 } else { off };
                prev = (rhs - lower * prev) * blk.inv[j * width + w];
                z[j] = prev;
            }
            for j in (0..ny - 1).rev() {
                z[j] -= blk.cp[j * width + w] * z[j + 1];
            }
            let ratio = off / gamma;
            blk.ratio[w] = ratio;
            blk.denom[w] = 1.0 / (1.0 + z[0] + ratio * z[ny - 1]);
            for j in 0..ny {
                blk.z[j * width + w] = z[j];
            }
        }
    }
    blk
}

impl FastSolver {
    /// A solver for `n[0] × n[1]` unknowns with the given end conditions,
    /// mass coefficient `mass` (α h²) and stiffness coefficient `stiffness` (ν).
    pub fn new(n: [usize; 2], ends: [Ends; 2], mass: f64, stiffness: f64) -> Self {
        assert!(
            n[0] >= 2 && n[1] >= 3,
            "fast solver needs at least 2 x 3 unknowns"
        );
        assert!(stiffness > 0.0 && mass >= 0.0);
        let (transform, m, lambda, scale) = x_transform(n[0], ends[0]);

        let ny = n[1];
        let ey = ends[1];
        let wy: Vec<f64> = (0..ny)
            .map(|j| {
                if (j == 0 && ey.natural_first()) || (j == ny - 1 && ey.natural_last()) {
                    0.5
                } else {
                    1.0
                }
            })
            .collect();
        let ky: Vec<f64> = wy
            .iter()
            .map(|w| if *w == 0.5 { 1.0 } else { 2.0 })
            .collect();
        let singular_x = |c: usize| -> bool {
            // the constant x-mode: FFT mode 0 (both its parts), DCT-I mode 0
            match ends[0] {
                Ends::Periodic => c < 2,
                Ends::Natural => c == 0,
                _ => false,
            }
        };
        let singular = mass == 0.0 && ends[0].singular() && ey.singular();
        let blocks = (0..m.div_ceil(BLOCK))
            .map(|b| {
                factor_block(b, m, ey, &lambda, &wy, &ky, (mass, stiffness), |c| {
                    singular && singular_x(c)
                })
            })
            .collect();
        FastSolver {
            n,
            ends,
            transform,
            m,
            scale,
            blocks,
            singular,
            coeffs: vec![0.0; ny * m],
            wy,
        }
    }

    /// Unknowns per direction.
    pub fn unknowns(&self) -> [usize; 2] {
        self.n
    }

    pub fn ends(&self) -> [Ends; 2] {
        self.ends
    }

    /// Solves `L u = b` in place (`b` row-major, `n[0]` per row).
    pub fn solve(&mut self, b: &mut [f64]) {
        let [nx, ny] = self.n;
        assert_eq!(b.len(), nx * ny);
        if self.singular {
            let mean = b.iter().sum::<f64>() / b.len() as f64;
            b.iter_mut().for_each(|x| *x -= mean);
        }
        let m = self.m;
        // 1. analysis along x, row by row
        let transform = &self.transform;
        self.coeffs
            .par_chunks_mut(m)
            .zip(b.par_chunks(nx))
            .with_min_len(rows_per_task(nx))
            .for_each_init(
                || Scratch::new(transform, nx),
                |s, (out, row)| s.analyse(transform, row, out),
            );
        // 2. the tridiagonal solves in y in place, a block of mode columns
        // per task: each task gets its block's segment of every row
        let mut segments: Vec<Vec<&mut [f64]>> = (0..self.blocks.len())
            .map(|_| Vec::with_capacity(ny))
            .collect();
        for row in self.coeffs.chunks_mut(m) {
            for (seg, part) in segments.iter_mut().zip(row.chunks_mut(BLOCK)) {
                seg.push(part);
            }
        }
        let wy = &self.wy;
        self.blocks
            .par_iter()
            .zip(segments.par_iter_mut())
            .for_each(|(blk, rows)| blk.solve(rows, wy));
        // 3. synthesis along x
        let (coeffs, scale) = (&self.coeffs, &self.scale);
        b.par_chunks_mut(nx)
            .with_min_len(rows_per_task(nx))
            .zip(coeffs.par_chunks(m))
            .for_each_init(
                || (Scratch::new(transform, nx), vec![0.0; m]),
                |(s, c), (row, coef)| {
                    c.iter_mut()
                        .zip(coef)
                        .zip(scale)
                        .for_each(|((x, k), s)| *x = k * s);
                    s.synthesise(transform, c, row);
                },
            );
    }
}

impl Block {
    /// Solves the block's columns in place: `d[j]` is row j's segment of
    /// the block (right-hand sides in, solutions out).
    fn solve(&self, d: &mut [&mut [f64]], wy: &[f64]) {
        let (w, ny) = (self.width, d.len());
        let off = self.off;
        // forward sweep: d_j = (b_j − lower_j d_{j−1}) / pivot_j. A pinned
        // column's row 0 is the equation u_0 = 0, decoupled from row 1.
        for k in 0..w {
            d[0][k] = if self.pinned[k] {
                0.0
            } else {
                d[0][k] * self.inv[k]
            };
        }
        for j in 1..ny {
            let (done, rest) = d.split_at_mut(j);
            let (prev, cur) = (&done[j - 1], &mut rest[0]);
            let inv = &self.inv[j * w..(j + 1) * w];
            for ((c, p), i) in cur.iter_mut().zip(prev.iter()).zip(inv) {
                *c = (*c - off * p) * i;
            }
        }
        // back substitution: u_j = d_j − cp_j u_{j+1}
        for j in (0..ny - 1).rev() {
            let (head, tail) = d.split_at_mut(j + 1);
            let (cur, next) = (&mut head[j], &tail[0]);
            let cp = &self.cp[j * w..(j + 1) * w];
            for ((c, n), q) in cur.iter_mut().zip(next.iter()).zip(cp) {
                *c -= q * n;
            }
        }
        // cyclic correction: u = y − (v·y) / (1 + v·z) z
        if !self.z.is_empty() {
            for k in 0..w {
                if self.pinned[k] {
                    continue;
                }
                let f = (d[0][k] + self.ratio[k] * d[ny - 1][k]) * self.denom[k];
                for (j, row) in d.iter_mut().enumerate() {
                    row[k] -= f * self.z[j * w + k];
                }
            }
        }
        // a singular column: the solution of zero (W-weighted) mean
        for k in 0..w {
            if self.pinned[k] {
                let (mut s, mut ws) = (0.0, 0.0);
                for (row, wj) in d.iter().zip(wy) {
                    s += wj * row[k];
                    ws += wj;
                }
                let mean = s / ws;
                for row in d.iter_mut() {
                    row[k] -= mean;
                }
            }
        }
    }
}

/// Per-task buffers for the transforms.
struct Scratch {
    buf: Vec<f64>,
    spec: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    real_scratch: Vec<f64>,
}

impl Scratch {
    fn new(t: &Transform, n: usize) -> Self {
        let (spec, scratch, real_scratch) = match t {
            Transform::Fourier(f, i) => (
                vec![Complex::default(); n / 2 + 1],
                vec![Complex::default(); f.get_scratch_len().max(i.get_scratch_len())],
                Vec::new(),
            ),
            Transform::Sine(f, _) => (
                vec![Complex::default(); n.div_ceil(2) + 1],
                vec![Complex::default(); f.get_scratch_len()],
                vec![0.0; n + 1],
            ),
            Transform::Quarter(q, _) => (
                vec![Complex::default(); n / 2 + 1],
                vec![Complex::default(); q.scratch_len()],
                vec![0.0; n],
            ),
            Transform::Cosine(d) => (Vec::new(), Vec::new(), vec![0.0; d.get_scratch_len()]),
        };
        Scratch {
            buf: vec![0.0; n],
            spec,
            scratch,
            real_scratch,
        }
    }

    /// The DST-I `out[k−1] = S_k = Σ_{j=1..n} x_{j−1} sin(πjk/N)`, N = n + 1,
    /// by one real FFT of length N (the half-length algorithm of Numerical
    /// Recipes' `sinft`). Writing x_j for `x[j − 1]` and `w_j = sin(πj/N)`,
    /// the sequence
    /// `y_0 = 0`, `y_j = w_j (x_j + x_{N−j}) + ½ (x_j − x_{N−j})` has the FFT
    /// `F_k = Σ y_j e^{−2πijk/N}` with `Im F_k = −S_{2k}` (the antisymmetric
    /// part) and `Re F_k = S_{2k+1} − S_{2k−1}` (the symmetric part, by
    /// 2 sin a cos b = sin(a + b) − sin(b − a)), so the odd S follow by a
    /// running sum from `S_1 = Re F_0 / 2`. Any N, odd or even.
    fn dst1(&mut self, f: &Arc<dyn RealToComplex<f64>>, w: &[f64], x: &[f64], out: &mut [f64]) {
        let n = x.len();
        let big = n + 1;
        let y = &mut self.real_scratch[..big];
        y[0] = 0.0;
        // pairs (j, N − j) share the weight, j = 1..=m; with N even,
        // j = N/2 pairs with itself. Slices and zipped iterators rather than
        // indices: the same arithmetic without a bounds check per element.
        let m = (big - 1) / 2;
        let (lower, upper) = y.split_at_mut(m + 1);
        let ends = x[..m].iter().zip(x[n - m..].iter().rev()).zip(&w[..m]);
        let skip = upper.len() - m;
        for ((lo, hi), ((a, b), wj)) in lower[1..]
            .iter_mut()
            .zip(upper[skip..].iter_mut().rev())
            .zip(ends)
        {
            let sym = wj * (a + b);
            let anti = 0.5 * (a - b);
            *lo = sym + anti;
            *hi = sym - anti;
        }
        if big.is_multiple_of(2) {
            // j = N/2 pairs with itself: the antisymmetric part ½ (x_j − x_j) is 0
            let a = x[m];
            upper[0] = w[m] * (a + a);
        }
        f.process_with_scratch(y, &mut self.spec, &mut self.scratch)
            .expect("FFT buffer sizes are fixed at construction");
        // out[2k − 1] = S_{2k} = −Im F_k, out[2k] = S_{2k+1} = S_{2k−1} + Re F_k
        let mut odd = 0.5 * self.spec[0].re;
        out[0] = odd;
        for (pair, z) in out[1..].chunks_mut(2).zip(&self.spec[1..]) {
            pair[0] = -z.im;
            if let Some(o) = pair.get_mut(1) {
                odd += z.re;
                *o = odd;
            }
        }
    }

    /// out = Vᵀ row (unweighted analysis).
    fn analyse(&mut self, t: &Transform, row: &[f64], out: &mut [f64]) {
        let n = row.len();
        match t {
            Transform::Fourier(f, _) => {
                self.buf.copy_from_slice(row);
                f.process_with_scratch(&mut self.buf, &mut self.spec, &mut self.scratch)
                    .expect("FFT buffer sizes are fixed at construction");
                for (k, z) in self.spec.iter().enumerate() {
                    out[2 * k] = z.re;
                    out[2 * k + 1] = z.im;
                }
            }
            Transform::Sine(f, w) => self.dst1(f, w, row, out),
            Transform::Quarter(q, reversed) => {
                if *reversed {
                    out.iter_mut()
                        .zip(row.iter().rev())
                        .for_each(|(o, r)| *o = *r);
                } else {
                    out.copy_from_slice(row);
                }
                out[0] *= 2.0;
                q.dct3(out, self);
            }
            Transform::Cosine(d) => {
                out.copy_from_slice(row);
                out[0] *= 2.0;
                out[n - 1] *= 2.0;
                d.process_dct1_with_scratch(out, &mut self.real_scratch);
            }
        }
    }

    /// row = V c (c already divided by D_k).
    fn synthesise(&mut self, t: &Transform, c: &mut [f64], row: &mut [f64]) {
        let n = row.len();
        match t {
            Transform::Fourier(_, i) => {
                for (k, z) in self.spec.iter_mut().enumerate() {
                    *z = Complex::new(c[2 * k], c[2 * k + 1]);
                }
                self.spec[0].im = 0.0;
                if n.is_multiple_of(2) {
                    self.spec[n / 2].im = 0.0;
                }
                i.process_with_scratch(&mut self.spec, row, &mut self.scratch)
                    .expect("FFT buffer sizes are fixed at construction");
            }
            Transform::Sine(f, w) => self.dst1(f, w, c, row),
            Transform::Quarter(q, reversed) => {
                q.dct2(c, self);
                if *reversed {
                    row.iter_mut()
                        .zip(c.iter().rev())
                        .for_each(|(o, r)| *o = *r);
                } else {
                    row.copy_from_slice(c);
                }
            }
            Transform::Cosine(d) => {
                c[0] *= 2.0;
                c[n - 1] *= 2.0;
                d.process_dct1_with_scratch(c, &mut self.real_scratch);
                row.copy_from_slice(c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The FFT-based DCT-II and DCT-III agree with `rustdct`'s to round-off
    /// (1e-13 of the largest coefficient; both are O(ε log N) accurate) for
    /// odd and even lengths, powers of two and the seed's grids included.
    #[test]
    fn quarter_transforms_match_rustdct() {
        for n in [2, 3, 5, 8, 13, 64, 127, 639, 1024] {
            let t = Transform::Quarter(Quarter::new(n), false);
            let Transform::Quarter(q, _) = &t else {
                unreachable!()
            };
            let mut buffers = Scratch::new(&t, n);
            let reference = DctPlanner::new().plan_dct2(n);
            let x: Vec<f64> = (0..n)
                .map(|i| ((i * 7919 + 13) % 101) as f64 / 50.0 - 1.0)
                .collect();
            let mut rs = vec![0.0; reference.get_scratch_len()];
            for third in [false, true] {
                let (mut ours, mut theirs) = (x.clone(), x.clone());
                if third {
                    q.dct3(&mut ours, &mut buffers);
                    reference.process_dct3_with_scratch(&mut theirs, &mut rs);
                } else {
                    q.dct2(&mut ours, &mut buffers);
                    reference.process_dct2_with_scratch(&mut theirs, &mut rs);
                }
                let big = theirs.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
                let err = ours
                    .iter()
                    .zip(&theirs)
                    .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    err < 1e-13 * big,
                    "n = {n}, DCT-{}: {err:e} of {big:e}",
                    if third { "III" } else { "II" }
                );
            }
        }
    }
}
