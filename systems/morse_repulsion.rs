//! `MorseRepulsion`: short-range repulsion of membrane nodes from walls,
//! rigid particles and other membranes (docs/method.md §5).
//!
//! φ(d) = k_r (1 − e^{−β(d − d0)})² for d < d0 (zero beyond), with d the
//! shortest distance from a node to the other body. The node gets −φ'(d) along
//! the separating direction n (from the closest point to the node):
//! F = 2 k_r β (e^{−β(d − d0)} − 1) e^{−β(d − d0)} n. The reaction goes to
//! the other body: to a particle as force and torque about G (applied at the
//! closest surface point), to the two nodes of the closest segment of another
//! membrane in proportion to the closest point's barycentric weights. Every
//! force is then exactly −∇E of E = Σ_nodes Σ_bodies φ(d). Walls are the
//! domain's walls in y, where it is not periodic (the ends of a channel let the
//! flow through); they take no reaction.
//!
//! Kernels, parry-style `[operation]_[shape1]_[shape2]`: `morse_node_wall`,
//! `morse_node_particle` (parry2d point projection on the ball or ellipse
//! polygon) and `morse_node_segment` (parry2d segment projection).
//!
//! Broad phase: each cell's bounding disk (centroid, farthest node, plus d0)
//! is binned in a uniform grid of bins as wide as the largest disk; only cells
//! in neighbouring bins whose disks overlap are tested node by segment, so N
//! cells at a fixed density cost O(N). Periodic directions use the minimum
//! image. Per-cell work runs in parallel; reactions are added in cell order
//! afterwards, so the result is the same for any thread count.
//!
//! Reads: Membrane.positions, RigidParticle pose, Domain. Writes:
//! Membrane.forces (+=), RigidParticle.force and torque (+=). Records
//! `energy.repulsion`.

use std::collections::BTreeMap;

use crate::prelude::*;
use parry::query::PointQueryWithLocation;
use parry::shape::{Segment, SegmentPointLocation};

/// Morse repulsion between membranes, particles and walls.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MorseRepulsion {
    /// k_r \[force\]: the well depth (seed: 1e-9).
    #[serde(alias = "kr")]
    pub strength: f64,
    /// β [1/length]: the steepness. The seed writes the exponent without β,
    /// in micrometres: β = 1/µm is the default.
    #[serde(alias = "beta")]
    pub steepness: f64,
    /// d0 \[length\]: the range; 0 (the default) means 2h.
    #[serde(alias = "d0")]
    pub range: f64,
    /// Repel nodes from the walls.
    pub walls: bool,
    /// Repel nodes of different membranes.
    pub membranes: bool,
    /// Repel nodes from rigid particles.
    pub particles: bool,
    #[serde(skip)]
    d0: f64,
}

impl Default for MorseRepulsion {
    fn default() -> Self {
        MorseRepulsion {
            strength: 1e-9,
            steepness: 1e6,
            range: 0.0,
            walls: true,
            membranes: true,
            particles: true,
            d0: 0.0,
        }
    }
}

/// The Morse force magnitude −φ'(d) (positive: repulsive) and φ(d).
#[inline]
pub fn morse(d: f64, kr: f64, beta: f64, d0: f64) -> (f64, f64) {
    if d >= d0 {
        return (0.0, 0.0);
    }
    let e = (-beta * (d - d0)).exp();
    (2.0 * kr * beta * (e - 1.0) * e, kr * (1.0 - e) * (1.0 - e))
}

/// A node at `x` against the walls y = `lo` and y = `hi`: (force, energy).
#[inline]
pub fn morse_node_wall(x: DVec2, lo: f64, hi: f64, kr: f64, beta: f64, d0: f64) -> (DVec2, f64) {
    let (fb, eb) = morse(x.y - lo, kr, beta, d0);
    let (ft, et) = morse(hi - x.y, kr, beta, d0);
    (DVec2::new(0.0, fb - ft), eb + et)
}

/// A node at `x` against a particle: (force on the node, closest surface
/// point, energy). Inside the particle the force still pushes outwards.
#[inline]
pub fn morse_node_particle(
    x: DVec2,
    p: &RigidParticle,
    kr: f64,
    beta: f64,
    d0: f64,
) -> (DVec2, DVec2, f64) {
    let (c, d) = p.surface_point(x);
    let (f, e) = morse(d, kr, beta, d0);
    if f == 0.0 {
        return (DVec2::ZERO, c, 0.0);
    }
    let sep = x - c;
    let len = sep.length();
    let n = if len > 0.0 {
        sep / len * d.signum()
    } else {
        (x - p.centre).normalize_or_zero()
    };
    (n * f, c, e)
}

/// A node at `x` against the segment (a, b): (force on the node, barycentric
/// weights of the closest point on a and b, energy).
#[inline]
pub fn morse_node_segment(
    x: DVec2,
    a: DVec2,
    b: DVec2,
    kr: f64,
    beta: f64,
    d0: f64,
) -> (DVec2, [f64; 2], f64) {
    let (proj, loc) = Segment::new(a, b).project_local_point_and_get_location(x, false);
    let w = match loc {
        SegmentPointLocation::OnVertex(0) => [1.0, 0.0],
        SegmentPointLocation::OnVertex(_) => [0.0, 1.0],
        SegmentPointLocation::OnEdge(w) => w,
    };
    let sep = x - proj.point;
    let d = sep.length();
    let (f, e) = morse(d, kr, beta, d0);
    if f == 0.0 || d == 0.0 {
        return (DVec2::ZERO, w, 0.0);
    }
    (sep / d * f, w, e)
}

/// One cell's share of the work: forces on its own nodes, reactions on other
/// cells' nodes and on particles, energy.
#[derive(Default)]
struct CellWork {
    own: Vec<DVec2>,
    /// (cell index, node, force)
    reactions: Vec<(usize, usize, DVec2)>,
    /// (particle index, force, torque)
    on_particles: Vec<(usize, DVec2, f64)>,
    energy: f64,
}

impl System for MorseRepulsion {
    fn name(&self) -> &'static str {
        "MorseRepulsion"
    }

    fn setup(&mut self, world: &mut World, res: &mut Resources) -> Result<(), SimError> {
        self.d0 = if self.range > 0.0 {
            self.range
        } else {
            2.0 * res.domain.h
        };
        // (only membrane nodes are repelled: without them nothing can overflow)
        let membranes = world.query_mut::<&Membrane>().into_iter().next().is_some();
        if membranes && self.steepness * self.d0 > 50.0 {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: format!(
                    "steepness x range = {:.3e} (beta = {:e} 1/m, d0 = {:e} m): the force e^(beta d0) would overflow; set steepness (the default 1/um suits micrometre-scale scenarios)",
                    self.steepness * self.d0,
                    self.steepness,
                    self.d0
                ),
            });
        }
        if !(self.strength >= 0.0 && self.steepness > 0.0) {
            return Err(SimError::Setup {
                system: self.name().into(),
                message: format!(
                    "needs strength >= 0 and steepness > 0, got {} and {}",
                    self.strength, self.steepness
                ),
            });
        }
        Ok(())
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let (kr, beta, d0) = (self.strength, self.steepness, self.d0);
        let domain = ctx.res.domain.clone();
        let particles: Vec<RigidParticle> = particles_mut(ctx.world)
            .into_iter()
            .map(|(_, p)| p.clone())
            .collect();
        let mut cells = cells_mut(ctx.world);
        let positions: Vec<&[DVec2]> = cells.iter().map(|(_, m)| m.positions.as_slice()).collect();
        let disks: Vec<(DVec2, f64)> = positions
            .iter()
            .map(|x| {
                let c = x.iter().copied().sum::<DVec2>() / x.len().max(1) as f64;
                let r = x.iter().fold(0.0_f64, |r, p| r.max((*p - c).length()));
                (c, r)
            })
            .collect();
        let neighbours = if self.membranes {
            broad_phase(&disks, d0, &domain)
        } else {
            vec![Vec::new(); disks.len()]
        };
        let (lo, hi) = (domain.origin.y, domain.origin.y + domain.size.y);
        let walls = self.walls && !domain.periodic[1];
        let use_particles = self.particles;
        let work: Vec<CellWork> = (0..positions.len())
            .into_par_iter()
            .map(|a| {
                let xa = positions[a];
                let mut w = CellWork {
                    own: vec![DVec2::ZERO; xa.len()],
                    ..CellWork::default()
                };
                for (i, x) in xa.iter().enumerate() {
                    if walls {
                        let (f, e) = morse_node_wall(*x, lo, hi, kr, beta, d0);
                        w.own[i] += f;
                        w.energy += e;
                    }
                    if use_particles {
                        for (k, p) in particles.iter().enumerate() {
                            let shift = domain.image_shift(p.centre - *x);
                            let xs = *x + shift; // the node's image nearest the particle
                            if (xs - p.centre).length() > p.shape.bounding_radius() + d0 {
                                continue;
                            }
                            let (f, c, e) = morse_node_particle(xs, p, kr, beta, d0);
                            if e != 0.0 || f != DVec2::ZERO {
                                w.own[i] += f;
                                w.energy += e;
                                w.on_particles.push((k, -f, (c - p.centre).perp_dot(-f)));
                            }
                        }
                    }
                }
                for &b in &neighbours[a] {
                    let xb = positions[b];
                    let shift = domain.image_shift(disks[b].0 - disks[a].0);
                    let reach = disks[b].1 + d0;
                    let nb = xb.len();
                    for (i, x) in xa.iter().enumerate() {
                        // the image of node i nearest cell b
                        let xs = *x + shift;
                        if (xs - disks[b].0).length() > reach {
                            continue;
                        }
                        // the closest segment of b (first of equals, in order)
                        let mut best: Option<(f64, usize)> = None;
                        for s in 0..nb {
                            let (pa, pb) = (xb[s], xb[(s + 1) % nb]);
                            let d = Segment::new(pa, pb)
                                .project_local_point_and_get_location(xs, false)
                                .0
                                .point
                                .distance(xs);
                            if best.is_none_or(|(bd, _)| d < bd) {
                                best = Some((d, s));
                            }
                        }
                        if let Some((d, s)) = best
                            && d < d0
                        {
                            let (f, wts, e) =
                                morse_node_segment(xs, xb[s], xb[(s + 1) % nb], kr, beta, d0);
                            w.own[i] += f;
                            w.energy += e;
                            w.reactions.push((b, s, -f * wts[0]));
                            w.reactions.push((b, (s + 1) % nb, -f * wts[1]));
                        }
                    }
                }
                w
            })
            .collect();
        // add everything in cell order: own forces, then reactions
        let mut energy = 0.0;
        let mut nodes = 0;
        for (a, w) in work.iter().enumerate() {
            let m = &mut *cells[a].1;
            for (f, o) in m.forces.iter_mut().zip(&w.own) {
                *f += *o;
            }
            nodes += w.own.len();
            energy += w.energy;
        }
        let mut on_particles = vec![(DVec2::ZERO, 0.0); particles.len()];
        for w in &work {
            for &(b, i, f) in &w.reactions {
                cells[b].1.forces[i] += f;
            }
            for &(k, f, t) in &w.on_particles {
                on_particles[k].0 += f;
                on_particles[k].1 += t;
            }
        }
        drop(cells);
        if !particles.is_empty() {
            for ((_, p), (f, t)) in particles_mut(ctx.world).iter_mut().zip(&on_particles) {
                p.force += *f;
                p.torque += *t;
            }
        }
        ctx.res.counters.record("energy.repulsion", energy);
        ctx.processed(nodes);
        Ok(())
    }

    fn reads(&self) -> Access {
        Access::MEMBRANE_POSITIONS | Access::PARTICLE_MOTION | Access::DOMAIN
    }

    fn writes(&self) -> Access {
        Access::MEMBRANE_FORCES | Access::PARTICLE_LOADS | Access::DIAGNOSTICS
    }
}

/// For each cell, the other cells whose bounding disks (grown by d0) overlap
/// its own, found through a uniform grid of bins at least as wide as the
/// largest grown disk diameter; each list is in increasing index order.
fn broad_phase(disks: &[(DVec2, f64)], d0: f64, domain: &Domain) -> Vec<Vec<usize>> {
    let n = disks.len();
    let mut out = vec![Vec::new(); n];
    if n < 2 {
        return out;
    }
    let width = disks.iter().fold(0.0_f64, |w, (_, r)| w.max(2.0 * r + d0));
    let bins_along = |k: usize| -> i64 {
        if domain.periodic[k] {
            ((domain.size[k] / width).floor() as i64).max(1)
        } else {
            i64::MAX
        }
    };
    let counts = [bins_along(0), bins_along(1)];
    let bin_of = |c: DVec2| -> [i64; 2] {
        let q = (c - domain.origin) / width;
        [0, 1].map(|k| {
            let b = q[k].floor() as i64;
            if counts[k] == i64::MAX {
                b
            } else {
                b.rem_euclid(counts[k])
            }
        })
    };
    let mut bins: BTreeMap<[i64; 2], Vec<usize>> = BTreeMap::new();
    for (i, (c, _)) in disks.iter().enumerate() {
        bins.entry(bin_of(*c)).or_default().push(i);
    }
    for (a, (ca, ra)) in disks.iter().enumerate() {
        let [bx, by] = bin_of(*ca);
        let mut cand: Vec<usize> = Vec::new();
        for dy in -1..=1 {
            for dx in -1..=1 {
                let key = [0, 1].map(|k| {
                    let b = [bx, by][k] + [dx, dy][k];
                    if counts[k] == i64::MAX {
                        b
                    } else {
                        b.rem_euclid(counts[k])
                    }
                });
                if let Some(v) = bins.get(&key) {
                    cand.extend(v.iter().copied().filter(|&b| b != a));
                }
            }
        }
        cand.sort_unstable();
        cand.dedup();
        out[a] = cand
            .into_iter()
            .filter(|&b| {
                let (cb, rb) = disks[b];
                let d = (cb - *ca) - domain.image_shift(cb - *ca);
                d.length() <= ra + rb + d0
            })
            .collect();
    }
    out
}

impl Configurable for MorseRepulsion {
    const DOC: &'static str =
        "Morse repulsion of membrane nodes from walls, particles and other membranes";

    fn aliases(name: &str) -> &'static [&'static str] {
        match name {
            "strength" => &["kr"],
            "steepness" => &["beta"],
            "range" => &["d0"],
            _ => &[],
        }
    }
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "strength",
            dim: Dim::Force,
            doc: "k_r, the well depth (alias kr; default 1e-9 N, the seed's)",
        },
        ParamDoc {
            name: "steepness",
            dim: Dim::InverseLength,
            doc: "beta (alias beta; default 1/um: the seed's exponent is in micrometres)",
        },
        ParamDoc {
            name: "range",
            dim: Dim::Length,
            doc: "d0, the range (alias d0; default 0 = 2h)",
        },
        ParamDoc {
            name: "walls",
            dim: Dim::None,
            doc: "repel nodes from the walls in y (default true)",
        },
        ParamDoc {
            name: "membranes",
            dim: Dim::None,
            doc: "repel nodes of different membranes (default true)",
        },
        ParamDoc {
            name: "particles",
            dim: Dim::None,
            doc: "repel nodes from rigid particles (default true)",
        },
    ];
}
