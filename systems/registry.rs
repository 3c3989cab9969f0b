//! The built-in registry and the default pipelines: the one place that
//! says which built-in systems exist, in which stage each runs, and which
//! run (in what order) when a scenario names none.
//!
//! The engine's [`Stage`] fixes the order of the stages; within a stage
//! systems run in the order they are added, which is the order of
//! [`default_systems`] followed by the scenario's own `systems` list.

use super::*;
use crate::prelude::*;

impl Registry {
    /// Every built-in system of `cellflow::systems` (see [`register_builtin`]).
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        register_builtin(&mut r);
        r
    }
}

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

/// The default systems of a fluid model, in order.
pub fn default_systems(fluid: &crate::setup::FluidModel) -> &'static [&'static str] {
    match fluid {
        crate::setup::FluidModel::FreeDraining { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "FreeDrainingVelocity",
            "IntegrateMembranes",
        ],
        crate::setup::FluidModel::Stokes { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "MorseRepulsion",
            "SpreadForces",
            "StokesStep",
            "InterpolateVelocity",
            "IntegrateMembranes",
        ],
        crate::setup::FluidModel::NavierStokes { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "MorseRepulsion",
            "SpreadForces",
            "NavierStokesStep",
            "InterpolateVelocity",
            "IntegrateMembranes",
        ],
    }
}
