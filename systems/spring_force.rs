//! `SpringForce`: the stretching springs between consecutive membrane nodes.
//!
//! E_l = k_l/2 · Σ_i ((l_i − l0)/l0)², l_i = |r_{i+1} − r_i| (docs/method.md §3, eq. 3.2.6).
//!
//! The total energy of all cells is recorded in the counter `energy.spring` \[N\].
//! The semi-implicit coupling takes the negative semi-definite part of its
//! Jacobian (`spring_force_jvp_definite`: a compressed spring's transverse
//! term stays explicit).
//!
//! Reads: Membrane.positions, rest_length, material. Writes: Membrane.forces (+=).

use crate::prelude::*;

/// Stretching springs of every membrane, stiffness from its material.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpringForce {}

impl System for SpringForce {
    fn name(&self) -> &'static str {
        "SpringForce"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, energy) = par_membranes(ctx.world, |m| {
            spring_force(
                &m.positions,
                m.rest_length,
                m.material.stretch_stiffness,
                &mut m.forces,
            )
        });
        ctx.res.counters.record("energy.spring", energy);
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

impl MembraneJacobian for SpringForce {
    fn add_jvp(&self, m: &Membrane, v: &[DVec2], out: &mut [DVec2]) {
        spring_force_jvp_definite(
            &m.positions,
            m.rest_length,
            m.material.stretch_stiffness,
            v,
            out,
        );
    }
}

impl Configurable for SpringForce {
    const DOC: &'static str =
        "stretching springs, E_l = kl/2 sum((l-l0)/l0)^2 (eq. 3.2.6); kl from the material";
}
