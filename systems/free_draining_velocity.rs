//! `FreeDrainingVelocity`: node velocity of the `FreeDraining` fluid model.
//!
//! u_i = F_i / γ: overdamped motion with no hydrodynamic interaction (the
//! relaxation dynamics m r̈ + γ ṙ = F in the limit m → 0).
//!
//! Reads: Membrane.forces, Params.drag. Writes: Membrane.velocities.

use crate::prelude::*;

/// Sets each node's velocity to its force over the model's drag.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FreeDrainingVelocity {}

impl System for FreeDrainingVelocity {
    fn name(&self) -> &'static str {
        "FreeDrainingVelocity"
    }

    fn setup(&mut self, _world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        match res.params.drag {
            Some(d) if d > 0.0 => Ok(()),
            _ => Err(SimError::Setup {
                system: self.name().into(),
                message: "needs the FreeDraining fluid model (a positive drag)".into(),
            }),
        }
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let inv = 1.0 / ctx.res.params.drag.unwrap_or(f64::NAN);
        let (n, _) = par_membranes(ctx.world, |m| {
            for (v, f) in m.velocities.iter_mut().zip(&m.forces) {
                *v = *f * inv;
            }
            0.0
        });
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_FORCES
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_VELOCITIES
    }
}

impl Configurable for FreeDrainingVelocity {
    const DOC: &'static str = "node velocity = force / drag (FreeDraining fluid model)";
}
