//! The grid-fluid resource and its finite-element solvers (SPEC §6, §7, Appendix A).
//!
//! - [`grid`]: the resource — velocity and force density on the fine grid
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
//!
//! The systems `StokesStep` and `NavierStokesStep` (in `systems/`) drive them.

pub mod advection;
pub mod boundary;
pub mod elliptic;
mod grid;
pub mod mesh;
pub mod uzawa;

pub use boundary::{Boundary, Flow, XBoundary};
pub use grid::FluidGrid;
pub use mesh::Mesh;
pub use uzawa::{SolveReport, SolverSettings, StokesSolver};

use glam::DVec2;

use crate::error::SimError;
use crate::resources::{Counters, Domain};

/// One (quasi-)Stokes solve on the grid resource, shared by the fluid-step
/// systems: adds the body force to the spread force density, solves, records
/// `<name>.iterations` and `<name>.residual`, and fails naming the step when
/// the iteration does not converge.
pub fn solve_on_grid(
    name: &str,
    solver: &mut StokesSolver,
    grid: &mut FluidGrid,
    force: &mut Vec<DVec2>,
    settings: &SolverSettings,
    step: u64,
    counters: &mut Counters,
) -> Result<SolveReport, SimError> {
    let body = grid.boundary.body_force;
    force.clear();
    force.extend(grid.force.iter().map(|f| *f + body));
    let rep = solver.solve(&mut grid.velocity, &mut grid.pressure, force, settings);
    counters.record(&format!("{name}.iterations"), rep.iterations as f64);
    counters.record(&format!("{name}.residual"), rep.residual);
    if rep.converged {
        Ok(rep)
    } else {
        Err(SimError::SolverDiverged {
            system: name.to_string(),
            step,
            iterations: rep.iterations,
            residual: rep.residual,
        })
    }
}

/// The mesh of the grid resource, checked against the domain.
pub fn mesh_of(name: &str, grid: &FluidGrid, domain: &Domain) -> Result<Mesh, SimError> {
    if grid.pressure.is_empty() || domain.cells.iter().any(|c| c % 2 != 0) {
        return Err(SimError::Setup {
            system: name.to_string(),
            message: "needs a Stokes or NavierStokes fluid model (a grid with a pressure field and an even number of cells)".into(),
        });
    }
    Ok(grid.mesh(domain))
}
