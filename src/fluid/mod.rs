//! The grid-fluid resource and its finite-element solvers (SPEC §6, §7, Appendix A).
//!
//! - `grid`: the resource — velocity and force density on the fine grid
//!   T_h (row-major, `j * nx + i`; a periodic direction stores its seam
//!   once, a walled one both boundary nodes), pressure on T_2h.
//! - [`boundary`]: boundary conditions and the undisturbed flow.
//! - [`mesh`]: the P1-iso-P2 / P1 operators as stencils (stiffness, lumped
//!   mass, divergence B and its transpose).
//! - [`elliptic`]: the fast direct solver of (αM + νA) u = r (FFT / DST /
//!   DCT in x, tridiagonal in y).
//! - [`uzawa`]: Stokes and quasi-Stokes by Uzawa PCG with the
//!   Cahouet–Chabard preconditioner.
//! - [`advection`]: the wave-like equation method for the advection sub-step.
//! - [`dlm`]: rigid bodies by distributed Lagrange multipliers (collocation
//!   points, C and Cᵀ); the one-shot Uzawa solve is in [`uzawa`].
//!
//! The systems `StokesStep` and `NavierStokesStep` (in `systems/`) drive them.

pub mod advection;
pub mod boundary;
pub mod dlm;
pub mod elliptic;
mod grid;
pub mod mesh;
pub mod uzawa;

pub use boundary::{Boundary, Flow, XBoundary};
pub use grid::{FluidGrid, shift_coarse_columns};
pub use mesh::Mesh;
pub use uzawa::{SolveReport, SolverSettings, StokesSolver};

use glam::DVec2;

use crate::error::SimError;
use crate::resources::Resources;
use crate::scenario::registry::ParamDoc;
use crate::scenario::units::Dim;

/// What a fluid-step system keeps between steps: the Uzawa solver (built in
/// `setup`, with its factorisations) and the force buffer. Shared by
/// `StokesStep` and `NavierStokesStep`.
#[derive(Default)]
pub struct FluidSolve {
    solver: Option<StokesSolver>,
    force: Vec<DVec2>,
    /// `Domain::shifts` when the solver's state last matched the window.
    seen_shifts: u64,
}

impl FluidSolve {
    /// Builds the solver of α M + µ A on the grid resource's mesh; fails
    /// (naming `system`) without a fluid grid.
    pub fn setup(&mut self, system: &str, res: &Resources, alpha: f64) -> Result<(), SimError> {
        let (grid, domain) = (&res.fluid, &res.domain);
        if grid.pressure.is_empty() || domain.cells.iter().any(|c| c % 2 != 0) {
            return Err(SimError::Setup {
                system: system.to_string(),
                message: "needs a Stokes or NavierStokes fluid model (a grid with a pressure field and an even number of cells)".into(),
            });
        }
        self.solver = Some(StokesSolver::new(
            grid.mesh(domain),
            alpha,
            res.params.viscosity,
        ));
        Ok(())
    }

    /// The mesh, once set up.
    pub fn mesh(&self) -> Option<&Mesh> {
        self.solver.as_ref().map(|s| &s.mesh)
    }

    /// What the solve carries between steps (the pressure history).
    pub fn save_state(&self) -> crate::checkpoint::State {
        let mut s = crate::checkpoint::State::new();
        if let Some(solver) = &self.solver {
            s.put("pressure_history", solver.pressure_history().to_vec());
        }
        s.put("seen_shifts", vec![self.seen_shifts as f64]);
        s
    }

    pub fn load_state(&mut self, s: &crate::checkpoint::State) -> Result<(), String> {
        let solver = self.solver.as_mut().ok_or("restored before setup")?;
        solver.set_pressure_history(s.get("pressure_history")?.to_vec());
        // absent from checkpoints written before the moving window existed
        self.seen_shifts = s.get_len("seen_shifts", Some(1)).map_or(0, |v| v[0] as u64);
        Ok(())
    }

    /// Brings what the solver carries between steps (the pressure history)
    /// along with a window that moved since the last call, and returns the
    /// fine columns it moved by (0 when it did not), for the caller's own
    /// grid-indexed state.
    pub fn follow_window(&mut self, domain: &crate::resources::Domain) -> usize {
        let columns = (domain.shifts - self.seen_shifts) as usize;
        self.seen_shifts = domain.shifts;
        if columns > 0
            && let Some(solver) = self.solver.as_mut()
        {
            let coarse = solver.mesh.coarse;
            let mut p = solver.pressure_history().to_vec();
            shift_coarse_columns(&mut p, coarse, columns / 2);
            solver.set_pressure_history(p);
        }
        columns
    }

    /// The solver, once set up.
    pub fn solver(&self) -> Option<&StokesSolver> {
        self.solver.as_ref()
    }

    /// One (quasi-)Stokes solve on the grid resource: adds the body force to
    /// the spread force density, solves, records `<system>.iterations` and
    /// `<system>.residual`, and fails naming the step when the iteration does
    /// not converge. With `bodies`, the one-shot DLM/FD solve.
    pub fn solve(
        &mut self,
        system: &str,
        res: &mut Resources,
        bodies: &mut [dlm::RigidBody],
        settings: &SolverSettings,
    ) -> Result<SolveReport, SimError> {
        self.follow_window(&res.domain);
        let solver = self.solver.as_mut().ok_or_else(|| SimError::Setup {
            system: system.to_string(),
            message: "run before setup".into(),
        })?;
        let grid = &mut res.fluid;
        let body = grid.boundary.body_force;
        self.force.clear();
        self.force.extend(grid.force.iter().map(|f| *f + body));
        let rep = solver.solve_with_bodies(
            &mut grid.velocity,
            &mut grid.pressure,
            &self.force,
            bodies,
            res.clock.dt,
            settings,
        );
        res.counters
            .record(&format!("{system}.iterations"), rep.iterations as f64);
        res.counters
            .record(&format!("{system}.residual"), rep.residual);
        if !bodies.is_empty() {
            res.counters.record(
                &format!("{system}.local_fallbacks"),
                rep.local_fallbacks as f64,
            );
        }
        if rep.converged {
            Ok(rep)
        } else {
            Err(SimError::SolverDiverged {
                system: system.to_string(),
                step: res.clock.step,
                iterations: rep.iterations,
                residual: rep.residual,
            })
        }
    }
}

/// The solver parameters both fluid-step systems take.
pub const SOLVER_PARAMS: [ParamDoc; 3] = [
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
