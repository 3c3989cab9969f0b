//! `StokesStep`: steady Stokes each step (SPEC §7a without particles).
//!
//! −µΔu + ∇p = f + f_body, ∇·u = 0, u = the undisturbed flow on Dirichlet
//! nodes, by Uzawa CG on the pressure (preconditioner µ M_p⁻¹), warm-started
//! from the last pressure. Records `StokesStep.iterations` and
//! `StokesStep.residual` (‖M_p⁻¹Bu‖/‖∇u‖) each step.
//!
//! Reads: FluidGrid.force, boundary; Params.viscosity. Writes: FluidGrid.velocity, pressure.

use crate::fluid::{FluidSolve, SOLVER_PARAMS, SolverSettings};
use crate::prelude::*;

/// Steady Stokes solve of the grid fluid.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StokesStep {
    /// Stop when ‖M_p⁻¹ B u‖ / ‖∇u‖ is below this.
    pub tolerance: f64,
    /// Fail beyond this many Uzawa iterations.
    pub max_iterations: usize,
    /// Start the pressure iteration from 2pⁿ − pⁿ⁻¹ (true) or from pⁿ (false, the seed's).
    pub extrapolate_pressure: bool,
    #[serde(skip)]
    solve: FluidSolve,
}

impl Default for StokesStep {
    fn default() -> Self {
        let s = SolverSettings::default();
        StokesStep {
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            extrapolate_pressure: s.extrapolate,
            solve: FluidSolve::default(),
        }
    }
}

impl System for StokesStep {
    fn name(&self) -> &'static str {
        "StokesStep"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        self.solve.setup("StokesStep", res, 0.0)
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let settings = SolverSettings {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            extrapolate: self.extrapolate_pressure,
        };
        let res = &mut *ctx.res;
        self.solve.solve("StokesStep", res, &settings)?;
        let n = res.fluid.len();
        ctx.processed(n);
        Ok(())
    }

    fn writes(&self) -> Writes {
        Writes::FLUID
    }
}

impl Configurable for StokesStep {
    const DOC: &'static str =
        "steady Stokes solve of the grid fluid (Uzawa CG, fast elliptic solver)";
    const PARAMS: &'static [ParamDoc] = &SOLVER_PARAMS;
}
