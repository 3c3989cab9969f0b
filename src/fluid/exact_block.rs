//! The exact multiplier block of a rigid body, the `Green` preconditioner
//! of a `Direct` solve with rigid bodies (docs/method.md Appendix B.1).
//!
//! `Direct` solves for a body's multipliers λ by CG, every product one
//! exact saddle solve (`super::uzawa`, `solve_multipliers`): the operator
//! is A = C S Cᵀ + R D Rᵀ, S the velocity block of the saddle system's
//! inverse. The translated Green's function of H = αM + νA (`super::dlm`)
//! lacks the incompressibility and, near walls, the images; on a disk of
//! radius 0.2 H in Poiseuille flow (h = 1/64) the CG took ~140 iterations
//! a step with it. The exact block needs no approximation of S at all:
//!
//! - **Responses.** Where x is periodic the discrete system is invariant
//!   under shifts by two fine columns (one pressure cell), so the velocity
//!   response to a unit force at node (i, j) is that to a force at
//!   (i mod 2, j) shifted by i − i mod 2. One exact solve per component,
//!   row and column parity the body touches gives every entry of C S Cᵀ
//!   between grid nodes, and the P1 weights every entry between its
//!   points (about 2 × 2 × 28 solves for that disk, once per solver). A
//!   response is kept on the window the body needs (its rows, and columns
//!   within its width of the source), and recomputed on a larger one when
//!   the body moves out of it.
//! - **Reference geometry.** The points change every step or two as a body
//!   moves (interior nodes come and go, the boundary points move with it),
//!   and a dense factor of the 2n × 2n block costs ~0.1 s. So the block is
//!   factored on a reference geometry: the body at its pose snapped to
//!   h/8 (`dlm::EXACT_SNAP`; the angle to h/8 over the bounding radius),
//!   anchored at an even column, and each body keeps the factors of its
//!   last [`EXACT_CACHE`] reference geometries: a body moving along x at one
//!   height cycles through 16 of them, one per h/8 over two columns, and
//!   then factors nothing more. Each of the body's points is taken to the
//!   reference point it corresponds to (an interior node by its offset
//!   from the anchor, a boundary point by index); a point without one is
//!   preconditioned by the inverse of its own 2 × 2 block. A reference
//!   point the body has no point for (an interior node the snapped pose
//!   has and the true one lacks) is taken out of the factor's inverse
//!   exactly: the base is the inverse of the block of the reference points
//!   in use, B_UU − B_UN (B_NN)⁻¹ B_NU with B the whole block's inverse and
//!   N the unused points' unknowns (one triangular solve pair each, per
//!   step). Left in, its multiplier is free and takes up part of the
//!   answer, and the CG needs more iterations where the two sets differ
//!   (docs/solver-measurements.md).
//! - **The null space.** Multipliers whose Cᵀλ is a discrete gradient inside
//!   the body move no fluid, so C S Cᵀ is singular; the factor is of the
//!   block shifted by 1e-8 of its largest diagonal entry, which leaves the
//!   CG's residuals (orthogonal to that null space) alone.
//!
//! The body term R D Rᵀ joins by the Woodbury formula ([`GreenBlock`]). The
//! factor is a function of the reference geometry alone, to the bit (it is
//! built at the anchor's canonical place), so a resumed run rebuilds what
//! the uninterrupted one had cached. The measurements are in
//! docs/solver-measurements.md.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::DVec2;

use super::dlm::{ExactGeometry, ExactKey, GreenBlock, RigidBody};
use super::mesh::Mesh;
use crate::linalg::{cholesky, packed_index, packed_len};

/// How many reference geometries' factors a body keeps (those of a body
/// moving along x at one height: 2 / `dlm::EXACT_SNAP`).
pub const EXACT_CACHE: usize = 16;

/// The Cholesky factor of S₀ = C G Cᵀ for points with the P1 `stencil`
/// and G the velocity response of the saddle system: `response(a, b)` =
/// the response at node a to a unit force at node b, `[c][d]` its
/// component c for a force along d. 2n × 2n, unknown 2k + c, packed
/// ([`crate::linalg::cholesky`]); `None` when it is not positive definite.
pub fn exact_factor(
    stencil: &[[(usize, f64); 3]],
    response: &dyn Fn(usize, usize) -> [[f64; 2]; 2],
) -> Option<Vec<f64>> {
    let m = 2 * stencil.len();
    let mut s0 = vec![0.0; packed_len(m)];
    for k in 0..stencil.len() {
        for l in 0..=k {
            let v = block(&stencil[k], &stencil[l], response);
            for c in 0..2 {
                for d in 0..2 {
                    let (r, q) = (2 * k + c, 2 * l + d);
                    if q <= r {
                        s0[packed_index(r, q)] = v[c][d];
                    }
                }
            }
        }
    }
    // the multipliers whose Cᵀλ is a gradient inside the body make S₀
    // singular: a relative shift keeps the factor finite
    let largest = (0..m)
        .map(|i| s0[packed_index(i, i)])
        .fold(0.0_f64, f64::max);
    for i in 0..m {
        s0[packed_index(i, i)] += 1e-8 * largest;
    }
    cholesky(&mut s0, m).ok()?;
    Some(s0)
}

/// The 2 × 2 block of C G Cᵀ between two points' stencils, symmetrised.
pub fn block(
    sk: &[(usize, f64); 3],
    sl: &[(usize, f64); 3],
    response: &dyn Fn(usize, usize) -> [[f64; 2]; 2],
) -> [[f64; 2]; 2] {
    let mut v = [[0.0; 2]; 2];
    for (a, wa) in sk.iter().filter(|(_, w)| *w != 0.0) {
        for (b, wb) in sl.iter().filter(|(_, w)| *w != 0.0) {
            let (g, h) = (response(*a, *b), response(*b, *a));
            for c in 0..2 {
                for d in 0..2 {
                    v[c][d] += wa * wb * 0.5 * (g[c][d] + h[d][c]);
                }
            }
        }
    }
    v
}

/// The exact velocity responses to a unit force along x and along y at one
/// node (column 0 or 1 of a row), on a window of rows and of columns
/// around the source.
#[derive(Clone, Debug)]
struct Response {
    /// The rows kept, first and last.
    rows: [usize; 2],
    /// Columns up to this far from the source are kept (all of them when
    /// that is the whole grid).
    reach: usize,
    /// By row, then by column slot: the response to a force along x, along y.
    data: Vec<[DVec2; 2]>,
    /// Columns a row keeps.
    width: usize,
}

impl Response {
    fn new(
        cols: &[Vec<DVec2>; 2],
        nx: usize,
        source: usize,
        rows: [usize; 2],
        reach: usize,
    ) -> Self {
        let width = (2 * reach + 1).min(nx);
        let mut data = Vec::with_capacity((rows[1] + 1 - rows[0]) * width);
        for j in rows[0]..=rows[1] {
            for slot in 0..width {
                let t = if width == nx || slot <= reach {
                    slot
                } else {
                    nx - (width - slot)
                };
                let at = j * nx + (source + t) % nx;
                data.push([cols[0][at], cols[1][at]]);
            }
        }
        Response {
            rows,
            reach,
            data,
            width,
        }
    }

    fn covers(&self, rows: [usize; 2], reach: usize, nx: usize) -> bool {
        self.rows[0] <= rows[0]
            && self.rows[1] >= rows[1]
            && (self.reach >= reach || self.width == nx)
    }

    /// The response at row `j`, `t` columns after the source (mod nx).
    fn at(&self, t: usize, j: usize, nx: usize) -> [DVec2; 2] {
        let slot = if self.width == nx || t <= self.reach {
            Some(t)
        } else if t >= nx - self.reach {
            Some(self.width - (nx - t))
        } else {
            None
        };
        match slot {
            Some(s) if (self.rows[0]..=self.rows[1]).contains(&j) => {
                self.data[(j - self.rows[0]) * self.width + s]
            }
            _ => {
                debug_assert!(false, "a response outside its window");
                [DVec2::ZERO; 2]
            }
        }
    }
}

/// A reference geometry's factor, kept.
type KeptFactor = (ExactKey, Option<Arc<Vec<f64>>>);

/// The responses and factors a solver keeps for the exact blocks of its
/// bodies.
#[derive(Clone, Debug, Default)]
pub struct ExactBlocks {
    /// Keyed (row, column parity) of the source.
    responses: BTreeMap<(usize, usize), Response>,
    /// Each body's (in order) factors by reference geometry, the latest last
    /// (`None`: that block was not positive definite).
    factors: Vec<Vec<KeptFactor>>,
}

impl ExactBlocks {
    /// Body `k`'s `Green` block for this step, from the factor of its
    /// reference geometry `geometry` (factored now if it is not kept); `solve(i, j)`
    /// gives the exact velocity responses to a unit force along x and
    /// along y at node (i, j) on the whole grid. `None` when the block is
    /// not positive definite. x must be periodic.
    pub fn block(
        &mut self,
        mesh: &Mesh,
        b: &RigidBody,
        geometry: &ExactGeometry,
        k: usize,
        dt: f64,
        solve: &mut dyn FnMut((usize, usize)) -> [Vec<DVec2>; 2],
    ) -> Option<GreenBlock> {
        debug_assert!(mesh.periodic()[0]);
        let nx = mesh.nodes[0];
        let nodes: Vec<usize> = geometry
            .stencil
            .iter()
            .chain(&b.stencil)
            .flatten()
            .filter(|(_, w)| *w != 0.0)
            .map(|(node, _)| *node)
            .collect();
        let rows = nodes.iter().fold([usize::MAX, 0], |[lo, hi], n| {
            [lo.min(n / nx), hi.max(n / nx)]
        });
        let reach = (2.0 * b.reach() / mesh.h).ceil() as usize + 3;
        for node in &nodes {
            let key = (node / nx, node % nx % 2);
            let kept = self.responses.get(&key);
            if kept.is_none_or(|r| !r.covers(rows, reach, nx)) {
                let (rows, reach) = match kept {
                    Some(r) => (
                        [r.rows[0].min(rows[0]), r.rows[1].max(rows[1])],
                        r.reach.max(reach),
                    ),
                    None => (rows, reach),
                };
                let cols = solve((key.1, key.0));
                self.responses
                    .insert(key, Response::new(&cols, nx, key.1, rows, reach));
            }
        }
        if self.factors.len() <= k {
            self.factors.resize(k + 1, Vec::new());
        }
        let responses = &self.responses;
        let response = |a: usize, b: usize| -> [[f64; 2]; 2] {
            let (ia, ja, ib, jb) = (a % nx, a / nx, b % nx, b / nx);
            // the source's shift from column ib mod 2 to ib
            let t = (ia + nx - ib) % nx;
            let [x, y] = responses[&(jb, ib % 2)].at(t, ja, nx);
            [[x.x, y.x], [x.y, y.y]]
        };
        let cache = &mut self.factors[k];
        let factor = match cache.iter().find(|(key, _)| *key == geometry.key) {
            Some((_, f)) => f.clone(),
            None => {
                let f = exact_factor(&geometry.stencil, &response).map(Arc::new);
                if cache.len() >= EXACT_CACHE {
                    cache.remove(0);
                }
                cache.push((geometry.key.clone(), f.clone()));
                f
            }
        }?;
        let index = geometry.map(b, mesh);
        let own = |p: usize| block(&b.stencil[p], &b.stencil[p], &response);
        Some(b.exact_block(factor, geometry, index, &own, dt))
    }
}
