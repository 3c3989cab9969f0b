//! `OverlapCheck`: checks, every `every` steps, that no membrane node has
//! entered a rigid particle or another cell or gone beyond a wall, and
//! keeps the result in the counters (so in summary.json):
//!
//! - `OverlapCheck.nodes_in_particles`, `.nodes_in_cells`,
//!   `.nodes_beyond_walls`: the counts at each check (their `max` is the
//!   worst over the run, 0 when nothing ever overlapped);
//! - `OverlapCheck.nodes_beyond_ends`, when x is not periodic: the nodes
//!   outside the window's ends (past an interface that bounds it, say);
//! - `OverlapCheck.min_particle_gap`, `.min_wall_gap` \[m\]: the smallest
//!   signed distance of any node from a particle's surface and from a wall
//!   so far (`last`; negative inside), absent without particles or walls.
//!
//! A node is inside another cell when it lies inside that cell's polygon
//! (even–odd rule, nearest periodic image). The counters are carried in
//! checkpoints like every counter; the running minima are this system's state.
//!
//! Reads: Membrane positions, RigidParticle poses, the domain. Writes: counters.

use crate::prelude::*;

/// Counts membrane nodes inside particles, other cells or beyond walls.
#[derive(Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OverlapCheck {
    /// Check every this many steps.
    pub every: u64,
    #[serde(skip)]
    min_particle_gap: f64,
    #[serde(skip)]
    min_wall_gap: f64,
}

impl Default for OverlapCheck {
    fn default() -> Self {
        OverlapCheck {
            every: 1,
            min_particle_gap: f64::INFINITY,
            min_wall_gap: f64::INFINITY,
        }
    }
}

/// Whether `x` is inside the closed polygon `p` (even–odd rule).
pub fn inside_polygon(x: DVec2, p: &[DVec2]) -> bool {
    let n = p.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        if (a.y > x.y) != (b.y > x.y) {
            let cross = a.x + (x.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if x.x < cross {
                inside = !inside;
            }
        }
    }
    inside
}

/// The counts and smallest gaps of one check.
#[derive(Default)]
struct Check {
    in_particles: usize,
    in_cells: usize,
    beyond_walls: usize,
    beyond_ends: usize,
    particle_gap: Option<f64>,
    wall_gap: Option<f64>,
}

fn check(cells: &[&[DVec2]], particles: &[RigidParticle], domain: &Domain) -> Check {
    let mut c = Check::default();
    let boxes: Vec<(DVec2, DVec2)> = cells
        .iter()
        .map(|p| {
            p.iter().fold(
                (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
                |(lo, hi), x| (lo.min(*x), hi.max(*x)),
            )
        })
        .collect();
    let walls = !domain.periodic[1];
    for (a, nodes) in cells.iter().enumerate() {
        for x in nodes.iter() {
            for p in particles {
                let q = *x + domain.image_shift(p.centre - *x);
                let d = p.surface_point(q).1;
                c.particle_gap = Some(c.particle_gap.map_or(d, |g: f64| g.min(d)));
                c.in_particles += usize::from(d < 0.0);
            }
            if !domain.periodic[0] {
                let q = x.x - domain.origin.x;
                c.beyond_ends += usize::from(q < 0.0 || q > domain.size.x);
            }
            if walls {
                let y = x.y - domain.origin.y;
                let d = y.min(domain.size.y - y);
                c.wall_gap = Some(c.wall_gap.map_or(d, |g: f64| g.min(d)));
                c.beyond_walls += usize::from(d < 0.0);
            }
            for (b, other) in cells.iter().enumerate() {
                if b == a {
                    continue;
                }
                let (lo, hi) = boxes[b];
                let q = *x + domain.image_shift(0.5 * (lo + hi) - *x);
                if q.cmpge(lo).all() && q.cmple(hi).all() && inside_polygon(q, other) {
                    c.in_cells += 1;
                }
            }
        }
    }
    c
}

impl System for OverlapCheck {
    fn name(&self) -> &'static str {
        "OverlapCheck"
    }

    fn setup(&mut self, _world: &mut World, _res: &mut Resources) -> Result<(), SimError> {
        if self.every == 0 {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: "needs every >= 1 (steps between checks)".into(),
            });
        }
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        if !(ctx.res.clock.step + 1).is_multiple_of(self.every) {
            return Ok(());
        }
        let particles: Vec<RigidParticle> = particles_mut(ctx.world)
            .into_iter()
            .map(|(_, p)| p.clone())
            .collect();
        let cells = cells_mut(ctx.world);
        let positions: Vec<&[DVec2]> = cells.iter().map(|(_, m)| m.positions.as_slice()).collect();
        let c = check(&positions, &particles, &ctx.res.domain);
        let n: usize = positions.iter().map(|p| p.len()).sum();
        let counters = &mut ctx.res.counters;
        counters.record("OverlapCheck.nodes_in_particles", c.in_particles as f64);
        counters.record("OverlapCheck.nodes_in_cells", c.in_cells as f64);
        counters.record("OverlapCheck.nodes_beyond_walls", c.beyond_walls as f64);
        if !ctx.res.domain.periodic[0] {
            counters.record("OverlapCheck.nodes_beyond_ends", c.beyond_ends as f64);
        }
        if let Some(g) = c.particle_gap {
            self.min_particle_gap = self.min_particle_gap.min(g);
            counters.record("OverlapCheck.min_particle_gap", self.min_particle_gap);
        }
        if let Some(g) = c.wall_gap {
            self.min_wall_gap = self.min_wall_gap.min(g);
            counters.record("OverlapCheck.min_wall_gap", self.min_wall_gap);
        }
        ctx.processed(n);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::PARTICLE_MOTION | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::DIAGNOSTICS
    }

    fn save_state(&self) -> State {
        let mut s = State::new();
        s.put("min_gaps", vec![self.min_particle_gap, self.min_wall_gap]);
        s
    }

    fn load_state(&mut self, s: &State) -> Result<(), String> {
        let g = s.get_len("min_gaps", Some(2))?;
        (self.min_particle_gap, self.min_wall_gap) = (g[0], g[1]);
        Ok(())
    }
}

impl Configurable for OverlapCheck {
    const DOC: &'static str = "counts membrane nodes inside particles, other cells or beyond walls (counters OverlapCheck.*)";
    const PARAMS: &'static [ParamDoc] = &[ParamDoc {
        name: "every",
        dim: Dim::None,
        doc: "check every this many steps (default 1)",
    }];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_inside_and_outside_a_square() {
        let sq = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        assert!(inside_polygon(DVec2::new(0.5, 0.5), &sq));
        assert!(!inside_polygon(DVec2::new(1.5, 0.5), &sq));
        assert!(!inside_polygon(DVec2::new(0.5, -0.1), &sq));
    }
}
