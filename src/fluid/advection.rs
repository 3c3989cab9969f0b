//! Advection by the wave-like equation method of Dean & Glowinski (docs/method.md §7d).
//!
//! With V frozen and ∇·V = 0, ∂u/∂t + V·∇u = 0 implies
//! ∂²u/∂t² − ∇·((V·∇u) V) = 0 with u(0) = uⁿ and ∂u/∂t(0) = −V·∇uⁿ. In space:
//! P1 on the fine triangles with lumped mass M, V taken at each triangle's
//! centroid; in time: the centred explicit scheme in Q sub-steps τ = Δt/Q,
//!
//! ```text
//! M (u¹ − u⁰) = −τ C u⁰ − (τ²/2) K u⁰,
//! M (u^{q+1} − 2u^q + u^{q−1}) = −τ² K u^q,
//! ```
//!
//! with C(u)_a = Σ_T |T| (V_T·∇u_T)/3 and K(u)_a = Σ_T |T| (V_T·∇u_T)(V_T·∇φ_a).
//! Dirichlet nodes keep their values; on a do-nothing end, the inflow nodes
//! (V·n < 0) keep theirs and the outflow nodes follow the natural condition
//! (V·n)(V·∇u) = 0. Q is the smallest count with τ |V|max √2 / h ≤ cfl.

use glam::DVec2;
use rayon::prelude::*;

use super::parallel::{max_speed, rows_per_task};

use super::boundary::XBoundary;
use super::mesh::Mesh;

/// Buffers of the advection sub-steps.
#[derive(Default)]
pub struct Advection {
    prev: Vec<DVec2>,
    cur: Vec<DVec2>,
    next: Vec<DVec2>,
    /// 1/m at moving nodes, 0 at held ones.
    inv_mass: Vec<f64>,
    /// The mesh `inv_mass` was computed for (h, nodes, x ends, periodic y).
    mass_key: Option<MeshKey>,
}

type MeshKey = (f64, [usize; 2], XBoundary, bool);

impl Advection {
    /// (Q, |V|max): the sub-steps [`advect`](Self::advect) takes over `dt`,
    /// the smallest count with τ |V|max √2 / h ≤ `cfl` (0 when V vanishes;
    /// `usize::MAX` when |V|max is not finite or Q would overflow).
    pub fn substeps(mesh: &Mesh, v: &[DVec2], dt: f64, cfl: f64) -> (usize, f64) {
        let vmax = max_speed(v);
        if vmax == 0.0 {
            return (0, vmax);
        }
        let q = (dt * vmax * std::f64::consts::SQRT_2 / (cfl * mesh.h)).ceil();
        // `as` saturates: a non-finite or huge count becomes usize::MAX
        let q = if q.is_finite() {
            q as usize
        } else {
            usize::MAX
        };
        (q.max(1), vmax)
    }

    /// Advects `u` by the frozen velocity `v` over `dt` in `q` sub-steps, the
    /// count [`substeps`](Self::substeps) gives for the CFL number wanted
    /// (the caller computes it once, to check it and to record it; nothing
    /// is done when `q` is 0, V vanishing).
    pub fn advect(&mut self, mesh: &Mesh, u: &mut [DVec2], v: &[DVec2], dt: f64, q: usize) {
        if q > 0 {
            u.copy_from_slice(self.sub_steps(mesh, u, v, dt, q));
        }
    }

    /// [`advect`](Self::advect) of `u` by itself frozen, uⁿ · ∇ (the
    /// Navier–Stokes step's advection): the same arithmetic, with no copy
    /// of uⁿ kept as V and the result swapped in rather than copied.
    pub fn advect_by_itself(&mut self, mesh: &Mesh, u: &mut Vec<DVec2>, dt: f64, q: usize) {
        if q > 0 {
            std::mem::swap(u, self.sub_steps(mesh, u, u, dt, q));
        }
    }

    /// The `q` ≥ 1 sub-steps from `u0` by `v`; returns the buffer holding
    /// the result. Each sub-step is one pass over the grid
    /// ([`Mesh::gather_triangles`]): the triangles' V and V·∇u, their sum
    /// at each node and the update.
    fn sub_steps(
        &mut self,
        mesh: &Mesh,
        u0: &[DVec2],
        v: &[DVec2],
        dt: f64,
        q: usize,
    ) -> &mut Vec<DVec2> {
        let tau = dt / q as f64;
        self.held_nodes(mesh, v);
        let area = 0.5 * mesh.h * mesh.h;
        let inv_h = 1.0 / mesh.h;
        // the update adds M⁻¹ acc, acc = −τ² K u^q (and, on the first
        // sub-step, half of it plus −τ C u⁰)
        let coefficients = |step: usize| {
            if step == 0 {
                (-0.5 * tau * tau * area * inv_h, -tau * area / 3.0)
            } else {
                (-tau * tau * area * inv_h, 0.0)
            }
        };
        // u^{q−1} is first read at sub-step 1, after the swap below: `prev`
        // needs no start value; with one sub-step u0 itself is read
        self.prev.resize(u0.len(), DVec2::ZERO);
        self.next.resize(u0.len(), DVec2::ZERO);
        if q > 1 {
            self.cur.clear();
            self.cur.extend_from_slice(u0);
        }
        for step in 0..q {
            let (ck, cc) = coefficients(step);
            let cur: &[DVec2] = if q == 1 { u0 } else { &self.cur };
            let (prev, inv_mass) = (&self.prev, &self.inv_mass);
            mesh.gather_triangles(
                &mut self.next,
                |corners| Self::slopes(v, cur, corners, inv_h),
                |acc: &mut DVec2, [vt, st], g| *acc += *st * (ck * vt.dot(g) + cc),
                |k, acc| {
                    if step == 0 {
                        cur[k] + acc * inv_mass[k]
                    } else {
                        cur[k] * 2.0 - prev[k] + acc * inv_mass[k]
                    }
                },
            );
            if q == 1 {
                return &mut self.next;
            }
            std::mem::swap(&mut self.prev, &mut self.cur);
            std::mem::swap(&mut self.cur, &mut self.next);
        }
        &mut self.cur
    }

    /// `inv_mass`: 1/m at the moving nodes, 0 at the held ones (Dirichlet
    /// nodes, and on a do-nothing end the inflow nodes, V·n < 0). Only that
    /// end's column depends on V: the rest is kept from the last call on the
    /// same mesh.
    fn held_nodes(&mut self, mesh: &Mesh, v: &[DVec2]) {
        let nx = mesh.nodes[0];
        let do_nothing = mesh.boundary.x == XBoundary::DoNothingLeft;
        let inv = |i: usize, j: usize| {
            let held =
                mesh.is_dirichlet(i, j) || (do_nothing && i == 0 && v[mesh.idx(i, j)].x > 0.0);
            if held { 0.0 } else { 1.0 / mesh.mass(i, j) }
        };
        let key = (
            mesh.h,
            mesh.nodes,
            mesh.boundary.x,
            mesh.boundary.periodic_y,
        );
        if self.mass_key != Some(key) {
            self.inv_mass.resize(mesh.len(), 0.0);
            self.inv_mass
                .par_chunks_mut(nx)
                .with_min_len(rows_per_task(nx))
                .enumerate()
                .for_each(|(j, row)| {
                    for (i, o) in row.iter_mut().enumerate() {
                        *o = inv(i, j);
                    }
                });
            self.mass_key = Some(key);
        } else if do_nothing {
            for (j, row) in self.inv_mass.chunks_mut(nx).enumerate() {
                row[0] = inv(0, j);
            }
        }
    }

    /// The lower and upper triangles of the square of `corners` [A, B, C,
    /// D]: V at the centroid and V·∇u.
    #[inline]
    fn slopes(v: &[DVec2], u: &[DVec2], [a, b, c, d]: [usize; 4], inv_h: f64) -> [[DVec2; 2]; 2] {
        let third = 1.0 / 3.0;
        let vl = (v[a] + v[b] + v[c]) * third;
        let vu = (v[a] + v[c] + v[d]) * third;
        [
            [vl, ((u[b] - u[a]) * vl.x + (u[c] - u[b]) * vl.y) * inv_h],
            [vu, ((u[c] - u[d]) * vu.x + (u[d] - u[a]) * vu.y) * inv_h],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::boundary::{Boundary, Flow};

    /// The held-node mask is kept between calls, and on a do-nothing end
    /// only its column is redone: a velocity whose inflow part of that end
    /// changes from call to call must advect exactly as with a fresh
    /// `Advection` each time (bit for bit: the same arithmetic), in one
    /// sub-step and in several.
    #[test]
    fn the_kept_held_node_mask_follows_a_do_nothing_end() {
        let b = Boundary {
            x: XBoundary::DoNothingLeft,
            periodic_y: false,
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        };
        let mesh = Mesh::new(1.0 / 16.0, [16, 8], b);
        let field = |k: usize, s: f64| {
            let (i, j) = ((k % mesh.nodes[0]) as f64, (k / mesh.nodes[0]) as f64);
            DVec2::new((0.7 * j + s).sin() + 0.1 * i, (0.3 * i - s).cos())
        };
        let mut kept = Advection::default();
        let mut counts = Vec::new();
        for (call, s) in [0.0, 1.5, 3.0, 4.5].into_iter().enumerate() {
            // the sign of v.x on the left end flips with s
            let v: Vec<DVec2> = (0..mesh.len()).map(|k| field(k, s)).collect();
            let u0: Vec<DVec2> = (0..mesh.len()).map(|k| field(k, 2.0 * s + 0.4)).collect();
            for dt in [0.004, 0.2] {
                let (q, _) = Advection::substeps(&mesh, &v, dt, 0.5);
                counts.push(q);
                let (mut a, mut b) = (u0.clone(), u0.clone());
                kept.advect(&mesh, &mut a, &v, dt, q);
                Advection::default().advect(&mesh, &mut b, &v, dt, q);
                assert!(
                    a.iter()
                        .zip(&b)
                        .all(|(x, y)| x.x.to_bits() == y.x.to_bits()
                            && x.y.to_bits() == y.y.to_bits()),
                    "call {call}, dt = {dt} ({q} sub-steps): the kept mask advects differently"
                );
                assert!(a != u0, "call {call}, dt = {dt}: nothing moved");
            }
        }
        // both paths: one sub-step in place, and the general loop
        assert!(
            counts.contains(&1) && counts.iter().any(|q| *q > 1),
            "sub-steps {counts:?}"
        );
    }
}
