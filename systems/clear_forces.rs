//! `ClearForces`: zeroes every force accumulator at the start of a step.
//!
//! Reads: —. Writes: Membrane.forces, RigidParticle.force and torque,
//! FluidGrid.force (= 0).

use crate::fluid::parallel::PAR_ELEMS;
use crate::prelude::*;

/// Zeroes membrane node forces, particle forces and torques, and the grid force density.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClearForces {}

impl System for ClearForces {
    fn name(&self) -> &'static str {
        "ClearForces"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, _) = par_membranes(ctx.world, |m| {
            m.forces.fill(DVec2::ZERO);
            0.0
        });
        for p in ctx.world.query_mut::<&mut RigidParticle>() {
            p.force = DVec2::ZERO;
            p.torque = 0.0;
        }
        // the grid in parallel chunks: a pass over memory, for both cores
        ctx.res
            .fluid
            .force
            .par_chunks_mut(PAR_ELEMS)
            .for_each(|c| c.fill(DVec2::ZERO));
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::NOTHING
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_FORCES | Access::PARTICLE_LOADS | Access::FLUID_FORCE
    }
}

impl Configurable for ClearForces {
    const DOC: &'static str =
        "zeroes membrane node forces, particle forces and torques, and the grid force density";
}
