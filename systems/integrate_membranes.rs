//! `IntegrateMembranes`: moves membrane nodes with their velocity.
//!
//! r ← r + Δt U(r) (docs/method.md §4, forward Euler as in the seed).
//!
//! Reads: Membrane.velocities, Clock.dt. Writes: Membrane.positions.

use crate::prelude::*;

/// Forward-Euler update of every membrane node.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntegrateMembranes {}

impl System for IntegrateMembranes {
    fn name(&self) -> &'static str {
        "IntegrateMembranes"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let dt = ctx.res.clock.dt;
        let (n, _) = par_membranes(ctx.world, |m| {
            for (r, v) in m.positions.iter_mut().zip(&m.velocities) {
                *r += *v * dt;
            }
            0.0
        });
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::MEMBRANE_VELOCITIES
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_POSITIONS
    }
}

impl Configurable for IntegrateMembranes {
    const DOC: &'static str = "forward Euler r <- r + dt u for every membrane node";
}
