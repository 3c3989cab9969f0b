//! The built-in systems, compiled into the crate as `cellflow::systems`.
//!
//! Each file is one system (or a family of kernels it runs), imports only
//! `crate::prelude::*` — the API a user's own systems get — and states what it
//! reads and writes in its header.

pub mod advance_domain;
pub mod area_penalty;
pub mod bending_force;
pub mod clear_forces;
pub mod free_draining_velocity;
pub mod hematocrit;
pub mod integrate_membranes;
pub mod interpolate_velocity;
pub mod morse_repulsion;
pub mod navier_stokes_step;
pub mod overlap_check;
pub mod spread_forces;
pub mod spring_force;
pub mod steady_state;
pub mod stokes_step;

pub use advance_domain::AdvanceDomain;
pub use area_penalty::AreaPenalty;
pub use bending_force::BendingForce;
pub use clear_forces::ClearForces;
pub use free_draining_velocity::FreeDrainingVelocity;
pub use hematocrit::Hematocrit;
pub use integrate_membranes::IntegrateMembranes;
pub use interpolate_velocity::InterpolateVelocity;
pub use morse_repulsion::MorseRepulsion;
pub use navier_stokes_step::NavierStokesStep;
pub use overlap_check::OverlapCheck;
pub use spread_forces::SpreadForces;
pub use spring_force::SpringForce;
pub use steady_state::SteadyState;
pub use stokes_step::StokesStep;

use crate::prelude::*;

/// Registers every built-in system under its own name.
pub fn register_builtin(r: &mut Registry) {
    r.register::<ClearForces>("ClearForces", Stage::ClearForces)
        .force::<SpringForce>("SpringForce")
        .force::<BendingForce>("BendingForce")
        .force::<AreaPenalty>("AreaPenalty")
        .force::<MorseRepulsion>("MorseRepulsion")
        .register::<SpreadForces>("SpreadForces", Stage::Spread)
        .register::<StokesStep>("StokesStep", Stage::Fluid)
        .register::<NavierStokesStep>("NavierStokesStep", Stage::Fluid)
        .register::<InterpolateVelocity>("InterpolateVelocity", Stage::Interpolate)
        .register::<FreeDrainingVelocity>("FreeDrainingVelocity", Stage::Interpolate)
        .register::<IntegrateMembranes>("IntegrateMembranes", Stage::Integrate)
        .register::<AdvanceDomain>("AdvanceDomain", Stage::Domain)
        .register::<SteadyState>("SteadyState", Stage::Diagnostics)
        .register::<Hematocrit>("Hematocrit", Stage::Diagnostics)
        .register::<OverlapCheck>("OverlapCheck", Stage::Diagnostics);
}

/// Every membrane, mutably, in cell-id order (the order every reduction uses).
pub fn cells_mut(world: &mut World) -> Vec<(CellId, &mut Membrane)> {
    let mut v: Vec<(CellId, &mut Membrane)> = world
        .query_mut::<(&CellId, &mut Membrane)>()
        .into_iter()
        .map(|(id, m)| (*id, m))
        .collect();
    v.sort_by_key(|(id, _)| *id);
    v
}

/// Every rigid particle, mutably, in particle-id order.
pub fn particles_mut(world: &mut World) -> Vec<(ParticleId, &mut RigidParticle)> {
    let mut v: Vec<(ParticleId, &mut RigidParticle)> = world
        .query_mut::<(&ParticleId, &mut RigidParticle)>()
        .into_iter()
        .map(|(id, p)| (*id, p))
        .collect();
    v.sort_by_key(|(id, _)| *id);
    v
}

/// Runs `kernel` on every membrane in parallel (one task per cell, so the
/// result does not depend on the thread count) and returns the node count
/// and the sum of the kernel's return values (an energy), added in cell order.
pub fn par_membranes(
    world: &mut World,
    kernel: impl Fn(&mut Membrane) -> f64 + Sync,
) -> (usize, f64) {
    let mut cells = cells_mut(world);
    let values: Vec<(usize, f64)> = cells
        .par_iter_mut()
        .map(|(_, m)| (m.len(), kernel(m)))
        .collect();
    values
        .iter()
        .fold((0, 0.0), |(n, e), (k, v)| (n + k, e + v))
}
