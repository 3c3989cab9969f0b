//! `AreaPenalty`: keeps each membrane's enclosed area near its target.
//!
//! Γ_s = k_s/2 · ((s − se)/se)², s by the shoelace formula,
//! ∂s/∂r_i = ½ (y_{i+1} − y_{i−1}, x_{i−1} − x_{i+1}) (docs/method.md §3, eq. 3.2.9).
//!
//! The total energy of all cells is recorded in the counter `energy.area` \[N\].
//! The semi-implicit coupling takes the negative semi-definite part of its
//! Jacobian (`area_penalty_jvp_definite`: the rank-one −(k_s/se²) ∇s ∇sᵀ;
//! the indefinite pressure-like term stays explicit).
//!
//! Reads: Membrane.positions, target_area, material. Writes: Membrane.forces (+=).

use crate::prelude::*;

/// Area penalty of every membrane, stiffness from its material.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AreaPenalty {}

impl System for AreaPenalty {
    fn name(&self) -> &'static str {
        "AreaPenalty"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (n, energy) = par_membranes(ctx.world, |m| {
            area_penalty(
                &m.positions,
                m.target_area,
                m.material.area_stiffness,
                &mut m.forces,
            )
        });
        ctx.res.counters.record("energy.area", energy);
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

impl MembraneJacobian for AreaPenalty {
    fn add_jvp(&self, m: &Membrane, v: &[DVec2], out: &mut [DVec2]) {
        area_penalty_jvp_definite(
            &m.positions,
            m.target_area,
            m.material.area_stiffness,
            v,
            out,
        );
    }
}

impl Configurable for AreaPenalty {
    const DOC: &'static str =
        "area penalty, G_s = ks/2 ((s-se)/se)^2 (eq. 3.2.9); ks from the material";
}
