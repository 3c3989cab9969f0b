//! The x-periodic saddle system between walls in one pass of Fourier
//! transforms in x (docs/method.md Appendix B.1): the walled counterpart of
//! `super::fourier`, and the periodic solve inside `super::capacitance`.
//!
//! A real FFT of each fine row makes H = αM + νA tridiagonal in y per fine
//! x-wavenumber k (T(k): αh² + ν(4 − 2cos θ) on the diagonal, −ν beside
//! it, over the rows between the walls), and B couples each coarse
//! wavenumber K to its two aliases k = K and K + N₀/2. With unnormalised
//! transforms, per K:
//!
//! ```text
//! T(k) û_k − Ĝ(k) p̂ = F̂_k,   ½ Σ_k B̂(k) û_k = ĝ
//! ⇒ Ŝ_K p̂ = ĝ − ½ Σ_k B̂(k) T(k)⁻¹ F̂_k,   û_k = T(k)⁻¹ (F̂_k + Ĝ(k) p̂),
//! ```
//!
//! with Ŝ_K the factorised Schur block of `super::direct` (the same S, so
//! the same regularisation of its constant mode at K = 0), B̂(k) banded in
//! y: row J couples fine rows 2J − 2 … 2J + 2 through the x-symbol
//! b(k; m_y) = Σ_{m_x} β(m_x, m_y) e^{iθ m_x} of B's stencil at that row
//! (one stencil at each wall, one inside), and Ĝ(k) = s B̂(k)ᴴ (the FE
//! gradient is s times the divergence's transpose, checked when the
//! stencils are probed from the mesh's own operators). A solve is one
//! forward and one inverse real FFT per row of each component, four
//! tridiagonal solves and one block solve per K: about one fast velocity
//! solve, against two for the two-solve route it replaces.
//!
//! Modes are independent and each is computed by one task: the same bits
//! for any thread count.

use std::sync::Arc;

use glam::DVec2;
use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

use super::boundary::{Boundary, XBoundary};
use super::direct::SchurFactor;
use super::fourier::{
    forward_components, forward_rows, inverse_components, inverse_rows, transpose_both,
    transpose_into,
};
use super::mesh::Mesh;

type C64 = Complex<f64>;

/// B's stencil at one kind of coarse row: β[c][m_y + 2][m_x + 2].
type Stencil = [[[f64; 5]; 5]; 2];

/// The stencils of B at the bottom wall row, inside and at the top wall
/// row, probed on a small mesh of the same spacing, and s of G = s Bᵀ.
fn probe(h: f64, boundary: Boundary) -> Result<([Stencil; 3], f64), String> {
    let mesh = Mesh::new(h, [8, 8], boundary);
    let at = |o: i64| o.rem_euclid(8) as usize;
    let mut fine = Vec::new();
    let mut u = vec![DVec2::ZERO; mesh.len()];
    let mut div = vec![0.0; mesh.coarse_len()];
    let mut out = [[[[0.0; 5]; 5]; 2]; 3];
    let (mut gb, mut bb) = (0.0, 0.0);
    let mut pairs = Vec::new();
    for (t, jc) in [0_i64, 2, 4].into_iter().enumerate() {
        let mut q = vec![0.0; mesh.coarse_len()];
        q[mesh.coarse_idx(0, jc as usize)] = 1.0;
        let mut grad = vec![DVec2::ZERO; mesh.len()];
        mesh.gradient(&q, &mut grad, &mut fine);
        for my in -2..=2_i64 {
            let j = 2 * jc + my;
            if !(1..=7).contains(&j) {
                continue; // a wall row (Dirichlet) or outside
            }
            for mx in -2..=2_i64 {
                let k = mesh.idx(at(mx), j as usize);
                for c in 0..2 {
                    u[k] = if c == 0 { DVec2::X } else { DVec2::Y };
                    mesh.divergence(&u, &mut div, &mut fine);
                    u[k] = DVec2::ZERO;
                    let b = div[mesh.coarse_idx(0, jc as usize)];
                    let g = if c == 0 { grad[k].x } else { grad[k].y };
                    out[t][c][(my + 2) as usize][(mx + 2) as usize] = b;
                    gb += g * b;
                    bb += b * b;
                    pairs.push((g, b));
                }
            }
        }
    }
    let s = gb / bb;
    let big = pairs.iter().fold(0.0_f64, |m, (_, b)| m.max(b.abs()));
    if pairs
        .iter()
        .any(|(g, b)| (g - s * b).abs() > 1e-12 * big * s.abs())
    {
        return Err("the mesh's gradient is not its divergence's transpose".into());
    }
    Ok((out, s))
}

/// The factorised walled x-periodic saddle system of one (α, ν) and grid.
pub struct WalledSaddle {
    /// Fine columns (periodic) and cells in y.
    n0: usize,
    cy: usize,
    /// Per stored fine mode k_x ∈ 0..=N₀/2, per row kind, per component,
    /// per m_y + 2: b(k; m_y).
    symbols: Vec<[[[C64; 5]; 2]; 3]>,
    /// Per stored fine mode, per row: the Thomas factors of T(k) (the
    /// multiplier c′ᵢ and 1/βᵢ of its constant tridiagonal (d_k, −ν)).
    thomas: Vec<Vec<(f64, f64)>>,
    nu: f64,
    s: f64,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    coarse_inverse: Arc<dyn ComplexToReal<f64>>,
    coarse_forward: Arc<dyn RealToComplex<f64>>,
    /// Scratch: the components' spectra by mode (k_x-major over rows
    /// 1..cy−1), rows, the coarse spectra.
    spec: [Vec<C64>; 2],
    rows: [Vec<C64>; 2],
    coarse: Vec<C64>,
    /// Scratch: each coarse mode's solution (see [`Self::mode`]).
    out: Vec<C64>,
}

impl WalledSaddle {
    /// The walled x-periodic saddle system of `mesh` for H = αM + νA
    /// (`alpha_h2` = αh²).
    pub fn new(mesh: &Mesh, alpha_h2: f64, nu: f64) -> Result<Self, String> {
        if mesh.boundary.x != XBoundary::Periodic || mesh.boundary.periodic_y {
            return Err("the walled Fourier solve is for x periodic between walls".into());
        }
        let (stencils, s) = probe(mesh.h, mesh.boundary)?;
        let [n0, cy] = mesh.cells;
        let nk = n0 / 2 + 1;
        let two_pi = 2.0 * std::f64::consts::PI;
        let symbols = (0..nk)
            .map(|kx| {
                let e: Vec<C64> = (-2..=2_i64)
                    .map(|m| {
                        let t = two_pi * kx as f64 * m as f64 / n0 as f64;
                        C64::new(t.cos(), t.sin())
                    })
                    .collect();
                let mut out = [[[C64::default(); 5]; 2]; 3];
                for (t, st) in stencils.iter().enumerate() {
                    for c in 0..2 {
                        for my in 0..5 {
                            out[t][c][my] = st[c][my]
                                .iter()
                                .zip(&e)
                                .fold(C64::default(), |a, (w, z)| a + z * *w);
                        }
                    }
                }
                out
            })
            .collect();
        let thomas = (0..nk)
            .map(|kx| {
                let d = alpha_h2 + nu * (4.0 - 2.0 * (two_pi * kx as f64 / n0 as f64).cos());
                let mut beta = d;
                let mut f = vec![(0.0, 1.0 / d)];
                for _ in 1..cy - 1 {
                    let c = -nu / beta;
                    beta = d + nu * c;
                    f.push((c, 1.0 / beta));
                }
                f
            })
            .collect();
        let mut planner = RealFftPlanner::<f64>::new();
        Ok(WalledSaddle {
            n0,
            cy,
            symbols,
            thomas,
            nu,
            s,
            forward: planner.plan_fft_forward(n0),
            inverse: planner.plan_fft_inverse(n0),
            coarse_inverse: planner.plan_fft_inverse(n0 / 2),
            coarse_forward: planner.plan_fft_forward(n0 / 2),
            spec: [Vec::new(), Vec::new()],
            rows: [Vec::new(), Vec::new()],
            coarse: Vec::new(),
            out: Vec::new(),
        })
    }

    /// Bytes held (tables and scratch).
    pub fn memory(&self) -> usize {
        let nk = self.n0 / 2 + 1;
        let out = (self.n0 / 4 + 1) * (self.cy / 2 + 1 + 8 * (self.cy - 1)) * 16;
        nk * (30 * 16 + 8) + 4 * nk * (self.cy + 1) * 16 + out
    }

    /// K̃⁻¹ in place with the Schur blocks `schur` of the same mesh: on
    /// entry `u` holds F on the rows between the walls (its wall rows are
    /// left as they are) and `p` holds g; on exit the solution of
    /// H u − G p = F, B u + c 11ᵀ p = g (c the factor's regularisation).
    pub fn solve(&mut self, schur: &SchurFactor, u: &mut [DVec2], p: &mut [f64]) {
        let (n0, cy) = (self.n0, self.cy);
        let (nk, rows) = (n0 / 2 + 1, cy - 1);
        let nodes0 = n0;
        // the components' spectra, by mode over the rows 1..cy−1
        forward_components(&self.forward, &u[nodes0..nodes0 * cy], n0, &mut self.rows);
        let [sx, sy] = &mut self.spec;
        sx.resize(nk * rows, C64::default());
        sy.resize(nk * rows, C64::default());
        transpose_both([&self.rows[0], &self.rows[1]], rows, nk, [sx, sy]);
        let (nc0, nc1) = (n0 / 2, cy / 2 + 1);
        let nkc = nc0 / 2 + 1;
        forward_rows(&self.coarse_forward, p, nc0, &mut self.rows[0]);
        self.coarse.resize(nkc * nc1, C64::default());
        transpose_into(&self.rows[0], nc1, nkc, &mut self.coarse);
        // each coarse mode: its pressure and its two aliases' velocities,
        // written to its own chunk of `out` (p̂, then û per alias and
        // component, then the scratch of T⁻¹ Ĝ p̂)
        let width = nc1 + 8 * rows;
        let mut out = std::mem::take(&mut self.out);
        out.resize(nkc * width, C64::default());
        let this = &*self;
        out.par_chunks_mut(width)
            .enumerate()
            .for_each(|(k, chunk)| this.mode(schur, k, chunk));
        for (k, chunk) in out.chunks(width).enumerate() {
            let (pk, w) = chunk.split_at(nc1);
            self.coarse[k * nc1..(k + 1) * nc1].copy_from_slice(pk);
            let k1 = nc0 - k;
            for c in 0..2 {
                let spec = &mut self.spec[c];
                spec[k * rows..(k + 1) * rows].copy_from_slice(&w[c * rows..(c + 1) * rows]);
                if k1 != k {
                    let a1 = &w[(2 + c) * rows..(3 + c) * rows];
                    for (o, v) in spec[k1 * rows..(k1 + 1) * rows].iter_mut().zip(a1) {
                        *o = v.conj();
                    }
                }
            }
        }
        self.out = out;
        // back to the grid
        let [rx, ry] = &mut self.rows;
        rx.resize(nk * rows, C64::default());
        ry.resize(nk * rows, C64::default());
        transpose_both([&self.spec[0], &self.spec[1]], nk, rows, [rx, ry]);
        let scale = 1.0 / n0 as f64;
        let u = &mut u[nodes0..nodes0 * cy];
        inverse_components(&self.inverse, &mut self.rows, n0, scale, u);
        let coarse_rows = &mut self.rows[0];
        coarse_rows.resize(nkc * nc1, C64::default());
        transpose_into(&self.coarse, nkc, nc1, coarse_rows);
        let scale = 1.0 / nc0 as f64;
        inverse_rows(&self.coarse_inverse, coarse_rows, nc0, scale, p);
    }

    /// Coarse mode `k` into `out` (`nc1 + 8 (cy − 1)` long): p̂, then û
    /// over the rows between the walls for (alias K, component x), (K, y),
    /// (K + N₀/2, x), (K + N₀/2, y), then scratch.
    fn mode(&self, schur: &SchurFactor, k: usize, out: &mut [C64]) {
        let (n0, cy) = (self.n0, self.cy);
        let rows = cy - 1;
        let nc1 = cy / 2 + 1;
        // the aliases: stored mode and whether it is conjugated
        let aliases = [(k, false), (n0 / 2 - k, true)];
        // B̂'s symbols per alias, row kind, component and m_y + 2
        let sym: [[[[C64; 5]; 2]; 3]; 2] = aliases.map(|(kx, conj)| {
            self.symbols[kx].map(|kind| kind.map(|c| c.map(|b| if conj { b.conj() } else { b })))
        });
        let kind = |j: usize| {
            if j == 0 {
                0
            } else if j == nc1 - 1 {
                2
            } else {
                1
            }
        };
        let (r, rest) = out.split_at_mut(nc1);
        let (w, gp) = rest.split_at_mut(4 * rows);
        for (a, &(kx, conj)) in aliases.iter().enumerate() {
            for c in 0..2 {
                let s = &self.spec[c][kx * rows..(kx + 1) * rows];
                let o = &mut w[(2 * a + c) * rows..(2 * a + c + 1) * rows];
                if conj {
                    o.iter_mut().zip(s).for_each(|(o, z)| *o = z.conj());
                } else {
                    o.copy_from_slice(s);
                }
            }
        }
        let kxs = aliases.map(|al| al.0);
        self.thomas4(kxs, w);
        // r = ĝ − ½ Σ B̂ w
        r.copy_from_slice(&self.coarse[k * nc1..(k + 1) * nc1]);
        for (jc, rj) in r.iter_mut().enumerate() {
            let t = kind(jc);
            for (a, sa) in sym.iter().enumerate() {
                for c in 0..2 {
                    let wc = &w[(2 * a + c) * rows..(2 * a + c + 1) * rows];
                    for my in 0..5 {
                        let j = 2 * jc as i64 + my as i64 - 2;
                        if (1..cy as i64).contains(&j) {
                            *rj -= sa[t][c][my] * wc[(j - 1) as usize] * 0.5;
                        }
                    }
                }
            }
        }
        schur.block_solve(k, r);
        // û = w + T⁻¹ Ĝ p̂, Ĝ = s B̂ᴴ
        gp.iter_mut().for_each(|z| *z = C64::default());
        for (a, sa) in sym.iter().enumerate() {
            for c in 0..2 {
                let g = &mut gp[(2 * a + c) * rows..(2 * a + c + 1) * rows];
                for (jc, pj) in r.iter().enumerate() {
                    let t = kind(jc);
                    for my in 0..5 {
                        let j = 2 * jc as i64 + my as i64 - 2;
                        if (1..cy as i64).contains(&j) {
                            g[(j - 1) as usize] += sa[t][c][my].conj() * *pj * self.s;
                        }
                    }
                }
            }
        }
        self.thomas4(kxs, gp);
        for (x, g) in w.iter_mut().zip(gp.iter()) {
            *x += *g;
        }
    }

    /// x ← T(k)⁻¹ x by its Thomas factors (T: the constant tridiagonal
    /// (d_k, −ν) over the rows between the walls), for both components of
    /// both aliases at once (`x`: four runs of the rows, (alias, component)
    /// in order, alias a of mode `kx[a]`): four independent recurrences side
    /// by side, so that each waits on its own previous row only (one alone
    /// is bound by the latency of its multiply-adds). Each is the same
    /// sequence of operations as on its own.
    fn thomas4(&self, kx: [usize; 2], x: &mut [C64]) {
        let f = kx.map(|k| &self.thomas[k]);
        let off = -self.nu;
        let n = x.len() / 4;
        let (x0, rest) = x.split_at_mut(n);
        let (x1, rest) = rest.split_at_mut(n);
        let (x2, x3) = rest.split_at_mut(n);
        let mut runs: [(&mut [C64], &[(f64, f64)]); 4] =
            [(x0, f[0]), (x1, f[0]), (x2, f[1]), (x3, f[1])];
        for (xc, fa) in runs.iter_mut() {
            xc[0] *= fa[0].1;
        }
        for i in 1..n {
            for (xc, fa) in runs.iter_mut() {
                let prev = xc[i - 1];
                xc[i] = (xc[i] - prev * off) * fa[i].1;
            }
        }
        for i in (0..n - 1).rev() {
            for (xc, fa) in runs.iter_mut() {
                let next = xc[i + 1];
                xc[i] -= next * fa[i + 1].0;
            }
        }
    }
}
