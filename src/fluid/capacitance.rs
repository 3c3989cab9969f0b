//! Non-periodic ends solved exactly: the window's saddle system as a
//! low-rank change of a periodic one, inverted by the capacitance-matrix
//! method (docs/method.md Appendix B.1; Buzbee, Dorr, George & Golub 1971;
//! Proskurowski & Widlund 1976).
//!
//! The window W (x ends Dirichlet, or do-nothing on the left) is embedded
//! in the x-periodic grid E of `pad` more fine columns (an even number ≥ 2,
//! chosen so that E's FFT lengths have no prime factor above 13): W's
//! columns 0..=cx are E's, E's columns cx + 1 … cx + pad − 1 are a padding
//! strip. On E's unknowns define T: the window's momentum and continuity
//! rows on its own unknowns (its triangles alone, its end columns' values
//! seen as K sees them), identity rows on the window's Dirichlet end
//! columns, and K's own rows on the padding strip's unknowns, which see the
//! window's end columns and end pressures as data. T is then block
//! triangular, its window block the window's own system, and it differs
//! from the x-periodic operator K of E only in the end columns' momentum
//! rows (identity rows, or at a do-nothing end the window's triangles
//! alone) and the end pressure nodes' continuity rows (the window's
//! triangles alone): T = K + U Vᵀ with U, V of rank r ≈ 5 N_y (2 N_y per
//! end column and N_y / 2 per end pressure column), whatever the padding's
//! width (docs/method.md Appendix B.1).
//! With K⁻¹ exact and cheap (`super::direct`), Woodbury gives
//!
//! ```text
//! T⁻¹ b = z₀ − K⁻¹ U (I + Vᵀ K⁻¹ U)⁻¹ Vᵀ z₀,   z₀ = K⁻¹ b,
//! ```
//!
//! two periodic solves a step and one dense solve with the capacitance
//! matrix I + Vᵀ K⁻¹ U, factorised once. U's columns are unit sources at
//! D's rows; K being invariant under shifts by two fine columns (one
//! pressure cell), K⁻¹ of each is a shift of K⁻¹ of the source of the same
//! unknown and row at its column's parity, so the set-up takes one
//! periodic solve per (unknown, parity, row), about 2.5 N_y (the end
//! columns share a parity), instead of r.
//!
//! Nothing is derived by hand: D = T − K is probed column by column from
//! the meshes' own operators (mass, stiffness, gradient, divergence) on a
//! small window of the same height and spacing, where the two ends are far
//! enough apart to tell apart, and mapped onto the real window by column
//! offset from each end. K carries the periodic solver's regularisation
//! c 11ᵀ of the pressure (its constant mode); T carries c 1_W 1_Wᵀ on the
//! window's pressure where it has a constant mode (Dirichlet at both ends;
//! the padding's block has none, its end pressures being the window's);
//! these rank-one terms are more (dense) columns of U.

use glam::DVec2;

use crate::linalg::{lu_factor, lu_solve};

use super::boundary::{Boundary, XBoundary};
use super::mesh::Mesh;

/// A vector on E's unknowns: velocity at every fine node (zero on the
/// walls), pressure at every coarse node.
#[derive(Clone, Debug, Default)]
pub struct Field {
    pub u: Vec<DVec2>,
    pub p: Vec<f64>,
}

/// Where a flat index of E's unknowns points: component `c` of fine node
/// `k` is 2k + c, coarse node q is 2 N + q.
#[derive(Clone, Copy, Debug)]
struct Layout {
    fine: usize,
}

impl Layout {
    fn get(&self, z: &Field, at: usize) -> f64 {
        if at < 2 * self.fine {
            let v = z.u[at / 2];
            if at.is_multiple_of(2) { v.x } else { v.y }
        } else {
            z.p[at - 2 * self.fine]
        }
    }

    fn add(&self, z: &mut Field, at: usize, value: f64) {
        if at < 2 * self.fine {
            let v = &mut z.u[at / 2];
            if at.is_multiple_of(2) {
                v.x += value;
            } else {
                v.y += value;
            }
        } else {
            z.p[at - 2 * self.fine] += value;
        }
    }
}

/// Shifts along x of E's flat indices by an even number of fine columns
/// (a whole number of coarse ones).
struct Shift {
    layout: Layout,
    /// E's fine nodes per direction.
    fine: [usize; 2],
    /// E's coarse nodes per row.
    coarse: usize,
}

impl Shift {
    /// The index at the same row and kind whose column is `at`'s parity
    /// (fine) or 0 (coarse), and the shift in fine columns from it to `at`.
    fn base(&self, at: usize) -> (usize, usize) {
        let n0 = self.fine[0];
        if at < 2 * self.layout.fine {
            let i = (at / 2) % n0;
            (at - 2 * (i - i % 2), i - i % 2)
        } else {
            let q = at - 2 * self.layout.fine;
            let i = q % self.coarse;
            (at - i, 2 * i)
        }
    }

    /// The index `s` fine columns before `at` (periodically).
    fn back(&self, at: usize, s: usize) -> usize {
        let n0 = self.fine[0];
        if at < 2 * self.layout.fine {
            let (k, c) = (at / 2, at % 2);
            let (i, j) = (k % n0, k / n0);
            2 * (j * n0 + (i + n0 - s % n0) % n0) + c
        } else {
            let q = at - 2 * self.layout.fine;
            let (i, j) = (q % self.coarse, q / self.coarse);
            let t = s / 2 % self.coarse;
            2 * self.layout.fine + j * self.coarse + (i + self.coarse - t) % self.coarse
        }
    }
}

/// The window and its periodic embedding, and the operators on them.
struct Pair {
    w: Mesh,
    e: Mesh,
    alpha_h2: f64,
    nu: f64,
}

impl Pair {
    fn new(window: &Mesh, cx: usize, pad: usize, alpha_h2: f64, nu: f64) -> Self {
        let w = Mesh::new(window.h, [cx, window.cells[1]], window.boundary);
        let periodic = Boundary {
            x: XBoundary::Periodic,
            ..window.boundary
        };
        let e = Mesh::new(window.h, [cx + pad, window.cells[1]], periodic);
        Pair { w, e, alpha_h2, nu }
    }

    /// Whether fine column `i` of E is inside the padding strip.
    fn padding(&self, i: usize) -> bool {
        i > self.w.cells[0]
    }

    /// Whether coarse column `i` of E is the padding's.
    fn padding_coarse(&self, i: usize) -> bool {
        i > self.w.cells[0] / 2
    }

    fn wall(&self, j: usize) -> bool {
        !self.e.boundary.periodic_y && (j == 0 || j == self.e.cells[1])
    }

    /// Whether E's fine node (i, j) is one of the window's unknowns.
    fn window_unknown(&self, i: usize, j: usize) -> bool {
        i <= self.w.cells[0] && !self.w.is_dirichlet(i, j)
    }

    /// H u − G p, B u on `mesh` (mass and stiffness with its weights).
    fn saddle(
        mesh: &Mesh,
        alpha_h2: f64,
        nu: f64,
        u: &[DVec2],
        p: &[f64],
    ) -> (Vec<DVec2>, Vec<f64>) {
        let mut fine = Vec::new();
        let mut a = vec![DVec2::ZERO; mesh.len()];
        mesh.stiffness(u, &mut a);
        let mut g = vec![DVec2::ZERO; mesh.len()];
        mesh.gradient(p, &mut g, &mut fine);
        let h2 = mesh.h * mesh.h;
        let mom = (0..mesh.len())
            .map(|k| {
                let (i, j) = (k % mesh.nodes[0], k / mesh.nodes[0]);
                u[k] * (alpha_h2 * mesh.mass(i, j) / h2) + a[k] * nu - g[k]
            })
            .collect();
        let mut div = vec![0.0; mesh.coarse_len()];
        mesh.divergence(u, &mut div, &mut fine);
        (mom, div)
    }

    /// T z without the regularisations: the window's rows on its
    /// unknowns, K's rows on the padding strip's, identity rows on the
    /// window's Dirichlet end columns. The window's rows see its end
    /// columns as K does (their values are the identity rows' data) and
    /// only the window's triangles, so they differ from K's at the end
    /// columns' momentum (a do-nothing end) and the end pressure nodes'
    /// continuity alone; the padding's see the window's end columns and end
    /// pressures as data, so T is block triangular and its window block is
    /// the window's own system.
    fn apply_t(&self, z: &Field) -> Field {
        let (w, e) = (&self.w, &self.e);
        let mut uw = vec![DVec2::ZERO; w.len()];
        for j in (0..w.nodes[1]).filter(|&j| !self.wall(j)) {
            for i in 0..w.nodes[0] {
                uw[w.idx(i, j)] = z.u[e.idx(i, j)];
            }
        }
        let pw: Vec<f64> = (0..w.coarse_len())
            .map(|q| z.p[e.coarse_idx(q % w.coarse[0], q / w.coarse[0])])
            .collect();
        let (mom, div) = Self::saddle(w, self.alpha_h2, self.nu, &uw, &pw);
        let k = self.apply_k(z);
        let mut out = z.clone();
        for j in 0..e.nodes[1] {
            for i in 0..e.nodes[0] {
                let at = e.idx(i, j);
                if self.window_unknown(i, j) {
                    out.u[at] = mom[w.idx(i, j)];
                } else if self.padding(i) {
                    out.u[at] = k.u[at];
                }
            }
        }
        for j in 0..e.coarse[1] {
            for i in 0..e.coarse[0] {
                let q = e.coarse_idx(i, j);
                out.p[q] = if self.padding_coarse(i) {
                    k.p[q]
                } else {
                    div[w.coarse_idx(i, j)]
                };
            }
        }
        out
    }

    /// K z without the regularisation: E's periodic rows on its unknowns.
    fn apply_k(&self, z: &Field) -> Field {
        let e = &self.e;
        let mut u = z.u.clone();
        for j in 0..e.nodes[1] {
            if self.wall(j) {
                for i in 0..e.nodes[0] {
                    u[e.idx(i, j)] = DVec2::ZERO;
                }
            }
        }
        let (mom, div) = Self::saddle(e, self.alpha_h2, self.nu, &u, &z.p);
        let mut out = Field {
            u: z.u.clone(),
            p: div,
        };
        for j in 0..e.nodes[1] {
            if !self.wall(j) {
                for i in 0..e.nodes[0] {
                    out.u[e.idx(i, j)] = mom[e.idx(i, j)];
                }
            }
        }
        out
    }
}

/// The probe window's width: its ends' regions (three fine columns and
/// the padding at each) stay apart.
const PROBE_CELLS: usize = 12;

/// A sparse row of D: (flat row index, its (column, entry) pairs).
type SparseRow = (usize, Vec<(usize, f64)>);

/// The factorised capacitance system of one window.
pub struct Capacitance {
    layout: Layout,
    /// The rows of D = T − K (flat E indices) with their entries.
    rows: Vec<SparseRow>,
    /// The rank-one terms γ v vᵀ of D on the pressure (columns of U, rows
    /// of Vᵀ): γ and the coarse nodes where v is 1 (zero elsewhere), whole
    /// coarse columns of E (the set-up sums them by column).
    dense: Vec<(f64, Vec<bool>)>,
    /// The LU factors (row-major, unit lower) and pivots of I + Vᵀ K⁻¹ U.
    lu: Vec<f64>,
    pivots: Vec<usize>,
}

impl Capacitance {
    /// The capacitance system of `window` (x not periodic, y walled) for
    /// H = αM + νA (`alpha_h2` = αh²), whose periodic embedding's solver
    /// `solve` applies K⁻¹ in place (with its regularisation `c` of the
    /// pressure's constant).
    pub fn new(
        window: &Mesh,
        pad: usize,
        alpha_h2: f64,
        nu: f64,
        c: f64,
        mut solve: impl FnMut(&mut Field),
    ) -> Result<Self, String> {
        let cx = window.cells[0];
        if window.boundary.x == XBoundary::Periodic || window.boundary.periodic_y {
            return Err("the capacitance solve is for non-periodic x ends between walls".into());
        }
        let small = cx.min(PROBE_CELLS);
        let probe = Pair::new(window, small, pad, alpha_h2, nu);
        let big = Pair::new(window, cx, pad, alpha_h2, nu);
        let rows = probe_rows(&probe, &big)?;
        let layout = Layout { fine: big.e.len() };
        // K's c 11ᵀ and T's c 1_W 1_Wᵀ (a closed window); the padding's
        // block has no constant mode, its end pressures being the window's
        let e = &big.e;
        let mask = |keep: &dyn Fn(usize) -> bool| -> Vec<bool> {
            (0..e.coarse_len()).map(|q| keep(q % e.coarse[0])).collect()
        };
        let mut dense = vec![(-c, mask(&|_| true))];
        if window.boundary.pressure_has_constant_mode() {
            dense.push((c, mask(&|i| !big.padding_coarse(i))));
        }
        let m = rows.len() + dense.len();
        let empty = Field {
            u: vec![DVec2::ZERO; big.e.len()],
            p: vec![0.0; big.e.coarse_len()],
        };
        let mut cap = Capacitance {
            layout,
            rows,
            dense,
            lu: vec![0.0; m * m],
            pivots: Vec::new(),
        };
        // K is invariant under shifts by two fine columns (one coarse): K⁻¹
        // of a unit source is that of the source of the same kind and row
        // at its column's parity, shifted; one periodic solve per (unknown,
        // parity, row) serves every column of U at that parity and row
        let shift = Shift {
            layout,
            fine: e.nodes,
            coarse: e.coarse[0],
        };
        let mut sources: std::collections::BTreeMap<(usize, usize), Vec<(usize, usize)>> =
            Default::default();
        for (col, (at, _)) in cap.rows.iter().enumerate() {
            let (base, s) = shift.base(*at);
            sources.entry((base, 0)).or_default().push((col, s));
        }
        for col in cap.rows.len()..m {
            sources.entry((usize::MAX, col)).or_default().push((col, 0));
        }
        for ((base, dense), cols) in sources {
            let mut z = empty.clone();
            if base == usize::MAX {
                cap.put_u(dense, 1.0, &mut z);
            } else {
                layout.add(&mut z, base, 1.0);
            }
            solve(&mut z);
            // the pressure terms' sums by coarse column (their masks are
            // whole columns)
            let c0 = e.coarse[0];
            let mut column_sums = vec![0.0; c0];
            for (q, p) in z.p.iter().enumerate() {
                column_sums[q % c0] += p;
            }
            for (col, s) in cols {
                let t = s / 2 % c0;
                let v = cap.apply_vt_with(
                    |at| layout.get(&z, shift.back(at, s)),
                    |mask| {
                        (0..c0)
                            .filter(|&i| mask[i])
                            .map(|i| column_sums[(i + c0 - t) % c0])
                            .sum()
                    },
                );
                for (row, x) in v.iter().enumerate() {
                    cap.lu[row * m + col] = x + if row == col { 1.0 } else { 0.0 };
                }
            }
        }
        cap.pivots = lu_factor(&mut cap.lu, m)
            .map_err(|_| "the capacitance matrix is singular".to_string())?;
        Ok(cap)
    }

    /// Bytes held.
    pub fn memory(&self) -> usize {
        let entries: usize = self.rows.iter().map(|(_, r)| r.len()).sum();
        self.lu.len() * 8 + entries * 16 + self.pivots.len() * 8
    }

    /// z += y times column `col` of U.
    fn put_u(&self, col: usize, y: f64, z: &mut Field) {
        if col < self.rows.len() {
            self.layout.add(z, self.rows[col].0, y);
        } else {
            let (_, mask) = &self.dense[col - self.rows.len()];
            z.p.iter_mut()
                .zip(mask)
                .filter(|(_, m)| **m)
                .for_each(|(p, _)| *p += y);
        }
    }

    /// Vᵀ z.
    fn apply_vt(&self, z: &Field) -> Vec<f64> {
        self.apply_vt_with(
            |at| self.layout.get(z, at),
            |mask| {
                z.p.iter()
                    .zip(mask)
                    .filter(|(_, m)| **m)
                    .map(|(p, _)| p)
                    .sum()
            },
        )
    }

    /// Vᵀ z, z given by its value at each flat index (`z`) and its sum
    /// over each rank-one term's mask of pressure nodes (`masked`).
    fn apply_vt_with(&self, z: impl Fn(usize) -> f64, masked: impl Fn(&[bool]) -> f64) -> Vec<f64> {
        let mut v: Vec<f64> = self
            .rows
            .iter()
            .map(|(_, entries)| entries.iter().map(|&(at, d)| d * z(at)).sum())
            .collect();
        for (gamma, mask) in &self.dense {
            v.push(gamma * masked(mask));
        }
        v
    }

    /// T⁻¹ b in place, given z = K⁻¹ b in `z` and the periodic solve.
    pub fn correct(&self, z: &mut Field, scratch: &mut Field, mut solve: impl FnMut(&mut Field)) {
        let mut y = self.apply_vt(z);
        lu_solve(&self.lu, &self.pivots, &mut y);
        scratch.u.clear();
        scratch.u.resize(z.u.len(), DVec2::ZERO);
        scratch.p.clear();
        scratch.p.resize(z.p.len(), 0.0);
        for (col, &v) in y.iter().enumerate() {
            self.put_u(col, v, scratch);
        }
        solve(scratch);
        z.u.iter_mut().zip(&scratch.u).for_each(|(a, b)| *a -= *b);
        z.p.iter_mut().zip(&scratch.p).for_each(|(a, b)| *a -= *b);
    }
}

/// The rows of D = T − K, probed on the small pair's columns near its ends
/// and mapped onto the big pair's indices.
fn probe_rows(probe: &Pair, big: &Pair) -> Result<Vec<SparseRow>, String> {
    let (e, cx) = (&probe.e, probe.w.cells[0]);
    let shift = big.w.cells[0] - cx;
    let layout = Layout { fine: e.len() };
    // a probe column is near an end when its fine column is within 3 of
    // either end (the padding included), its coarse column within 1
    let near_fine = |i: usize| i <= 3 || i + 3 >= cx;
    let near_coarse = |i: usize| i <= 1 || i + 1 >= cx / 2;
    let map_fine = |i: usize| if i <= cx / 2 { i } else { i + shift };
    let map_coarse = |i: usize| if i <= cx / 4 { i } else { i + shift / 2 };
    let map = |at: usize| -> usize {
        if at < 2 * e.len() {
            let (k, c) = (at / 2, at % 2);
            let (i, j) = (k % e.nodes[0], k / e.nodes[0]);
            2 * big.e.idx(map_fine(i), j) + c
        } else {
            let q = at - 2 * e.len();
            let (i, j) = (q % e.coarse[0], q / e.coarse[0]);
            2 * big.e.len() + big.e.coarse_idx(map_coarse(i), j)
        }
    };
    let mut columns: Vec<usize> = Vec::new();
    for j in 0..e.nodes[1] {
        if probe.wall(j) {
            continue;
        }
        for i in (0..e.nodes[0]).filter(|&i| near_fine(i)) {
            columns.extend([2 * e.idx(i, j), 2 * e.idx(i, j) + 1]);
        }
    }
    for j in 0..e.coarse[1] {
        for i in (0..e.coarse[0]).filter(|&i| near_coarse(i)) {
            columns.push(2 * e.len() + e.coarse_idx(i, j));
        }
    }
    let mut z = Field {
        u: vec![DVec2::ZERO; e.len()],
        p: vec![0.0; e.coarse_len()],
    };
    let mut rows: std::collections::BTreeMap<usize, Vec<(usize, f64)>> = Default::default();
    for &col in &columns {
        layout.add(&mut z, col, 1.0);
        let (t, k) = (probe.apply_t(&z), probe.apply_k(&z));
        layout.add(&mut z, col, -1.0);
        let scale = 1e-12
            * (0..2 * e.len() + e.coarse_len())
                .map(|at| layout.get(&k, at).abs())
                .fold(0.0, f64::max);
        for at in 0..2 * e.len() + e.coarse_len() {
            let d = layout.get(&t, at) - layout.get(&k, at);
            if d.abs() > scale {
                let near = if at < 2 * e.len() {
                    near_fine((at / 2) % e.nodes[0])
                } else {
                    near_coarse((at - 2 * e.len()) % e.coarse[0])
                };
                if !near {
                    return Err(
                        "the window's operator differs from the periodic one away from its ends"
                            .into(),
                    );
                }
                rows.entry(map(at)).or_default().push((map(col), d));
            }
        }
    }
    Ok(rows.into_iter().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Appendix B.1's rank: the window's system differs from its periodic
    /// embedding only in the end columns' momentum rows, 2 (N_y − 1) each,
    /// and the end pressure nodes' continuity rows, N_y / 2 + 1 each; the
    /// rows of D are exactly those. (With the padding closed off from the
    /// window, as the first embedding had it, D had 17.5 N_y rows.)
    #[test]
    fn the_correction_is_the_end_columns_rows_alone() {
        let ny = 16;
        for x in [XBoundary::Dirichlet, XBoundary::DoNothingLeft] {
            let window = Mesh::new(
                0.1,
                [40, ny],
                Boundary {
                    x,
                    ..Boundary::at_rest([false, false])
                },
            );
            let probe = Pair::new(&window, PROBE_CELLS, 8, 1e-2, 1.0);
            let big = Pair::new(&window, 40, 8, 1e-2, 1.0);
            let rows = probe_rows(&probe, &big).expect("the probe");
            assert_eq!(rows.len(), 2 * (2 * (ny - 1) + ny / 2 + 1), "{x:?}");
            let e = &big.e;
            for (at, _) in &rows {
                let column = if *at < 2 * e.len() {
                    (at / 2) % e.nodes[0]
                } else {
                    2 * ((at - 2 * e.len()) % e.coarse[0])
                };
                assert!(
                    column == 0 || column == 40,
                    "{x:?}: a row of column {column}"
                );
            }
        }
    }
}
