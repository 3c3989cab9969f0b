//! Spreading and interpolation between membrane nodes and the grid
//! (docs/method.md §4): f(x) = Σ_i F_i Dh(x − r_i) and U(r_i) = Σ_x h² u(x) Dh(x − r_i).
//! Periodic directions wrap; in a walled direction the grid holds the wall
//! nodes and weights on nodes beyond the wall are dropped.

use glam::DVec2;

use super::kernel::stencil_1d;

/// The grid the transfer works on: node (0, 0) at `origin`, spacing `h`,
/// `cells` per direction; a periodic direction stores its seam once (so
/// `cells` nodes), a walled one both boundary nodes (`cells + 1`). Fields
/// are row-major, `j * nx + i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    pub origin: DVec2,
    pub h: f64,
    pub cells: [usize; 2],
    pub periodic: [bool; 2],
}

impl Lattice {
    /// Nodes stored per direction.
    pub fn nodes(&self) -> [usize; 2] {
        std::array::from_fn(|d| self.cells[d] + usize::from(!self.periodic[d]))
    }

    /// The index of node (i, j) in a field.
    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        j * self.nodes()[0] + i
    }
}

/// The 16 (node index, weight) pairs of a point, weight = h² Dh (sums to 1
/// away from walls).
#[inline]
pub fn stencil(lattice: &Lattice, p: DVec2) -> [(usize, f64); 16] {
    let q = (p - lattice.origin) / lattice.h;
    let sx = stencil_1d(q.x, lattice.cells[0], lattice.periodic[0]);
    let sy = stencil_1d(q.y, lattice.cells[1], lattice.periodic[1]);
    let mut out = [(0usize, 0.0); 16];
    for (b, (j, wy)) in sy.iter().enumerate() {
        for (a, (i, wx)) in sx.iter().enumerate() {
            out[4 * b + a] = match (i, j) {
                (Some(i), Some(j)) => (lattice.idx(*i, *j), wx * wy),
                _ => (0, 0.0),
            };
        }
    }
    out
}

/// Appends the (grid node, force density) contributions of node forces
/// [N/m] at `points` to `out`: 16 per point, F_i Dh(x − r_i) [N/m³].
pub fn spread_contributions(
    lattice: &Lattice,
    points: &[DVec2],
    forces: &[DVec2],
    out: &mut Vec<(usize, DVec2)>,
) {
    let inv_h2 = 1.0 / (lattice.h * lattice.h);
    for (p, f) in points.iter().zip(forces) {
        let g = *f * inv_h2;
        out.extend(stencil(lattice, *p).iter().map(|(k, w)| (*k, g * *w)));
    }
}

/// f(x) += Σ_i F_i Dh(x − r_i): node forces [N/m] onto a force density [N/m³].
pub fn spread(lattice: &Lattice, points: &[DVec2], forces: &[DVec2], into: &mut [DVec2]) {
    let mut c = Vec::with_capacity(16 * points.len());
    spread_contributions(lattice, points, forces, &mut c);
    for (k, v) in c {
        into[k] += v;
    }
}

/// U(r_i) = Σ_x h² u(x) Dh(x − r_i).
pub fn interpolate(lattice: &Lattice, field: &[DVec2], points: &[DVec2], out: &mut [DVec2]) {
    for (p, u) in points.iter().zip(out.iter_mut()) {
        *u = stencil(lattice, *p)
            .iter()
            .fold(DVec2::ZERO, |acc, (k, w)| acc + field[*k] * *w);
    }
}
