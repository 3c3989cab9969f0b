//! `AdvanceDomain`: moves the computational window with its
//! [`DomainShifter`] (docs/method.md §9, the seed's Remark 3.2.3).
//!
//! After the bodies have moved, the followed x position (a cell's centroid,
//! or an interface at `start + U t`) is compared with the window: each time
//! it has gone one stride further right than its `anchor`, the window drops
//! its leftmost columns, appends columns with the undisturbed flow on the
//! right and moves its origin ([`FluidGrid::shift_columns`]). The fields on
//! the kept columns are unchanged bit for bit; bodies keep their lab-frame
//! coordinates; `Domain::shifts` counts the fine columns shifted (domain.csv
//! has it and the origin). The fluid systems bring their own grid-indexed
//! state (pressure history, multiplier warm starts) along at their next step.
//!
//! **Stride 2h, not the seed's h.** The pressure lives on the twice coarser
//! grid T_2h, whose nodes are the even fine nodes; dropping one fine column
//! would put the coarse nodes on odd columns. So the window moves two fine
//! columns (one coarse column) at a time, and the followed position stays
//! within 2h (instead of h) of where it started relative to the window.
//!
//! Cells with a node left of the window, and particles reaching past its
//! left edge, have left the window behind: they are removed (a cell cut by
//! the left boundary no longer feels the fluid it is in), and the time of
//! each removal is the counter `AdvanceDomain.dropped.cell<k>` (or
//! `.particle<k>`). Following a cell that leaves is an error.
//!
//! Reads: the shifter, Membrane positions, RigidParticle poses, the clock.
//! Writes: the fluid grid, the domain's origin and shifts; despawns bodies.

use crate::prelude::*;

/// Moves the window with the world's `DomainShifter`.
#[derive(Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdvanceDomain {}

/// Fine columns per shift (one coarse column).
pub const STRIDE: usize = 2;

impl AdvanceDomain {
    fn shifter(world: &World) -> Result<DomainShifter, SimError> {
        let mut q = world.query::<&DomainShifter>();
        let mut it = q.iter().copied();
        match (it.next(), it.next()) {
            (Some(s), None) => Ok(s),
            (None, _) => Err(setup_error(
                "needs a domain shifter: set the scenario's `window` (e.g. `window: FollowCell(cell: 0)`)",
            )),
            (Some(_), Some(_)) => Err(setup_error("found more than one domain shifter")),
        }
    }
}

fn setup_error(message: &str) -> SimError {
    SimError::Setup {
        system: "AdvanceDomain".into(),
        message: message.into(),
    }
}

impl System for AdvanceDomain {
    fn name(&self) -> &'static str {
        "AdvanceDomain"
    }

    fn setup(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        let s = Self::shifter(world)?;
        if res.domain.periodic[0] {
            return Err(setup_error(
                "cannot move a window that is periodic in x (make x non-periodic)",
            ));
        }
        if followed_x(&s.follow, world, 0.0).is_none() {
            return Err(setup_error(&format!(
                "follows {:?}, which does not exist",
                s.follow
            )));
        }
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let s = Self::shifter(ctx.world)?;
        let res = &mut *ctx.res;
        // the bodies have moved to the end of this step
        let t = (res.clock.step + 1) as f64 * res.clock.dt;
        let x = followed_x(&s.follow, ctx.world, t).ok_or_else(|| SimError::Step {
            system: "AdvanceDomain".into(),
            step: res.clock.step,
            message: format!("the window follows {:?}, which has left it", s.follow),
        })?;
        let stride = STRIDE as f64 * res.domain.h;
        let ahead = x - res.domain.origin.x - s.anchor;
        let strides = (ahead / stride).floor().max(0.0) as usize;
        if strides > 0 {
            res.fluid.shift_columns(strides, &res.domain);
            res.domain.shifts += (strides * STRIDE) as u64;
            res.domain.origin.x += (strides * STRIDE) as f64 * res.domain.h;
        }
        // also a body that drifted left out of a window that did not move
        drop_left_behind(ctx.world, res, t);
        ctx.processed(strides);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::PARTICLE_MOTION | Access::FLUID | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::FLUID | Access::DOMAIN | Access::BODIES | Access::DIAGNOSTICS
    }
}

/// Despawns the cells and particles that reach left of the window, recording when.
fn drop_left_behind(world: &mut World, res: &mut Resources, t: f64) {
    let left = res.domain.origin.x;
    let mut gone: Vec<(Entity, String)> = Vec::new();
    for (e, id, m) in world.query::<(Entity, &CellId, &Membrane)>().iter() {
        if m.positions.iter().any(|p| p.x < left) {
            gone.push((e, format!("cell{}", id.0)));
        }
    }
    for (e, id, p) in world
        .query::<(Entity, &ParticleId, &RigidParticle)>()
        .iter()
    {
        if p.centre.x - p.shape.bounding_radius() < left {
            gone.push((e, format!("particle{}", id.0)));
        }
    }
    gone.sort_by(|a, b| a.1.cmp(&b.1));
    for (e, name) in gone {
        let _ = world.despawn(e);
        res.counters
            .record(&format!("AdvanceDomain.dropped.{name}"), t);
    }
}

impl Configurable for AdvanceDomain {
    const DOC: &'static str = "moves the window with the scenario's `window` (a cell or an interface), 2h at a time (stage Domain; added by `window`)";
    const PARAMS: &'static [ParamDoc] = &[];
}
