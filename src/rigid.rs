//! Rigid particles as numbers: the shape (area, bounding radius, outline,
//! the exact closest point) and the rigid body's pose, velocities and
//! loads. The DLM solver, the repulsion queries and the frames use these
//! plain values; [`crate::components`] makes [`RigidParticle`] the ECS
//! component of a particle entity.

use glam::DVec2;
use serde::Serialize;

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

/// A particle's shape for distance queries in its body frame: a parry2d
/// ball, or an exact ellipse. (parry2d has no ellipse, and the projection on
/// its convex polygons comes from an iterative support-map algorithm whose
/// closest point jitters by ~1e-12 relative: the repulsion energy would not
/// be smooth enough for its gradient to be the force.)
#[derive(Clone, Debug)]
pub enum Collider {
    Ball(parry2d_f64::shape::Ball),
    Ellipse { semi_major: f64, semi_minor: f64 },
}

impl Collider {
    pub fn of(shape: &ParticleShape) -> Self {
        match *shape {
            ParticleShape::Disk { radius } => Collider::Ball(parry2d_f64::shape::Ball::new(radius)),
            ParticleShape::Ellipse {
                semi_major,
                semi_minor,
            } => Collider::Ellipse {
                semi_major,
                semi_minor,
            },
        }
    }

    /// The closest surface point to `q` (body frame) and the signed distance
    /// (negative inside).
    pub fn project(&self, q: DVec2) -> (DVec2, f64) {
        match *self {
            Collider::Ball(b) => {
                use parry2d_f64::query::PointQuery;
                let proj = b.project_local_point(q, false);
                let d = (q - proj.point).length();
                (proj.point, if proj.is_inside { -d } else { d })
            }
            Collider::Ellipse {
                semi_major,
                semi_minor,
            } => {
                let c = closest_on_ellipse(semi_major, semi_minor, q);
                let inside = (q.x / semi_major).powi(2) + (q.y / semi_minor).powi(2) < 1.0;
                let d = (q - c).length();
                (c, if inside { -d } else { d })
            }
        }
    }
}

/// The point of the ellipse x²/a² + y²/b² = 1 closest to `q`, by Eberly's
/// robust bisection ("Distance from a point to an ellipse", 2013): with q in
/// the first quadrant and a ≥ b, the closest point is (a²q0/(t+a²),
/// b²q1/(t+b²)) for the root t of Σ (e_i q_i/(t + e_i²))² = 1, bracketed in
/// [−b² + b q1, −b² + |(a q0, b q1)|]; bisection runs to round-off.
pub fn closest_on_ellipse(a: f64, b: f64, q: DVec2) -> DVec2 {
    // reduce to a >= b and the first quadrant
    let (swap, e0, e1) = if a >= b { (false, a, b) } else { (true, b, a) };
    let (mut y0, mut y1) = if swap { (q.y, q.x) } else { (q.x, q.y) };
    let (s0, s1) = (y0.signum(), y1.signum());
    y0 = y0.abs();
    y1 = y1.abs();
    let (x0, x1) = if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (e0 * y0, e1 * y1);
            let (mut t0, mut t1) = (-e1 * e1 + z1, -e1 * e1 + z0.hypot(z1));
            let f = |t: f64| (z0 / (t + e0 * e0)).powi(2) + (z1 / (t + e1 * e1)).powi(2) - 1.0;
            for _ in 0..200 {
                let t = 0.5 * (t0 + t1);
                if t == t0 || t == t1 {
                    break;
                }
                if f(t) > 0.0 {
                    t0 = t;
                } else {
                    t1 = t;
                }
            }
            let t = 0.5 * (t0 + t1);
            (e0 * e0 * y0 / (t + e0 * e0), e1 * e1 * y1 / (t + e1 * e1))
        } else {
            (0.0, e1)
        }
    } else {
        let lim = (e0 * e0 - e1 * e1) / e0;
        if y0 < lim {
            let x0 = e0 * e0 * y0 / (e0 * e0 - e1 * e1);
            (x0, e1 * (1.0 - (x0 / e0).powi(2)).max(0.0).sqrt())
        } else {
            (e0, 0.0)
        }
    };
    let (x0, x1) = (
        x0 * if s0 < 0.0 { -1.0 } else { 1.0 },
        x1 * if s1 < 0.0 { -1.0 } else { 1.0 },
    );
    if swap {
        DVec2::new(x1, x0)
    } else {
        DVec2::new(x0, x1)
    }
}

/// A rigid particle: pose and velocities of a neutrally buoyant or heavy body.
#[derive(Clone, Debug)]
pub struct RigidParticle {
    pub shape: ParticleShape,
    /// The shape for distance queries (body frame).
    pub collider: Collider,
    /// G \[m\]
    pub centre: DVec2,
    /// θ \[rad\]
    pub angle: f64,
    /// V [m/s]
    pub velocity: DVec2,
    /// ω [rad/s], counter-clockwise positive
    pub angular_velocity: f64,
    /// ρs [kg/m³]
    pub density: f64,
    /// Fr [N/m]: non-hydrodynamic force (repulsion reactions), zeroed each step.
    pub force: DVec2,
    /// Tr \[N\]: its torque about G, counter-clockwise positive.
    pub torque: f64,
}

impl RigidParticle {
    /// A particle at rest.
    pub fn new(shape: ParticleShape, centre: DVec2, angle: f64, density: f64) -> Self {
        RigidParticle {
            collider: Collider::of(&shape),
            shape,
            centre,
            angle,
            velocity: DVec2::ZERO,
            angular_velocity: 0.0,
            density,
            force: DVec2::ZERO,
            torque: 0.0,
        }
    }

    /// The closest point of the surface to `x` (lab frame) and the signed
    /// distance of `x` from it (negative inside).
    pub fn surface_point(&self, x: DVec2) -> (DVec2, f64) {
        let rot = DVec2::from_angle(self.angle);
        let q = DVec2::from_angle(-self.angle).rotate(x - self.centre);
        let (p, d) = self.collider.project(q);
        (self.centre + rot.rotate(p), d)
    }
}
