//! Stokes and quasi-Stokes problems by Uzawa conjugate gradients on the
//! pressure (docs/method.md §7a without particles, §7b step 3, Appendix A).
//!
//! Find u (= g on the Dirichlet nodes) and p with
//!
//! ```text
//! α M u + ν A u − Bᵀ p = M (α u* + f),    B u = 0,
//! ```
//!
//! α = ρ/Δt for the quasi-Stokes step of Navier–Stokes, α = 0 for steady
//! Stokes. Eliminating u leaves the Schur complement S = B (αM + νA)⁻¹ Bᵀ on
//! the pressure, solved by preconditioned CG; each iteration costs one fast
//! elliptic solve per velocity component. The preconditioner is Cahouet–
//! Chabard, P⁻¹ = ν M_p⁻¹ + α A_p⁻¹ (just ν M_p⁻¹ for steady Stokes), which
//! makes the iteration count (nearly) independent of h. The iteration starts
//! from the pressure passed in (the previous step's), or from its linear
//! extrapolation 2pⁿ − pⁿ⁻¹ when `extrapolate` is set, so a few iterations
//! suffice once the flow is developed.
//!
//! Convergence: the L²(Ω) norm of the discrete divergence (the L² projection
//! M_p⁻¹ B u on the pressure space) relative to ‖∇u‖ (or to the largest
//! speed, when that is larger: in a plug flow ‖∇u‖ ≈ 0), a dimensionless
//! measure of how far the field is from divergence-free.

use std::sync::Arc;

use glam::DVec2;
use rayon::prelude::*;

use super::parallel::{PAR_ELEMS, max_speed, rows_per_task};

use super::boundary::{Boundary, XBoundary};
use super::capacitance::{Capacitance, Field};
use super::direct::{FactorError, SchurFactor};
use super::dlm::{
    GREEN_MAX_POINTS, GreenBlock, GreenKey, MultiplierPreconditioner, RigidBody, Rows, apply_rows,
};
use super::elliptic::FastSolver;
use super::exact_block::ExactBlocks;
use super::fourier::FourierSaddle;
use super::mesh::Mesh;
use super::walled::WalledSaddle;

/// How the saddle system is solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Solver {
    /// Uzawa PCG on the pressure (the seed's; every boundary set).
    #[default]
    Uzawa,
    /// The saddle system solved exactly: by Fourier transforms where x is
    /// periodic (`super::fourier` for the doubly periodic box,
    /// `super::walled` with the Schur blocks of `super::direct` between
    /// walls), by
    /// the capacitance correction of a periodic embedding for non-periodic
    /// ends between walls (`super::capacitance`). With rigid bodies (x
    /// periodic), the one-shot CG with the exact pressure block as its
    /// preconditioner; non-periodic ends with bodies stay with Uzawa.
    Direct,
}

/// When the pressure iteration stops.
#[derive(Clone, Copy, Debug)]
pub struct SolverSettings {
    /// ‖M_p⁻¹ B u‖ / ‖∇u‖ at which the iteration stops.
    pub tolerance: f64,
    /// The iteration fails beyond this many iterations.
    pub max_iterations: usize,
    /// Start from the linear extrapolation 2pⁿ − pⁿ⁻¹ of the last two
    /// pressures instead of pⁿ (the seed's warm start).
    pub extrapolate: bool,
    /// The preconditioner of the rigid bodies' multipliers.
    pub multipliers: MultiplierPreconditioner,
    /// Uzawa, or the exact solve (used once [`StokesSolver::factorise`] has
    /// succeeded).
    pub solver: Solver,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tolerance: 1e-8,
            max_iterations: 200,
            extrapolate: true,
            multipliers: MultiplierPreconditioner::default(),
            solver: Solver::default(),
        }
    }
}

/// How a solve went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    pub iterations: usize,
    /// ‖M_p⁻¹ B u‖ / ‖∇u‖ of the returned field (recomputed from it).
    pub residual: f64,
    pub converged: bool,
    /// Bodies for which the `Green` multiplier preconditioner was asked
    /// but `Local` served: more than `GREEN_MAX_POINTS` collocation points,
    /// or a dense block that is not positive definite.
    pub local_fallbacks: usize,
}

/// The Uzawa solver for one (α, ν) on one mesh, with its factorisations and buffers.
pub struct StokesSolver {
    pub mesh: Mesh,
    alpha: f64,
    nu: f64,
    velocity: FastSolver,
    /// A_p for the Cahouet–Chabard preconditioner (α > 0 only).
    pressure_laplacian: Option<FastSolver>,
    // buffers
    rhs: Vec<DVec2>,
    grad: Vec<DVec2>,
    ubar: Vec<DVec2>,
    comp: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    w: Vec<f64>,
    sw: Vec<f64>,
    pz: Vec<f64>,
    /// The pressure of the previous solve (for the linear extrapolation guess).
    p_prev: Vec<f64>,
    fine: Vec<f64>,
    inv_coarse_mass: Vec<f64>,
    /// H⁻¹ e_c on the whole grid, for the `Green` multiplier preconditioner.
    column: Vec<f64>,
    /// The Dirichlet nodes, and A g of their values g (zero elsewhere): the
    /// lift of the boundary values into the right-hand side, with the bits
    /// of the g it was computed from (None: not yet computed).
    dirichlet: Vec<usize>,
    lift: Vec<DVec2>,
    lift_of: Option<Vec<[u64; 2]>>,
    /// Each body's (in order) last `Green` factorisation and the geometry
    /// it is of (`None` inside: that geometry's S₀ was not positive definite).
    green_cache: Vec<Option<GreenCached>>,
    /// The factorised Schur complement of the `Direct` solver.
    direct: Option<SchurFactor>,
    /// The exact multiplier blocks' responses and factors (`Direct` with
    /// rigid bodies, x periodic).
    exact: ExactBlocks,
    /// Doubly periodic: the whole saddle system in one pass of 2D FFTs
    /// (`Direct` without bodies).
    fourier: Option<FourierSaddle>,
    /// x periodic between walls: the saddle system in one pass of FFTs in x.
    walled: Option<WalledSaddle>,
    /// Non-periodic ends: the periodic embedding and its capacitance
    /// system (`Direct` without bodies).
    ends: Option<Box<EndSolve>>,
}

/// The exact solve of a window with non-periodic ends (`super::capacitance`).
struct EndSolve {
    /// The x-periodic solver of the window embedded in two more columns.
    periodic: StokesSolver,
    capacitance: Capacitance,
    z: Field,
    scratch: Field,
}

/// A `Green` factorisation and the geometry it is of (`None`: that
/// geometry's dense block was not positive definite).
type GreenCached = (GreenKey, Option<Arc<Vec<f64>>>);

impl StokesSolver {
    /// A solver for `α M + ν A`: `alpha` = ρ/Δt [kg/(m³ s)] (0 for steady
    /// Stokes), `nu` = µ [Pa s].
    pub fn new(mesh: Mesh, alpha: f64, nu: f64) -> Self {
        let h2 = mesh.h * mesh.h;
        let (_, n, ends) = mesh.velocity_unknowns();
        let velocity = FastSolver::new(n, ends, alpha * h2, nu);
        let pressure_laplacian = (alpha > 0.0).then(|| {
            let (_, n, ends) = mesh.pressure_unknowns();
            FastSolver::new(n, ends, 0.0, 1.0)
        });
        let inv_coarse_mass = (0..mesh.coarse_len())
            .map(|k| {
                let (i, j) = (k % mesh.coarse[0], k / mesh.coarse[0]);
                1.0 / mesh.coarse_mass(i, j)
            })
            .collect();
        let (nf, nc) = (mesh.len(), mesh.coarse_len());
        let dirichlet = (0..nf)
            .filter(|&k| mesh.is_dirichlet(k % mesh.nodes[0], k / mesh.nodes[0]))
            .collect();
        StokesSolver {
            alpha,
            nu,
            velocity,
            pressure_laplacian,
            rhs: vec![DVec2::ZERO; nf],
            grad: vec![DVec2::ZERO; nf],
            ubar: vec![DVec2::ZERO; nf],
            comp: Vec::new(),
            r: vec![0.0; nc],
            z: vec![0.0; nc],
            w: vec![0.0; nc],
            sw: vec![0.0; nc],
            pz: Vec::new(),
            p_prev: Vec::new(),
            fine: Vec::new(),
            inv_coarse_mass,
            column: Vec::new(),
            dirichlet,
            lift: vec![DVec2::ZERO; nf],
            lift_of: None,
            green_cache: Vec::new(),
            direct: None,
            exact: ExactBlocks::default(),
            fourier: None,
            walled: None,
            ends: None,
            mesh,
        }
    }

    /// Factorises for the `Direct` solver: the Schur complement
    /// S = B H⁻¹ Bᵀ by a column of velocity solves and the transforms
    /// (`super::direct`) where x is periodic, the 2D Fourier saddle solve
    /// too where y is (`super::fourier`), the periodic embedding and its
    /// capacitance system for non-periodic ends (`super::capacitance`).
    /// Fails for non-periodic ends without walls.
    pub fn factorise(&mut self) -> Result<(), FactorError> {
        if self.direct.is_some() || self.ends.is_some() {
            return Ok(());
        }
        if self.mesh.boundary.x != XBoundary::Periodic {
            return self.factorise_ends();
        }
        let mesh = &self.mesh;
        let (velocity, grad, ubar, comp, fine) = (
            &mut self.velocity,
            &mut self.grad,
            &mut self.ubar,
            &mut self.comp,
            &mut self.fine,
        );
        let factor = SchurFactor::new(mesh.coarse, mesh.periodic(), |w, out| {
            mesh.gradient(w, grad, fine);
            ubar.iter_mut().for_each(|u| *u = DVec2::ZERO);
            solve_velocity(mesh, velocity, grad, ubar, comp);
            mesh.divergence(ubar, out, fine);
        })?;
        self.direct = Some(factor);
        if mesh.periodic() == [true, false] {
            let (h, alpha, nu) = (mesh.h, self.alpha, self.nu);
            self.walled =
                Some(WalledSaddle::new(mesh, alpha * h * h, nu).map_err(FactorError::Probe)?);
        }
        if mesh.periodic() == [true, true] {
            let (h, alpha, nu) = (mesh.h, self.alpha, self.nu);
            self.fourier = Some(
                FourierSaddle::new(mesh.cells, h, alpha * h * h, nu).map_err(FactorError::Probe)?,
            );
        }
        Ok(())
    }

    /// Non-periodic ends: the window embedded in an x-periodic grid of two
    /// more columns, factorised, and the capacitance system of the
    /// difference (`super::capacitance`). Needs walls in y.
    fn factorise_ends(&mut self) -> Result<(), FactorError> {
        let mesh = &self.mesh;
        if mesh.boundary.periodic_y {
            return Err(FactorError::NotPeriodic);
        }
        let (h, alpha, nu) = (mesh.h, self.alpha, self.nu);
        let pad = padding(mesh.cells[0]);
        let embedding = Mesh::new(
            h,
            [mesh.cells[0] + pad, mesh.cells[1]],
            Boundary {
                x: XBoundary::Periodic,
                ..mesh.boundary
            },
        );
        let mut periodic = StokesSolver::new(embedding, alpha, nu);
        periodic.factorise()?;
        let c = periodic
            .direct
            .as_ref()
            .map_or(0.0, SchurFactor::regularisation);
        let capacitance = Capacitance::new(mesh, pad, alpha * h * h, nu, c, |z| {
            periodic.apply_inverse(&mut z.u, &mut z.p)
        })
        .map_err(FactorError::Probe)?;
        self.ends = Some(Box::new(EndSolve {
            periodic,
            capacitance,
            z: Field::default(),
            scratch: Field::default(),
        }));
        Ok(())
    }

    /// K̃⁻¹ in place, on an x-periodic mesh with walls, factorised: on entry
    /// `u` holds F (zero on the walls) and `p` holds g; on exit they hold
    /// the solution of H u − G p = F, B u + c 11ᵀ p = g (c the factor's
    /// [`SchurFactor::regularisation`]), with u zero on the walls.
    pub fn apply_inverse(&mut self, u: &mut [DVec2], p: &mut [f64]) {
        let factor = self.direct.as_ref().expect("factorised");
        let walled = self.walled.as_mut().expect("x periodic between walls");
        walled.solve(factor, u, p);
    }

    /// The exact solve x periodic between walls: the lifted F on the rows
    /// between the walls (the walls keep their Dirichlet values), −B g of
    /// the Dirichlet values g, one pass of [`WalledSaddle`].
    fn solve_walled(&mut self, u: &mut [DVec2], p: &mut [f64]) {
        self.dirichlet_divergence(u, p);
        let mesh = &self.mesh;
        for (k, (v, f)) in u.iter_mut().zip(&self.rhs).enumerate() {
            if !mesh.is_dirichlet(k % mesh.nodes[0], k / mesh.nodes[0]) {
                *v = *f;
            }
        }
        let factor = self.direct.as_ref().expect("factorised");
        self.walled
            .as_mut()
            .expect("factorised")
            .solve(factor, u, p);
    }

    /// `g` = −B of the Dirichlet values of `u` (zero elsewhere): the
    /// continuity equation's right-hand side for the unknowns.
    fn dirichlet_divergence(&mut self, u: &[DVec2], g: &mut [f64]) {
        let mesh = &self.mesh;
        for (k, b) in self.ubar.iter_mut().enumerate() {
            let (i, j) = (k % mesh.nodes[0], k / mesh.nodes[0]);
            *b = if mesh.is_dirichlet(i, j) {
                u[k]
            } else {
                DVec2::ZERO
            };
        }
        mesh.divergence(&self.ubar, g, &mut self.fine);
        g.iter_mut().for_each(|x| *x = -*x);
    }

    /// The exact solve of a window with non-periodic ends: the right-hand
    /// side (the lifted F on the unknowns, −B g of the Dirichlet values g)
    /// embedded, solved periodically and corrected by the capacitance
    /// system.
    fn solve_ends(&mut self, u: &mut [DVec2], p: &mut [f64]) {
        let mut g = std::mem::take(&mut self.r);
        self.dirichlet_divergence(u, &mut g);
        self.r = g;
        let mesh = &self.mesh;
        let ends = self.ends.as_mut().expect("factorised");
        let e = ends.periodic.mesh.clone();
        ends.z.u.clear();
        ends.z.u.resize(e.len(), DVec2::ZERO);
        for j in 0..mesh.nodes[1] {
            for i in 0..mesh.nodes[0] {
                if !mesh.is_dirichlet(i, j) {
                    ends.z.u[e.idx(i, j)] = self.rhs[mesh.idx(i, j)];
                }
            }
        }
        ends.z.p.clear();
        ends.z.p.resize(e.coarse_len(), 0.0);
        for (q, g) in self.r.iter().enumerate() {
            let (i, j) = (q % mesh.coarse[0], q / mesh.coarse[0]);
            ends.z.p[e.coarse_idx(i, j)] = *g;
        }
        let EndSolve {
            periodic,
            capacitance,
            z,
            scratch,
        } = &mut **ends;
        periodic.apply_inverse(&mut z.u, &mut z.p);
        capacitance.correct(z, scratch, |f| periodic.apply_inverse(&mut f.u, &mut f.p));
        for j in 0..mesh.nodes[1] {
            for i in 0..mesh.nodes[0] {
                if !mesh.is_dirichlet(i, j) {
                    u[mesh.idx(i, j)] = z.u[e.idx(i, j)];
                }
            }
        }
        for (q, v) in p.iter_mut().enumerate() {
            let (i, j) = (q % mesh.coarse[0], q / mesh.coarse[0]);
            *v = z.p[e.coarse_idx(i, j)];
        }
    }

    /// The bytes the `Direct` factorisation holds (0 before [`Self::factorise`]).
    pub fn factor_memory(&self) -> usize {
        self.ends
            .as_ref()
            .map_or(0, |e| e.periodic.factor_memory() + e.capacitance.memory())
            + self.direct.as_ref().map_or(0, SchurFactor::memory)
            + self.fourier.as_ref().map_or(0, FourierSaddle::memory)
            + self.walled.as_ref().map_or(0, WalledSaddle::memory)
    }

    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    pub fn viscosity(&self) -> f64 {
        self.nu
    }

    /// The previous solve's pressure, kept for the extrapolated start (empty
    /// before the first solve): state for checkpoints.
    pub fn pressure_history(&self) -> &[f64] {
        &self.p_prev
    }

    pub fn set_pressure_history(&mut self, p: Vec<f64>) {
        self.p_prev = p;
    }

    /// Solves the (quasi-)Stokes problem. On entry `u` holds the Dirichlet
    /// values on the Dirichlet nodes (its other values are ignored, unless
    /// α > 0: then `u` itself is u*), and `p` the starting pressure; `f` is
    /// the force density [N/m³] at the nodes. On return both hold the
    /// solution. The report says whether it converged; the fields are the
    /// last iterate either way.
    pub fn solve(
        &mut self,
        u: &mut [DVec2],
        p: &mut [f64],
        f: &[DVec2],
        settings: &SolverSettings,
    ) -> SolveReport {
        self.solve_with_bodies(u, p, f, &mut [], 0.0, settings)
    }

    /// [`StokesSolver::solve`] with rigid bodies (docs/method.md §7a, the one-shot
    /// Uzawa CG): the unknowns are p and the multipliers λ of every body, the
    /// momentum equation gains Cᵀλ, each body moves by
    /// Mp (V − Vⁿ)/Δt = F_r − Σ_k λ_k, Ip (ω − ωⁿ)/Δt = T_r − Σ_k λ_k·(x_k − G)^⊥,
    /// and the constraint u(x_k) = V + ω (x_k − G)^⊥ joins ∇·u = 0. The
    /// preconditioner is µ M_p⁻¹ (+ α A_p⁻¹) on the pressure and, on each
    /// body's multipliers, the one `settings.multipliers` names (the
    /// `super::dlm` module docs; the plain iteration of the seed crawls
    /// below a 1e-3 defect). Converged when
    /// both the relative divergence and the rms rigid-motion defect relative
    /// to the largest speed are below the tolerance. λ starts from the
    /// bodies' `lambda`.
    pub fn solve_with_bodies(
        &mut self,
        u: &mut [DVec2],
        p: &mut [f64],
        f: &[DVec2],
        bodies: &mut [RigidBody],
        dt: f64,
        settings: &SolverSettings,
    ) -> SolveReport {
        let exact = self.direct.is_some() || self.ends.is_some();
        if settings.solver == Solver::Direct && exact {
            return if bodies.is_empty() {
                self.solve_direct(u, p, f, settings)
            } else {
                self.solve_multipliers(u, p, f, bodies, dt, settings)
            };
        }
        let direct = settings.solver == Solver::Direct && self.direct.is_some();
        if settings.extrapolate && !direct {
            self.extrapolate_pressure(p);
        }
        self.assemble_rhs(u, f);
        let (entry, body_speed) = self.first_iterate(u, p, bodies);
        let (mut blocks, local_fallbacks) = self.body_blocks(u, bodies, dt, settings, false);
        let (grad, speed) = flow_scales(&self.mesh, u, body_speed);
        let (grad, speed) = match entry {
            Some((g, v)) => (grad.min(g), speed.min(v)),
            None => (grad, speed),
        };
        // ‖∇u‖, but never below the largest speed (both m/s in 2D): a plug
        // flow has ‖∇u‖ ≈ 0, and its divergence is small against its speed
        let scale = grad.max(speed);
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let speed = if speed > 0.0 { speed } else { 1.0 };
        let (iterations, residual) = self.conjugate_gradient(
            u,
            p,
            bodies,
            &mut blocks,
            dt,
            settings,
            (scale, speed),
            direct,
        );
        if self.mesh.boundary.pressure_has_constant_mode() {
            self.fix_gauge(p);
        }
        SolveReport {
            iterations,
            residual,
            converged: residual <= settings.tolerance,
            local_fallbacks,
        }
    }

    /// The exact solve without bodies: one pass of the doubly periodic, the
    /// walled or the capacitance solve.
    fn solve_direct(
        &mut self,
        u: &mut [DVec2],
        p: &mut [f64],
        f: &[DVec2],
        settings: &SolverSettings,
    ) -> SolveReport {
        self.assemble_rhs(u, f);
        let grad_sq = self.exact_pass(u, p);
        self.direct_report(u, settings, grad_sq)
    }

    /// The linear part of the solution operator, exactly: u, p of
    /// (α M + ν A) u + Bᵀp = M f, B u = 0 with zero Dirichlet values and no
    /// α u* term, without bodies (the semi-implicit coupling's products,
    /// `crate::coupling`). Needs [`Self::factorise`]; returns false (and
    /// leaves u, p alone) where there is no exact solve.
    pub fn solve_linear(&mut self, f: &[DVec2], u: &mut [DVec2], p: &mut [f64]) -> bool {
        if self.direct.is_none() && self.ends.is_none() {
            return false;
        }
        self.weigh_by_mass(None, f);
        u.par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .for_each(|x| *x = DVec2::ZERO);
        p.iter_mut().for_each(|x| *x = 0.0);
        self.exact_pass(u, p);
        true
    }

    /// The exact saddle solve of the assembled right-hand side `self.rhs`,
    /// the Dirichlet values being those of `u` on entry: u and p in place
    /// (p in the zero-mean gauge where the pressure has a constant mode);
    /// ‖∇u‖² where the doubly periodic pass gives it.
    fn exact_pass(&mut self, u: &mut [DVec2], p: &mut [f64]) -> Option<f64> {
        if let Some(fourier) = self.fourier.as_mut() {
            return Some(fourier.solve(&self.rhs, u, p));
        }
        if self.walled.is_some() {
            self.solve_walled(u, p);
        } else {
            self.solve_ends(u, p);
        }
        if self.mesh.boundary.pressure_has_constant_mode() {
            self.fix_gauge(p);
        }
        None
    }

    /// `Direct` with rigid bodies (docs/method.md Appendix B.1): CG on the
    /// multipliers alone, every product one exact saddle solve.
    ///
    /// For given λ the exact solve of H u − Bᵀ-side p = F + Cᵀλ, B u = 0
    /// gives u(λ), and each body's momentum balance gives V(λ), ω(λ); the
    /// rigid-motion defect g(λ) = C u(λ) − V(λ) − ω(λ)(x − G)^⊥ is affine in
    /// λ with the operator A = C S Cᵀ + R D Rᵀ (S the velocity block of the
    /// saddle system's inverse, symmetric and positive on the
    /// divergence-free fields; R D Rᵀ the bodies' own response), so CG
    /// applies, preconditioned by each body's block of `settings.multipliers`
    /// (`Green`: the dense inverse of C H⁻¹ Cᵀ + R D Rᵀ, which lacks only
    /// the incompressibility). The divergence is zero to round-off at
    /// every iterate, so the stopping test is the defect alone, relative to
    /// the largest speed as in the one-shot CG. λ starts from the bodies'
    /// `lambda`.
    fn solve_multipliers(
        &mut self,
        u: &mut [DVec2],
        p: &mut [f64],
        f: &[DVec2],
        bodies: &mut [RigidBody],
        dt: f64,
        settings: &SolverSettings,
    ) -> SolveReport {
        let body_speed = rigid_speed(bodies);
        // the flow's scale on entry (the last step's), as `first_iterate`
        let entry = flow_scales(&self.mesh, u, body_speed);
        self.assemble_rhs(u, f);
        for b in bodies.iter() {
            b.scatter(&b.lambda, &mut self.rhs);
        }
        self.exact_pass(u, p);
        let (mut blocks, local_fallbacks) = self.body_blocks(u, bodies, dt, settings, true);
        // the largest speed of the first iterate, or on entry where that is
        // smaller: a poor warm start drives spurious flow in the first
        // iterate (see `first_iterate`)
        let (_, speed) = flow_scales(&self.mesh, u, body_speed);
        let speed = if entry.1 > 0.0 {
            speed.min(entry.1)
        } else {
            speed
        };
        let speed = if speed > 0.0 { speed } else { 1.0 };
        // the product's fields: ū, p̄ of the exact solve of Cᵀw with zero
        // Dirichlet values, and the collocated ū
        let mut ubar = vec![DVec2::ZERO; u.len()];
        let mut pbar = vec![0.0; p.len()];
        let mut at = Vec::new();
        let mut residual = defect(&blocks, speed);
        let mut iterations = 0;
        while residual > settings.tolerance && iterations < settings.max_iterations {
            for blk in blocks.iter_mut() {
                blk.precondition();
                blk.w.copy_from_slice(&blk.z);
            }
            let mut rz = blocks.iter().map(BodyBlock::rz).sum::<f64>();
            loop {
                iterations += 1;
                self.rhs
                    .par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .for_each(|r| *r = DVec2::ZERO);
                for (b, blk) in bodies.iter().zip(&blocks) {
                    b.scatter(&blk.w, &mut self.rhs);
                }
                ubar.par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .for_each(|x| *x = DVec2::ZERO);
                self.exact_pass(&mut ubar, &mut pbar);
                let mut wq = 0.0;
                for (b, blk) in bodies.iter().zip(blocks.iter_mut()) {
                    wq += blk.respond(b, &ubar, dt, &mut at);
                }
                if !(wq > 0.0) {
                    break;
                }
                let rho = rz / wq;
                u.par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&ubar)
                    .for_each(|(u, b)| *u += *b * rho);
                p.par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&pbar)
                    .for_each(|(p, b)| *p += rho * b);
                for (b, blk) in bodies.iter_mut().zip(blocks.iter_mut()) {
                    blk.step(b, rho);
                }
                residual = defect(&blocks, speed);
                if residual <= settings.tolerance || iterations >= settings.max_iterations {
                    break;
                }
                for blk in blocks.iter_mut() {
                    blk.precondition();
                }
                let rz_new = blocks.iter().map(BodyBlock::rz).sum::<f64>();
                let beta = rz_new / rz;
                rz = rz_new;
                for blk in blocks.iter_mut() {
                    blk.new_direction(beta);
                }
            }
            // the true defect of the current fields: restart from it if the
            // recursively updated one has drifted below the tolerance alone
            for (b, blk) in bodies.iter().zip(blocks.iter_mut()) {
                blk.defect(b, u);
            }
            let true_residual = defect(&blocks, speed);
            let done = residual <= settings.tolerance && true_residual <= settings.tolerance;
            residual = true_residual;
            if done || !true_residual.is_finite() || iterations >= settings.max_iterations {
                break;
            }
        }
        if self.mesh.boundary.pressure_has_constant_mode() {
            self.fix_gauge(p);
        }
        SolveReport {
            iterations,
            residual,
            converged: residual <= settings.tolerance,
            local_fallbacks,
        }
    }

    /// The report of an exact solve: the divergence left, relative to the
    /// flow's scale (as Uzawa's), and no iterations; `grad_sq`: ‖∇u‖²
    /// where the solve has it already (else computed here).
    fn direct_report(
        &mut self,
        u: &[DVec2],
        settings: &SolverSettings,
        grad_sq: Option<f64>,
    ) -> SolveReport {
        let mesh = &self.mesh;
        mesh.divergence(u, &mut self.r, &mut self.fine);
        let (grad, speed) = match grad_sq {
            Some(g) => (g.sqrt(), max_speed(u)),
            None => flow_scales(mesh, u, 0.0),
        };
        let scale = grad.max(speed);
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let residual = self.divergence_norm() / scale;
        SolveReport {
            iterations: 0,
            residual,
            converged: residual <= settings.tolerance,
            local_fallbacks: 0,
        }
    }

    /// Starts from pⁿ + (pⁿ − pⁿ⁻¹): the pressure of a smoothly evolving
    /// flow, to first order in Δt (the converged answer is the same).
    fn extrapolate_pressure(&mut self, p: &mut [f64]) {
        if self.p_prev.len() == p.len() {
            for (q, old) in p.iter_mut().zip(self.p_prev.iter_mut()) {
                let cur = *q;
                *q = 2.0 * cur - *old;
                *old = cur;
            }
        } else {
            self.p_prev = p.to_vec();
        }
    }

    /// `rhs` = M (α u* + f), or M f without `u_star`.
    fn weigh_by_mass(&mut self, u_star: Option<&[DVec2]>, f: &[DVec2]) {
        let mesh = &self.mesh;
        let alpha = self.alpha;
        self.rhs
            .par_chunks_mut(mesh.nodes[0])
            .with_min_len(rows_per_task(mesh.nodes[0]))
            .enumerate()
            .for_each(|(j, row)| {
                for (i, o) in row.iter_mut().enumerate() {
                    let k = mesh.idx(i, j);
                    let g = u_star.map_or(f[k], |u| u[k] * alpha + f[k]);
                    *o = g * mesh.mass(i, j);
                }
            });
    }

    /// The right-hand side F = M (α u* + f) at the unknowns, less the lift
    /// −ν A g of the Dirichlet values (g = u on Dirichlet nodes, 0
    /// elsewhere); A g is kept while those values are the same to the bit.
    fn assemble_rhs(&mut self, u: &[DVec2], f: &[DVec2]) {
        self.weigh_by_mass(Some(u), f);
        let mesh = &self.mesh;
        // A g is kept while the Dirichlet values are the same to the bit
        // (a steady boundary: walls, an undisturbed profile at the ends)
        let bits = |v: DVec2| [v.x.to_bits(), v.y.to_bits()];
        let same = self.lift_of.as_ref().is_some_and(|of| {
            of.len() == self.dirichlet.len()
                && self
                    .dirichlet
                    .iter()
                    .zip(of)
                    .all(|(&k, b)| bits(u[k]) == *b)
        });
        if !same {
            self.ubar
                .par_chunks_mut(mesh.nodes[0])
                .with_min_len(rows_per_task(mesh.nodes[0]))
                .enumerate()
                .for_each(|(j, row)| {
                    for (i, g) in row.iter_mut().enumerate() {
                        *g = if mesh.is_dirichlet(i, j) {
                            u[mesh.idx(i, j)]
                        } else {
                            DVec2::ZERO
                        };
                    }
                });
            mesh.stiffness(&self.ubar, &mut self.lift);
            self.lift_of = Some(self.dirichlet.iter().map(|&k| bits(u[k])).collect());
        }
        // without Dirichlet nodes the lift is zero: nothing to subtract
        if self.dirichlet.is_empty() {
            return;
        }
        let nu = self.nu;
        self.rhs
            .par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .zip(&self.lift)
            .for_each(|(r, a)| *r -= *a * nu);
    }

    /// The first iterate u = H⁻¹ (F + Bᵀp + Cᵀλ), with the flow's scales on
    /// entry (with bodies) and the largest rigid speed.
    fn first_iterate(
        &mut self,
        u: &mut [DVec2],
        p: &[f64],
        bodies: &[RigidBody],
    ) -> (Option<(f64, f64)>, f64) {
        let mesh = &self.mesh;
        mesh.gradient(p, &mut self.grad, &mut self.fine);
        self.grad
            .par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .zip(&self.rhs)
            .for_each(|(g, r)| *g += *r);
        for b in bodies.iter() {
            b.scatter(&b.lambda, &mut self.grad);
        }
        // The residuals are relative to the flow's scales: ‖∇u‖ and the
        // largest speed (the bodies' rigid speeds Vⁿ, ωⁿ included). With
        // bodies these are taken of the flow on entry (the last step's) as
        // well as of the first iterate, and the smaller kept: a poor warm
        // start of the multipliers drives spurious flow in the first
        // iterate, and a tolerance relative to its inflated scale let the
        // solve stop early, feeding the error into the next step's start
        // (seen with the warm start `RigidBody::start_from` mends: the first
        // iterate's speed grew from 1e-2 to 1e2 m/s while the true one
        // stayed 1e-2). The rigid speeds are those on entry, not after the
        // warm start's load below, which kicks V and ω by Δt/Mp and Δt/Ip,
        // large for a small body.
        let body_speed = rigid_speed(bodies);
        let entry = (!bodies.is_empty())
            .then(|| flow_scales(mesh, u, body_speed))
            .filter(|(grad, speed)| *grad > 0.0 || *speed > 0.0);
        solve_velocity(mesh, &mut self.velocity, &self.grad, u, &mut self.comp);
        (entry, body_speed)
    }

    /// Each body moved by its momentum balance under its kept multipliers,
    /// and its block of the CG with the preconditioner `settings` names;
    /// with the count of bodies that fell back to `Local`.
    fn body_blocks(
        &mut self,
        u: &[DVec2],
        bodies: &mut [RigidBody],
        dt: f64,
        settings: &SolverSettings,
        exact: bool,
    ) -> (Vec<BodyBlock>, usize) {
        let (alpha, nu) = (self.alpha, self.nu);
        let (m, s) = (alpha * self.mesh.h * self.mesh.h, nu);
        let mut blocks: Vec<BodyBlock> = Vec::with_capacity(bodies.len());
        let mut local_fallbacks = 0;
        for b in bodies.iter_mut() {
            let (sl, tl) = b.load(&b.lambda);
            b.velocity += (b.force - sl) * (dt / b.mass);
            b.omega += (b.torque - tl) * (dt / b.inertia);
            // a `Direct` solve where x is periodic: the exact block of the
            // reference geometry; else, or should it not be positive
            // definite, the translated Green's function of H
            let k = blocks.len();
            let reference = b.exact.as_ref().filter(|g| {
                exact
                    && self.mesh.periodic()[0]
                    && settings.multipliers == MultiplierPreconditioner::Green
                    && g.points() <= GREEN_MAX_POINTS
            });
            let exact_block = reference.and_then(|geometry| {
                let mut blocks = std::mem::take(&mut self.exact);
                let mesh = self.mesh.clone();
                let block = blocks.block(&mesh, b, geometry, k, dt, &mut |node| {
                    self.stokes_columns(node)
                });
                self.exact = blocks;
                block
            });
            let green = match settings.multipliers {
                _ if exact_block.is_some() => exact_block,
                MultiplierPreconditioner::Green if b.points.len() <= GREEN_MAX_POINTS => {
                    if self.green_cache.len() <= k {
                        self.green_cache.resize(k + 1, None);
                    }
                    let hit = matches!(&self.green_cache[k], Some((key, _)) if *key == b.green.key);
                    if !hit {
                        green_column(
                            &self.mesh,
                            &mut self.velocity,
                            b.green.centre_node(),
                            &mut self.comp,
                            &mut self.column,
                        );
                        let factor = b.green_factor(&self.mesh, &self.column);
                        self.green_cache[k] = Some((b.green.key.clone(), factor.map(Arc::new)));
                    }
                    let factor = self.green_cache[k].as_ref().and_then(|(_, f)| f.clone());
                    factor.map(|f| b.green_block(f, dt))
                }
                _ => None,
            };
            let precond = match green {
                Some(g) => BlockPreconditioner::Green(Box::new(g)),
                None => {
                    local_fallbacks +=
                        usize::from(settings.multipliers == MultiplierPreconditioner::Green);
                    BlockPreconditioner::Local(b.preconditioner(&self.mesh, m, s))
                }
            };
            blocks.push(BodyBlock::new(b, u, precond));
        }
        (blocks, local_fallbacks)
    }

    /// The exact saddle solve's velocity response to a unit force along x
    /// and along y at grid node `node` (zero Dirichlet values).
    fn stokes_columns(&mut self, node: (usize, usize)) -> [Vec<DVec2>; 2] {
        let k = self.mesh.idx(node.0, node.1);
        let mut p = vec![0.0; self.mesh.coarse_len()];
        std::array::from_fn(|d| {
            self.rhs.iter_mut().for_each(|r| *r = DVec2::ZERO);
            self.rhs[k] = if d == 0 { DVec2::X } else { DVec2::Y };
            let mut u = vec![DVec2::ZERO; self.mesh.len()];
            self.exact_pass(&mut u, &mut p);
            u
        })
    }

    /// CG on (p, λ), restarted from the true residual when the recursively
    /// updated one has drifted below the tolerance alone: (iterations,
    /// residual), relative to `scales` (‖∇u‖ or the largest speed, and the
    /// largest speed for the rigid-motion defect).
    #[allow(clippy::too_many_arguments)]
    fn conjugate_gradient(
        &mut self,
        u: &mut [DVec2],
        p: &mut [f64],
        bodies: &mut [RigidBody],
        blocks: &mut [BodyBlock],
        dt: f64,
        settings: &SolverSettings,
        (scale, speed): (f64, f64),
        exact_pressure: bool,
    ) -> (usize, f64) {
        let mesh = &self.mesh;
        mesh.divergence(u, &mut self.r, &mut self.fine);
        self.r
            .par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .for_each(|x| *x = -*x);
        let mut residual = (self.divergence_norm() / scale).max(defect(blocks, speed));
        let mut iterations = 0;
        self.ubar
            .par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .for_each(|b| *b = DVec2::ZERO);
        let mut ubar_at = Vec::new();
        while residual > settings.tolerance && iterations < settings.max_iterations {
            self.precondition(exact_pressure);
            self.w.copy_from_slice(&self.z);
            for blk in blocks.iter_mut() {
                blk.precondition();
                blk.w.copy_from_slice(&blk.z);
            }
            let mut rz = dot(&self.r, &self.z) + blocks.iter().map(BodyBlock::rz).sum::<f64>();
            loop {
                iterations += 1;
                // ū = H⁻¹ (Bᵀ w1 + Cᵀ w2) (homogeneous); q = the operator applied to w
                let mesh = &self.mesh;
                mesh.gradient(&self.w, &mut self.grad, &mut self.fine);
                for (b, blk) in bodies.iter().zip(blocks.iter()) {
                    b.scatter(&blk.w, &mut self.grad);
                }
                solve_velocity(
                    mesh,
                    &mut self.velocity,
                    &self.grad,
                    &mut self.ubar,
                    &mut self.comp,
                );
                mesh.divergence(&self.ubar, &mut self.sw, &mut self.fine);
                let mut wq = dot(&self.w, &self.sw);
                for (b, blk) in bodies.iter().zip(blocks.iter_mut()) {
                    wq += blk.respond(b, &self.ubar, dt, &mut ubar_at);
                }
                if !(wq > 0.0) {
                    break;
                }
                let rho = rz / wq;
                p.par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&self.w)
                    .for_each(|(p, w)| *p += rho * w);
                u.par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&self.ubar)
                    .for_each(|(u, b)| *u += *b * rho);
                self.r
                    .par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&self.sw)
                    .for_each(|(r, s)| *r -= rho * s);
                for (b, blk) in bodies.iter_mut().zip(blocks.iter_mut()) {
                    blk.step(b, rho);
                }
                residual = (self.divergence_norm() / scale).max(defect(blocks, speed));
                if residual <= settings.tolerance || iterations >= settings.max_iterations {
                    break;
                }
                self.precondition(exact_pressure);
                for blk in blocks.iter_mut() {
                    blk.precondition();
                }
                let rz_new = dot(&self.r, &self.z) + blocks.iter().map(BodyBlock::rz).sum::<f64>();
                let beta = rz_new / rz;
                rz = rz_new;
                self.w
                    .par_iter_mut()
                    .with_min_len(PAR_ELEMS)
                    .zip(&self.z)
                    .for_each(|(w, z)| *w = z + beta * *w);
                for blk in blocks.iter_mut() {
                    blk.new_direction(beta);
                }
            }
            // the true residual of the current fields
            self.mesh.divergence(u, &mut self.r, &mut self.fine);
            self.r
                .par_iter_mut()
                .with_min_len(PAR_ELEMS)
                .for_each(|x| *x = -*x);
            for (b, blk) in bodies.iter().zip(blocks.iter_mut()) {
                blk.defect(b, u);
            }
            let true_residual = (self.divergence_norm() / scale).max(defect(blocks, speed));
            let done = residual <= settings.tolerance && true_residual <= settings.tolerance;
            residual = true_residual;
            if done || !true_residual.is_finite() {
                break;
            }
        }
        (iterations, residual)
    }

    /// The gauge: zero mean pressure.
    fn fix_gauge(&self, p: &mut [f64]) {
        let (mut s, mut m) = (0.0, 0.0);
        for (k, q) in p.iter().enumerate() {
            let w = 1.0 / self.inv_coarse_mass[k];
            s += w * q;
            m += w;
        }
        let mean = s / m;
        p.iter_mut().for_each(|q| *q -= mean);
    }

    /// ‖M_p⁻¹ r‖_{L²} = (Σ r_P² / M_P)^{1/2} of the coarse residual `r`.
    fn divergence_norm(&self) -> f64 {
        self.r
            .iter()
            .zip(&self.inv_coarse_mass)
            .map(|(r, m)| r * r * m)
            .sum::<f64>()
            .sqrt()
    }

    /// z = (ν M_p⁻¹ + α A_p⁻¹) r, or z = S⁻¹ r with `exact`.
    fn precondition(&mut self, exact: bool) {
        if exact && let Some(factor) = self.direct.as_mut() {
            factor.solve(&self.r, &mut self.z);
            return;
        }
        let nu = self.nu;
        self.z
            .par_iter_mut()
            .with_min_len(PAR_ELEMS)
            .zip(&self.r)
            .zip(&self.inv_coarse_mass)
            .for_each(|((z, r), m)| *z = nu * r * m);
        if let Some(ap) = &mut self.pressure_laplacian {
            let (start, n, _) = self.mesh.pressure_unknowns();
            let ncx = self.mesh.coarse[0];
            self.pz.resize(n[0] * n[1], 0.0);
            for j in 0..n[1] {
                for i in 0..n[0] {
                    self.pz[j * n[0] + i] = self.r[(start[1] + j) * ncx + start[0] + i];
                }
            }
            ap.solve(&mut self.pz);
            let alpha = self.alpha;
            for j in 0..n[1] {
                for i in 0..n[0] {
                    self.z[(start[1] + j) * ncx + start[0] + i] += alpha * self.pz[j * n[0] + i];
                }
            }
        }
    }
}

/// The padding of a window of `cx` cells in its periodic embedding: the
/// smallest even number ≥ 2 that leaves the embedding's coarse FFT length
/// (cx + pad)/2 without a prime factor above 13 (rustfft's fast kernels;
/// a larger one falls back to Bluestein's algorithm, several times slower:
/// 640 + 2 columns = 2 · 3 · 107).
fn padding(cx: usize) -> usize {
    let smooth = |mut n: usize| {
        for p in [2, 3, 5, 7, 11, 13] {
            while n.is_multiple_of(p) {
                n /= p;
            }
        }
        n == 1
    };
    (1..)
        .map(|k| 2 * k)
        .find(|pad| smooth((cx + pad) / 2))
        .unwrap_or(2)
}

/// The rms rigid-motion defect of the bodies' blocks relative to `speed`.
fn defect(blocks: &[BodyBlock], speed: f64) -> f64 {
    let (s, n) = blocks.iter().fold((0.0, 0usize), |(s, n), b| {
        (
            s + b.r.iter().map(|r| r.length_squared()).sum::<f64>(),
            n + b.r.len(),
        )
    });
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt() / speed
    }
}

/// (‖∇u‖, the largest of |u| and `body_speed`): the scales the one-shot
/// solve's residuals are measured against.
/// The largest rigid-motion speed of the bodies, |V| + |ω| reach.
fn rigid_speed(bodies: &[RigidBody]) -> f64 {
    bodies.iter().fold(0.0_f64, |m, b| {
        m.max(b.velocity.length() + b.omega.abs() * b.reach())
    })
}

fn flow_scales(mesh: &Mesh, u: &[DVec2], body_speed: f64) -> (f64, f64) {
    let speed = max_speed(u).max(body_speed);
    (mesh.gradient_norm_sq(u).sqrt(), speed)
}

/// Solves `(αM + νA) u = rhs` at the velocity unknowns, one component at a
/// time, writing the unknown nodes of `u` (its Dirichlet nodes are untouched).
pub fn solve_velocity(
    mesh: &Mesh,
    solver: &mut FastSolver,
    rhs: &[DVec2],
    u: &mut [DVec2],
    comp: &mut Vec<f64>,
) {
    let (start, n, _) = mesh.velocity_unknowns();
    comp.resize(n[0] * n[1], 0.0);
    // the component is picked by a closure, monomorphised per component,
    // not by index: `DVec2[c]` checks c at every node and keeps the copies
    // from vectorising
    fn gather(
        mesh: &Mesh,
        (start, n): ([usize; 2], [usize; 2]),
        rhs: &[DVec2],
        comp: &mut [f64],
        pick: impl Fn(&DVec2) -> f64 + Sync,
    ) {
        comp.par_chunks_mut(n[0])
            .with_min_len(rows_per_task(n[0]))
            .enumerate()
            .for_each(|(j, row)| {
                let first = mesh.idx(start[0], start[1] + j);
                for (o, v) in row.iter_mut().zip(&rhs[first..first + n[0]]) {
                    *o = pick(v);
                }
            });
    }
    fn scatter(
        mesh: &Mesh,
        (start, n): ([usize; 2], [usize; 2]),
        comp: &[f64],
        u: &mut [DVec2],
        put: impl Fn(&mut DVec2, f64) + Sync,
    ) {
        u.par_chunks_mut(mesh.nodes[0])
            .with_min_len(rows_per_task(mesh.nodes[0]))
            .enumerate()
            .skip(start[1])
            .take(n[1])
            .for_each(|(j, row)| {
                let src = &comp[(j - start[1]) * n[0]..(j - start[1] + 1) * n[0]];
                for (o, v) in row[start[0]..start[0] + n[0]].iter_mut().zip(src) {
                    put(o, *v);
                }
            });
    }
    let at = (start, n);
    gather(mesh, at, rhs, comp, |v| v.x);
    solver.solve(comp);
    scatter(mesh, at, comp, u, |o, v| o.x = v);
    gather(mesh, at, rhs, comp, |v| v.y);
    solver.solve(comp);
    scatter(mesh, at, comp, u, |o, v| o.y = v);
}

/// `column` = H⁻¹ e_c on the whole grid, H = αM + νA the velocity operator
/// of `solver` and c = `node` (i, j); zero on the Dirichlet nodes, and all
/// zero when c is one.
fn green_column(
    mesh: &Mesh,
    solver: &mut FastSolver,
    node: (usize, usize),
    comp: &mut Vec<f64>,
    column: &mut Vec<f64>,
) {
    let (start, n, _) = mesh.velocity_unknowns();
    column.clear();
    column.resize(mesh.len(), 0.0);
    let (i, j) = (node.0.wrapping_sub(start[0]), node.1.wrapping_sub(start[1]));
    if i >= n[0] || j >= n[1] {
        return;
    }
    comp.clear();
    comp.resize(n[0] * n[1], 0.0);
    comp[j * n[0] + i] = 1.0;
    solver.solve(comp);
    for (jj, row) in comp.chunks_exact(n[0]).enumerate() {
        let first = mesh.idx(start[0], start[1] + jj);
        column[first..first + n[0]].copy_from_slice(row);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The multiplier block of one body in the one-shot CG: residual r2_k =
/// −(u(x_k) − V − ω (x_k − G)^⊥), its preconditioned z, direction w, the
/// operator applied to w (q) and the body's velocity response (V̄, ω̄).
struct BodyBlock {
    r: Vec<DVec2>,
    z: Vec<DVec2>,
    w: Vec<DVec2>,
    q: Vec<DVec2>,
    vbar: DVec2,
    obar: f64,
    precond: BlockPreconditioner,
}

/// A body's multiplier preconditioner in the one-shot CG.
enum BlockPreconditioner {
    /// The rows of C H Cᵀ.
    Local(Rows),
    Green(Box<GreenBlock>),
}

impl BodyBlock {
    fn new(b: &RigidBody, u: &[DVec2], precond: BlockPreconditioner) -> Self {
        let n = b.points.len();
        let mut blk = BodyBlock {
            r: vec![DVec2::ZERO; n],
            z: vec![DVec2::ZERO; n],
            w: vec![DVec2::ZERO; n],
            q: vec![DVec2::ZERO; n],
            vbar: DVec2::ZERO,
            obar: 0.0,
            precond,
        };
        blk.defect(b, u);
        blk
    }

    /// r = −(C u − V − ω r⊥) for the body's current V, ω.
    fn defect(&mut self, b: &RigidBody, u: &[DVec2]) {
        let mut at = Vec::new();
        b.collocate(u, &mut at);
        for (k, r) in self.r.iter_mut().enumerate() {
            *r = b.rigid_velocity(b.velocity, b.omega, k) - at[k];
        }
    }

    /// z = P r.
    fn precondition(&mut self) {
        match &self.precond {
            BlockPreconditioner::Local(chc) => apply_rows(chc, &self.r, &mut self.z),
            BlockPreconditioner::Green(g) => g.apply(&self.r, &mut self.z),
        }
    }

    fn rz(&self) -> f64 {
        self.r.iter().zip(&self.z).map(|(r, z)| r.dot(*z)).sum()
    }

    /// The operator applied to the direction w, given ū (the fluid's
    /// response to Cᵀw, collocated into `at`): the body's own response
    /// (V̄, ω̄) = −(Δt/Mp Σ w, Δt/Ip Σ w·(x − G)^⊥) and q = C ū − V̄ − ω̄ r⊥;
    /// returns w·q.
    fn respond(&mut self, b: &RigidBody, ubar: &[DVec2], dt: f64, at: &mut Vec<DVec2>) -> f64 {
        let (sl, tl) = b.load(&self.w);
        self.vbar = -sl * (dt / b.mass);
        self.obar = -tl * (dt / b.inertia);
        b.collocate(ubar, at);
        for (k, q) in self.q.iter_mut().enumerate() {
            *q = at[k] - b.rigid_velocity(self.vbar, self.obar, k);
        }
        self.w.iter().zip(&self.q).map(|(w, q)| w.dot(*q)).sum()
    }

    /// w = z + β w.
    fn new_direction(&mut self, beta: f64) {
        self.w
            .iter_mut()
            .zip(&self.z)
            .for_each(|(w, z)| *w = *z + *w * beta);
    }

    /// λ += ρ w, (V, ω) += ρ (V̄, ω̄), r −= ρ q.
    fn step(&mut self, b: &mut RigidBody, rho: f64) {
        for (l, w) in b.lambda.iter_mut().zip(&self.w) {
            *l += *w * rho;
        }
        b.velocity += self.vbar * rho;
        b.omega += self.obar * rho;
        for (r, q) in self.r.iter_mut().zip(&self.q) {
            *r -= *q * rho;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::boundary::{Boundary, Flow, XBoundary};

    /// The lift of the Dirichlet values is kept while they are the same to
    /// the bit: a solver that solved with other wall and end values before
    /// must solve exactly as a fresh one (bit for bit, the same arithmetic),
    /// and keeping it with unchanged values must too.
    #[test]
    fn the_kept_dirichlet_lift_follows_the_boundary_values() {
        let b = Boundary {
            x: XBoundary::Dirichlet,
            periodic_y: false,
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        };
        let mesh = Mesh::new(1.0 / 16.0, [24, 12], b);
        let (alpha, nu) = (50.0, 1.0);
        // no pressure extrapolation: the kept solver's history would differ
        let settings = SolverSettings {
            extrapolate: false,
            ..SolverSettings::default()
        };
        let field = |s: f64| -> Vec<DVec2> {
            (0..mesh.len())
                .map(|k| {
                    let (i, j) = ((k % mesh.nodes[0]) as f64, (k / mesh.nodes[0]) as f64);
                    DVec2::new((0.3 * j + s).sin(), 0.2 * (0.5 * i - s).cos())
                })
                .collect()
        };
        let f = field(0.7);
        let mut kept = StokesSolver::new(mesh.clone(), alpha, nu);
        // the boundary values of s = 0, 1, 1 (unchanged), 2
        for (call, s) in [0.0, 1.0, 1.0, 2.0].into_iter().enumerate() {
            let u0 = field(s);
            let (mut u1, mut p1) = (u0.clone(), vec![0.0; mesh.coarse_len()]);
            let (mut u2, mut p2) = (u0.clone(), vec![0.0; mesh.coarse_len()]);
            kept.solve(&mut u1, &mut p1, &f, &settings);
            StokesSolver::new(mesh.clone(), alpha, nu).solve(&mut u2, &mut p2, &f, &settings);
            let same = u1
                .iter()
                .zip(&u2)
                .all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits())
                && p1.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same,
                "call {call} (s = {s}): the kept lift solves differently"
            );
        }
    }
}
