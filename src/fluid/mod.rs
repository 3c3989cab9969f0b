//! The grid fluid's finite-element solvers (docs/method.md §6, §7, Appendix A).
//!
//! - [`boundary`]: boundary conditions and the undisturbed flow.
//! - [`mesh`]: the P1-iso-P2 / P1 operators as stencils (stiffness, lumped
//!   mass, divergence B and its transpose).
//! - [`elliptic`]: the fast direct solver of (αM + νA) u = r (FFT / DST /
//!   DCT in x, tridiagonal in y).
//! - [`uzawa`]: Stokes and quasi-Stokes by Uzawa PCG with the
//!   Cahouet–Chabard preconditioner, or exactly by [`direct`].
//! - [`direct`]: the pressure Schur complement factorised by Fourier
//!   transforms (x periodic) and solved without iteration.
//! - [`fourier`]: the doubly periodic saddle system in one pass of 2D FFTs.
//! - [`walled`]: the x-periodic saddle system between walls in one pass of
//!   FFTs in x.
//! - [`capacitance`]: non-periodic ends as a low-rank change of a periodic
//!   problem (the capacitance-matrix method).
//! - [`advection`]: the wave-like equation method for the advection sub-step.
//! - [`dlm`]: rigid bodies by distributed Lagrange multipliers (collocation
//!   points, C and Cᵀ, the multiplier preconditioners); the one-shot Uzawa
//!   solve and `Direct`'s CG on the multipliers are in [`uzawa`].
//! - [`exact_block`]: the exact multiplier block of a body, `Direct`'s
//!   multiplier preconditioner where x is periodic.
//!
//! - [`window`]: grid fields carried along a moving window.
//!
//! These are numerics: slices and meshes in, slices out. The grid-fluid
//! resource they work on is [`crate::resources::FluidGrid`]; the interface a
//! fluid-step system drives them through (solver set-up, carried state, the
//! counters) is [`crate::fluid_solve`]; the systems `StokesStep` and
//! `NavierStokesStep` (in `systems/`) are built on it.

pub mod advection;
pub mod boundary;
pub mod capacitance;
pub mod direct;
pub mod dlm;
pub mod elliptic;
pub mod exact_block;
pub mod fourier;
pub mod mesh;
pub mod parallel;
pub mod uzawa;
pub mod walled;
pub mod window;

pub use boundary::{Boundary, Flow, XBoundary};
pub use mesh::Mesh;
pub use uzawa::{SolveReport, Solver, SolverSettings, StokesSolver};
