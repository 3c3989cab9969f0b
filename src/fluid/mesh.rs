//! The finite-element layout on the structured grid and its operators as
//! stencils over arrays (docs/method.md Appendix A).
//!
//! Fine nodes (i, j) sit at (i h, j h); each square [i, i+1] × [j, j+1] is cut
//! by its diagonal from (i, j) to (i+1, j+1) into a lower triangle
//! L = {A(i,j), B(i+1,j), C(i+1,j+1)} and an upper one U = {A(i,j),
//! C(i+1,j+1), D(i,j+1)}. Velocity is P1 on these triangles; pressure is P1
//! on the twice coarser grid of the same pattern, whose node (I, J) is the
//! fine node (2I, 2J); every other fine node is the midpoint of a coarse edge.
//!
//! - Stiffness ∫∇φa·∇φb: the 5-point stencil, written `W_y ⊗ K_x + W_x ⊗ K_y`
//!   with 1D weights W (½ at a non-periodic end) and 1D stiffness K (row
//!   [1, −1] at a natural end).
//! - Lumped mass: h² W_x W_y.
//! - b(v, q) = ∫ q ∇·v, exact per fine triangle: |T| (∇·v)_T q(c_T), with q
//!   the coarse P1 interpolant; assembled as a per-triangle pass, a gather to
//!   the fine nodes and a restriction to the coarse nodes (B), or the reverse
//!   (Bᵀ). No matrix is stored; every pass runs in parallel by rows and is
//!   deterministic (each output value is computed by one task, in a fixed order).

use glam::DVec2;
use rayon::prelude::*;

use super::boundary::{Boundary, XBoundary};
use super::elliptic::Ends;
use super::parallel::rows_per_task;

/// The neighbour below index `i` of `n` stored indices, wrapping if periodic.
#[inline]
fn step_down(i: usize, n: usize, periodic: bool) -> Option<usize> {
    if i > 0 {
        Some(i - 1)
    } else if periodic {
        Some(n - 1)
    } else {
        None
    }
}

/// The neighbour above index `i` of `n` stored indices, wrapping if periodic.
#[inline]
fn step_up(i: usize, n: usize, periodic: bool) -> Option<usize> {
    if i + 1 < n {
        Some(i + 1)
    } else if periodic {
        Some(0)
    } else {
        None
    }
}

/// The grid, its boundary conditions and the FE operators on it.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// h \[m\]: the fine (velocity) spacing.
    pub h: f64,
    /// Fine grid cells per direction (both even).
    pub cells: [usize; 2],
    pub boundary: Boundary,
    /// Fine nodes stored per direction.
    pub nodes: [usize; 2],
    /// Coarse (pressure) nodes stored per direction.
    pub coarse: [usize; 2],
}

/// Each fine node's six triangles: the square it belongs to, as an offset
/// subtracted from the node, the triangle (0 lower, 1 upper), and the node's
/// ∇φ on it in units of 1/h.
const ROLES: [(usize, usize, usize, DVec2); 6] = [
    (0, 0, 0, DVec2::new(-1.0, 0.0)), // A of L(i, j)
    (0, 0, 1, DVec2::new(0.0, -1.0)), // A of U(i, j)
    (1, 0, 0, DVec2::new(1.0, -1.0)), // B of L(i-1, j)
    (1, 1, 0, DVec2::new(0.0, 1.0)),  // C of L(i-1, j-1)
    (1, 1, 1, DVec2::new(1.0, 0.0)),  // C of U(i-1, j-1)
    (0, 1, 1, DVec2::new(-1.0, 1.0)), // D of U(i, j-1)
];

impl Mesh {
    /// The mesh of a `cells[0] × cells[1]` grid of spacing `h`; both counts must be even.
    pub fn new(h: f64, cells: [usize; 2], boundary: Boundary) -> Self {
        assert!(
            cells.iter().all(|c| c % 2 == 0 && *c >= 4),
            "the P1-iso-P2 mesh needs an even number (>= 4) of cells per direction, got {cells:?}"
        );
        let periodic = boundary.periodic();
        let nodes = [0, 1].map(|d| cells[d] + usize::from(!periodic[d]));
        let coarse = [0, 1].map(|d| cells[d] / 2 + usize::from(!periodic[d]));
        Mesh {
            h,
            cells,
            boundary,
            nodes,
            coarse,
        }
    }

    pub fn periodic(&self) -> [bool; 2] {
        self.boundary.periodic()
    }

    pub fn len(&self) -> usize {
        self.nodes[0] * self.nodes[1]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn coarse_len(&self) -> usize {
        self.coarse[0] * self.coarse[1]
    }

    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        j * self.nodes[0] + i
    }

    #[inline]
    pub fn coarse_idx(&self, i: usize, j: usize) -> usize {
        j * self.coarse[0] + i
    }

    /// Whether fine node (i, j) carries a Dirichlet value.
    #[inline]
    pub fn is_dirichlet(&self, i: usize, j: usize) -> bool {
        let wall = !self.boundary.periodic_y && (j == 0 || j == self.cells[1]);
        wall || match self.boundary.x {
            XBoundary::Periodic => false,
            XBoundary::Dirichlet => i == 0 || i == self.cells[0],
            XBoundary::DoNothingLeft => i == self.cells[0],
        }
    }

    /// The 1D lumped-mass weight of node `i` along direction `d`: ½ at a
    /// non-periodic end, 1 elsewhere.
    #[inline]
    fn weight(i: usize, last: usize, periodic: bool) -> f64 {
        if !periodic && (i == 0 || i == last) {
            0.5
        } else {
            1.0
        }
    }

    /// Lumped mass of fine node (i, j) \[m²\].
    #[inline]
    pub fn mass(&self, i: usize, j: usize) -> f64 {
        let p = self.periodic();
        self.h
            * self.h
            * Self::weight(i, self.cells[0], p[0])
            * Self::weight(j, self.cells[1], p[1])
    }

    /// Lumped pressure mass of coarse node (I, J) \[m²\].
    #[inline]
    pub fn coarse_mass(&self, i: usize, j: usize) -> f64 {
        let p = self.periodic();
        4.0 * self.h
            * self.h
            * Self::weight(i, self.cells[0] / 2, p[0])
            * Self::weight(j, self.cells[1] / 2, p[1])
    }

    /// Velocity unknowns: (first node, count) per direction, and the end
    /// conditions of the elliptic operator on them.
    pub fn velocity_unknowns(&self) -> ([usize; 2], [usize; 2], [Ends; 2]) {
        let [cx, cy] = self.cells;
        let (x0, nx, ex) = match self.boundary.x {
            XBoundary::Periodic => (0, cx, Ends::Periodic),
            XBoundary::Dirichlet => (1, cx - 1, Ends::Dirichlet),
            XBoundary::DoNothingLeft => (0, cx, Ends::NaturalDirichlet),
        };
        let (y0, ny, ey) = if self.boundary.periodic_y {
            (0, cy, Ends::Periodic)
        } else {
            (1, cy - 1, Ends::Dirichlet)
        };
        ([x0, y0], [nx, ny], [ex, ey])
    }

    /// The pressure Laplacian's unknowns for the Cahouet–Chabard
    /// preconditioner: natural where the velocity is Dirichlet, p = 0 on a
    /// do-nothing end.
    pub fn pressure_unknowns(&self) -> ([usize; 2], [usize; 2], [Ends; 2]) {
        let [cx, cy] = [self.cells[0] / 2, self.cells[1] / 2];
        let (x0, nx, ex) = match self.boundary.x {
            XBoundary::Periodic => (0, cx, Ends::Periodic),
            XBoundary::Dirichlet => (0, cx + 1, Ends::Natural),
            XBoundary::DoNothingLeft => (1, cx, Ends::DirichletNatural),
        };
        let (ny, ey) = if self.boundary.periodic_y {
            (cy, Ends::Periodic)
        } else {
            (cy + 1, Ends::Natural)
        };
        ([x0, 0], [nx, ny], [ex, ey])
    }

    /// Calls `f(si, corners)` for each square of row `sj`, in order, with
    /// the node indices [A(i,j), B(i+1,j), C(i+1,j+1), D(i,j+1)].
    #[inline]
    fn squares_of_row(&self, sj: usize, mut f: impl FnMut(usize, [usize; 4])) {
        let cx = self.cells[0];
        let [nx, ny] = self.nodes;
        // a square's far corner wraps only on a periodic seam
        let (r0, r1) = (sj * nx, if sj + 1 == ny { 0 } else { (sj + 1) * nx });
        for si in 0..cx {
            let i1 = if si + 1 == nx { 0 } else { si + 1 };
            f(si, [r0 + si, r0 + i1, r1 + i1, r1 + si]);
        }
    }

    /// A value per fine triangle gathered onto the fine nodes, in one pass:
    /// `tri(corners)` gets the node indices [A(i,j), B(i+1,j), C(i+1,j+1),
    /// D(i,j+1)] of a square and returns the values of its [lower, upper]
    /// triangles; `add(acc, value, grad)` is called for each of a node's
    /// triangles (in the fixed order of `ROLES`) with the node's ∇φ on it
    /// in units of 1/h, and `out[k] = finish(k, acc)`.
    ///
    /// The triangle values are never stored for the whole grid (at 512²
    /// that array is 17 MB, past the caches, written once and read six
    /// times): each task of node rows computes the two rows of squares
    /// around its current node row into buffers it keeps, one row ahead.
    /// A node's value is the same arithmetic whatever the rows of its task,
    /// so the result does not depend on the thread count.
    pub fn gather_triangles<T, A, R>(
        &self,
        out: &mut [R],
        tri: impl Fn([usize; 4]) -> [T; 2] + Sync,
        add: impl Fn(&mut A, &T, DVec2) + Sync,
        finish: impl Fn(usize, A) -> R + Sync,
    ) where
        T: Copy + Default + Send,
        A: Default,
        R: Send,
    {
        let nx = self.nodes[0];
        let [cx, cy] = self.cells;
        let py = self.periodic()[1];
        let rows = rows_per_task(nx);
        let fill = |buf: &mut Vec<T>, sj: usize| {
            buf.resize(2 * cx, T::default());
            self.squares_of_row(sj, |si, corners| {
                let [l, u] = tri(corners);
                buf[2 * si] = l;
                buf[2 * si + 1] = u;
            });
        };
        out.par_chunks_mut(nx * rows).enumerate().for_each_init(
            || (Vec::new(), Vec::new()),
            |(up, down), (c, chunk)| {
                let j0 = c * rows;
                // `down` holds the squares' row below the node row (sjm),
                // `up` the row above it (sj)
                if let Some(sjm) = step_down(j0, cy, py) {
                    fill(down, sjm);
                }
                for (dj, row) in chunk.chunks_mut(nx).enumerate() {
                    let j = j0 + dj;
                    let sj = (j < cy).then_some(j);
                    if let Some(sj) = sj {
                        fill(up, sj);
                    }
                    let sjm = step_down(j, cy, py);
                    for (i, o) in row.iter_mut().enumerate() {
                        let mut acc = A::default();
                        if sj.is_some() && sjm.is_some() && i >= 1 && i < cx {
                            // all six triangles, in the order of ROLES
                            let own = [
                                &up[2 * i],
                                &up[2 * i + 1],
                                &up[2 * i - 2],
                                &down[2 * i - 2],
                                &down[2 * i - 1],
                                &down[2 * i + 1],
                            ];
                            for (v, (_, _, _, g)) in own.into_iter().zip(ROLES) {
                                add(&mut acc, v, g);
                            }
                        } else {
                            self.each_triangle_of(i, j, |[si, s], _, t, g| {
                                let buf = if Some(s) == sj { &*up } else { &*down };
                                add(&mut acc, &buf[2 * si + t], g)
                            });
                        }
                        *o = finish(j * nx + i, acc);
                    }
                    std::mem::swap(up, down);
                }
            },
        );
    }

    /// B u: the divergence form ∫ q ∇·u against each coarse basis function [m²/s].
    /// `fine` is scratch.
    ///
    /// The fine-node sums D_a = Σ_{T∋a} |T| (∇·u)_T / 3 are one stencil pass:
    /// at a node with all six triangles
    ///
    /// ```text
    /// D = (h/6) [2(u_{i+1,j} − u_{i−1,j}) + u_{i+1,j+1} − u_{i,j+1} + u_{i,j−1} − u_{i−1,j−1}]
    ///   + (h/6) [2(v_{i,j+1} − v_{i,j−1}) + v_{i+1,j+1} − v_{i+1,j} + v_{i−1,j} − v_{i−1,j−1}],
    /// ```
    ///
    /// elsewhere triangle by triangle; then the restriction to the coarse nodes.
    pub fn divergence(&self, u: &[DVec2], out: &mut [f64], fine: &mut Vec<f64>) {
        let h6 = self.h / 6.0;
        let half_h = 0.5 * self.h;
        fine.resize(self.len(), 0.0);
        // the six neighbours' values [e, w, n, s, ne, sw]
        let stencil = |[e, w, n, s, ne, sw]: [DVec2; 6]| {
            let dx = 2.0 * (e.x - w.x) + ne.x - n.x + s.x - sw.x;
            let dy = 2.0 * (n.y - s.y) + ne.y - e.y + w.y - sw.y;
            h6 * (dx + dy)
        };
        let inner = |s: &[DVec2], c: &[DVec2], n: &[DVec2], i: usize| {
            stencil([c[i + 1], c[i - 1], n[i], s[i], n[i + 1], s[i - 1]])
        };
        self.each_node(u, fine, inner, |i, j| match self.neighbourhood(i, j) {
            Some([_, e, w, n, s, ne, sw]) => stencil([u[e], u[w], u[n], u[s], u[ne], u[sw]]),
            None => {
                let mut acc = 0.0;
                self.each_triangle_of(i, j, |_, [a, b, c, d], t, _| {
                    acc += half_h
                        * if t == 0 {
                            (u[b].x - u[a].x) + (u[c].y - u[b].y)
                        } else {
                            (u[c].x - u[d].x) + (u[d].y - u[a].y)
                        }
                        / 3.0;
                });
                acc
            }
        });
        self.restrict(fine, out);
    }

    /// Bᵀ q: the fine-node vectors ∫ q ∇·φ_a \[m\], the gradient term of the
    /// momentum equation. `fine` is scratch.
    ///
    /// With Q the fine values of q (prolonged), at a node with all six
    /// triangles Bᵀq = (h/6) (2(Q_{i−1,j} − Q_{i+1,j}) + Q_{i,j+1} − Q_{i,j−1} +
    /// Q_{i−1,j−1} − Q_{i+1,j+1}, 2(Q_{i,j−1} − Q_{i,j+1}) + Q_{i+1,j} −
    /// Q_{i−1,j} + Q_{i−1,j−1} − Q_{i+1,j+1}); elsewhere triangle by triangle.
    pub fn gradient(&self, q: &[f64], out: &mut [DVec2], fine: &mut Vec<f64>) {
        fine.resize(self.len(), 0.0);
        self.prolong(q, fine);
        let fine = &*fine;
        let h6 = self.h / 6.0;
        // the six neighbours' values [e, w, n, s, ne, sw]
        let stencil = |[e, w, n, s, ne, sw]: [f64; 6]| {
            let diag = sw - ne;
            DVec2::new(2.0 * (w - e) + n - s + diag, 2.0 * (s - n) + e - w + diag) * h6
        };
        let inner = |s: &[f64], c: &[f64], n: &[f64], i: usize| {
            stencil([c[i + 1], c[i - 1], n[i], s[i], n[i + 1], s[i - 1]])
        };
        self.each_node(fine, out, inner, |i, j| match self.neighbourhood(i, j) {
            Some([_, e, w, n, s, ne, sw]) => {
                stencil([fine[e], fine[w], fine[n], fine[s], fine[ne], fine[sw]])
            }
            None => {
                let mut acc = DVec2::ZERO;
                self.each_triangle_of(i, j, |_, [a, b, c, d], t, g| {
                    let sum = if t == 0 {
                        fine[a] + fine[b] + fine[c]
                    } else {
                        fine[a] + fine[c] + fine[d]
                    };
                    acc += g * (sum * h6);
                });
                acc
            }
        });
    }

    /// Fills `out`, one value per fine node, in parallel by rows. A node of a
    /// row with a row below and above, and not first or last in its row, gets
    /// `inner(south, own, north, i)` from those three rows of `field` (its
    /// neighbours are then at i ± 1 of them); every other node gets
    /// `edge(i, j)`, which must handle wrapping and missing neighbours. The
    /// split only saves the per-node neighbour lookup: both must compute the
    /// same value where both apply.
    fn each_node<V: Sync, T: Send>(
        &self,
        field: &[V],
        out: &mut [T],
        inner: impl Fn(&[V], &[V], &[V], usize) -> T + Sync,
        edge: impl Fn(usize, usize) -> T + Sync,
    ) {
        let [nx, ny] = self.nodes;
        let p = self.periodic();
        out.par_chunks_mut(nx)
            .with_min_len(rows_per_task(nx))
            .enumerate()
            .for_each(
                |(j, row)| match (step_down(j, ny, p[1]), step_up(j, ny, p[1])) {
                    (Some(s), Some(n)) if nx >= 3 => {
                        let rows = |r: usize| &field[r * nx..(r + 1) * nx];
                        let (south, own, north) = (rows(s), rows(j), rows(n));
                        row[0] = edge(0, j);
                        for (i, o) in row.iter_mut().enumerate().take(nx - 1).skip(1) {
                            *o = inner(south, own, north, i);
                        }
                        row[nx - 1] = edge(nx - 1, j);
                    }
                    _ => {
                        for (i, o) in row.iter_mut().enumerate() {
                            *o = edge(i, j);
                        }
                    }
                },
            );
    }

    /// The node (i, j) and its six triangle neighbours [c, e, w, n, s, ne,
    /// sw] when it has all six triangles (away from walls, or periodic).
    #[inline]
    fn neighbourhood(&self, i: usize, j: usize) -> Option<[usize; 7]> {
        let [nx, ny] = self.nodes;
        let p = self.periodic();
        let (w, e) = (step_down(i, nx, p[0])?, step_up(i, nx, p[0])?);
        let (s, n) = (step_down(j, ny, p[1])?, step_up(j, ny, p[1])?);
        Some([
            j * nx + i,
            j * nx + e,
            j * nx + w,
            n * nx + i,
            s * nx + i,
            n * nx + e,
            s * nx + w,
        ])
    }

    /// Calls `f(square, corners, triangle, grad)` for each triangle of node
    /// (i, j), in the fixed order of `ROLES`: its square (si, sj), the
    /// square's corners [A, B, C, D], 0 (lower) or 1 (upper), and the node's
    /// ∇φ there in units of 1/h.
    #[inline]
    fn each_triangle_of(
        &self,
        i: usize,
        j: usize,
        mut f: impl FnMut([usize; 2], [usize; 4], usize, DVec2),
    ) {
        let [nx, ny] = self.nodes;
        let [cx, cy] = self.cells;
        let p = self.periodic();
        let here = |i: usize, c: usize| (i < c).then_some(i);
        let (si, sim) = (here(i, cx), step_down(i, cx, p[0]));
        let (sj, sjm) = (here(j, cy), step_down(j, cy, p[1]));
        let squares = [
            (si, sj),
            (si, sj),
            (sim, sj),
            (sim, sjm),
            (sim, sjm),
            (si, sjm),
        ];
        for ((a, b), (_, _, t, g)) in squares.into_iter().zip(ROLES) {
            if let (Some(a), Some(b)) = (a, b) {
                let (r0, r1) = (b * nx, if b + 1 == ny { 0 } else { (b + 1) * nx });
                let a1 = if a + 1 == nx { 0 } else { a + 1 };
                f([a, b], [r0 + a, r0 + a1, r1 + a1, r1 + a], t, g);
            }
        }
    }

    /// Fine values of the coarse P1 field q: the value at coarse nodes, the
    /// mean of the edge's ends at coarse edge midpoints.
    pub fn prolong(&self, q: &[f64], out: &mut [f64]) {
        let nx = self.nodes[0];
        let [ncx, ncy] = self.coarse;
        out.par_chunks_mut(nx)
            .with_min_len(rows_per_task(nx))
            .enumerate()
            .for_each(|(j, row)| {
                let cj = j / 2;
                let here = &q[cj * ncx..(cj + 1) * ncx];
                // an odd fine row lies between coarse rows cj and cj + 1
                // (wrapping); its nodes take the mean along the vertical or
                // diagonal edge, an even row's odd nodes along the horizontal
                let next = if j % 2 == 1 {
                    let cj1 = if cj + 1 == ncy { 0 } else { cj + 1 };
                    &q[cj1 * ncx..(cj1 + 1) * ncx]
                } else {
                    here
                };
                let odd_row = j % 2 == 1;
                for (i, o) in row.iter_mut().enumerate() {
                    let ci = i / 2;
                    let a = here[ci];
                    *o = if i % 2 == 1 {
                        let ci1 = if ci + 1 == ncx { 0 } else { ci + 1 };
                        0.5 * (a + next[ci1])
                    } else if odd_row {
                        0.5 * (a + next[ci])
                    } else {
                        a
                    };
                }
            });
    }

    /// The transpose of [`Mesh::prolong`]: each coarse node collects its own
    /// fine value and half of each of its six edge midpoints'.
    pub fn restrict(&self, fine: &[f64], out: &mut [f64]) {
        let [nx, ny] = self.nodes;
        let p = self.periodic();
        let ncx = self.coarse[0];
        out.par_chunks_mut(ncx)
            .with_min_len(rows_per_task(ncx))
            .enumerate()
            .for_each(|(cj, row)| {
                let j = 2 * cj;
                let (jm, jp) = (step_down(j, ny, p[1]), step_up(j, ny, p[1]));
                let rows = |r: usize| &fine[r * nx..(r + 1) * nx];
                let own = rows(j);
                // all six midpoints in the stored rows: no lookup
                let inner = match (jm, jp) {
                    (Some(s), Some(n)) if ncx >= 3 => Some((rows(s), rows(n))),
                    _ => None,
                };
                for (ci, o) in row.iter_mut().enumerate() {
                    let i = 2 * ci;
                    if let Some((south, north)) = inner
                        && ci > 0
                        && ci + 1 < ncx
                    {
                        let mid = own[i + 1]
                            + own[i - 1]
                            + north[i]
                            + south[i]
                            + north[i + 1]
                            + south[i - 1];
                        *o = own[i] + 0.5 * mid;
                        continue;
                    }
                    let (im, ip) = (step_down(i, nx, p[0]), step_up(i, nx, p[0]));
                    let at = |a: Option<usize>, b: Option<usize>| match (a, b) {
                        (Some(a), Some(b)) => fine[b * nx + a],
                        _ => 0.0,
                    };
                    let mid = at(ip, Some(j))
                        + at(im, Some(j))
                        + at(Some(i), jp)
                        + at(Some(i), jm)
                        + at(ip, jp)
                        + at(im, jm);
                    *o = own[i] + 0.5 * mid;
                }
            });
    }

    /// The 5-point stiffness `W_y K_x + W_x K_y` applied to each component of
    /// `u` at every node (rows of Dirichlet nodes are meaningless).
    pub fn stiffness(&self, u: &[DVec2], out: &mut [DVec2]) {
        let [nx, ny] = self.nodes;
        let [cx, cy] = self.cells;
        let p = self.periodic();
        // away from the ends both weights are 1 (and x * 1 = x exactly)
        let inner = |s: &[DVec2], c: &[DVec2], n: &[DVec2], i: usize| {
            let kx = (c[i] - c[i - 1]) + (c[i] - c[i + 1]);
            let ky = (c[i] - s[i]) + (c[i] - n[i]);
            kx + ky
        };
        self.each_node(u, out, inner, |i, j| {
            let (wx, wy) = (Self::weight(i, cx, p[0]), Self::weight(j, cy, p[1]));
            let c = u[j * nx + i];
            let diff = |k: Option<usize>| k.map_or(DVec2::ZERO, |k| c - u[k]);
            let kx = diff(step_down(i, nx, p[0]).map(|a| j * nx + a))
                + diff(step_up(i, nx, p[0]).map(|a| j * nx + a));
            let ky = diff(step_down(j, ny, p[1]).map(|b| b * nx + i))
                + diff(step_up(j, ny, p[1]).map(|b| b * nx + i));
            kx * wy + ky * wx
        });
    }

    /// ‖∇u‖² = Σ_T |T| |∇u_T|² over both components [m²/s²], summed in
    /// one fixed order (square by square, lower then upper triangle): the
    /// same for any thread count.
    pub fn gradient_norm_sq(&self, u: &[DVec2]) -> f64 {
        // |T| |∇u|² = (h²/2) |Δ|²/h² = |Δ|²/2 with Δ the nodal differences.
        // One pass without a per-triangle buffer: the sum is sequential
        // anyway, and it starts from −0, as `Iterator::sum` does.
        let mut sum = -0.0;
        for sj in 0..self.cells[1] {
            self.squares_of_row(sj, |_, [a, b, c, d]| {
                sum += 0.5 * ((u[b] - u[a]).length_squared() + (u[c] - u[b]).length_squared());
                sum += 0.5 * ((u[c] - u[d]).length_squared() + (u[d] - u[a]).length_squared());
            });
        }
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused pass against the plain definition: at every node, each of
    /// its triangles' values computed afresh from the triangle's corners
    /// and summed in the order of `ROLES` (`each_triangle_of`). Bit for bit,
    /// on each kind of x end, periodic in y or not, on a grid wide enough
    /// (rows_per_task(2049) = 7 rows) that the pass is cut into several
    /// tasks, each starting its row buffers afresh: a buffer kept from the
    /// wrong row, a seam square not wrapped or the last node row of a
    /// walled grid mishandled changes some node's sum.
    #[test]
    fn the_fused_triangle_pass_sums_every_nodes_own_triangles() {
        let tri = |[a, b, c, d]: [usize; 4]| {
            let s = (a * 3 + b * 5 + c * 7 + d * 11) as f64;
            [
                DVec2::new(s.sin(), (0.5 * s).cos()),
                DVec2::new(s.cos(), (0.3 * s).sin()),
            ]
        };
        let add = |acc: &mut DVec2, t: &DVec2, g: DVec2| *acc += *t * g.x + t.perp() * g.y;
        for x in [
            XBoundary::Periodic,
            XBoundary::Dirichlet,
            XBoundary::DoNothingLeft,
        ] {
            for periodic_y in [true, false] {
                let boundary = Boundary {
                    x,
                    periodic_y,
                    ..Boundary::at_rest([false, false])
                };
                let mesh = Mesh::new(1.0, [2048, 40], boundary);
                let mut fused = vec![DVec2::ZERO; mesh.len()];
                mesh.gather_triangles(&mut fused, tri, add, |k, acc| acc + DVec2::splat(k as f64));
                for j in 0..mesh.nodes[1] {
                    for i in 0..mesh.nodes[0] {
                        let mut acc = DVec2::ZERO;
                        mesh.each_triangle_of(i, j, |_, corners, t, g| {
                            add(&mut acc, &tri(corners)[t], g)
                        });
                        let k = mesh.idx(i, j);
                        let want = acc + DVec2::splat(k as f64);
                        assert!(
                            fused[k].x.to_bits() == want.x.to_bits()
                                && fused[k].y.to_bits() == want.y.to_bits(),
                            "{x:?}, periodic y {periodic_y}: node ({i}, {j}) {} against {want}",
                            fused[k]
                        );
                    }
                }
            }
        }
    }
}
