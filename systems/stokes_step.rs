//! `StokesStep`: steady Stokes each step (SPEC §7a without particles).
//!
//! −µΔu + ∇p = f + f_body, ∇·u = 0, u = the undisturbed flow on Dirichlet
//! nodes, by Uzawa CG on the pressure (preconditioner µ M_p⁻¹), warm-started
//! from the last pressure. Records `StokesStep.iterations` and
//! `StokesStep.residual` (‖M_p⁻¹Bu‖/‖∇u‖) each step.
//!
//! Reads: FluidGrid.force, boundary; Params.viscosity. Writes: FluidGrid.velocity, pressure.

use crate::fluid::{SolverSettings, StokesSolver, mesh_of, solve_on_grid};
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
    solver: Option<StokesSolver>,
    #[serde(skip)]
    force: Vec<DVec2>,
}

impl Default for StokesStep {
    fn default() -> Self {
        let s = SolverSettings::default();
        StokesStep {
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            extrapolate_pressure: s.extrapolate,
            solver: None,
            force: Vec::new(),
        }
    }
}

impl System for StokesStep {
    fn name(&self) -> &'static str {
        "StokesStep"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        let mesh = mesh_of(self.name(), &res.fluid, &res.domain)?;
        self.solver = Some(StokesSolver::new(mesh, 0.0, res.params.viscosity));
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let settings = SolverSettings {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            extrapolate: self.extrapolate_pressure,
        };
        let solver = self.solver.as_mut().ok_or_else(|| SimError::Setup {
            system: "StokesStep".into(),
            message: "run before setup".into(),
        })?;
        let res = &mut *ctx.res;
        solve_on_grid(
            "StokesStep",
            solver,
            &mut res.fluid,
            &mut self.force,
            &settings,
            res.clock.step,
            &mut res.counters,
        )?;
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
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "tolerance",
            dim: Dim::None,
            doc: "stop when |M_p^-1 B u| / |grad u| is below this (default 1e-8)",
        },
        ParamDoc {
            name: "max_iterations",
            dim: Dim::None,
            doc: "fail beyond this many Uzawa iterations (default 200)",
        },
        ParamDoc {
            name: "extrapolate_pressure",
            dim: Dim::None,
            doc: "start from 2p^n - p^(n-1) (default true) or from p^n (the seed's warm start)",
        },
    ];
}
