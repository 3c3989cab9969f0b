//! # cellflow
//!
//! Two-dimensional simulation of red blood cells, vesicles and rigid particles
//! flowing through microchannels: elastic spring-network membranes coupled to
//! the fluid by the immersed boundary method, rigid particles by distributed
//! Lagrange multipliers, in a computational window that can follow a cell or a
//! meniscus. The method is in `SPEC.md` of the project; the architecture is an
//! ECS: cells, particles and domain shifters are [`hecs`] entities, the grid
//! fluid and the other exactly-one things are [`Resources`], and named
//! [`System`]s run in a fixed, timed [`Pipeline`].
//!
//! Load a scenario, step it, read the state:
//!
//! ```
//! use cellflow::prelude::*;
//!
//! let ron = r#"Scenario(
//!     name: "doc", units: (base: Seed),
//!     domain: (size: (20.0, 20.0), h: 0.5),
//!     fluid: FreeDraining(drag: 1.0),
//!     materials: {"rbc": ()},
//!     bodies: [Cell(material: "rbc", radius: 2.8, nodes: 40, centre: (10.0, 10.0))],
//!     time: (dt: 1e-6, max_steps: 10),
//! )"#;
//! let loaded = cellflow::scenario::load_str("doc.ron".as_ref(), ron, &[], &Registry::builtin()).unwrap();
//! let mut sim = Simulation::new(loaded).unwrap();
//! sim.proceed(10).unwrap();
//! sim.for_each_cell(|id, m| {
//!     let d = CellDiagnostics::of(m, None);
//!     // a circle at rest stays where it is
//!     assert!((d.cx - 10e-6).abs() < 1e-12, "cell {} moved", id.0);
//! });
//! ```

// `!(x > 0.0)` rejects NaN as well as the non-positive, on purpose, in the
// checks of input and settings; the numerical kernels index their arrays as
// the formulas do (the tridiagonal and FFT sweeps, the small dense solve).
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    clippy::nonminimal_bool,
    clippy::needless_range_loop
)]

/// The source this binary was built from: the git commit, `-dirty` with
/// uncommitted changes, or `unknown` (see `build.rs`). Run folders record
/// it in manifest.json, with the build of each resume.
pub const BUILD: &str = env!("CELLFLOW_BUILD");

pub mod checkpoint;
pub mod components;
pub mod error;
pub mod fluid;
pub mod ib;
pub mod linalg;
pub mod membrane;
pub mod output;
pub mod pipeline;
pub mod resources;
pub mod scenario;
pub mod sim;
pub mod validate;

#[path = "../systems/mod.rs"]
pub mod systems;

pub use pipeline::{Pipeline, Stage, System};
pub use resources::Resources;
pub use sim::Simulation;

/// Everything a system (built-in or user) needs.
pub mod prelude {
    pub use crate::checkpoint::State;
    pub use crate::components::{
        CellId, DomainShifter, Follow, Material, Membrane, ParticleId, ParticleShape, RigidParticle,
    };
    pub use crate::error::{ScenarioError, SimError};
    pub use crate::fluid::FluidGrid;
    pub use crate::membrane::{
        CellDiagnostics, area_in_strip, aspect_ratio, centroid, perimeter, polygon_area,
    };
    pub use crate::pipeline::{Pipeline, Stage, StepCtx, System, Writes};
    pub use crate::resources::{Clock, Domain, Params, Resources, Series};
    pub use crate::scenario::registry::{Configurable, ParamDoc, Registry};
    pub use crate::scenario::units::Dim;
    pub use crate::sim::Simulation;
    pub use glam::DVec2;
    pub use hecs::{Entity, World};
    pub use parry2d_f64 as parry;
    pub use rayon::prelude::*;
    pub use serde::{Deserialize, Serialize};
}
