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
pub mod registry;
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
