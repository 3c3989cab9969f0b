//! The doubly periodic saddle system solved in one pass of 2D Fourier
//! transforms (docs/method.md Appendix B.1, "with y periodic too").
//!
//! On a grid periodic in x and y every operator is diagonal in Fourier
//! space, up to the aliasing of the pressure's twice coarser grid: a fine
//! plane wave φ_k, k = (k_x, k_y), is an eigenvector of H = αM + νA with
//! T(k) = αh² + ν(4 − 2cos θ_x − 2cos θ_y), B maps it to b(k) times the
//! coarse wave ψ_K of K = k mod (N/2), and Bᵀ-like G maps ψ_K to
//! Σ_{k ≡ K} ĝ(k) φ_k. Each coarse mode K therefore couples its four fine
//! aliases k ∈ {K, K + (N₀/2, 0), K + (0, N₁/2), K + (N₀/2, N₁/2)} and one
//! pressure coefficient:
//!
//! ```text
//! T(k) û(k) − ĝ(k) p̂_K = F̂(k),   Σ_{k ≡ K} b(k)·û(k) = 0
//! ⇒ p̂_K = −Σ_k b(k)·F̂(k)/T(k) ÷ Σ_k b(k)·ĝ(k)/T(k),   û(k) = (F̂(k) + ĝ(k) p̂_K)/T(k),
//! ```
//!
//! with p̂_0 = 0 (the constant pressure; the zero-mean gauge of the Uzawa
//! solve) and û(0) = 0 where T(0) = 0 (steady Stokes: the mean-free velocity
//! the fast solver returns). A solve is a forward real 2D FFT of both force
//! components, the two per-mode passes and the inverse FFTs of the velocity
//! and the (coarse) pressure: about the cost of one fast velocity solve.
//! The passes are arranged for memory traffic, which is what a step on a
//! grid past the caches costs: the x transforms of a row do both
//! components in one task, and everything along y (the forward transforms,
//! both per-mode passes, the inverse fine and coarse transforms) is one
//! pass over the coarse columns, each task holding the two fine columns
//! K_x and N₀/2 − K_x in which every alias of its K_x lies.
//!
//! The symbols are not derived by hand: b's stencil β(m) = (B e_m)(0, 0)
//! and G's γ(m) = (G e₀)(m) are probed from the mesh's own `divergence` and
//! `gradient` on a small periodic mesh of the same h, and G = s Bᵀ is
//! checked (the FE gradient is the divergence's transpose), so
//! ĝ(k) = (s/4) conj(b(k)). The answer is the Uzawa solution at zero
//! tolerance; `tests/direct_solver.rs` holds them to 1e-9.
//!
//! Rows, columns and modes are independent and each is computed by one
//! task in a fixed order: the same bits for any thread count.

use std::sync::Arc;

use glam::DVec2;
use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use super::boundary::Boundary;
use super::mesh::Mesh;

type C64 = Complex<f64>;

/// The factorised doubly periodic saddle system of one (α, ν) and grid.
pub struct FourierSaddle {
    /// Fine nodes per direction (= cells, periodic).
    n: [usize; 2],
    /// Per stored fine mode (k_x ∈ 0..=N₀/2 by k_y, k_x-major): b(k) and 1/T(k)
    /// (0 where T = 0).
    b: Vec<[C64; 2]>,
    inv_t: Vec<f64>,
    /// s/4 of ĝ(k) = (s/4) conj(b(k)).
    g_scale: f64,
    /// Per coarse mode (K_x ∈ 0..=N₀/4 by K_y ∈ 0..N₁/2): 1 / Σ_k b·ĝ/T
    /// (0 at K = 0 and where the sum vanishes).
    inv_d: Vec<f64>,
    plans: Plans,
    /// Spectra of the two components, then of the velocity, k_x-major.
    spec: [Vec<C64>; 2],
    /// The coarse pressure spectrum, K_x-major.
    pressure: Vec<C64>,
    /// Row-major complex scratch of the transposes, per component.
    rows: [Vec<C64>; 2],
    /// cos(2π k_y / N₁) per k_y.
    cos_y: Vec<f64>,
}

struct Plans {
    fine_x: (Arc<dyn RealToComplex<f64>>, Arc<dyn ComplexToReal<f64>>),
    fine_y: (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>),
    coarse_x: Arc<dyn ComplexToReal<f64>>,
    coarse_y: Arc<dyn Fft<f64>>,
}

impl Plans {
    /// Scratch for any of the in-place y transforms.
    fn column_scratch(&self) -> Vec<C64> {
        let len = [&self.fine_y.0, &self.fine_y.1, &self.coarse_y]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0);
        vec![C64::default(); len]
    }
}

/// The stencils of B (β_c(m) = (B e_{m,c})(0,0)) and of G (γ(m) = (G e₀)(m))
/// on the offsets m ∈ [−2, 2]², probed on an 8 × 8 periodic mesh of spacing h.
fn probe_stencils(h: f64) -> ([[[f64; 5]; 5]; 2], [[DVec2; 5]; 5]) {
    let mesh = Mesh::new(h, [8, 8], Boundary::at_rest([true, true]));
    let mut fine = Vec::new();
    let mut u = vec![DVec2::ZERO; mesh.len()];
    let mut div = vec![0.0; mesh.coarse_len()];
    let mut beta = [[[0.0; 5]; 5]; 2];
    let at = |o: i64| o.rem_euclid(8) as usize;
    for (c, b) in beta.iter_mut().enumerate() {
        for my in -2..=2_i64 {
            for mx in -2..=2_i64 {
                let k = mesh.idx(at(mx), at(my));
                u[k] = if c == 0 { DVec2::X } else { DVec2::Y };
                mesh.divergence(&u, &mut div, &mut fine);
                u[k] = DVec2::ZERO;
                b[(my + 2) as usize][(mx + 2) as usize] = div[0];
            }
        }
    }
    let mut p = vec![0.0; mesh.coarse_len()];
    p[0] = 1.0;
    let mut grad = vec![DVec2::ZERO; mesh.len()];
    mesh.gradient(&p, &mut grad, &mut fine);
    let mut gamma = [[DVec2::ZERO; 5]; 5];
    for my in -2..=2_i64 {
        for mx in -2..=2_i64 {
            gamma[(my + 2) as usize][(mx + 2) as usize] = grad[mesh.idx(at(mx), at(my))];
        }
    }
    (beta, gamma)
}

impl FourierSaddle {
    /// Factorises the saddle system of `H = αM + νA` (`mass` = αh², `nu` =
    /// ν) on a doubly periodic grid of `n` cells of spacing `h`. Fails if
    /// the probed gradient is not a multiple of the divergence's transpose.
    pub fn new(n: [usize; 2], h: f64, mass: f64, nu: f64) -> Result<Self, String> {
        let (beta, gamma) = probe_stencils(h);
        // G = s Bᵀ: γ(m) = s β(m)
        let (mut gb, mut bb, mut big) = (0.0, 0.0, 0.0_f64);
        for my in 0..5 {
            for mx in 0..5 {
                let g = gamma[my][mx];
                let b = DVec2::new(beta[0][my][mx], beta[1][my][mx]);
                gb += g.dot(b);
                bb += b.dot(b);
                big = big.max(b.abs().max_element());
            }
        }
        let s = gb / bb;
        for my in 0..5 {
            for mx in 0..5 {
                let b = DVec2::new(beta[0][my][mx], beta[1][my][mx]);
                if (gamma[my][mx] - b * s).abs().max_element() > 1e-12 * big * s.abs() {
                    return Err("the mesh's gradient is not its divergence's transpose".into());
                }
            }
        }
        let [n0, n1] = n;
        let nk = n0 / 2 + 1;
        let two_pi = 2.0 * std::f64::consts::PI;
        let phase = |k: usize, m: i64, n: usize| {
            let t = two_pi * (k as f64) * (m as f64) / n as f64;
            C64::new(t.cos(), t.sin())
        };
        let mut b = vec![[C64::default(); 2]; nk * n1];
        let mut inv_t = vec![0.0; nk * n1];
        b.par_chunks_mut(n1)
            .zip(inv_t.par_chunks_mut(n1))
            .enumerate()
            .for_each(|(kx, (b, inv_t))| {
                let ex: Vec<C64> = (-2..=2).map(|m| phase(kx, m, n0)).collect();
                for ky in 0..n1 {
                    let ey: Vec<C64> = (-2..=2).map(|m| phase(ky, m, n1)).collect();
                    let mut s = [C64::default(); 2];
                    for (c, sc) in s.iter_mut().enumerate() {
                        for my in 0..5 {
                            let row = ex
                                .iter()
                                .zip(&beta[c][my])
                                .fold(C64::default(), |a, (e, w)| a + e * *w);
                            *sc += row * ey[my];
                        }
                    }
                    b[ky] = s;
                    let tx = (two_pi * kx as f64 / n0 as f64).cos();
                    let ty = (two_pi * ky as f64 / n1 as f64).cos();
                    let t = mass + nu * (4.0 - 2.0 * tx - 2.0 * ty);
                    inv_t[ky] = if t > 0.0 { 1.0 / t } else { 0.0 };
                }
            });
        let g_scale = s / 4.0;
        let mut saddle = FourierSaddle {
            n,
            b,
            inv_t,
            g_scale,
            inv_d: Vec::new(),
            plans: Plans::new(n),
            spec: [Vec::new(), Vec::new()],
            pressure: Vec::new(),
            rows: [Vec::new(), Vec::new()],
            cos_y: (0..n1)
                .map(|k| (two_pi * k as f64 / n1 as f64).cos())
                .collect(),
        };
        saddle.inv_d = saddle.denominators();
        Ok(saddle)
    }

    /// The bytes the factorisation and its buffers hold.
    pub fn memory(&self) -> usize {
        let nk = self.n[0] / 2 + 1;
        let modes = nk * self.n[1];
        modes * (32 + 8 + 4 * 16) + self.inv_d.len() * 8
    }

    /// The bytes a factorisation of `n` cells will hold.
    pub fn memory_estimate(n: [usize; 2]) -> usize {
        (n[0] / 2 + 1) * n[1] * 104 + (n[0] / 4 + 1) * (n[1] / 2) * 8
    }

    /// The four fine aliases of coarse mode (K_x, K_y), each as (stored
    /// index, whether it is the conjugate of the stored mode).
    #[inline]
    fn aliases(&self, kx: usize, ky: usize) -> [(usize, bool); 4] {
        let [n0, n1] = self.n;
        let mut out = [(0, false); 4];
        for (a, o) in out.iter_mut().enumerate() {
            let fx = kx + (a & 1) * n0 / 2;
            let fy = ky + (a >> 1) * n1 / 2;
            *o = if fx <= n0 / 2 {
                (fx * n1 + fy, false)
            } else {
                ((n0 - fx) * n1 + (n1 - fy) % n1, true)
            };
        }
        out
    }

    /// 1 / Σ_k b(k)·ĝ(k)/T(k) per coarse mode K_x ∈ 0..=N₀/4, K_y ∈ 0..N₁/2.
    fn denominators(&self) -> Vec<f64> {
        let [n0, n1] = self.n;
        let (kxs, kys) = (n0 / 4 + 1, n1 / 2);
        let mut d = vec![0.0; kxs * kys];
        d.par_chunks_mut(kys).enumerate().for_each(|(kx, d)| {
            for (ky, o) in d.iter_mut().enumerate() {
                let s: f64 = self
                    .aliases(kx, ky)
                    .iter()
                    .map(|&(k, _)| {
                        let b = self.b[k];
                        (b[0].norm_sqr() + b[1].norm_sqr()) * self.g_scale * self.inv_t[k]
                    })
                    .sum();
                *o = if kx == 0 && ky == 0 || s.abs() <= 1e-300 {
                    0.0
                } else {
                    1.0 / s
                };
            }
        });
        d
    }

    /// Solves H u − G p = `rhs`, B u = 0 for u (every node) and p (every
    /// coarse node, zero mean), and returns ‖∇u‖² = uᵀAu, summed over the
    /// modes (Parseval; the same value as `Mesh::gradient_norm_sq` to
    /// round-off, without a pass over the grid).
    pub fn solve(&mut self, rhs: &[DVec2], u: &mut [DVec2], p: &mut [f64]) -> f64 {
        let [n0, n1] = self.n;
        let nk = n0 / 2 + 1;
        forward_components(&self.plans.fine_x.0, rhs, n0, &mut self.rows);
        let [sx, sy] = &mut self.spec;
        sx.resize(nk * n1, C64::default());
        sy.resize(nk * n1, C64::default());
        transpose_both([&self.rows[0], &self.rows[1]], n1, nk, [sx, sy]);
        let grad_sq = self.modes();
        let scale = 1.0 / (n0 * n1) as f64;
        let [rx, ry] = &mut self.rows;
        transpose_both([&self.spec[0], &self.spec[1]], nk, n1, [rx, ry]);
        inverse_components(&self.plans.fine_x.1, &mut self.rows, n0, scale, u);
        let kxs = n0 / 4 + 1;
        let rows = &mut self.rows[0];
        rows.resize(kxs * (n1 / 2), C64::default());
        transpose_into(&self.pressure, kxs, n1 / 2, rows);
        inverse_rows(&self.plans.coarse_x, rows, n0 / 2, scale, p);
        grad_sq
    }

    /// The y half of the solve, in one pass over the k_x-major spectra: per
    /// coarse column K_x ∈ 0..=N₀/4, the forward y FFTs of its two fine
    /// columns K_x and N₀/2 − K_x (every alias of K_x lies in them, the
    /// second as conjugates), p̂_K, the velocities û(k) = (F̂(k) + ĝ(k)
    /// p̂_K)/T(k) and the inverse y FFTs of the fine and the coarse
    /// columns, while they are in cache. Returns ‖∇u‖² = (1/N) Σ_k |ũ(k)|²
    /// λ(k) over all N modes (ũ the unnormalised coefficients, λ = 4 − 2cos
    /// θ_x − 2cos θ_y the symbol of A; a stored k_x other than 0 and N₀/2
    /// stands for itself and its conjugate), summed per fine column and
    /// then in k_x order.
    fn modes(&mut self) -> f64 {
        let [n0, n1] = self.n;
        let (half, kys) = (n0 / 2, n1 / 2);
        let kxs = n0 / 4 + 1;
        let mut pressure = std::mem::take(&mut self.pressure);
        pressure.resize(kxs * kys, C64::default());
        let mut energy = vec![0.0; half + 1];
        let [mut sx, mut sy] = std::mem::take(&mut self.spec);
        // columns 0..kxs, and kxs..=N₀/2, whose reverse pairs with the
        // first ones (K_x with N₀/2 − K_x); where N₀/4 is whole, its column
        // is its own partner (`lone`) and has none in the second part
        let pairs = half + 1 - kxs;
        {
            let this = &*self;
            let (ax, bx) = sx.split_at_mut(kxs * n1);
            let (ay, by) = sy.split_at_mut(kxs * n1);
            let (ea, eb) = energy.split_at_mut(kxs);
            let (ax, lone_x) = ax.split_at_mut(pairs * n1);
            let (ay, lone_y) = ay.split_at_mut(pairs * n1);
            let (pa, lone_p) = pressure.split_at_mut(pairs * kys);
            let (ea, lone_e) = ea.split_at_mut(pairs);
            let partner = bx
                .par_chunks_mut(n1)
                .zip(by.par_chunks_mut(n1))
                .zip(eb.par_iter_mut())
                .rev();
            ax.par_chunks_mut(n1)
                .zip(ay.par_chunks_mut(n1))
                .zip(pa.par_chunks_mut(kys))
                .zip(ea.par_iter_mut())
                .zip(partner)
                .enumerate()
                .for_each_init(
                    || this.plans.column_scratch(),
                    |scratch, (kx, ((((ax, ay), pk), ea), ((bx, by), eb)))| {
                        this.column_pair(kx, [ax, ay], pk, ea, Some(([bx, by], eb)), scratch);
                    },
                );
            if let Some(e) = lone_e.first_mut() {
                let mut scratch = this.plans.column_scratch();
                this.column_pair(pairs, [lone_x, lone_y], lone_p, e, None, &mut scratch);
            }
        }
        self.spec = [sx, sy];
        self.pressure = pressure;
        energy.iter().sum::<f64>() / (n0 * n1) as f64
    }

    /// [`modes`](Self::modes) of coarse column `kx`: the fine columns `own`
    /// (k_x = kx) and `partner` (k_x = N₀/2 − kx, where it is another
    /// column) of both components, the coarse column `pk` of p̂, and each
    /// fine column's share of ‖∇u‖².
    fn column_pair(
        &self,
        kx: usize,
        mut own: [&mut [C64]; 2],
        pk: &mut [C64],
        e_own: &mut f64,
        mut partner: Option<([&mut [C64]; 2], &mut f64)>,
        scratch: &mut Vec<C64>,
    ) {
        let [n0, n1] = self.n;
        let (half, kys) = (n0 / 2, n1 / 2);
        let fine_y = &self.plans.fine_y;
        for col in own.iter_mut() {
            fine_y.0.process_with_scratch(col, scratch);
        }
        if let Some((cols, _)) = partner.as_mut() {
            for col in cols.iter_mut() {
                fine_y.0.process_with_scratch(col, scratch);
            }
        }
        // p̂_K for K = (kx, ky), ky ∈ 0..N₁/2: the aliases in column kx are
        // stored, those in column N₀/2 − kx are conjugates
        for (ky, o) in pk.iter_mut().enumerate() {
            let inv_d = self.inv_d[kx * kys + ky];
            let mut num = C64::default();
            if inv_d != 0.0 {
                for (k, conj) in self.aliases(kx, ky) {
                    let (fx, fy) = (k / n1, k % n1);
                    let f = if fx == kx {
                        [own[0][fy], own[1][fy]]
                    } else {
                        let (cols, _) =
                            partner.as_ref().expect("the alias's column is the partner");
                        [cols[0][fy], cols[1][fy]]
                    };
                    let b = self.b[k];
                    // b(−k)·F̂(−k) = conj(b(k)·F̂(k)) for the conjugate alias
                    let s = (b[0] * f[0] + b[1] * f[1]) * self.inv_t[k];
                    num += if conj { s.conj() } else { s };
                }
            }
            *o = -num * inv_d;
        }
        // the velocities of each fine column, then its inverse y FFTs
        let p_col: &[C64] = pk;
        let mut velocities = |fx: usize, [sx, sy]: [&mut [C64]; 2], e: &mut f64| {
            let two_pi = 2.0 * std::f64::consts::PI;
            let cos_x = (two_pi * fx as f64 / n0 as f64).cos();
            let weight = if fx == 0 || 2 * fx == n0 { 1.0 } else { 2.0 };
            let cx = fx % half;
            let g = self.g_scale;
            for ky in 0..n1 {
                let cy = ky % kys;
                let p = if cx <= n0 / 4 {
                    p_col[cy]
                } else {
                    p_col[(kys - cy) % kys].conj()
                };
                let k = fx * n1 + ky;
                let bk = self.b[k];
                sx[ky] = (sx[ky] + bk[0].conj() * (g * p)) * self.inv_t[k];
                sy[ky] = (sy[ky] + bk[1].conj() * (g * p)) * self.inv_t[k];
                let lambda = 4.0 - 2.0 * cos_x - 2.0 * self.cos_y[ky];
                *e += weight * lambda * (sx[ky].norm_sqr() + sy[ky].norm_sqr());
            }
            for col in [sx, sy] {
                fine_y.1.process_with_scratch(col, scratch);
            }
        };
        velocities(kx, own, e_own);
        if let Some((cols, e)) = partner {
            velocities(half - kx, cols, e);
        }
        self.plans.coarse_y.process_with_scratch(pk, scratch);
    }
}

impl Plans {
    fn new([n0, n1]: [usize; 2]) -> Self {
        let mut real = RealFftPlanner::<f64>::new();
        let mut complex = FftPlanner::<f64>::new();
        Plans {
            fine_x: (real.plan_fft_forward(n0), real.plan_fft_inverse(n0)),
            fine_y: (complex.plan_fft_forward(n1), complex.plan_fft_inverse(n1)),
            coarse_x: real.plan_fft_inverse(n0 / 2),
            coarse_y: complex.plan_fft_inverse(n1 / 2),
        }
    }
}

/// Output rows per task of the transposes.
const TILE: usize = 16;

/// `x` (rows × cols, row-major) transposed into `out` (cols × rows), by
/// tiles of `TILE` output rows (read `TILE` columns of `x` at a time).
pub(super) fn transpose_into(x: &[C64], rows: usize, cols: usize, out: &mut [C64]) {
    out.par_chunks_mut(rows * TILE)
        .enumerate()
        .for_each(|(t, o)| transpose_tile(x, rows, cols, t, o));
}

/// [`transpose_into`] of the two components' arrays at once.
pub(super) fn transpose_both(x: [&[C64]; 2], rows: usize, cols: usize, out: [&mut [C64]; 2]) {
    let [ox, oy] = out;
    ox.par_chunks_mut(rows * TILE)
        .zip(oy.par_chunks_mut(rows * TILE))
        .enumerate()
        .for_each(|(t, (ox, oy))| {
            transpose_tile(x[0], rows, cols, t, ox);
            transpose_tile(x[1], rows, cols, t, oy);
        });
}

/// Tile `t` of [`transpose_into`]: output rows t·TILE … into `o`.
#[inline]
fn transpose_tile(x: &[C64], rows: usize, cols: usize, t: usize, o: &mut [C64]) {
    let c0 = t * TILE;
    let width = o.len() / rows;
    for r in 0..rows {
        let src = &x[r * cols + c0..r * cols + c0 + width];
        for (dc, z) in src.iter().enumerate() {
            o[dc * rows + r] = *z;
        }
    }
}

/// The real DFT of each length-`n` row of `x` into `out` (rows × (n/2 + 1)).
pub(super) fn forward_rows(
    f: &Arc<dyn RealToComplex<f64>>,
    x: &[f64],
    n: usize,
    out: &mut Vec<C64>,
) {
    let nk = n / 2 + 1;
    out.resize(x.len() / n * nk, C64::default());
    out.par_chunks_mut(nk).zip(x.par_chunks(n)).for_each_init(
        || (vec![0.0; n], vec![C64::default(); f.get_scratch_len()]),
        |(row, scratch), (spec, x)| {
            row.copy_from_slice(x);
            transform_row(f, row, spec, scratch);
        },
    );
}

/// The real DFT of `row` into `spec`; a row of zeros (the rows a body's
/// multipliers do not reach, in a product of `Direct`'s multiplier CG)
/// is not transformed, its spectrum being zero.
#[inline]
fn transform_row(
    f: &Arc<dyn RealToComplex<f64>>,
    row: &mut [f64],
    spec: &mut [C64],
    scratch: &mut [C64],
) {
    if row.iter().all(|r| *r == 0.0) {
        spec.iter_mut().for_each(|z| *z = C64::default());
    } else {
        f.process_with_scratch(row, spec, scratch)
            .expect("the row has the length the plan was made for");
    }
}

/// The real DFT of both components of each length-`n` row of `x` into
/// `out[0]` (x) and `out[1]` (y), each rows × (n/2 + 1): one pass over
/// the vectors, a row's two transforms in one task.
pub(super) fn forward_components(
    f: &Arc<dyn RealToComplex<f64>>,
    x: &[DVec2],
    n: usize,
    [out_x, out_y]: &mut [Vec<C64>; 2],
) {
    let nk = n / 2 + 1;
    let rows = x.len() / n;
    out_x.resize(rows * nk, C64::default());
    out_y.resize(rows * nk, C64::default());
    out_x
        .par_chunks_mut(nk)
        .zip(out_y.par_chunks_mut(nk))
        .zip(x.par_chunks(n))
        .for_each_init(
            || (vec![0.0; n], vec![C64::default(); f.get_scratch_len()]),
            |(row, scratch), ((sx, sy), x)| {
                for (c, spec) in [sx, sy].into_iter().enumerate() {
                    if c == 0 {
                        row.iter_mut().zip(x).for_each(|(r, v)| *r = v.x);
                    } else {
                        row.iter_mut().zip(x).for_each(|(r, v)| *r = v.y);
                    }
                    transform_row(f, row, spec, scratch);
                }
            },
        );
}

/// The inverse of [`forward_rows`] (unnormalised) times `scale` into
/// `out` (rows of `n`), `spec` destroyed.
pub(super) fn inverse_rows(
    f: &Arc<dyn ComplexToReal<f64>>,
    spec: &mut [C64],
    n: usize,
    scale: f64,
    out: &mut [f64],
) {
    out.par_chunks_mut(n)
        .zip(spec.par_chunks_mut(n / 2 + 1))
        .for_each_init(
            || vec![C64::default(); f.get_scratch_len()],
            |scratch, (o, s)| {
                inverse_row(f, s, o, scratch);
                o.iter_mut().for_each(|x| *x *= scale);
            },
        );
}

/// The inverse of [`forward_components`] times `scale` into `x` (rows of
/// `n` vectors), `spec` destroyed: a row's two transforms in one task.
pub(super) fn inverse_components(
    f: &Arc<dyn ComplexToReal<f64>>,
    [spec_x, spec_y]: &mut [Vec<C64>; 2],
    n: usize,
    scale: f64,
    x: &mut [DVec2],
) {
    let nk = n / 2 + 1;
    x.par_chunks_mut(n)
        .zip(spec_x.par_chunks_mut(nk))
        .zip(spec_y.par_chunks_mut(nk))
        .for_each_init(
            || (vec![0.0; n], vec![C64::default(); f.get_scratch_len()]),
            |(row, scratch), ((x, sx), sy)| {
                for (c, s) in [sx, sy].into_iter().enumerate() {
                    inverse_row(f, s, row, scratch);
                    if c == 0 {
                        x.iter_mut().zip(&*row).for_each(|(v, r)| v.x = r * scale);
                    } else {
                        x.iter_mut().zip(&*row).for_each(|(v, r)| v.y = r * scale);
                    }
                }
            },
        );
}

/// One inverse real DFT of `spec` (destroyed) into `row`: a real field's
/// k = 0 and Nyquist coefficients are taken as real.
fn inverse_row(
    f: &Arc<dyn ComplexToReal<f64>>,
    spec: &mut [C64],
    row: &mut [f64],
    scratch: &mut [C64],
) {
    let (n, nk) = (row.len(), spec.len());
    spec[0].im = 0.0;
    if n.is_multiple_of(2) {
        spec[nk - 1].im = 0.0;
    }
    f.process_with_scratch(spec, row, scratch)
        .expect("the spectrum has the length the plan was made for");
}
