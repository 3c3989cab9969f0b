//! `InterpolateVelocity`: the grid velocity at each membrane node (docs/method.md §4).
//!
//! U(r_i) = Σ_x h² u(x) Dh(x − r_i), one task per cell.
//!
//! Reads: FluidGrid.velocity, Membrane.positions, Domain. Writes: Membrane.velocities.

use crate::prelude::*;

/// Sets every membrane node's velocity from the grid.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InterpolateVelocity {}

impl System for InterpolateVelocity {
    fn name(&self) -> &'static str {
        "InterpolateVelocity"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (lattice, grid) = (ctx.res.domain.lattice(), &ctx.res.fluid);
        let (n, _) = par_membranes(ctx.world, |m| {
            interpolate(&lattice, &grid.velocity, &m.positions, &mut m.velocities);
            0.0
        });
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::FLUID_VELOCITY | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_VELOCITIES
    }
}

impl Configurable for InterpolateVelocity {
    const DOC: &'static str =
        "interpolates the grid velocity to membrane nodes (Peskin 4-point kernel)";
}
