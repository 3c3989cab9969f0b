//! `NavierStokesStep`: one Lie step of Navier–Stokes (docs/method.md §7b).
//!
//! 1. advection ∂u/∂t + (uⁿ·∇)u = 0 over Δt by the wave-like equation method
//!    (docs/method.md §7d), in Q sub-steps set by `cfl`;
//! 2. quasi-Stokes ρ(uⁿ⁺¹ − u*)/Δt − µΔuⁿ⁺¹ + ∇pⁿ⁺¹ = f, ∇·uⁿ⁺¹ = 0, by
//!    Uzawa PCG with the Cahouet–Chabard preconditioner µ M_p⁻¹ + (ρ/Δt) A_p⁻¹,
//!    warm-started from the last pressure, or with `solver: Direct` exactly
//!    (`fluid::fourier`, `fluid::direct`, `fluid::capacitance`).
//!
//! 3. with rigid particles, docs/method.md §7c steps 5–7: half a step of each
//!    particle's motion, the rigid-body projection of the fluid at the
//!    predicted pose (the velocity at its collocation points set to the
//!    least-squares rigid fit V + ω (x − G)^⊥), and the second half step
//!    (see `move_particles`). The seed's scheme projects, advects and
//!    diffuses in separate fractional steps; here projection and diffusion
//!    are the one quasi-Stokes solve of step 2, as without particles.
//!
//! Records `NavierStokesStep.iterations`, `.residual`, `.advection_substeps`
//! and, with particles, `.rigid_defect` (the rms of the rigid-motion defect
//! left by the projection, relative to the largest rigid speed). A step
//! that would need more than `max_advection_substeps` sub-steps fails with
//! an error: the flow has blown up (an unstable Δt sends the speed, and
//! with it the sub-step count, up by orders of magnitude within steps).
//!
//! With `coupling: Implicit` the membrane force is taken at the new
//! positions, linearised: after the solve above, `cellflow::coupling`
//! solves for the nodes' displacement by GMRES and corrects the velocity
//! and pressure (docs/method.md B.2); it then also reads the membrane
//! positions and records `.coupling_iterations` and `.coupling_residual`.
//!
//! Reads: FluidGrid.force, boundary; Params.density, viscosity; Clock.dt;
//! RigidParticle pose, velocities, force.
//! Writes: FluidGrid.velocity, pressure; RigidParticle pose and velocities.

use crate::prelude::*;

/// Navier–Stokes step of the grid fluid.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavierStokesStep {
    /// Uzawa, or the exact Direct solve (`fluid::direct`, `fluid::fourier`,
    /// `fluid::capacitance`).
    pub solver: Solver,
    /// Stop when ‖M_p⁻¹ B u‖ / ‖∇u‖ is below this.
    pub tolerance: f64,
    /// Fail beyond this many Uzawa iterations.
    pub max_iterations: usize,
    /// Start the pressure iteration from 2pⁿ − pⁿ⁻¹ (true) or from pⁿ (false, the seed's).
    pub extrapolate_pressure: bool,
    /// Advection sub-steps satisfy τ |u|max √2 / h ≤ cfl.
    pub cfl: f64,
    /// Fail when a step would need more advection sub-steps than this: the
    /// flow has blown up (an unstable Δt), and the sub-steps, whose count
    /// grows with the speed, would otherwise run on for hours.
    pub max_advection_substeps: usize,
    /// Explicit (the seed's) or Implicit (`cellflow::coupling`).
    pub coupling: Coupling,
    /// Implicit: GMRES stops at this residual relative to the displacement its start predicts.
    pub coupling_tolerance: f64,
    /// Implicit: the step fails beyond this many GMRES products.
    pub coupling_max_iterations: usize,
    /// Implicit: the preconditioner is rebuilt every this many steps.
    pub coupling_refresh: u64,
    #[serde(skip)]
    solve: FluidSolve,
    #[serde(skip)]
    implicit: ImplicitCoupling,
    #[serde(skip)]
    advection: Advection,
    #[serde(skip)]
    dt: f64,
}

impl Default for NavierStokesStep {
    fn default() -> Self {
        let s = SolverSettings::default();
        NavierStokesStep {
            solver: s.solver,
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            extrapolate_pressure: s.extrapolate,
            cfl: 0.5,
            max_advection_substeps: 1000,
            coupling: Coupling::default(),
            coupling_tolerance: ImplicitSettings::default().tolerance,
            coupling_max_iterations: ImplicitSettings::default().max_iterations,
            coupling_refresh: ImplicitSettings::default().refresh,
            solve: FluidSolve::default(),
            implicit: ImplicitCoupling::default(),
            advection: Advection::default(),
            dt: 0.0,
        }
    }
}

impl NavierStokesStep {
    /// docs/method.md §7c steps 5–7 for every rigid particle, after the fluid step:
    /// half a step of the particle's predictor–corrector with its
    /// non-hydrodynamic force F (repulsion), the rigid-body projection of
    /// the fluid at the predicted pose ([`RigidBody::project_rigid`]: the
    /// velocity at its collocation points made rigid, V and ω its momentum
    /// fit), and the second half step. F is the force the force systems
    /// left on the particle at the start of the step (the seed re-evaluates
    /// it at each sub-step: the same when the particle's repulsion changes
    /// little over one Δt).
    fn move_particles(&self, world: &mut World, res: &mut Resources) {
        let Some(solver) = self.solve.solver() else {
            return;
        };
        let dt = self.dt;
        let mesh = &solver.mesh;
        let mut worst: f64 = 0.0;
        let mut any = false;
        for (_, p) in particles_mut(world) {
            any = true;
            let accel = p.force / (p.density * p.shape.area());
            // step 5: to t + Δt/2
            let v5 = p.velocity + accel * (0.5 * dt);
            p.centre += (p.velocity + v5) * (0.25 * dt);
            p.angle += p.angular_velocity * (0.5 * dt);
            // step 6: the rigid-body projection at the predicted pose
            let body = RigidBody::new(p, mesh, res.domain.origin, 1.0);
            let (v6, w6, defect) = body.project_rigid(mesh, &mut res.fluid.velocity);
            worst = worst.max(defect);
            // step 7: to t + Δt
            let v7 = v6 + accel * (0.5 * dt);
            p.centre += (v6 + v7) * (0.25 * dt);
            p.angle += w6 * (0.5 * dt);
            p.velocity = v7;
            p.angular_velocity = w6;
        }
        if any {
            res.counters.record("NavierStokesStep.rigid_defect", worst);
        }
    }
}

impl NavierStokesStep {
    /// The implicit coupling's settings, checked.
    fn implicit_settings(&self) -> Result<ImplicitSettings, SimError> {
        implicit_settings(
            self.name(),
            self.coupling_tolerance,
            self.coupling_max_iterations,
            self.coupling_refresh,
        )
    }
}

impl System for NavierStokesStep {
    fn name(&self) -> &'static str {
        "NavierStokesStep"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        if !(res.params.density > 0.0) || !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: format!(
                    "needs a positive density and 0 < cfl <= 1 (density {}, cfl {})",
                    res.params.density, self.cfl
                ),
            });
        }
        self.dt = res.clock.dt;
        let alpha = res.params.density / self.dt;
        self.implicit = ImplicitCoupling::new(self.implicit_settings()?);
        let implicit = self.coupling == Coupling::Implicit;
        self.solve.setup_factorised(
            "NavierStokesStep",
            res,
            alpha,
            self.solver,
            self.solver == Solver::Direct || implicit,
        )
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let settings = SolverSettings {
            solver: self.solver,
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            extrapolate: self.extrapolate_pressure,
            ..SolverSettings::default()
        };
        let res = &mut *ctx.res;
        let mesh = self.solve.mesh().ok_or_else(|| SimError::Setup {
            system: "NavierStokesStep".into(),
            message: "run before setup".into(),
        })?;
        let (q, vmax) = Advection::substeps(mesh, &res.fluid.velocity, self.dt, self.cfl);
        if q > self.max_advection_substeps {
            return Err(SimError::Step {
                system: "NavierStokesStep".into(),
                step: res.clock.step,
                message: format!(
                    "the flow's largest speed, {vmax:.3e} m/s, needs {} advection sub-steps at cfl = {}, \
                     more than max_advection_substeps = {}: the flow has blown up (is Δt too large for \
                     the membrane's stiffness?) or the limit is too low for this flow",
                    if q == usize::MAX {
                        "countless".to_string()
                    } else {
                        q.to_string()
                    },
                    self.cfl,
                    self.max_advection_substeps
                ),
            });
        }
        self.advection
            .advect_by_itself(mesh, &mut res.fluid.velocity, self.dt, q);
        res.counters
            .record("NavierStokesStep.advection_substeps", q as f64);
        let start = match self.coupling {
            Coupling::Implicit => self.implicit.start_force(ctx.world, res, &ctx.forces),
            Coupling::Explicit => None,
        };
        self.solve
            .solve_with_extra("NavierStokesStep", res, &mut [], &settings, start)?;
        if self.coupling == Coupling::Implicit {
            self.implicit.step(
                "NavierStokesStep",
                ctx.world,
                res,
                &mut self.solve,
                &ctx.forces,
                &mut [],
                &settings,
            )?;
        }
        self.move_particles(ctx.world, res);
        let n = res.fluid.len();
        ctx.processed(n);
        Ok(())
    }

    fn lifted_limits(&self) -> &'static [&'static str] {
        lifted_limits(self.coupling)
    }

    fn reads(&self) -> Access {
        coupled_reads(
            self.coupling,
            Access::FLUID | Access::PARTICLES | Access::DOMAIN,
        )
    }

    fn writes(&self) -> Access {
        Access::FLUID_VELOCITY
            | Access::FLUID_PRESSURE
            | Access::PARTICLE_MOTION
            | Access::DIAGNOSTICS
    }

    fn memory_estimate(&self, setup: &Setup) -> u64 {
        if self.solver == Solver::Direct || self.coupling == Coupling::Implicit {
            FluidSolve::factor_estimate(setup)
        } else {
            0
        }
    }

    fn save_state(&self) -> State {
        let mut s = self.solve.save_state();
        s.nest("coupling", self.implicit.save_state());
        s
    }

    fn load_state(&mut self, s: &State) -> Result<(), String> {
        self.solve.load_state(s)?;
        self.implicit.load_state(&s.sub("coupling"));
        Ok(())
    }
}

impl Configurable for NavierStokesStep {
    const DOC: &'static str = "Navier-Stokes step of the grid fluid (wave-like advection, then quasi-Stokes by Uzawa PCG)";
    const PARAMS: &'static [ParamDoc] = &[
        SOLVER_PARAMS[0],
        SOLVER_PARAMS[1],
        SOLVER_PARAMS[2],
        SOLVER_PARAMS[3],
        COUPLING_PARAMS[0],
        COUPLING_PARAMS[1],
        COUPLING_PARAMS[2],
        COUPLING_PARAMS[3],
        ParamDoc {
            name: "cfl",
            dim: Dim::None,
            doc: "advection sub-steps satisfy tau |u|max sqrt2 / h <= cfl (default 0.5)",
        },
        ParamDoc {
            name: "max_advection_substeps",
            dim: Dim::None,
            doc: "fail when a step needs more advection sub-steps than this: the flow has blown up (default 1000)",
        },
    ];
}
