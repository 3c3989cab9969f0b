//! `BendingForce`: the bending resistance at each membrane node.
//!
//! E_b = k_b/2 · Σ_i tan²(θ_i/2), θ_i the turning angle between
//! a = r_i − r_{i−1} and b = r_{i+1} − r_i, with
//! tan(θ/2) = (a×b)/(|a||b| + a·b) (docs/method.md §3, eq. 3.2.7).
//!
//! The total energy of all cells is recorded in the counter `energy.bending` \[N\].
//! The semi-implicit coupling takes its exact Jacobian (`bending_force_jvp`).
//!
//! Reads: Membrane.positions, material. Writes: Membrane.forces (+=).

use crate::prelude::*;

/// Bending at every membrane node, stiffness from its material.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BendingForce {}

impl System for BendingForce {
    fn name(&self) -> &'static str {
        "BendingForce"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, energy) = par_membranes(ctx.world, |m| {
            bending_force(&m.positions, m.material.bending_stiffness, &mut m.forces)
        });
        ctx.res.counters.record("energy.bending", energy);
        ctx.processed(n);
        Ok(())
    }

    fn jacobian(&self) -> Option<&dyn MembraneJacobian> {
        Some(self)
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_FORCES | Access::DIAGNOSTICS
    }
}

impl MembraneJacobian for BendingForce {
    fn add_jvp(&self, m: &Membrane, v: &[DVec2], out: &mut [DVec2]) {
        bending_force_jvp(&m.positions, m.material.bending_stiffness, v, out);
    }
}

impl Configurable for BendingForce {
    const DOC: &'static str =
        "bending, E_b = kb/2 sum tan^2(theta/2) (eq. 3.2.7); kb from the material";
}
