//! Rigid bodies in the fluid by distributed Lagrange multipliers / fictitious
//! domain (docs/method.md §7a, §8).
//!
//! The fluid fills each particle; a multiplier λ_k at each collocation point
//! x_k forces the fluid velocity there to the rigid motion V + ω (x_k − G)^⊥.
//! The collocation points are the fine grid nodes inside the particle deeper
//! than `depth`·h below its boundary, plus points on the boundary about h
//! apart. The seed takes depth = ½;
//! nodes that close to the boundary points make nearly dependent
//! constraints, and depth = 1 (the default of `StokesStep`) cuts the
//! one-shot iterations by a third to two thirds with the same result once
//! the particle is resolved (measured in `docs/solver-measurements.md`).
//! The collocation value of a velocity is its P1 interpolant at x_k
//! (C u); its transpose scatters λ_k onto the three nodes of x_k's triangle
//! with the same weights (Cᵀλ), so (Cu, λ) = (u, Cᵀλ) exactly.
//!
//! The solve itself is [`super::StokesSolver::solve_with_bodies`]: the
//! one-shot Uzawa CG on (p, λ) with the particle velocities updated inside
//! the iteration.
//!
//! # The multiplier preconditioner
//!
//! The CG's multiplier block is S = C H⁻¹ Cᵀ + R D Rᵀ: the fluid's response
//! at the points to forces at the points (H = αM + νA), plus the body's own
//! response (R the rigid modes at the points, D = diag(Δt/Mp, Δt/Mp, Δt/Ip)).
//! H⁻¹ is a Green's function, so S is dense and smoothing, and its inverse
//! is what the block needs. Two preconditioners, chosen by
//! [`MultiplierPreconditioner`]:
//!
//! - `Local`: C H Cᵀ, sparse, exact only for points on grid nodes away from
//!   the boundary points. It misses the exterior's response, so the
//!   iterations grow fast with resolution.
//! - `Green` (the default): S⁻¹ itself, dense, with H⁻¹ replaced by the
//!   translated Green's function of H at the node c nearest the centre (one
//!   fast solve): H⁻¹(a, b) ≈ ½ [g(c + a − b) + g(c − a + b)], g = H⁻¹ e_c
//!   (exact along x in a periodic channel; in y the walls are far against
//!   the particle). S₀ = C G Cᵀ is factored by Cholesky, O(n³) in the number
//!   of points n, on the body's [`GreenGeometry`] (its pose snapped to h/16),
//!   and the factor is reused while that geometry stays the same; the
//!   rank-3 body term is added each step by the Woodbury formula. Should S₀
//!   come out not positive definite (a particle against a wall, where the
//!   translated Green's function is poor), the body falls back to `Local`.
//!
//! In a `Direct` solve where x is periodic, `Green` is instead the exact
//! multiplier block C S Cᵀ + R D Rᵀ (S the velocity block of the saddle
//! system's inverse, incompressible and with the walls' images) of a
//! reference geometry near the body's: [`super::exact_block`]. The
//! translated Green's function of H serves `Direct` elsewhere, and Uzawa,
//! whose one-shot CG has H itself in its velocity block.
//!
//! `Green` serves bodies of up to [`GREEN_MAX_POINTS`] collocation points,
//! past which its dense factor costs more than the iterations it saves, and
//! `Local` the larger ones (counted in `StokesStep.local_fallbacks`). The
//! iteration counts and timings behind these choices, and the variants
//! tried and dropped, are in `docs/solver-measurements.md`.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::mesh::Mesh;
use crate::linalg::{cholesky, cholesky_solve, lu_factor, lu_solve, packed_index, packed_len};
use crate::rigid::RigidParticle;

/// `Green` serves bodies of at most this many collocation points (`Local`
/// the larger ones): beyond about a thousand, the dense factor's two
/// triangular solves each iteration cost more than the iterations they save
/// (module docs: the two broke even on the seed's circle at h = 1/128,
/// a = 0.15, 1 160 points).
pub const GREEN_MAX_POINTS: usize = 1000;

/// Which preconditioner the one-shot solve applies to a body's multipliers
/// (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MultiplierPreconditioner {
    /// C H Cᵀ: sparse, cheap, weak at fine grids.
    Local,
    /// The dense inverse of the multiplier block, with a translated Green's
    /// function of the velocity operator.
    #[default]
    Green,
}

/// One rigid body in a (quasi-)Stokes solve.
#[derive(Clone, Debug)]
pub struct RigidBody {
    /// G \[m\]
    pub centre: DVec2,
    /// Mp = ρs |P| [kg/m]
    pub mass: f64,
    /// Ip [kg m / m]: the moment of inertia per unit thickness.
    pub inertia: f64,
    /// Vⁿ on entry, Vⁿ⁺¹ on return [m/s].
    pub velocity: DVec2,
    /// ωⁿ on entry, ωⁿ⁺¹ on return [rad/s].
    pub omega: f64,
    /// The non-hydrodynamic force (repulsion; (1 − ρf/ρs) Mp g for a heavy
    /// particle) \[N/m\] and its torque about G \[N\].
    pub force: DVec2,
    pub torque: f64,
    /// Collocation points x_k \[m\].
    pub points: Vec<DVec2>,
    /// λ_k [N/m]: the force each point applies to the fluid.
    pub lambda: Vec<DVec2>,
    /// The P1 weights of each point: three (node, weight) pairs.
    pub(super) stencil: Vec<[(usize, f64); 3]>,
    /// The first `interior` points are grid nodes (in grid order); the rest
    /// are boundary points (body-fixed on an ellipse, lab-fixed on a disk).
    pub interior: usize,
    /// The geometry the `Green` multiplier preconditioner is built on.
    pub green: GreenGeometry,
    /// The reference geometry of the `Green` preconditioner of a `Direct`
    /// solve, where one asked for it ([`RigidBody::with_exact_reference`]).
    pub exact: Option<ExactGeometry>,
}

/// The geometry a body's `Green` multiplier preconditioner is factored on:
/// its interior collocation nodes, and its boundary points at the pose
/// snapped to a lattice (h/16 in G, h/(16 r) in the angle, r the bounding
/// radius). One factorisation then serves every step while the snapped pose
/// and the interior nodes stay the same, and it is a function of the
/// current geometry alone, so a resumed run rebuilds the same one.
/// What identifies a [`GreenGeometry`]: the interior nodes, the snapped
/// pose (lattice units) and the grid node (i, j) nearest the snapped
/// centre, where the Green's function is taken.
pub type GreenKey = (Vec<usize>, [i64; 3], (usize, usize));

#[derive(Clone, Debug, PartialEq)]
pub struct GreenGeometry {
    pub key: GreenKey,
    /// The P1 stencils of the interior nodes and the snapped boundary points.
    stencil: Vec<[(usize, f64); 3]>,
}

impl GreenGeometry {
    pub fn centre_node(&self) -> (usize, usize) {
        self.key.2
    }
}

impl RigidBody {
    /// A body for `particle` on `mesh` (whose node (0, 0) is at `origin`),
    /// with collocation points as in docs/method.md §7a: interior collocation nodes
    /// lie deeper than `depth`·h.
    pub fn new(particle: &RigidParticle, mesh: &Mesh, origin: DVec2, depth: f64) -> Self {
        let (points, interior) = collocation_points(particle, mesh, origin, depth);
        let stencil: Vec<[(usize, f64); 3]> = points
            .iter()
            .map(|x| p1_stencil(mesh, origin, *x))
            .collect();
        let area = particle.shape.area();
        let mass = particle.density * area;
        let inertia = particle.density * second_moment(&particle.shape);
        let green = green_geometry(particle, mesh, origin, &points, interior, &stencil);
        RigidBody {
            green,
            exact: None,
            centre: particle.centre,
            mass,
            inertia,
            velocity: particle.velocity,
            omega: particle.angular_velocity,
            force: particle.force,
            torque: particle.torque,
            lambda: vec![DVec2::ZERO; points.len()],
            points,
            stencil,
            interior,
        }
    }

    /// The body with the reference geometry of a `Direct` solve's exact
    /// multiplier block ([`ExactGeometry::new`], same arguments as
    /// [`RigidBody::new`]); only a `Direct` solve reads it.
    pub fn with_exact_reference(
        mut self,
        particle: &RigidParticle,
        mesh: &Mesh,
        origin: DVec2,
        depth: f64,
    ) -> Self {
        self.exact = Some(ExactGeometry::new(particle, mesh, origin, depth));
        self
    }

    /// The grid node of interior point `k`.
    pub fn node_of(&self, k: usize) -> usize {
        self.stencil[k][0].0
    }

    /// The multipliers as a warm start for the next step: interior ones by
    /// grid node, boundary ones by their index (body-fixed on an ellipse).
    pub fn warm_start(&self) -> LambdaGuess {
        LambdaGuess {
            by_node: (0..self.interior)
                .map(|k| (self.node_of(k), self.lambda[k]))
                .collect(),
            boundary: self.lambda[self.interior..].to_vec(),
        }
    }

    /// Starts λ from `guess` where it applies (zero elsewhere): the
    /// boundary multipliers by index, the interior ones by grid node if the
    /// interior nodes are those of the guess.
    ///
    /// When the interior set has changed (a body crossing the grid gains
    /// and loses nodes near its surface), the interior multipliers start
    /// from zero. Carrying them over node by node made the multipliers grow
    /// without bound: the multiplier block is nearly singular for patterns
    /// that alternate from point to point (the fluid hardly feels them),
    /// the nodes that leave take their share of such a pattern with them,
    /// and each step's solve adds more of it. On the compound vesicle in
    /// Poiseuille flow at h = 0.125 µm (φ = 0.2), from step 2900, the
    /// largest multiplier grew 10¹¹-fold in 475 steps and the iterations
    /// from 22 to 400 a step with `Green` (to 1266 with `Local`), and the
    /// disk's spin blew up; the ellipse at h = 1/192 went the same way
    /// within 500 steps. Starting the changed interior from zero keeps the
    /// multipliers at their size over those steps (Σ|λ_k| 5–8e-3 N/m, as
    /// when every multiplier starts from zero) at 44 iterations a step,
    /// against 40 from zero. A body whose interior stays the same (a disk
    /// spinning in place) keeps the whole warm start.
    pub fn start_from(&mut self, guess: &LambdaGuess) {
        let same_interior = guess.by_node.len() == self.interior
            && (0..self.interior).all(|k| guess.by_node.contains_key(&self.node_of(k)));
        for k in 0..self.interior {
            self.lambda[k] = if same_interior {
                guess.by_node[&self.node_of(k)]
            } else {
                DVec2::ZERO
            };
        }
        if guess.boundary.len() == self.points.len() - self.interior {
            self.lambda[self.interior..].copy_from_slice(&guess.boundary);
        }
    }

    /// The rows of C H Cᵀ with H = m I + s A the nodal elliptic operator
    /// (m + 4s on the diagonal, −s to each axis neighbour; m = αh², s = µ):
    /// the multiplier preconditioner of the one-shot solve. C H⁻¹ Cᵀ smooths
    /// like a Green's function; C H Cᵀ is its approximate inverse (exact for
    /// points on grid nodes away from the boundary points).
    pub fn preconditioner(&self, mesh: &Mesh, m: f64, s: f64) -> Rows {
        gram_rows(mesh, &self.stencil, &|_| m + 4.0 * s, -s)
    }

    /// The Cholesky factor (packed, [`crate::linalg::cholesky`]) of S₀ = C G Cᵀ on [`RigidBody::green`]'s
    /// geometry (the `Green` preconditioner, module docs), with `column` =
    /// H⁻¹ e_c on the whole grid (c = its centre node, zero on Dirichlet
    /// nodes); `None` when S₀ is not positive definite.
    pub fn green_factor(&self, mesh: &Mesh, column: &[f64]) -> Option<Vec<f64>> {
        let stencil = &self.green.stencil;
        let n = stencil.len();
        let [nx, ny] = mesh.nodes.map(|v| v as i64);
        let periodic = mesh.periodic();
        let (ic, jc) = self.green.centre_node();
        let (ic, jc) = (ic as i64, jc as i64);
        // each point's stencil as (offset from c, weight), unwrapped across a periodic seam
        let offset = |node: usize| -> (i64, i64) {
            let (i, j) = ((node as i64) % nx, (node as i64) / nx);
            let mut di = i - ic;
            if periodic[0] {
                di = (di + nx / 2).rem_euclid(nx) - nx / 2;
            }
            (di, j - jc)
        };
        let stencils: Vec<Vec<((i64, i64), f64)>> = stencil
            .iter()
            .map(|s| {
                s.iter()
                    .filter(|(_, w)| *w != 0.0)
                    .map(|(k, w)| (offset(*k), *w))
                    .collect()
            })
            .collect();
        // the symmetrised translated kernel on every offset the stencils span
        let reach = stencils
            .iter()
            .flatten()
            .fold(0_i64, |m, ((di, dj), _)| m.max(di.abs()).max(dj.abs()));
        let span = 2 * reach;
        let g = |di: i64, dj: i64| -> f64 {
            let (mut i, j) = (ic + di, jc + dj);
            if periodic[0] {
                i = i.rem_euclid(nx);
            }
            if (0..nx).contains(&i) && (0..ny).contains(&j) {
                column[(j * nx + i) as usize]
            } else {
                0.0
            }
        };
        let width = 2 * span + 1;
        let kernel: Vec<f64> = (0..width * width)
            .map(|k| {
                let (di, dj) = (k % width - span, k / width - span);
                0.5 * (g(di, dj) + g(-di, -dj))
            })
            .collect();
        let at = |a: (i64, i64), b: (i64, i64)| {
            kernel[((a.1 - b.1 + span) * width + a.0 - b.0 + span) as usize]
        };
        let mut s0 = vec![0.0; packed_len(n)];
        for k in 0..n {
            for l in 0..=k {
                let mut v = 0.0;
                for (a, wa) in &stencils[k] {
                    for (b, wb) in &stencils[l] {
                        v += wa * wb * at(*a, *b);
                    }
                }
                s0[packed_index(k, l)] = v;
            }
        }
        cholesky(&mut s0, n).ok()?;
        Some(s0)
    }

    /// The `Green` preconditioner for this step: `factor` (from
    /// [`RigidBody::green_factor`], perhaps of an earlier step with the same
    /// [`GreenGeometry`]) and this step's body term R D Rᵀ, D from `dt`,
    /// added by the Woodbury formula.
    pub fn green_block(&self, factor: std::sync::Arc<Vec<f64>>, dt: f64) -> GreenBlock {
        assert_eq!(
            factor.len(),
            packed_len(self.points.len()),
            "a Green factor of another geometry"
        );
        self.woodbury(Base::Shared(factor), dt)
    }

    /// The `Green` preconditioner of a `Direct` solve: the exact block's
    /// `factor` on `geometry` (from `exact_block::exact_factor`), through the
    /// correspondence `index` of this body's points to the reference points
    /// ([`ExactGeometry::map`]), each point without one by the inverse of
    /// its own 2 × 2 block (`own`), and the body term by Woodbury.
    pub fn exact_block(
        &self,
        factor: std::sync::Arc<Vec<f64>>,
        geometry: &ExactGeometry,
        index: Vec<Option<usize>>,
        own: &dyn Fn(usize) -> [[f64; 2]; 2],
        dt: f64,
    ) -> GreenBlock {
        let n_ref = geometry.points();
        assert_eq!(
            factor.len(),
            packed_len(2 * n_ref),
            "an exact factor of another geometry"
        );
        let jacobi = index
            .iter()
            .enumerate()
            .map(|(k, p)| match p {
                Some(_) => [[0.0; 2]; 2],
                None => {
                    let [[a, b], [c, d]] = own(k);
                    let det = a * d - b * c;
                    if det > 0.0 && a > 0.0 {
                        [[d / det, -b / det], [-c / det, a / det]]
                    } else {
                        [[0.0; 2]; 2]
                    }
                }
            })
            .collect();
        let unused = Unused::new(&factor, &index, n_ref);
        let base = Base::Tensor {
            factor,
            index,
            jacobi,
            n_ref,
            unused,
        };
        self.woodbury(base, dt)
    }

    /// The block (B⁻¹ + R D Rᵀ)⁻¹ = B − B R (D⁻¹ + Rᵀ B R)⁻¹ Rᵀ B for the
    /// base B ≈ S₀⁻¹ and this step's body term.
    fn woodbury(&self, base: Base, dt: f64) -> GreenBlock {
        let n = self.points.len();
        let modes = self.rigid_modes();
        let mut y = modes.clone();
        for v in &mut y {
            base.apply(v);
        }
        let small = if dt > 0.0 {
            let dinv = [self.mass / dt, self.mass / dt, self.inertia / dt];
            let a: [[f64; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    let ry: f64 = modes[i].iter().zip(&y[j]).map(|(r, v)| r.dot(*v)).sum();
                    ry + if i == j { dinv[i] } else { 0.0 }
                })
            });
            // the inverse, column by column
            let cols: [[f64; 3]; 3] = std::array::from_fn(|j| {
                crate::linalg::solve_dense(a, std::array::from_fn(|i| f64::from(u8::from(i == j))))
            });
            std::array::from_fn(|i| std::array::from_fn(|j| cols[j][i]))
        } else {
            [[0.0; 3]; 3]
        };
        GreenBlock {
            n,
            base,
            modes,
            y,
            small,
        }
    }

    /// C u: the P1 values of `u` at the collocation points.
    pub fn collocate(&self, u: &[DVec2], out: &mut Vec<DVec2>) {
        out.clear();
        out.extend(
            self.stencil
                .iter()
                .map(|s| s.iter().map(|(k, w)| u[*k] * *w).sum::<DVec2>()),
        );
    }

    /// rhs += Cᵀ λ: each multiplier scattered onto its triangle's nodes.
    pub fn scatter(&self, lambda: &[DVec2], rhs: &mut [DVec2]) {
        for (s, l) in self.stencil.iter().zip(lambda) {
            for (k, w) in s {
                rhs[*k] += *l * *w;
            }
        }
    }

    /// Σ_k λ_k and Σ_k λ_k·(x_k − G)^⊥ of the multipliers `lambda`.
    pub fn load(&self, lambda: &[DVec2]) -> (DVec2, f64) {
        lambda
            .iter()
            .enumerate()
            .fold((DVec2::ZERO, 0.0), |(s, t), (k, l)| {
                (s + *l, t + l.dot(self.arm(k)))
            })
    }

    /// The rigid modes at the points: translation in x, in y, and the
    /// rotation (x_k − G)^⊥.
    pub fn rigid_modes(&self) -> [Vec<DVec2>; 3] {
        let n = self.points.len();
        [
            vec![DVec2::X; n],
            vec![DVec2::Y; n],
            (0..n).map(|k| self.arm(k)).collect(),
        ]
    }

    /// (x_k − G)^⊥ = (−(y_k − G_y), x_k − G_x).
    #[inline]
    pub fn arm(&self, k: usize) -> DVec2 {
        (self.points[k] - self.centre).perp()
    }

    /// The largest |x_k − G| over the collocation points.
    pub fn reach(&self) -> f64 {
        self.points
            .iter()
            .fold(0.0_f64, |m, x| m.max((*x - self.centre).length()))
    }

    /// The rigid velocity V + ω (x_k − G)^⊥ at point k.
    #[inline]
    pub fn rigid_velocity(&self, v: DVec2, omega: f64, k: usize) -> DVec2 {
        v + self.arm(k) * omega
    }
}

impl RigidBody {
    /// The rigid-body projection of docs/method.md §7c step 6 ([2.2.78]–[2.2.79]):
    /// the smallest change of `u` in the lumped-mass norm, u += M⁻¹ Cᵀ λ,
    /// that makes its values at the collocation points a rigid motion
    /// V + ω (x_k − G)^⊥, with multipliers of zero net force and torque
    /// (λ ∈ Λ₀), so the fluid's linear and angular momentum are kept and
    /// (V, ω) is their momentum fit. With G = C M⁻¹ Cᵀ and R the rigid
    /// modes at the points: λ = G⁻¹(R ξ − C u), Rᵀλ = 0, so
    /// (Rᵀ G⁻¹ R) ξ = Rᵀ G⁻¹ C u, a 3 × 3 system after four solves with G
    /// (Jacobi-preconditioned CG; G couples only points that share a node).
    /// M is `mesh`'s lumped mass; Dirichlet nodes are not changed. Returns
    /// (V, ω) and the rms defect left, relative to the largest rigid speed.
    pub fn project_rigid(&self, mesh: &Mesh, u: &mut [DVec2]) -> (DVec2, f64, f64) {
        let n = self.points.len();
        let nx = mesh.nodes[0];
        let inv = |k: usize| {
            let (i, j) = (k % nx, k / nx);
            if mesh.is_dirichlet(i, j) {
                0.0
            } else {
                1.0 / mesh.mass(i, j)
            }
        };
        let g = gram_rows(mesh, &self.stencil, &inv, 0.0);
        let apply = |lam: &[DVec2], out: &mut Vec<DVec2>| {
            out.resize(n, DVec2::ZERO);
            apply_rows(&g, lam, out);
        };
        let diag: Vec<f64> = g
            .iter()
            .enumerate()
            .map(|(k, row)| row.iter().find(|(l, _)| *l == k).map_or(0.0, |(_, v)| *v))
            .collect();
        let dot = |a: &[DVec2], b: &[DVec2]| a.iter().zip(b).map(|(x, y)| x.dot(*y)).sum::<f64>();
        // x = G⁻¹ b by preconditioned CG
        let solve = |b: &[DVec2]| -> Vec<DVec2> {
            let precond = |r: &[DVec2]| -> Vec<DVec2> {
                r.iter()
                    .zip(&diag)
                    .map(|(x, d)| if *d > 0.0 { *x / *d } else { DVec2::ZERO })
                    .collect()
            };
            let norm0 = dot(b, b).sqrt();
            let mut x = vec![DVec2::ZERO; n];
            let mut r = b.to_vec();
            let mut z = precond(&r);
            let mut w = z.clone();
            let mut rz = dot(&r, &z);
            let mut q = Vec::new();
            for _ in 0..(4 * n).max(50) {
                if dot(&r, &r).sqrt() <= 1e-13 * norm0 {
                    break;
                }
                apply(&w, &mut q);
                let wq = dot(&w, &q);
                if !(wq > 0.0) {
                    break;
                }
                let a = rz / wq;
                for k in 0..n {
                    x[k] += w[k] * a;
                    r[k] -= q[k] * a;
                }
                z = precond(&r);
                let rz_new = dot(&r, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                for k in 0..n {
                    w[k] = z[k] + w[k] * beta;
                }
            }
            x
        };
        let modes = self.rigid_modes();
        let gm: Vec<Vec<DVec2>> = modes.iter().map(|m| solve(m)).collect();
        let mut at = Vec::new();
        self.collocate(u, &mut at);
        let gu = solve(&at);
        let mut a = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = dot(&modes[i], &gm[j]);
            }
        }
        let b: [f64; 3] = std::array::from_fn(|i| dot(&modes[i], &gu));
        let xi = crate::linalg::solve_dense(a, b);
        let lam: Vec<DVec2> = (0..n)
            .map(|k| gm[0][k] * xi[0] + gm[1][k] * xi[1] + gm[2][k] * xi[2] - gu[k])
            .collect();
        for (s, l) in self.stencil.iter().zip(&lam) {
            for (node, wgt) in s {
                u[*node] += *l * (*wgt * inv(*node));
            }
        }
        let (v, omega) = (DVec2::new(xi[0], xi[1]), xi[2]);
        self.collocate(u, &mut at);
        let scale = (0..n)
            .map(|k| self.rigid_velocity(v, omega, k).length())
            .fold(0.0_f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let defect = (at
            .iter()
            .enumerate()
            .map(|(k, x)| (*x - self.rigid_velocity(v, omega, k)).length_squared())
            .sum::<f64>()
            / n.max(1) as f64)
            .sqrt()
            / scale;
        (v, omega, defect)
    }
}

/// The factored `Green` multiplier preconditioner of one body
/// ([`RigidBody::green_block`], [`RigidBody::exact_block`]).
#[derive(Clone, Debug)]
pub struct GreenBlock {
    n: usize,
    /// B ≈ S₀⁻¹.
    base: Base,
    /// The rigid modes R at the points (x, y translation and rotation).
    modes: [Vec<DVec2>; 3],
    /// B R.
    y: [Vec<DVec2>; 3],
    /// (D⁻¹ + Rᵀ B R)⁻¹.
    small: [[f64; 3]; 3],
}

/// The base B of a [`GreenBlock`].
#[derive(Clone, Debug)]
enum Base {
    /// The Cholesky factor of the n × n block both components share.
    Shared(std::sync::Arc<Vec<f64>>),
    /// The Cholesky factor of a reference geometry's 2n × 2n block, the
    /// reference point of each point (`index`), the inverse 2 × 2 block
    /// of each point without one, and the reference points without a
    /// point taken out ([`Unused`]).
    Tensor {
        factor: std::sync::Arc<Vec<f64>>,
        index: Vec<Option<usize>>,
        jacobi: Vec<[[f64; 2]; 2]>,
        n_ref: usize,
        unused: Option<Unused>,
    },
}

/// The reference points a body has no point for, taken out of a
/// reference factor's inverse: with S₀⁻¹ = B and N their unknowns,
/// (S₀)_UU⁻¹ = B_UU − B_UN (B_NN)⁻¹ B_NU, the exact inverse of the block of
/// the points the body does use (applying B alone leaves the unused
/// points' multipliers free, and they take up part of the answer).
#[derive(Clone, Debug)]
struct Unused {
    /// N's unknowns in the reference's numbering.
    at: Vec<usize>,
    /// B's columns at N, one after another.
    columns: Vec<f64>,
    /// B_NN, LU-factored, and its pivots.
    lu: Vec<f64>,
    pivots: Vec<usize>,
}

impl Unused {
    /// The unknowns of the reference points no point of `index` maps to,
    /// and B's columns there (`None` when every reference point is used).
    fn new(factor: &[f64], index: &[Option<usize>], n_ref: usize) -> Option<Unused> {
        let mut used = vec![false; n_ref];
        index.iter().flatten().for_each(|p| used[*p] = true);
        let at: Vec<usize> = (0..n_ref)
            .filter(|p| !used[*p])
            .flat_map(|p| [2 * p, 2 * p + 1])
            .collect();
        if at.is_empty() {
            return None;
        }
        let m = 2 * n_ref;
        let mut columns = vec![0.0; at.len() * m];
        for (c, col) in at.iter().zip(columns.chunks_mut(m)) {
            col[*c] = 1.0;
            cholesky_solve(factor, m, col);
        }
        let q = at.len();
        let mut lu = vec![0.0; q * q];
        for (r, i) in at.iter().enumerate() {
            for c in 0..q {
                lu[r * q + c] = columns[c * m + i];
            }
        }
        let pivots = lu_factor(&mut lu, q).ok()?;
        Some(Unused {
            at,
            columns,
            lu,
            pivots,
        })
    }

    /// y ← y − B_·N (B_NN)⁻¹ y_N, for y = B x with x zero on N.
    fn apply(&self, y: &mut [f64]) {
        let mut t: Vec<f64> = self.at.iter().map(|i| y[*i]).collect();
        lu_solve(&self.lu, &self.pivots, &mut t);
        for (col, tc) in self.columns.chunks(y.len()).zip(&t) {
            for (yi, ci) in y.iter_mut().zip(col) {
                *yi -= ci * tc;
            }
        }
    }
}

impl Base {
    /// v = B v.
    fn apply(&self, v: &mut [DVec2]) {
        match self {
            Base::Shared(factor) => cholesky_solve(factor, v.len(), v),
            Base::Tensor {
                factor,
                index,
                jacobi,
                n_ref,
                unused,
            } => {
                let mut flat = vec![0.0; 2 * n_ref];
                for (x, p) in v.iter().zip(index) {
                    if let Some(p) = p {
                        flat[2 * p] = x.x;
                        flat[2 * p + 1] = x.y;
                    }
                }
                cholesky_solve(factor, 2 * n_ref, &mut flat);
                if let Some(unused) = unused {
                    unused.apply(&mut flat);
                }
                for ((x, p), j) in v.iter_mut().zip(index).zip(jacobi) {
                    *x = match p {
                        Some(p) => DVec2::new(flat[2 * p], flat[2 * p + 1]),
                        None => {
                            DVec2::new(j[0][0] * x.x + j[0][1] * x.y, j[1][0] * x.x + j[1][1] * x.y)
                        }
                    };
                }
            }
        }
    }
}

impl GreenBlock {
    /// z = (B⁻¹ + R D Rᵀ)⁻¹ r.
    pub fn apply(&self, r: &[DVec2], z: &mut [DVec2]) {
        debug_assert_eq!(r.len(), self.n);
        z.copy_from_slice(r);
        self.base.apply(z);
        let t: [f64; 3] = std::array::from_fn(|i| {
            self.modes[i]
                .iter()
                .zip(z.iter())
                .map(|(m, v)| m.dot(*v))
                .sum()
        });
        let c: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| self.small[i][j] * t[j]).sum());
        for (k, v) in z.iter_mut().enumerate() {
            *v -= self.y[0][k] * c[0] + self.y[1][k] * c[1] + self.y[2][k] * c[2];
        }
    }
}

/// The lattice of the `Direct` multiplier preconditioner's reference
/// poses, in h (`super::exact_block`).
pub const EXACT_SNAP: f64 = 0.125;

/// What identifies an [`ExactGeometry`]'s factor: the interior nodes'
/// offsets from the anchor node, the pose in lattice units (x from the
/// anchor where x is periodic, absolute otherwise), the number of boundary
/// points and the bits of the shape's bounding radius.
pub type ExactKey = (Vec<(i64, i64)>, [i64; 3], usize, u64);

/// The reference geometry the `Green` preconditioner of a `Direct` solve
/// is factored on: the body at its pose snapped to [`EXACT_SNAP`], anchored
/// at an even column so that, x being periodic, every pose two columns
/// apart shares the factor (the saddle system is invariant under shifts by
/// one pressure cell).
#[derive(Clone, Debug)]
pub struct ExactGeometry {
    pub key: ExactKey,
    /// The P1 stencils of the reference points: interior nodes, then the
    /// boundary points.
    pub stencil: Vec<[(usize, f64); 3]>,
    /// The reference interior nodes' offsets from the anchor → their index.
    index: std::collections::BTreeMap<(i64, i64), usize>,
    /// The anchor node (unwrapped column, row).
    anchor: (i64, i64),
    interior: usize,
    /// Where node (0, 0) is \[m\].
    origin: DVec2,
}

impl ExactGeometry {
    /// The reference geometry of `particle` (`super::exact_block`). Where x is
    /// periodic it is built at the anchor's canonical place, column 0 (its
    /// stencils wrap across the seam), so that its factor is a function of
    /// the key alone, to the bit, wherever along x it is first needed: a
    /// resumed run factors what the uninterrupted one had cached.
    pub fn new(particle: &RigidParticle, mesh: &Mesh, origin: DVec2, depth: f64) -> Self {
        let h = mesh.h;
        let r = particle.shape.bounding_radius();
        let c = (particle.centre - origin) / h;
        let snap = |v: f64| (v / EXACT_SNAP).round() as i64;
        let (cx, cy) = (snap(c.x), snap(c.y));
        // the anchor: an even column at or below the snapped centre
        let per_two = (2.0 / EXACT_SNAP).round() as i64;
        let anchor = if mesh.periodic()[0] {
            2 * cx.div_euclid(per_two)
        } else {
            0
        };
        let reduced = cx - anchor * per_two / 2;
        let turn = EXACT_SNAP * h / r;
        let angle = (frame_angle(particle) / turn).round() as i64;
        let mut reference = particle.clone();
        reference.centre = origin + DVec2::new(reduced as f64, cy as f64) * (EXACT_SNAP * h);
        reference.angle = angle as f64 * turn;
        let (points, interior) = collocation_points(&reference, mesh, origin, depth);
        let offsets: Vec<(i64, i64)> = points[..interior]
            .iter()
            .map(|x| {
                let q = ((*x - origin) / h).round();
                (q.x as i64, q.y as i64)
            })
            .collect();
        let index = offsets.iter().enumerate().map(|(k, o)| (*o, k)).collect();
        let stencil = points
            .iter()
            .map(|x| p1_stencil(mesh, origin, *x))
            .collect();
        ExactGeometry {
            key: (
                offsets,
                [reduced, cy, angle],
                points.len() - interior,
                r.to_bits(),
            ),
            stencil,
            index,
            anchor: (anchor, 0),
            interior,
            origin,
        }
    }

    /// The number of reference points.
    pub fn points(&self) -> usize {
        self.stencil.len()
    }

    /// For each of `body`'s points, the reference point it corresponds to:
    /// an interior node by its offset from the anchor, a boundary point by
    /// its index (when the counts agree); `None` where there is none.
    pub fn map(&self, body: &RigidBody, mesh: &Mesh) -> Vec<Option<usize>> {
        let origin = self.origin;
        let nb = self.stencil.len() - self.interior;
        let same_boundary = body.points.len() - body.interior == nb;
        (0..body.points.len())
            .map(|k| {
                if k < body.interior {
                    let q = ((body.points[k] - origin) / mesh.h).round();
                    let o = (q.x as i64 - self.anchor.0, q.y as i64 - self.anchor.1);
                    self.index.get(&o).copied()
                } else if same_boundary {
                    Some(self.interior + k - body.interior)
                } else {
                    None
                }
            })
            .collect()
    }
}

/// A body's multipliers kept from one step to the next.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LambdaGuess {
    by_node: std::collections::BTreeMap<usize, DVec2>,
    boundary: Vec<DVec2>,
}

impl LambdaGuess {
    /// Follows a window that moved `columns` fine columns right on a grid
    /// `nx` nodes wide: node (i, j) is now (i − columns, j); multipliers of
    /// nodes that left the grid are dropped.
    pub fn shift_columns(&mut self, columns: usize, nx: usize) {
        if columns == 0 {
            return;
        }
        let old = std::mem::take(&mut self.by_node);
        self.by_node = old
            .into_iter()
            .filter(|(k, _)| k % nx >= columns)
            .map(|(k, v)| (k - columns, v))
            .collect();
    }

    /// The multipliers kept: (grid node, λ) of the interior points in node
    /// order, and λ of the boundary points (what a checkpoint saves).
    pub fn parts(&self) -> (Vec<(usize, DVec2)>, &[DVec2]) {
        (
            self.by_node.iter().map(|(k, v)| (*k, *v)).collect(),
            &self.boundary,
        )
    }

    /// The guess made of [`LambdaGuess::parts`].
    pub fn from_parts(
        by_node: impl IntoIterator<Item = (usize, DVec2)>,
        boundary: Vec<DVec2>,
    ) -> Self {
        LambdaGuess {
            by_node: by_node.into_iter().collect(),
            boundary,
        }
    }
}

/// ∫_P |x − G|² dA per unit density: πa⁴/2 for a disk, πab(a² + b²)/4 for an ellipse.
fn second_moment(shape: &crate::rigid::ParticleShape) -> f64 {
    use crate::rigid::ParticleShape;
    match *shape {
        ParticleShape::Disk { radius } => std::f64::consts::PI * radius.powi(4) / 2.0,
        ParticleShape::Ellipse {
            semi_major: a,
            semi_minor: b,
        } => std::f64::consts::PI * a * b * (a * a + b * b) / 4.0,
    }
}

/// The angle of the frame `p`'s boundary points are fixed in: its own for
/// an ellipse, 0 for a disk. A disk's outline does not change as it turns:
/// its boundary points stay fixed in the lab frame, so a steadily spinning
/// disk keeps the same points and stencils and the last step's multipliers
/// remain a nearly exact start (a few iterations a step instead of ~100).
pub(super) fn frame_angle(p: &RigidParticle) -> f64 {
    match p.shape {
        crate::rigid::ParticleShape::Disk { .. } => 0.0,
        crate::rigid::ParticleShape::Ellipse { .. } => p.angle,
    }
}

/// The fine nodes inside the particle deeper than `depth`·h below its
/// boundary, in grid order, then boundary points about h apart,
/// counter-clockwise (body-fixed for an ellipse, lab-fixed for a disk);
/// and the number of the former.
pub fn collocation_points(
    p: &RigidParticle,
    mesh: &Mesh,
    origin: DVec2,
    depth: f64,
) -> (Vec<DVec2>, usize) {
    let h = mesh.h;
    let r = p.shape.bounding_radius();
    let lo = ((p.centre - origin - DVec2::splat(r)) / h).floor();
    let hi = ((p.centre - origin + DVec2::splat(r)) / h).ceil();
    let mut pts = Vec::new();
    for j in lo.y as i64..=hi.y as i64 {
        for i in lo.x as i64..=hi.x as i64 {
            let x = origin + DVec2::new(i as f64, j as f64) * h;
            if p.surface_point(x).1 < -depth * h {
                pts.push(x);
            }
        }
    }
    // boundary points: the outline's perimeter / h of them, at equal parameter steps
    let outline = p.shape.outline(p.centre, p.angle, 512);
    let perimeter: f64 = (0..outline.len())
        .map(|k| (outline[(k + 1) % outline.len()] - outline[k]).length())
        .sum();
    let n = ((perimeter / h).ceil() as usize).max(8);
    let interior = pts.len();
    pts.extend(p.shape.outline(p.centre, frame_angle(p), n));
    (pts, interior)
}

/// The [`GreenGeometry`] of `particle`, whose collocation `points` (the
/// first `interior` of them grid nodes) have the P1 `stencil`.
fn green_geometry(
    particle: &RigidParticle,
    mesh: &Mesh,
    origin: DVec2,
    points: &[DVec2],
    interior: usize,
    stencil: &[[(usize, f64); 3]],
) -> GreenGeometry {
    let h = mesh.h;
    let step = h / 16.0;
    let c = ((particle.centre - origin) / step).round();
    let turn = step / particle.shape.bounding_radius();
    let (angle, snapped_angle) = match particle.shape {
        // a disk's boundary points do not turn with it
        crate::rigid::ParticleShape::Disk { .. } => (0, 0.0),
        crate::rigid::ParticleShape::Ellipse { .. } => {
            let a = (particle.angle / turn).round();
            (a as i64, a * turn)
        }
    };
    let centre = origin + c * step;
    let q = ((centre - origin) / h).round();
    let periodic = mesh.periodic();
    let node: [usize; 2] = std::array::from_fn(|d| {
        let (v, n) = (q[d] as i64, mesh.nodes[d] as i64);
        if periodic[d] {
            v.rem_euclid(n) as usize
        } else {
            v.clamp(0, n - 1) as usize
        }
    });
    let boundary = particle
        .shape
        .outline(centre, snapped_angle, points.len() - interior);
    let mut snapped = stencil[..interior].to_vec();
    snapped.extend(boundary.iter().map(|x| p1_stencil(mesh, origin, *x)));
    GreenGeometry {
        key: (
            stencil[..interior].iter().map(|s| s[0].0).collect(),
            [c.x as i64, c.y as i64, angle],
            (node[0], node[1]),
        ),
        stencil: snapped,
    }
}

/// The three (node, weight) pairs of the P1 interpolant at `x`: the fine
/// triangle holding x (lower if its offset in the square has fx ≥ fy).
pub fn p1_stencil(mesh: &Mesh, origin: DVec2, x: DVec2) -> [(usize, f64); 3] {
    let q = (x - origin) / mesh.h;
    let periodic = mesh.periodic();
    let (i, j) = (q.x.floor(), q.y.floor());
    let (fx, fy) = (q.x - i, q.y - j);
    let wrap = |v: i64, d: usize| -> usize {
        let cells = mesh.cells[d] as i64;
        if periodic[d] {
            v.rem_euclid(cells) as usize
        } else {
            v.clamp(0, cells) as usize
        }
    };
    let (i, j) = (i as i64, j as i64);
    let node = |a: i64, b: i64| mesh.idx(wrap(a, 0), wrap(b, 1));
    if fx >= fy {
        [
            (node(i, j), 1.0 - fx),
            (node(i + 1, j), fx - fy),
            (node(i + 1, j + 1), fy),
        ]
    } else {
        [
            (node(i, j), 1.0 - fy),
            (node(i + 1, j + 1), fx),
            (node(i, j + 1), fy - fx),
        ]
    }
}

/// Sparse rows (point, entry) of a matrix on the collocation points.
pub type Rows = Vec<Vec<(usize, f64)>>;

/// z = R r for the sparse rows R.
pub fn apply_rows(rows: &Rows, r: &[DVec2], z: &mut [DVec2]) {
    for (row, zk) in rows.iter().zip(z.iter_mut()) {
        *zk = row.iter().map(|(l, v)| r[*l] * *v).sum();
    }
}

/// The rows of C N Cᵀ for the P1 stencils of the points, N a nodal operator
/// with `diag(node)` on the diagonal and `off` to each axis neighbour (none
/// when `off` is 0): points couple when their stencils share or neighbour a
/// node.
fn gram_rows(
    mesh: &Mesh,
    stencil: &[[(usize, f64); 3]],
    diag: &dyn Fn(usize) -> f64,
    off: f64,
) -> Rows {
    use std::collections::BTreeMap;
    let mut by_node: BTreeMap<usize, Vec<(usize, f64)>> = BTreeMap::new();
    for (k, s) in stencil.iter().enumerate() {
        for (n, w) in s {
            if *w != 0.0 {
                by_node.entry(*n).or_default().push((k, *w));
            }
        }
    }
    let [nx, ny] = mesh.nodes;
    let periodic = mesh.periodic();
    let neighbours = |n: usize| -> Vec<usize> {
        let (i, j) = ((n % nx) as i64, (n / nx) as i64);
        let mut v = Vec::with_capacity(4);
        for (di, dj) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
            let (mut a, mut b) = (i + di, j + dj);
            if periodic[0] {
                a = a.rem_euclid(nx as i64);
            }
            if periodic[1] {
                b = b.rem_euclid(ny as i64);
            }
            if (0..nx as i64).contains(&a) && (0..ny as i64).contains(&b) {
                v.push(b as usize * nx + a as usize);
            }
        }
        v
    };
    stencil
        .iter()
        .map(|s| {
            let mut row: BTreeMap<usize, f64> = BTreeMap::new();
            for (n, w) in s {
                let mut couple = |m: usize, h: f64| {
                    if let Some(list) = by_node.get(&m) {
                        for (l, wl) in list {
                            *row.entry(*l).or_default() += w * h * wl;
                        }
                    }
                };
                couple(*n, diag(*n));
                if off != 0.0 {
                    for m in neighbours(*n) {
                        couple(m, off);
                    }
                }
            }
            row.into_iter().collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reference point the body does not use is taken out exactly: the
    /// base then applies the inverse of the block of the points in use
    /// (the principal submatrix), not a restriction of the whole block's
    /// inverse. Checked against a dense solve of that submatrix, to
    /// round-off (1e-12 relative; the matrix's condition is about 10).
    #[test]
    fn an_unused_reference_point_is_taken_out_of_the_inverse() {
        let n_ref = 5;
        let m = 2 * n_ref;
        // a well-conditioned SPD matrix with every entry coupled
        let a = |i: usize, j: usize| {
            let d = (i as f64 - j as f64).abs();
            if i == j {
                4.0 + 0.1 * i as f64
            } else {
                0.9 / (1.0 + d * d)
            }
        };
        let mut factor = vec![0.0; packed_len(m)];
        for i in 0..m {
            for j in 0..=i {
                factor[packed_index(i, j)] = a(i, j);
            }
        }
        cholesky(&mut factor, m).expect("positive definite");
        // the body's four points are reference points 3, 0, 4, 1; 2 is unused
        let index = vec![Some(3), Some(0), Some(4), Some(1)];
        let used: Vec<usize> = index
            .iter()
            .flatten()
            .flat_map(|p| [2 * p, 2 * p + 1])
            .collect();
        let base = Base::Tensor {
            factor: std::sync::Arc::new(factor.clone()),
            index: index.clone(),
            jacobi: vec![[[0.0; 2]; 2]; index.len()],
            n_ref,
            unused: Unused::new(&factor, &index, n_ref),
        };
        let x: Vec<DVec2> = (0..index.len())
            .map(|k| DVec2::new(1.0 + k as f64, (k as f64).sin() - 0.5))
            .collect();
        let mut got = x.clone();
        base.apply(&mut got);
        // the submatrix's solve, by LU of the dense block
        let q = used.len();
        let mut sub: Vec<f64> = used
            .iter()
            .flat_map(|i| used.iter().map(move |j| a(*i, *j)))
            .collect();
        let pivots = lu_factor(&mut sub, q).expect("regular");
        let mut want: Vec<f64> = x.iter().flat_map(|v| [v.x, v.y]).collect();
        lu_solve(&sub, &pivots, &mut want);
        let size = want.iter().fold(0.0_f64, |s, w| s.max(w.abs()));
        for (k, v) in got.iter().enumerate() {
            for (c, g) in [v.x, v.y].into_iter().enumerate() {
                let w = want[2 * k + c];
                assert!(
                    (g - w).abs() <= 1e-12 * size,
                    "point {k}, component {c}: {g} against the submatrix's {w}"
                );
            }
        }
    }
}
