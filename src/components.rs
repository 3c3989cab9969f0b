//! ECS components: one entity per cell, per rigid particle, per domain shifter.
//!
//! A cell's nodes are parallel arrays inside its [`Membrane`], not entities of
//! their own: the ring neighbour loops of the force systems stay plain slices.

use glam::DVec2;
use serde::Serialize;

use crate::membrane::geometry::{
    aspect_ratio, centroid, farthest_node_angle, inclination, max_strain, perimeter, polygon_area,
    tank_treading_velocity,
};
pub use crate::membrane::material::Material;
pub use crate::rigid::{Collider, ParticleShape, RigidParticle, closest_on_ellipse};

/// The index of a cell in the scenario's body list order (stable for the run).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct CellId(pub u32);

/// The index of a rigid particle in the scenario's body list order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct ParticleId(pub u32);

/// A closed membrane: N nodes counter-clockwise, a spring between consecutive nodes.
#[derive(Clone, Debug)]
pub struct Membrane {
    /// Node positions \[m\], lab frame.
    pub positions: Vec<DVec2>,
    /// Node velocities [m/s], set by the velocity stage (interpolation or drag).
    pub velocities: Vec<DVec2>,
    /// Force accumulators [N/m]: zeroed by `ClearForces`, added to by force systems.
    pub forces: Vec<DVec2>,
    /// l0 \[m\]: one rest length for every spring, the side of the initial N-gon.
    pub rest_length: f64,
    /// se \[m²\]: the target enclosed area, s*·πR0².
    pub target_area: f64,
    /// R0 \[m\]: radius of the initial circle.
    pub radius: f64,
    pub material: Material,
}

impl Membrane {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// What a [`DomainShifter`] keeps in place in the window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Follow {
    /// The centroid of a cell (docs/method.md §9: a single cell in a long channel).
    Cell(CellId),
    /// A flat interface moving right at `speed` \[m/s\], at `start` \[m\] (lab
    /// frame) at t = 0.
    Interface { speed: f64, start: f64 },
}

/// Moves the computational window with what it follows (docs/method.md §9): the
/// `AdvanceDomain` system shifts the grid whenever the followed x position
/// is one stride (2h) further right, relative to the window, than it was
/// at the start (`anchor`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DomainShifter {
    pub follow: Follow,
    /// x of the followed position minus the window's left edge at t = 0 \[m\].
    pub anchor: f64,
}

/// Diagnostics of one cell (docs/method.md §10), as written to cells.csv.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CellDiagnostics {
    pub cx: f64,
    pub cy: f64,
    /// Principal-axis inclination \[rad\], (−π/2, π/2].
    pub angle: f64,
    /// The seed's farthest-node inclination \[rad\].
    pub angle_far: f64,
    /// Tank-treading velocity: [m/s], or scaled by γ̇R0/2 when a shear rate is defined.
    pub tt_velocity: f64,
    pub area_rel_err: f64,
    pub max_strain: f64,
    pub perimeter: f64,
    /// a/b of the ellipse with the same second area moments.
    pub aspect_ratio: f64,
}

impl CellDiagnostics {
    pub fn of(m: &Membrane, shear_rate: Option<f64>) -> Self {
        let c = centroid(&m.positions);
        let vtt = tank_treading_velocity(&m.positions, &m.velocities);
        CellDiagnostics {
            cx: c.x,
            cy: c.y,
            angle: inclination(&m.positions),
            angle_far: farthest_node_angle(&m.positions),
            tt_velocity: match shear_rate {
                Some(g) if g != 0.0 => vtt / (g * m.radius / 2.0),
                _ => vtt,
            },
            area_rel_err: (polygon_area(&m.positions) - m.target_area) / m.target_area,
            max_strain: max_strain(&m.positions, m.rest_length),
            perimeter: perimeter(&m.positions),
            aspect_ratio: aspect_ratio(&m.positions),
        }
    }
}
