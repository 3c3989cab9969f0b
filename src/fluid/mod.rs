//! The grid-fluid resource: the uniform grid and its nodal fields.
//!
//! Velocity and force density live on the nodes of the fine grid T_h
//! (row-major, `j * nx + i`). A periodic direction stores each node once (the
//! node at `L` is the node at `0`); a walled direction stores both boundary
//! nodes.

mod grid;

pub use grid::FluidGrid;
