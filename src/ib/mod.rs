//! The immersed boundary: Peskin's 4-point kernel, spreading and
//! interpolation (SPEC §4).
//!
//! 1D kernel, r = |z|/h:
//! δh(z) = (3 − 2r + √(1 + 4r − 4r²)) / (8h) for r ≤ 1,
//!         (5 − 2r − √(−7 + 12r − 4r²)) / (8h) for 1 ≤ r ≤ 2, 0 beyond;
//! Dh(x) = δh(x1) δh(x2). Periodic directions wrap; in a walled direction the
//! grid holds the wall nodes and weights on nodes beyond the wall are dropped,
//! so a membrane node closer than 2h to a wall hands part of its force to the
//! wall (the repulsion keeps nodes near d0 = 2h away).

use glam::DVec2;

use crate::fluid::FluidGrid;
use crate::resources::Domain;

/// Peskin's 4-point function φ(r) = h δh(r h), dimensionless, r in grid units.
#[inline]
pub fn phi(r: f64) -> f64 {
    let r = r.abs();
    if r <= 1.0 {
        (3.0 - 2.0 * r + (1.0 + 4.0 * r - 4.0 * r * r).sqrt()) / 8.0
    } else if r < 2.0 {
        (5.0 - 2.0 * r - (-7.0 + 12.0 * r - 4.0 * r * r).max(0.0).sqrt()) / 8.0
    } else {
        0.0
    }
}

/// The 4 grid indices a point touches along one direction and their weights
/// φ (dimensionless, summing to 1). An index is `None` where it lies beyond a wall.
#[inline]
pub fn stencil_1d(s: f64, cells: usize, periodic: bool) -> [(Option<usize>, f64); 4] {
    let base = s.floor() as i64 - 1;
    let mut out = [(None, 0.0); 4];
    for (k, o) in out.iter_mut().enumerate() {
        let i = base + k as i64;
        let w = phi(s - i as f64);
        let idx = if periodic {
            Some(i.rem_euclid(cells as i64) as usize)
        } else if (0..=cells as i64).contains(&i) {
            Some(i as usize)
        } else {
            None
        };
        *o = (idx, w);
    }
    out
}

/// The 16 (node index, weight) pairs of a point, weight = h² Dh (sums to 1
/// away from walls).
#[inline]
pub fn stencil(domain: &Domain, grid: &FluidGrid, p: DVec2) -> [(usize, f64); 16] {
    let q = (p - domain.origin) / domain.h;
    let sx = stencil_1d(q.x, domain.cells[0], domain.periodic[0]);
    let sy = stencil_1d(q.y, domain.cells[1], domain.periodic[1]);
    let mut out = [(0usize, 0.0); 16];
    for (b, (j, wy)) in sy.iter().enumerate() {
        for (a, (i, wx)) in sx.iter().enumerate() {
            out[4 * b + a] = match (i, j) {
                (Some(i), Some(j)) => (grid.idx(*i, *j), wx * wy),
                _ => (0, 0.0),
            };
        }
    }
    out
}

/// Appends the (grid node, force density) contributions of node forces
/// [N/m] at `points` to `out`: 16 per point, F_i Dh(x − r_i) [N/m³].
pub fn spread_contributions(
    domain: &Domain,
    grid: &FluidGrid,
    points: &[DVec2],
    forces: &[DVec2],
    out: &mut Vec<(usize, DVec2)>,
) {
    let inv_h2 = 1.0 / (domain.h * domain.h);
    for (p, f) in points.iter().zip(forces) {
        let g = *f * inv_h2;
        out.extend(stencil(domain, grid, *p).iter().map(|(k, w)| (*k, g * *w)));
    }
}

/// f(x) += Σ_i F_i Dh(x − r_i): node forces [N/m] onto a force density [N/m³].
pub fn spread(
    domain: &Domain,
    grid: &FluidGrid,
    points: &[DVec2],
    forces: &[DVec2],
    into: &mut [DVec2],
) {
    let mut c = Vec::with_capacity(16 * points.len());
    spread_contributions(domain, grid, points, forces, &mut c);
    for (k, v) in c {
        into[k] += v;
    }
}

/// U(r_i) = Σ_x h² u(x) Dh(x − r_i).
pub fn interpolate(
    domain: &Domain,
    grid: &FluidGrid,
    field: &[DVec2],
    points: &[DVec2],
    out: &mut [DVec2],
) {
    for (p, u) in points.iter().zip(out.iter_mut()) {
        *u = stencil(domain, grid, *p)
            .iter()
            .fold(DVec2::ZERO, |acc, (k, w)| acc + field[*k] * *w);
    }
}
