//! The immersed boundary (docs/method.md §4): Peskin's 4-point kernel ([`kernel`]),
//! spreading and interpolation on a [`Lattice`] ([`transfer`]).
//!
//! 1D kernel, r = |z|/h:
//! δh(z) = (3 − 2r + √(1 + 4r − 4r²)) / (8h) for r ≤ 1,
//!         (5 − 2r − √(−7 + 12r − 4r²)) / (8h) for 1 ≤ r ≤ 2, 0 beyond;
//! Dh(x) = δh(x1) δh(x2). Periodic directions wrap; in a walled direction the
//! grid holds the wall nodes and weights on nodes beyond the wall are dropped,
//! so a membrane node closer than 2h to a wall hands part of its force to the
//! wall (the repulsion keeps nodes near d0 = 2h away).

pub mod kernel;
pub mod transfer;

pub use kernel::{phi, stencil_1d};
pub use transfer::{Lattice, interpolate, spread, spread_contributions, stencil};
