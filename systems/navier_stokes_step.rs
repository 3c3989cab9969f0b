//! `NavierStokesStep`: one Lie step of Navier–Stokes (SPEC §7b).
//!
//! 1. advection ∂u/∂t + (uⁿ·∇)u = 0 over Δt by the wave-like equation method
//!    (SPEC §7d), in Q sub-steps set by `cfl`;
//! 2. quasi-Stokes ρ(uⁿ⁺¹ − u*)/Δt − µΔuⁿ⁺¹ + ∇pⁿ⁺¹ = f, ∇·uⁿ⁺¹ = 0, by
//!    Uzawa PCG with the Cahouet–Chabard preconditioner µ M_p⁻¹ + (ρ/Δt) A_p⁻¹,
//!    warm-started from the last pressure.
//!
//! Records `NavierStokesStep.iterations`, `.residual` and `.advection_substeps`.
//!
//! Reads: FluidGrid.force, boundary; Params.density, viscosity; Clock.dt.
//! Writes: FluidGrid.velocity, pressure.

use crate::fluid::advection::Advection;
use crate::fluid::{FluidSolve, SOLVER_PARAMS, SolverSettings};
use crate::prelude::*;

/// Navier–Stokes step of the grid fluid.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NavierStokesStep {
    /// Stop when ‖M_p⁻¹ B u‖ / ‖∇u‖ is below this.
    pub tolerance: f64,
    /// Fail beyond this many Uzawa iterations.
    pub max_iterations: usize,
    /// Start the pressure iteration from 2pⁿ − pⁿ⁻¹ (true) or from pⁿ (false, the seed's).
    pub extrapolate_pressure: bool,
    /// Advection sub-steps satisfy τ |u|max √2 / h ≤ cfl.
    pub cfl: f64,
    #[serde(skip)]
    solve: FluidSolve,
    #[serde(skip)]
    advection: Advection,
    #[serde(skip)]
    frozen: Vec<DVec2>,
    #[serde(skip)]
    dt: f64,
}

impl Default for NavierStokesStep {
    fn default() -> Self {
        let s = SolverSettings::default();
        NavierStokesStep {
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            extrapolate_pressure: s.extrapolate,
            cfl: 0.5,
            solve: FluidSolve::default(),
            advection: Advection::default(),
            frozen: Vec::new(),
            dt: 0.0,
        }
    }
}

impl System for NavierStokesStep {
    fn name(&self) -> &'static str {
        "NavierStokesStep"
    }

    fn setup(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        if world
            .query_mut::<&RigidParticle>()
            .into_iter()
            .next()
            .is_some()
        {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: "rigid particles need the Stokes fluid model (Navier-Stokes with particles, SPEC 7c, is not built yet)".into(),
            });
        }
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
        self.solve.setup("NavierStokesStep", res, alpha)
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let settings = SolverSettings {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            extrapolate: self.extrapolate_pressure,
        };
        let res = &mut *ctx.res;
        let mesh = self.solve.mesh().ok_or_else(|| SimError::Setup {
            system: "NavierStokesStep".into(),
            message: "run before setup".into(),
        })?;
        self.frozen.clear();
        self.frozen.extend_from_slice(&res.fluid.velocity);
        let q = self.advection.advect(
            mesh,
            &mut res.fluid.velocity,
            &self.frozen,
            self.dt,
            self.cfl,
        );
        res.counters
            .record("NavierStokesStep.advection_substeps", q as f64);
        self.solve
            .solve("NavierStokesStep", res, &mut [], &settings)?;
        let n = res.fluid.len();
        ctx.processed(n);
        Ok(())
    }

    fn writes(&self) -> Writes {
        Writes::FLUID
    }

    fn save_state(&self) -> State {
        self.solve.save_state()
    }

    fn load_state(&mut self, s: &State) -> Result<(), String> {
        self.solve.load_state(s)
    }
}

impl Configurable for NavierStokesStep {
    const DOC: &'static str = "Navier-Stokes step of the grid fluid (wave-like advection, then quasi-Stokes by Uzawa PCG)";
    const PARAMS: &'static [ParamDoc] = &[
        SOLVER_PARAMS[0],
        SOLVER_PARAMS[1],
        SOLVER_PARAMS[2],
        ParamDoc {
            name: "cfl",
            dim: Dim::None,
            doc: "advection sub-steps satisfy tau |u|max sqrt2 / h <= cfl (default 0.5)",
        },
    ];
}
