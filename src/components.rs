//! ECS components: one entity per cell, per rigid particle, per domain shifter.
//!
//! A cell's nodes are parallel arrays inside its [`Membrane`], not entities of
//! their own: the ring neighbour loops of the force systems stay plain slices.

use glam::DVec2;
use serde::Serialize;

/// The index of a cell in the scenario's body list order (stable for the run).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct CellId(pub u32);

/// The index of a rigid particle in the scenario's body list order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct ParticleId(pub u32);

/// Elastic constants of a membrane, SI (energies per unit thickness, so N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Material {
    /// k_l [N], eq. 3.2.6
    pub stretch_stiffness: f64,
    /// k_b [N], eq. 3.2.7
    pub bending_stiffness: f64,
    /// k_s [N], eq. 3.2.9
    pub area_stiffness: f64,
}

/// A closed membrane: N nodes counter-clockwise, a spring between consecutive nodes.
#[derive(Clone, Debug)]
pub struct Membrane {
    /// Node positions [m], lab frame.
    pub positions: Vec<DVec2>,
    /// Node velocities [m/s], set by the velocity stage (interpolation or drag).
    pub velocities: Vec<DVec2>,
    /// Force accumulators [N/m]: zeroed by `ClearForces`, added to by force systems.
    pub forces: Vec<DVec2>,
    /// l0 [m]: one rest length for every spring, the side of the initial N-gon.
    pub rest_length: f64,
    /// se [m²]: the target enclosed area, s*·πR0².
    pub target_area: f64,
    /// R0 [m]: radius of the initial circle.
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

/// The shape of a rigid particle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum ParticleShape {
    Disk {
        radius: f64,
    },
    /// Semi-axes along the body's x and y axes.
    Ellipse {
        semi_major: f64,
        semi_minor: f64,
    },
}

impl ParticleShape {
    pub fn area(&self) -> f64 {
        match *self {
            ParticleShape::Disk { radius } => std::f64::consts::PI * radius * radius,
            ParticleShape::Ellipse {
                semi_major,
                semi_minor,
            } => std::f64::consts::PI * semi_major * semi_minor,
        }
    }

    /// Largest distance from the centre to the boundary.
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            ParticleShape::Disk { radius } => radius,
            ParticleShape::Ellipse {
                semi_major,
                semi_minor,
            } => semi_major.max(semi_minor),
        }
    }

    /// `n` boundary points at pose (`centre`, `angle`), counter-clockwise.
    pub fn outline(&self, centre: DVec2, angle: f64, n: usize) -> Vec<DVec2> {
        let (a, b) = match *self {
            ParticleShape::Disk { radius } => (radius, radius),
            ParticleShape::Ellipse {
                semi_major,
                semi_minor,
            } => (semi_major, semi_minor),
        };
        let rot = DVec2::from_angle(angle);
        (0..n)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                centre + rot.rotate(DVec2::new(a * t.cos(), b * t.sin()))
            })
            .collect()
    }
}

/// A rigid particle: pose and velocities of a neutrally buoyant or heavy body.
#[derive(Clone, Debug)]
pub struct RigidParticle {
    pub shape: ParticleShape,
    /// G [m]
    pub centre: DVec2,
    /// θ [rad]
    pub angle: f64,
    /// V [m/s]
    pub velocity: DVec2,
    /// ω [rad/s], counter-clockwise positive
    pub angular_velocity: f64,
    /// ρs [kg/m³]
    pub density: f64,
}
