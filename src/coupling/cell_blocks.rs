//! The implicit coupling's preconditioner: block Jacobi over the cells,
//! each block P_c = I − Δt M̃_c K_c dense and LU-factorised.
//!
//! The stiff part of I − Δt Sᵀ L⁻¹ S K is local: a membrane's short
//! waves, whose mobility is set by the fluid within a cell's reach. So each
//! cell's block takes K_c, its own linearised force (2N × 2N, column k the
//! Jacobian–vector product of the unit displacement k), and M̃_c, the
//! mobility Sᵀ L⁻¹ S between its own nodes, assembled from Green's
//! functions of the grid: the exact linear solve's response to a unit
//! force (x and y) at one grid node, kept in a box about the source. Node
//! j's force is spread onto its 16 stencil nodes, each one's Green's
//! function is read at node i's 16 stencil nodes, and the weights are
//! those of spreading and interpolation, so M̃_c is exact wherever the
//! grid is translation invariant in x: walls enter through the source's
//! row, and the source's column parity counts (velocity on the fine
//! nodes, pressure on every other one: a shift by one column is not a
//! symmetry). Window ends enter only as seen from the window's middle.
//! Hydrodynamic coupling between cells is left to GMRES. On the
//! tank-treading cell at 200 × the seed's Δt, the freshly built block
//! leaves ‖A P⁻¹ r − r‖ = 4e-14 ‖r‖, and GMRES takes one product a step
//! with blocks rebuilt every step, 1.67 with every third (5.9 with the
//! single-node-source interpolation and no parity used before, whose
//! block missed by 2e-3 ‖r‖); a step costs 20 against 71 ms. The 12-cell
//! capillary at 100 × gains nothing (8.3 products a step, the cells'
//! coupling and the window's ends) and pays about 10 % more a step for
//! the assembly; the coarse tank-treading tier at 100 ×, whose grid is
//! coarser than the membrane, goes from 23.6 to 2.4 products a step.
//!
//! The blocks are rebuilt every `refresh` steps, sooner when a cell has
//! changed shape by [`DEFORMATION`] h or the cells' node counts change,
//! from a snapshot of the positions that the coupling
//! saves with its state, so a resumed run rebuilds the same factors and
//! stays bit for bit an uninterrupted one. The Green's functions depend
//! only on the source's row and column parity and the solver, so they are
//! cached by those (2 exact solves each, 4 a row); a box is indexed by
//! the offset from its source, so a wider box gives the same entries to
//! the bit and the cache may grow (by
//! a quarter more than asked, so rarely) and be rebuilt after a resume
//! without changing a result. A cell of more than
//! [`MAX_NODES`] nodes gets no block (the identity): its dense block would
//! cost more than the iterations it saves.

use std::collections::BTreeMap;

use glam::DVec2;
use rayon::prelude::*;

use crate::components::Membrane;
use crate::fluid_solve::FluidSolve;
use crate::ib::{Lattice, stencil_1d};
use crate::linalg::{lu_factor, lu_solve};
use crate::pipeline::MembraneJacobian;
use crate::state::State;

/// The blocks are rebuilt before `refresh` steps have passed once a cell
/// has changed shape by this many grid spacings (a node about its
/// centroid): M̃ and K vary on the scale of h and of the node spacing,
/// and a stale block on a fast-relaxing shape costs many more GMRES
/// iterations than its rebuild (relaxing_ring at 100 × the explicit
/// limit: 20.9 a step with blocks kept 3 steps regardless, 9.8 with this
/// trigger, 8.9 rebuilt every step). A translation alone does not count.
pub const DEFORMATION: f64 = 0.1;

/// Cells with more nodes than this are not preconditioned (a block of
/// 2N = 512 unknowns costs about 0.2 GFlop to form and factorise).
pub const MAX_NODES: usize = 256;

/// The cells' factorised blocks and what they were built from.
#[derive(Clone, Debug, Default)]
pub struct CellBlocks {
    /// Each cell's LU factors and pivots (None: the identity).
    blocks: Vec<Option<(Vec<f64>, Vec<usize>)>>,
    /// The step and positions the blocks are (to be) built from.
    snapshot: Option<(u64, Vec<Vec<DVec2>>)>,
    /// Green's functions by source row.
    green: Green,
}

/// Green's functions by source row and column parity: the half-width of
/// the box and, at each of its nodes, the responses to a unit x and to a
/// unit y force, the box row-major from its lower left corner (offset
/// (ox, oy) from the source at (oy + half) (2 half + 1) + ox + half, so
/// that a row's columns lie side by side for the assembly's 7-point
/// sums). The parity counts:
/// velocity lives on the fine nodes and pressure on every other one, so
/// the discrete operator is invariant under a shift by two columns, not
/// by one (a source shifted by one column answers 13 % differently at
/// itself on tank_treading's grid).
type Green = BTreeMap<(usize, usize), (usize, Vec<[DVec2; 2]>)>;

impl CellBlocks {
    /// Makes the blocks current for this step: a new snapshot every
    /// `refresh` steps, when a cell has changed shape by [`DEFORMATION`] h
    /// or when the cells' node counts change, then the blocks built from
    /// the snapshot if they are not yet. Returns whether they were built.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        step: u64,
        refresh: u64,
        cells: &[&Membrane],
        jacobians: &[&dyn MembraneJacobian],
        lattice: &Lattice,
        dt: f64,
        solve: &mut FluidSolve,
    ) -> bool {
        let same_shape = |snap: &[Vec<DVec2>]| {
            snap.len() == cells.len() && snap.iter().zip(cells).all(|(s, m)| s.len() == m.len())
        };
        let stale = match &self.snapshot {
            Some((at, snap)) => {
                step >= at + refresh.max(1)
                    || !same_shape(snap)
                    || deformed(
                        snap,
                        cells.iter().map(|m| m.positions.as_slice()),
                        DEFORMATION * lattice.h,
                    )
            }
            None => true,
        };
        if stale {
            let positions = cells.iter().map(|m| m.positions.clone()).collect();
            self.snapshot = Some((step, positions));
            self.blocks.clear();
        }
        let build = self.blocks.len() != cells.len();
        if build {
            self.build(cells, jacobians, lattice, dt, solve);
        }
        build
    }

    /// Builds every cell's block from the snapshot's positions.
    fn build(
        &mut self,
        cells: &[&Membrane],
        jacobians: &[&dyn MembraneJacobian],
        lattice: &Lattice,
        dt: f64,
        solve: &mut FluidSolve,
    ) {
        let Some((_, snap)) = &self.snapshot else {
            return;
        };
        let shapes: Vec<Membrane> = cells
            .iter()
            .zip(snap)
            .map(|(m, p)| Membrane {
                positions: p.clone(),
                ..(*m).clone()
            })
            .collect();
        // each node's stencil: its force is spread onto, and its velocity
        // interpolated from, these nodes; the sources' rows need Green's
        // functions
        let stencils: Vec<Vec<NodeStencil>> = shapes
            .iter()
            .map(|m| {
                m.positions
                    .iter()
                    .map(|p| NodeStencil::new(*p, lattice))
                    .collect()
            })
            .collect();
        let half = shapes
            .iter()
            .map(|m| reach(m, lattice.h))
            .max()
            .unwrap_or(0);
        // a box at least this wide about each row (its entries do not
        // depend on its width, so the blocks are a function of the
        // snapshot alone); a grown box takes a quarter more than needed
        let needed: std::collections::BTreeSet<usize> = stencils
            .iter()
            .flatten()
            .flat_map(|s| s.y.iter().filter_map(|(row, _)| row.map(|r| r.1)))
            .collect();
        for key in needed.into_iter().flat_map(|row| [(row, 0), (row, 1)]) {
            if !self.green.get(&key).is_some_and(|(h, _)| *h >= half) {
                let wider = half + half / 4;
                let g = green_box(key, wider, lattice, solve);
                self.green.insert(key, (wider, g));
            }
        }
        let green = &self.green;
        self.blocks = shapes
            .par_iter()
            .zip(&stencils)
            .map(|(m, st)| {
                (m.len() <= MAX_NODES)
                    .then(|| block(m, st, jacobians, green, dt))
                    .flatten()
            })
            .collect();
    }

    /// z = P⁻¹ r, cell by cell (`r` and `z` flat, the cells in order).
    pub fn apply(&self, cells: &[&Membrane], r: &[f64], z: &mut [f64]) {
        z.copy_from_slice(r);
        let mut at = 0;
        for (m, b) in cells.iter().zip(&self.blocks) {
            let seg = &mut z[at..at + 2 * m.len()];
            if let Some((lu, piv)) = b {
                lu_solve(lu, piv, seg);
            }
            at += 2 * m.len();
        }
    }

    /// The snapshot, for the coupling's state.
    pub fn save_state(&self) -> State {
        let mut s = State::new();
        if let Some((step, snap)) = &self.snapshot {
            s.put("step", vec![*step as f64]);
            s.put("cells", vec![snap.len() as f64]);
            for (k, p) in snap.iter().enumerate() {
                s.put_vec2(&format!("positions.{k}"), p);
            }
        }
        s
    }

    /// Restores [`CellBlocks::save_state`]; the blocks are rebuilt from the
    /// snapshot at the next step (absent: built afresh then).
    pub fn load_state(&mut self, s: &State) {
        *self = CellBlocks::default();
        let (Ok(step), Ok(n)) = (s.get_len("step", Some(1)), s.get_len("cells", Some(1))) else {
            return;
        };
        let snap: Result<Vec<Vec<DVec2>>, String> = (0..n[0] as usize)
            .map(|k| s.get_vec2(&format!("positions.{k}"), None))
            .collect();
        if let Ok(snap) = snap {
            self.snapshot = Some((step[0] as u64, snap));
        }
    }
}

/// Whether some cell has changed shape by more than `by` since `snap`:
/// a node's position about its cell's centroid moved that far.
fn deformed<'a>(snap: &[Vec<DVec2>], now: impl IntoIterator<Item = &'a [DVec2]>, by: f64) -> bool {
    let centroid = |p: &[DVec2]| p.iter().copied().sum::<DVec2>() / p.len().max(1) as f64;
    snap.iter().zip(now).any(|(s, m)| {
        let (cs, cm) = (centroid(s), centroid(m));
        s.iter()
            .zip(m)
            .any(|(a, b)| ((*b - cm) - (*a - cs)).length() > by)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A translation is no change of shape; one node of a square pulled by
    /// d moves 3d/4 about the centroid (which moves d/4), so the threshold
    /// `by` is crossed between d = 1.32 and 1.34 `by`.
    #[test]
    fn a_change_of_shape_counts_and_a_translation_does_not() {
        let square = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let snap = vec![square.clone()];
        let moved: Vec<DVec2> = square.iter().map(|p| *p + DVec2::new(5.0, -3.0)).collect();
        assert!(!deformed(&snap, [moved.as_slice()], 0.01));
        let pulled = |d: f64| {
            let mut p = square.clone();
            p[2].x += d;
            p
        };
        // node 2 moves d, the centroid d/4: node 2 is 3d/4 off about it
        assert!(deformed(&snap, [pulled(0.0134).as_slice()], 0.01));
        assert!(!deformed(&snap, [pulled(0.0132).as_slice()], 0.01));
    }
}

/// A node's 4 × 4 stencil by direction: per direction the unwrapped
/// grid index of the first of its four nodes, and each node's weight with
/// (unwrapped, stored) index (None beyond a wall).
#[derive(Clone, Copy, Debug)]
struct NodeStencil {
    base: [i64; 2],
    x: [f64; 4],
    y: [(Option<(i64, usize)>, f64); 4],
}

impl NodeStencil {
    fn new(p: DVec2, lattice: &Lattice) -> Self {
        let q = (p - lattice.origin) / lattice.h;
        let sx = stencil_1d(q.x, lattice.cells[0], lattice.periodic[0]);
        let sy = stencil_1d(q.y, lattice.cells[1], lattice.periodic[1]);
        let base = [q.x.floor() as i64 - 1, q.y.floor() as i64 - 1];
        // a column beyond a wall (x not periodic) has no node: weight 0
        let x = std::array::from_fn(|k| if sx[k].0.is_some() { sx[k].1 } else { 0.0 });
        let y = std::array::from_fn(|k| (sy[k].0.map(|r| (base[1] + k as i64, r)), sy[k].1));
        NodeStencil { base, x, y }
    }
}

/// The box half-width, in nodes, that holds every separation of the
/// cell's nodes with the kernel's support (2h) to spare.
fn reach(m: &Membrane, h: f64) -> usize {
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for p in &m.positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let span = (hi - lo).max_element();
    (span / h).ceil() as usize + 3
}

/// The responses to a unit x and a unit y force at the one grid node
/// (`row`, a middle column of the given parity) (a force density 1/h²
/// there, not spread), on the box of `half` nodes each way about it (zero
/// beyond a wall; wrapped where the grid is periodic), laid out as
/// [`Green`] says.
fn green_box(
    (row, parity): (usize, usize),
    half: usize,
    lattice: &Lattice,
    solve: &mut FluidSolve,
) -> Vec<[DVec2; 2]> {
    let [nx, ny] = lattice.nodes();
    let (i0, len) = (2 * (nx / 4) + parity, nx * ny);
    let side = 2 * half + 1;
    let mut p = vec![0.0; solve.pressure_len()];
    let mut out = vec![[DVec2::ZERO; 2]; side * side];
    for (c, unit) in [DVec2::X, DVec2::Y].into_iter().enumerate() {
        let mut f = vec![DVec2::ZERO; len];
        f[lattice.idx(i0, row)] = unit / (lattice.h * lattice.h);
        let mut u = vec![DVec2::ZERO; len];
        solve.solve_linear(&f, &mut u, &mut p);
        for b in 0..side {
            for a in 0..side {
                let at = |k: usize, off: usize, n: usize, periodic: bool| {
                    let g = (k + off) as isize - half as isize;
                    if periodic {
                        Some(g.rem_euclid(n as isize) as usize)
                    } else {
                        (0..n as isize).contains(&g).then_some(g as usize)
                    }
                };
                if let (Some(i), Some(j)) = (
                    at(i0, a, nx, lattice.periodic[0]),
                    at(row, b, ny, lattice.periodic[1]),
                ) {
                    out[b * side + a][c] = u[lattice.idx(i, j)];
                }
            }
        }
    }
    out
}

/// The LU factors of I − Δt M̃ K for one cell (None: singular). M̃ is
/// the mobility between the cell's own nodes, Sᵀ L⁻¹ S restricted to
/// them: node j's force spread onto its 16 stencil nodes b, each one's
/// response g_b (the Green's function of b's row and column parity,
/// translated in x) read at node i's 16 stencil nodes a,
/// M̃_ij = Σ_a Σ_b w_a(x_i) w_b(x_j) g_b(a) ([`mobility`]), exact where
/// the grid is translation invariant in x. K is symmetric
/// (the [`MembraneJacobian`] contract), so row r of M̃ K is K applied to
/// row r of M̃: 2N Jacobian–vector products instead of a dense product.
fn block(
    m: &Membrane,
    stencils: &[NodeStencil],
    jacobians: &[&dyn MembraneJacobian],
    green: &Green,
    dt: f64,
) -> Option<(Vec<f64>, Vec<usize>)> {
    let n = m.len();
    let dim = 2 * n;
    // M̃ is symmetric (Sᵀ L⁻¹ S with L symmetric): the pairs j ≤ i, and
    // the 2 × 2 block of (j, i) the transpose of (i, j)'s (a node's own
    // block as assembled)
    let mut p = vec![0.0; dim * dim];
    for (i, si) in stencils.iter().enumerate() {
        for (j, sj) in stencils.iter().enumerate().take(i + 1) {
            let (gx, gy) = mobility(si, sj, green);
            for (r, c, v) in [
                (2 * i, 2 * j, gx.x),
                (2 * i + 1, 2 * j, gx.y),
                (2 * i, 2 * j + 1, gy.x),
                (2 * i + 1, 2 * j + 1, gy.y),
            ] {
                p[r * dim + c] = v;
                if j < i {
                    p[c * dim + r] = v;
                }
            }
        }
    }
    // P = I − Δt M̃ K, row by row
    let (mut v, mut kv) = (vec![DVec2::ZERO; n], vec![DVec2::ZERO; n]);
    for r in 0..dim {
        let row = &mut p[r * dim..(r + 1) * dim];
        for (k, x) in v.iter_mut().enumerate() {
            *x = DVec2::new(row[2 * k], row[2 * k + 1]);
        }
        kv.iter_mut().for_each(|x| *x = DVec2::ZERO);
        for j in jacobians {
            j.add_jvp(m, &v, &mut kv);
        }
        for (k, x) in kv.iter().enumerate() {
            row[2 * k] = -dt * x.x;
            row[2 * k + 1] = -dt * x.y;
        }
        row[r] += 1.0;
    }
    let piv = lu_factor(&mut p, dim).ok()?;
    Some((p, piv))
}

/// The velocity at node i (stencil `si`) of a unit x and of a unit y force
/// at node j (`sj`): Σ_a Σ_b w_a w_b g_b(a), the source b's Green's
/// function by its row and column parity. For each parity the x-weights
/// fold into a 7-point convolution over the column offsets a_x − b_x.
fn mobility(si: &NodeStencil, sj: &NodeStencil, green: &Green) -> (DVec2, DVec2) {
    // c[parity of b_x][d]: Σ over a_x − b_x = dx + d of w_a w_b
    let mut c = [[0.0; 7]; 2];
    for (kb, wb) in sj.x.iter().enumerate() {
        let parity = (sj.base[0] + kb as i64).rem_euclid(2) as usize;
        for (ka, wa) in si.x.iter().enumerate() {
            c[parity][ka + 3 - kb] += wa * wb;
        }
    }
    let dx = si.base[0] - sj.base[0] - 3;
    let (mut gx, mut gy) = (DVec2::ZERO, DVec2::ZERO);
    for (b, wb) in &sj.y {
        let Some((by, row)) = b else { continue };
        for (parity, cp) in c.iter().enumerate() {
            let (half, g) = &green[&(*row, parity)];
            let (half, side) = (*half as i64, 2 * *half as i64 + 1);
            for (a, wa) in &si.y {
                let Some((ay, _)) = a else { continue };
                let w = wa * wb;
                // the offsets (dx + d, ay − by), d = 0..7, lie within the
                // box (`reach`), side by side in its row
                let at = ((ay - by + half) * side + dx + half) as usize;
                for (e, cd) in g[at..at + 7].iter().zip(cp) {
                    gx += e[0] * (w * cd);
                    gy += e[1] * (w * cd);
                }
            }
        }
    }
    (gx, gy)
}
