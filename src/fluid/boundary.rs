//! Boundary conditions of the grid fluid (docs/method.md §6) and the undisturbed flow
//! that supplies their values.
//!
//! The y direction is periodic or walled (walls at y = 0 and y = H); the x
//! direction is periodic, Dirichlet at both ends, or do-nothing
//! (µ∂u/∂n − p n = 0) at the left end and Dirichlet at the right. Every
//! Dirichlet node takes the undisturbed flow's velocity at its height, so the
//! walls of a shear flow move at ∓U/2 and the ends of a Poiseuille channel
//! carry its parabola.

use glam::DVec2;
use serde::Serialize;

/// What the left and right ends of the window are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum XBoundary {
    /// Periodic in x.
    Periodic,
    /// Dirichlet on both ends (the undisturbed profile).
    Dirichlet,
    /// Do-nothing µ∂u/∂n − p n = 0 on the left end (Γ4), Dirichlet on the right.
    DoNothingLeft,
}

/// The flow far from any body: it fills the Dirichlet nodes and, optionally,
/// the initial field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Flow {
    /// Fluid and walls at rest.
    Rest,
    /// Simple shear u = γ̇ (y − H/2) e_x: walls at ∓γ̇H/2.
    Shear {
        /// γ̇ [1/s]
        rate: f64,
    },
    /// Plane Poiseuille u = 4 U y (H − y)/H² e_x, walls at rest. In a periodic
    /// channel a body force G = 8 µ U / H² drives it; with Dirichlet ends the
    /// profile at the ends does (and the pressure gradient develops).
    Poiseuille {
        /// U [m/s], the centre-line speed.
        centre_speed: f64,
    },
    /// Plug flow u = U e_x, the walls sliding at U.
    Uniform {
        /// U [m/s]
        speed: f64,
    },
    /// A flat interface (a meniscus) advancing at U (seed §3.3.2): u = U e_x
    /// between the walls, which are at rest. On the right end of a window
    /// that follows the interface, it is the interface's velocity.
    Interface {
        /// U [m/s]
        speed: f64,
    },
}

impl Flow {
    /// The undisturbed velocity at height `y` above the bottom wall of a
    /// channel of height `height` [m/s].
    pub fn velocity(&self, y: f64, height: f64) -> DVec2 {
        match *self {
            Flow::Rest => DVec2::ZERO,
            Flow::Shear { rate } => DVec2::new(rate * (y - 0.5 * height), 0.0),
            Flow::Poiseuille { centre_speed } => DVec2::new(
                4.0 * centre_speed * y * (height - y) / (height * height),
                0.0,
            ),
            Flow::Uniform { speed } => DVec2::new(speed, 0.0),
            Flow::Interface { speed } => {
                // the wall nodes (y = 0, H up to round-off) are at rest
                let eps = 1e-9 * height;
                if y > eps && y < height - eps {
                    DVec2::new(speed, 0.0)
                } else {
                    DVec2::ZERO
                }
            }
        }
    }

    /// The shear rate of the undisturbed flow, when it is a shear flow.
    pub fn shear_rate(&self) -> Option<f64> {
        match *self {
            Flow::Shear { rate } => Some(rate),
            _ => None,
        }
    }
}

/// The fluid's boundary conditions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Boundary {
    pub x: XBoundary,
    /// Periodic in y (else walls at y = 0, H).
    pub periodic_y: bool,
    pub flow: Flow,
    /// A uniform body force density [N/m³] added to the spread forces (the
    /// driving force of a periodic Poiseuille channel).
    pub body_force: DVec2,
}

impl Boundary {
    /// Boundary conditions at rest with the given periodicity: walls with
    /// no-slip where a direction is not periodic.
    pub fn at_rest(periodic: [bool; 2]) -> Self {
        Boundary {
            x: if periodic[0] {
                XBoundary::Periodic
            } else {
                XBoundary::Dirichlet
            },
            periodic_y: periodic[1],
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        }
    }

    pub fn periodic(&self) -> [bool; 2] {
        [self.x == XBoundary::Periodic, self.periodic_y]
    }

    /// Whether the pressure is defined only up to a constant (no do-nothing boundary).
    pub fn pressure_has_constant_mode(&self) -> bool {
        self.x != XBoundary::DoNothingLeft
    }
}
