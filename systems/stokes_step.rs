//! `StokesStep`: steady Stokes each step (docs/method.md §7a without particles).
//!
//! −µΔu + ∇p = f + f_body, ∇·u = 0, u = the undisturbed flow on Dirichlet
//! nodes, by Uzawa CG on the pressure (preconditioner µ M_p⁻¹), started from
//! the last pressures (extrapolated; see `extrapolate_pressure`), or with
//! `solver: Direct` exactly (0 iterations: `fluid::direct` where x is
//! periodic, `fluid::capacitance` for non-periodic ends between walls). Records `StokesStep.iterations` and
//! `StokesStep.residual` (‖M_p⁻¹Bu‖/‖∇u‖) each step.
//!
//! With rigid particles, the one-shot Uzawa CG of docs/method.md §7a (DLM/FD): each
//! particle's pose is first advanced by forward Euler with its last velocity,
//! then the multipliers at its collocation points make the fluid move rigidly
//! there, and its new velocity comes out of the same iteration (its
//! repulsion force and torque included). The multipliers start from the last
//! step's (by index on the boundary; by grid node inside while the interior
//! nodes stay the same, else from zero: see `RigidBody::start_from`).
//!
//! With `coupling: Implicit` the membrane force is taken at the new
//! positions, linearised: after the solve above, `cellflow::coupling`
//! solves for the nodes' displacement by GMRES and corrects the velocity
//! and pressure (docs/method.md B.2); it then also reads the membrane
//! positions and records `.coupling_iterations` and `.coupling_residual`.
//!
//! Reads: FluidGrid.force, boundary; Params.viscosity; RigidParticle force,
//! torque. Writes: FluidGrid.velocity, pressure; RigidParticle pose and velocities.

use crate::prelude::*;

/// Steady Stokes solve of the grid fluid.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StokesStep {
    /// Uzawa, or the exact Direct solve (`fluid::direct`, `fluid::fourier`,
    /// `fluid::capacitance`).
    pub solver: Solver,
    /// Stop when ‖M_p⁻¹ B u‖ / ‖∇u‖ is below this.
    pub tolerance: f64,
    /// Fail beyond this many Uzawa iterations.
    pub max_iterations: usize,
    /// Start the pressure iteration from 2pⁿ − pⁿ⁻¹ (true) or from pⁿ (false, the seed's).
    pub extrapolate_pressure: bool,
    /// Interior collocation nodes of a particle lie deeper than this many h
    /// below its surface (the seed: 0.5; see `fluid::dlm`).
    pub collocation_depth: f64,
    /// The preconditioner of the particles' multipliers (`Green`, the
    /// default, or `Local`; see `fluid::dlm`).
    pub multiplier_preconditioner: MultiplierPreconditioner,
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
    /// Each particle's multipliers from the last step (the warm start).
    #[serde(skip)]
    lambda: Vec<LambdaGuess>,
}

impl Default for StokesStep {
    fn default() -> Self {
        let s = SolverSettings::default();
        StokesStep {
            solver: s.solver,
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            extrapolate_pressure: s.extrapolate,
            collocation_depth: 1.0,
            multiplier_preconditioner: s.multipliers,
            coupling: Coupling::default(),
            coupling_tolerance: ImplicitSettings::default().tolerance,
            coupling_max_iterations: ImplicitSettings::default().max_iterations,
            coupling_refresh: ImplicitSettings::default().refresh,
            solve: FluidSolve::default(),
            implicit: ImplicitCoupling::default(),
            lambda: Vec::new(),
        }
    }
}

impl StokesStep {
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

impl System for StokesStep {
    fn name(&self) -> &'static str {
        "StokesStep"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        if !(self.collocation_depth >= 0.0) {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: format!(
                    "needs collocation_depth >= 0 (in units of h), got {}",
                    self.collocation_depth
                ),
            });
        }
        self.implicit = ImplicitCoupling::new(self.implicit_settings()?);
        let implicit = self.coupling == Coupling::Implicit;
        self.solve.setup_factorised(
            "StokesStep",
            res,
            0.0,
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
            multipliers: self.multiplier_preconditioner,
        };
        let res = &mut *ctx.res;
        let dt = res.clock.dt;
        let moved = self.solve.follow_window(&res.domain);
        for g in &mut self.lambda {
            g.shift_columns(moved, res.fluid.nodes[0]);
        }
        let solver = self.solve.solver().ok_or_else(|| SimError::Setup {
            system: "StokesStep".into(),
            message: "run before setup".into(),
        })?;
        // particles: predict the pose with the last velocity (forward Euler),
        // then solve for the new velocities at the new pose
        let depth = self.collocation_depth;
        let mut bodies: Vec<RigidBody> = particles_mut(ctx.world)
            .into_iter()
            .map(|(_, p)| {
                p.centre += p.velocity * dt;
                p.angle += p.angular_velocity * dt;
                let body = RigidBody::new(p, &solver.mesh, res.domain.origin, depth);
                match self.solver {
                    Solver::Direct => {
                        body.with_exact_reference(p, &solver.mesh, res.domain.origin, depth)
                    }
                    Solver::Uzawa => body,
                }
            })
            .collect();
        if self.lambda.len() != bodies.len() {
            // first step, or a particle left the window: start afresh
            self.lambda = vec![LambdaGuess::default(); bodies.len()];
        }
        for (b, g) in bodies.iter_mut().zip(&self.lambda) {
            b.start_from(g);
        }
        let start = match self.coupling {
            Coupling::Implicit if bodies.is_empty() => {
                self.implicit.start_force(ctx.world, res, &ctx.forces)
            }
            _ => None,
        };
        self.solve
            .solve_with_extra("StokesStep", res, &mut bodies, &settings, start)?;
        if self.coupling == Coupling::Implicit {
            self.implicit.step(
                "StokesStep",
                ctx.world,
                res,
                &mut self.solve,
                &ctx.forces,
                &mut bodies,
                &settings,
            )?;
        }
        let particles = particles_mut(ctx.world);
        for (((_, p), b), g) in particles.into_iter().zip(&bodies).zip(&mut self.lambda) {
            p.velocity = b.velocity;
            p.angular_velocity = b.omega;
            *g = b.warm_start();
        }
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
        s.put("particles", vec![self.lambda.len() as f64]);
        for (k, g) in self.lambda.iter().enumerate() {
            s.nest(&format!("lambda.{k}"), save_lambda(g));
        }
        s
    }

    fn load_state(&mut self, s: &State) -> Result<(), String> {
        self.solve.load_state(s)?;
        self.implicit.load_state(&s.sub("coupling"));
        let n = s.get_len("particles", Some(1))?[0] as usize;
        self.lambda = (0..n)
            .map(|k| load_lambda(&s.sub(&format!("lambda.{k}"))))
            .collect::<Result<_, _>>()?;
        Ok(())
    }
}

impl Configurable for StokesStep {
    const DOC: &'static str =
        "steady Stokes solve of the grid fluid (Uzawa CG, fast elliptic solver)";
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
            name: "collocation_depth",
            dim: Dim::None,
            doc: "particles: interior collocation nodes deeper than this many h (default 1; the seed's 0.5)",
        },
        ParamDoc {
            name: "multiplier_preconditioner",
            dim: Dim::None,
            doc: "particles: Green (default: the dense inverse of the multiplier block, with a translated Green's function, or with solver Direct and x periodic the exact block of the pose snapped to h/8; for bodies of up to 1000 collocation points) or Local (the sparse C H C^T)",
        },
    ];
}
