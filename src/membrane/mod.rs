//! Membranes as numbers (docs/method.md §3, §10): the geometry of a closed node
//! polygon, the force kernels of the three membrane energies, the elastic
//! constants, and rest-shape generation. Plain functions on slices: the
//! systems map them over cells, and nothing here knows of entities, files or
//! scenarios.

pub mod forces;
pub mod geometry;
pub mod material;
pub mod rest_shape;

pub use forces::{
    area_penalty, area_penalty_jvp, area_penalty_jvp_definite, bending_force, bending_force_jvp,
    spring_force, spring_force_jvp, spring_force_jvp_definite,
};
pub use geometry::*;
pub use material::Material;
pub use rest_shape::{
    REST_SHAPE_MAX_ITERATIONS, REST_SHAPE_TOLERANCE, REST_SHAPE_WORK, RestShape, ShapeCache,
    generate_rest_shape,
};
