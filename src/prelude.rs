//! The API of a system: what every built-in system imports, and all a
//! user's own system needs (`use cellflow::prelude::*;`).
//!
//! Beyond the ECS data and the engine it holds the public numerics a system
//! is built from: the membrane force kernels, the IB transfer on a
//! [`Lattice`], the fluid-solve interface ([`FluidSolve`], its settings and
//! report), the rigid-body multipliers and the advection sub-step.

pub use crate::components::{
    CellDiagnostics, CellId, DomainShifter, Follow, Material, Membrane, ParticleId, ParticleShape,
    RigidParticle,
};
pub use crate::coupling::{
    COUPLING_PARAMS, Coupling, ImplicitCoupling, ImplicitSettings, coupled_reads,
    implicit_settings, lifted_limits,
};
pub use crate::error::{ScenarioError, SimError};
pub use crate::fluid::advection::Advection;
pub use crate::fluid::dlm::{LambdaGuess, MultiplierPreconditioner, RigidBody};
pub use crate::fluid::{Mesh, SolveReport, Solver, SolverSettings};
pub use crate::fluid_solve::{FluidSolve, SOLVER_PARAMS, load_lambda, save_lambda};
pub use crate::ib::{Lattice, interpolate, spread, spread_contributions};
pub use crate::membrane::{
    area_in_strip, area_penalty, area_penalty_jvp, area_penalty_jvp_definite, aspect_ratio,
    bending_force, bending_force_jvp, centroid, perimeter, polygon_area, spring_force,
    spring_force_jvp, spring_force_jvp_definite,
};
pub use crate::pipeline::{Access, Linearised, MembraneJacobian, Pipeline, Stage, StepCtx, System};
pub use crate::query::{cells_mut, followed_x, par_membranes, particles_mut};
pub use crate::registry::{Configurable, ParamDoc, Registry};
pub use crate::resources::{Clock, Domain, FluidGrid, Params, Resources, Series};
pub use crate::setup::Setup;
pub use crate::sim::Simulation;
pub use crate::state::State;
pub use crate::units::Dim;
pub use glam::DVec2;
pub use hecs::{Entity, World};
pub use parry2d_f64 as parry;
pub use rayon::prelude::*;
pub use serde::{Deserialize, Serialize};
