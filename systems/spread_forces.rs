//! `SpreadForces`: membrane node forces onto the grid's force density (docs/method.md §4).
//!
//! f(x) += Σ_i F_i Dh(x − r_i). The kernel weights are computed in parallel,
//! one task per cell, into per-cell lists of (grid node, contribution); the
//! lists are then added to the grid in cell order, node order, stencil order —
//! the same additions in the same order as a serial spread, so the result is
//! bitwise the same for any thread count (no float atomics, no grid-sized
//! per-thread buffers).
//!
//! Reads: Membrane.positions, forces; Domain. Writes: FluidGrid.force (+=).

use crate::prelude::*;

/// Spreads every membrane's node forces onto the grid.
#[derive(Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpreadForces {
    /// Per-cell contributions, reused between steps.
    #[serde(skip)]
    contributions: Vec<Vec<(usize, DVec2)>>,
}

impl System for SpreadForces {
    fn name(&self) -> &'static str {
        "SpreadForces"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let mut cells: Vec<(CellId, &Membrane)> = ctx
            .world
            .query_mut::<(&CellId, &Membrane)>()
            .into_iter()
            .map(|(id, m)| (*id, m))
            .collect();
        cells.sort_by_key(|(id, _)| *id);
        let lattice = ctx.res.domain.lattice();
        self.contributions.resize_with(cells.len(), Vec::new);
        self.contributions
            .par_iter_mut()
            .zip(&cells)
            .for_each(|(out, (_, m))| {
                out.clear();
                spread_contributions(&lattice, &m.positions, &m.forces, out);
            });
        let force = &mut ctx.res.fluid.force;
        let mut nodes = 0;
        for list in &self.contributions {
            for (k, v) in list {
                force[*k] += *v;
            }
            nodes += list.len() / 16;
        }
        ctx.processed(nodes);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::MEMBRANE_FORCES | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::FLUID_FORCE
    }
}

impl Configurable for SpreadForces {
    const DOC: &'static str =
        "spreads membrane node forces onto the grid force density (Peskin 4-point kernel)";
}
