//! `SpreadForces`: membrane node forces onto the grid's force density (SPEC §4).
//!
//! f(x) += Σ_i F_i Dh(x − r_i). Cells are split into a fixed number of chunks
//! (by cell order, independent of the thread count); each chunk spreads into
//! its own buffer in parallel, and the buffers are added to the grid in chunk
//! order, so the sum at every node is bitwise the same for any thread count.
//!
//! Reads: Membrane.positions, forces; Domain. Writes: FluidGrid.force (+=).

use crate::ib::spread;
use crate::prelude::*;

/// Chunks the cells are spread in (at most; fewer with fewer cells).
const CHUNKS: usize = 8;

/// Spreads every membrane's node forces onto the grid.
#[derive(Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpreadForces {
    #[serde(skip)]
    buffers: Vec<Vec<DVec2>>,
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
            .map(|(id, m)| (*id, &*m))
            .collect();
        cells.sort_by_key(|(id, _)| *id);
        let nodes: usize = cells.iter().map(|(_, m)| m.len()).sum();
        let (domain, grid) = (&ctx.res.domain, &ctx.res.fluid);
        let chunks = CHUNKS.min(cells.len());
        if chunks <= 1 {
            let mut f = std::mem::take(&mut ctx.res.fluid.force);
            for (_, m) in &cells {
                spread(
                    &ctx.res.domain,
                    &ctx.res.fluid,
                    &m.positions,
                    &m.forces,
                    &mut f,
                );
            }
            ctx.res.fluid.force = f;
        } else {
            let n = grid.len();
            self.buffers.resize_with(chunks, Vec::new);
            let per = cells.len().div_ceil(chunks);
            self.buffers
                .par_iter_mut()
                .enumerate()
                .for_each(|(c, buf)| {
                    buf.clear();
                    buf.resize(n, DVec2::ZERO);
                    for (_, m) in cells.iter().skip(c * per).take(per) {
                        spread(domain, grid, &m.positions, &m.forces, buf);
                    }
                });
            let buffers = &self.buffers;
            ctx.res
                .fluid
                .force
                .par_chunks_mut(4096)
                .enumerate()
                .for_each(|(b, out)| {
                    for buf in buffers {
                        for (o, x) in out.iter_mut().zip(&buf[b * 4096..]) {
                            *o += *x;
                        }
                    }
                });
        }
        ctx.processed(nodes);
        Ok(())
    }

    fn writes(&self) -> Writes {
        Writes::FLUID
    }
}

impl Configurable for SpreadForces {
    const DOC: &'static str =
        "spreads membrane node forces onto the grid force density (Peskin 4-point kernel)";
}
