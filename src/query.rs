//! Deterministic queries over the world, for built-in and user systems:
//! every cell or particle in id order, and a parallel map over membranes.
//!
//! hecs iterates in archetype order, which depends on spawn history; every
//! reduction of the engine instead runs in id order, so its result is the
//! same for any thread count and any spawn order.

use hecs::World;
use rayon::prelude::*;

use crate::components::{CellId, Follow, Membrane, ParticleId, RigidParticle};
use crate::membrane::centroid;

/// Every membrane, mutably, in cell-id order (the order every reduction uses).
pub fn cells_mut(world: &mut World) -> Vec<(CellId, &mut Membrane)> {
    let mut v: Vec<(CellId, &mut Membrane)> = world
        .query_mut::<(&CellId, &mut Membrane)>()
        .into_iter()
        .map(|(id, m)| (*id, m))
        .collect();
    v.sort_by_key(|(id, _)| *id);
    v
}

/// Every rigid particle, mutably, in particle-id order.
pub fn particles_mut(world: &mut World) -> Vec<(ParticleId, &mut RigidParticle)> {
    let mut v: Vec<(ParticleId, &mut RigidParticle)> = world
        .query_mut::<(&ParticleId, &mut RigidParticle)>()
        .into_iter()
        .map(|(id, p)| (*id, p))
        .collect();
    v.sort_by_key(|(id, _)| *id);
    v
}

/// Runs `kernel` on every membrane in parallel (one task per cell, so the
/// result does not depend on the thread count) and returns the node count
/// and the sum of the kernel's return values (an energy), added in cell order.
pub fn par_membranes(
    world: &mut World,
    kernel: impl Fn(&mut Membrane) -> f64 + Sync,
) -> (usize, f64) {
    let mut cells = cells_mut(world);
    let values: Vec<(usize, f64)> = cells
        .par_iter_mut()
        .map(|(_, m)| (m.len(), kernel(m)))
        .collect();
    values
        .iter()
        .fold((0, 0.0), |(n, e), (k, v)| (n + k, e + v))
}

/// The lab-frame x the shifter follows, at time `t`.
pub fn followed_x(follow: &Follow, world: &World, t: f64) -> Option<f64> {
    match *follow {
        Follow::Cell(id) => world
            .query::<(&CellId, &Membrane)>()
            .iter()
            .find(|(c, _)| **c == id)
            .map(|(_, m)| centroid(&m.positions).x),
        Follow::Interface { speed, start } => Some(start + speed * t),
    }
}
