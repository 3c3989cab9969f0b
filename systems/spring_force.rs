//! `SpringForce`: the stretching springs between consecutive membrane nodes.
//!
//! E_l = k_l/2 · Σ_i ((l_i − l0)/l0)², l_i = |r_{i+1} − r_i| (SPEC §3, eq. 3.2.6).
//!
//! The total energy of all cells is recorded in the counter `energy.spring` \[N\].
//!
//! Reads: Membrane.positions, rest_length, material. Writes: Membrane.forces (+=).

use crate::prelude::*;

/// Adds −∂E_l/∂r to `forces` and returns E_l \[N\].
pub fn spring_force(
    positions: &[DVec2],
    rest_length: f64,
    stiffness: f64,
    forces: &mut [DVec2],
) -> f64 {
    let n = positions.len();
    let inv_l0 = 1.0 / rest_length;
    let mut energy = 0.0;
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let d = positions[j] - positions[i];
        let l = d.length();
        let strain = (l - rest_length) * inv_l0;
        energy += strain * strain;
        // ∂E/∂r_j = k_l · strain/l0 · d/l
        let g = d * (stiffness * strain * inv_l0 / l);
        forces[i] += g;
        forces[j] -= g;
    }
    0.5 * stiffness * energy
}

/// Stretching springs of every membrane, stiffness from its material.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpringForce {}

impl System for SpringForce {
    fn name(&self) -> &'static str {
        "SpringForce"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, energy) = super::par_membranes(ctx.world, |m| {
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

    fn writes(&self) -> Writes {
        Writes::MEMBRANES
    }
}

impl Configurable for SpringForce {
    const DOC: &'static str =
        "stretching springs, E_l = kl/2 sum((l-l0)/l0)^2 (eq. 3.2.6); kl from the material";
}
