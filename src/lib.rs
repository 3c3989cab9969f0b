//! # cellflow
//!
//! Two-dimensional simulation of red blood cells, vesicles and rigid particles
//! flowing through microchannels: elastic spring-network membranes coupled to
//! the fluid by the immersed boundary method, rigid particles by distributed
//! Lagrange multipliers, in a computational window that can follow a cell or a
//! meniscus. The method is in `docs/method.md`; the architecture is an
//! ECS: cells, particles and domain shifters are [`hecs`] entities, the grid
//! fluid and the other exactly-one things are [`Resources`], and named
//! [`System`]s run in a fixed, timed [`Pipeline`].
//!
//! # Layers
//!
//! The modules are in layers, bottom up; an import only points down the
//! list, and no two files import each other in a cycle (`tests/layers.rs`
//! reads the source and holds it to both):
//!
//! 1. **numerics** — [`linalg`], [`krylov`] (GMRES), [`fluid`] (meshes, the fast elliptic
//!    solver, Uzawa, DLM, advection), [`ib`] (kernel, spread, interpolate),
//!    [`membrane`] (geometry, force kernels, rest shapes), [`rigid`]
//!    (shapes, a rigid body's motion). Slices in, slices out: nothing of
//!    entities, files, scenarios or checkpoints.
//! 2. **state** — plain data: [`state::State`] (what a run carries, no
//!    I/O), [`components`], [`resources`], [`setup`] (the resolved problem),
//!    [`units`], [`error`].
//! 3. **engine** — [`pipeline`] (the [`System`] contract, [`pipeline::Access`]),
//!    [`sim`], [`registry`], [`fluid_solve`] (the interface fluid systems
//!    build on), [`coupling`] (explicit or semi-implicit membrane–fluid
//!    coupling), [`query`], [`prelude`] (the API of a system).
//! 4. **systems** — [`systems`]: the built-in systems on the prelude only,
//!    the built-in registry and the default pipelines.
//! 5. **files** — [`scenario`] (parse, resolve) and [`output`] (writers,
//!    the checkpoint file). Only these and the front end touch the disk.
//! 6. **front end** — `cli` (cargo feature `cli`, on by default): the
//!    command line, setup printing, the validation harness. The engine
//!    builds and tests without it (`cargo test --no-default-features --lib`).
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

// numerics: slices and meshes in, slices out
pub mod fluid;
pub mod ib;
pub mod krylov;
pub mod linalg;
pub mod membrane;
pub mod rigid;

// state: plain data, the ECS components and resources
pub mod components;
pub mod error;
pub mod resources;
pub mod setup;
pub mod state;
pub mod units;

// engine
pub mod coupling;
pub mod fluid_solve;
pub mod pipeline;
pub mod prelude;
pub mod query;
pub mod registry;
pub mod sim;

// the built-in systems, on the prelude only
#[path = "../systems/mod.rs"]
pub mod systems;

// files in and out
pub mod output;
pub mod scenario;

// the front end
#[cfg(feature = "cli")]
pub mod cli;

pub use pipeline::{Pipeline, Stage, System};
pub use resources::Resources;
pub use sim::Simulation;
