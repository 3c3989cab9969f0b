//! The implicit coupling's preconditioner: block Jacobi over the cells,
//! each block P_c = I − Δt M̃_c K_c dense and LU-factorised.
//!
//! The stiff part of I − Δt Sᵀ L⁻¹ S K is local: a membrane's short
//! waves, whose mobility is set by the fluid within a cell's reach. So each
//! cell's block takes K_c, its own linearised force (2N × 2N, column k the
//! Jacobian–vector product of the unit displacement k), and M̃_c, the
//! mobility between its own nodes read off a Green's function of the grid:
//! the exact linear solve's response to a unit point force (x and y)
//! spread at a grid node of the forced node's row, kept in a box about the
//! source and interpolated at the node pairs' separations x_i − x_j. That
//! is exact for a doubly periodic grid up to the kernel's sub-grid
//! variation; walls enter through the source's row (the capillary's 12
//! cells at 100 × the seed's Δt: 8.0 GMRES products a step, against 12.9
//! with every node seen from its cell's centroid row), window ends only
//! as seen from the window's middle column. Hydrodynamic coupling between
//! cells is left to GMRES.
//!
//! The blocks are rebuilt every `refresh` steps, sooner when a cell has
//! changed shape by [`DEFORMATION`] h or the cells' node counts change,
//! from a snapshot of the positions that the coupling
//! saves with its state, so a resumed run rebuilds the same factors and
//! stays bit for bit an uninterrupted one. The Green's functions depend
//! only on the row and the solver, so they are cached by row (2 exact
//! solves each); a box is indexed by the offset from its source, so a
//! wider box gives the same entries to the bit and the cache may grow (by
//! a quarter more than asked, so rarely) and be rebuilt after a resume
//! without changing a result. A cell of more than
//! [`MAX_NODES`] nodes gets no block (the identity): its dense block would
//! cost more than the iterations it saves.

use std::collections::BTreeMap;

use glam::DVec2;
use rayon::prelude::*;

use crate::components::Membrane;
use crate::fluid_solve::FluidSolve;
use crate::ib::{Lattice, spread, stencil_1d};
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

/// Green's functions by source row: the half-width of the box and the
/// responses to a unit x and y force, stored by offset from the source
/// (offset o at o mod the box's side).
type Green = BTreeMap<usize, (usize, [Vec<DVec2>; 2])>;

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
        // the rows of every node: each node's force is seen from its own row
        let rows: Vec<Vec<usize>> = shapes
            .iter()
            .map(|m| m.positions.iter().map(|p| node_row(*p, lattice)).collect())
            .collect();
        let half = shapes
            .iter()
            .map(|m| reach(m, lattice.h))
            .max()
            .unwrap_or(0);
        // a box at least this wide about each row (its entries do not
        // depend on its width, so the blocks are a function of the
        // snapshot alone); a grown box takes a quarter more than needed
        let needed: std::collections::BTreeSet<usize> = rows.iter().flatten().copied().collect();
        for row in needed {
            if !self.green.get(&row).is_some_and(|(h, _)| *h >= half) {
                let wider = half + half / 4;
                let g = green_box(row, wider, lattice, solve);
                self.green.insert(row, (wider, g));
            }
        }
        let green = &self.green;
        self.blocks = shapes
            .par_iter()
            .zip(&rows)
            .map(|(m, rows)| {
                (m.len() <= MAX_NODES)
                    .then(|| block(m, rows, jacobians, green, lattice.h, dt))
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

/// The grid row nearest `p` (clamped to the grid).
fn node_row(p: DVec2, lattice: &Lattice) -> usize {
    let y = ((p.y - lattice.origin.y) / lattice.h).round();
    let rows = lattice.nodes()[1];
    (y.max(0.0) as usize).min(rows - 1)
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

/// The responses to a unit x and a unit y force at node (middle column,
/// `row`), on the box of `half` nodes each way about it (zero beyond a
/// wall; wrapped where the grid is periodic), offset o stored at
/// o mod (2 half + 1) in each direction.
fn green_box(
    row: usize,
    half: usize,
    lattice: &Lattice,
    solve: &mut FluidSolve,
) -> [Vec<DVec2>; 2] {
    let [nx, ny] = lattice.nodes();
    let (i0, len) = (nx / 2, nx * ny);
    let source = lattice.origin + DVec2::new(i0 as f64, row as f64) * lattice.h;
    let side = 2 * half + 1;
    let mut p = vec![0.0; solve.pressure_len()];
    [DVec2::X, DVec2::Y].map(|unit| {
        let mut f = vec![DVec2::ZERO; len];
        spread(lattice, &[source], &[unit], &mut f);
        let mut u = vec![DVec2::ZERO; len];
        solve.solve_linear(&f, &mut u, &mut p);
        let mut out = vec![DVec2::ZERO; side * side];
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
                    let wrap = |k: usize| (k + side - half) % side;
                    out[wrap(b) * side + wrap(a)] = u[lattice.idx(i, j)];
                }
            }
        }
        out
    })
}

/// The LU factors of I − Δt M̃ K for one cell (None: singular). K is
/// symmetric (the [`MembraneJacobian`] contract), so row r of M̃ K is K
/// applied to row r of M̃: 2N Jacobian–vector products instead of a dense
/// product.
fn block(
    m: &Membrane,
    rows: &[usize],
    jacobians: &[&dyn MembraneJacobian],
    green: &Green,
    h: f64,
    dt: f64,
) -> Option<(Vec<f64>, Vec<usize>)> {
    let n = m.len();
    let dim = 2 * n;
    // M̃: the box's response at the separations, row-major; the stencil of
    // a separation d is taken about the source (offset 0 at d = 0), so it
    // is the same whatever the box's width
    let mut p = vec![0.0; dim * dim];
    for (i, xi) in m.positions.iter().enumerate() {
        for (j, xj) in m.positions.iter().enumerate() {
            let (side, fields) = {
                let (half, f) = &green[&rows[j]];
                (2 * half + 1, f)
            };
            let d = (*xi - *xj) / h;
            let sx = stencil_1d(d.x, side, true);
            let sy = stencil_1d(d.y, side, true);
            let (mut gx, mut gy) = (DVec2::ZERO, DVec2::ZERO);
            for (b, wy) in sy {
                for (a, wx) in sx {
                    let (Some(a), Some(b)) = (a, b) else { continue };
                    let node = b * side + a;
                    gx += fields[0][node] * (wx * wy);
                    gy += fields[1][node] * (wx * wy);
                }
            }
            p[(2 * i) * dim + 2 * j] = gx.x;
            p[(2 * i + 1) * dim + 2 * j] = gx.y;
            p[(2 * i) * dim + 2 * j + 1] = gy.x;
            p[(2 * i + 1) * dim + 2 * j + 1] = gy.y;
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
