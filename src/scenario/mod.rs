//! Scenario files: parse, apply `--set` overrides, validate, convert to SI.
//!
//! [`load`] turns a RON file into a [`Loaded`] scenario: the resolved
//! [`Setup`] (SI, every range checked, rest shapes generated) and the
//! [`crate::Pipeline`] of systems built by the [`crate::registry::Registry`].
//! Every problem is a [`crate::error::ScenarioError`] naming the file,
//! line:column (or the `--set` argument), the field path and what was
//! expected.
//!
//! - [`schema`]: the file's typed fields (serde);
//! - [`doc`]: the untyped document, for positions and `--set` edits;
//! - `load`: read, override, parse; `locate`: where an error is;
//! - `resolve`: the stages of checking and converting, with `fluid`,
//!   `bodies` and `pipeline` for the larger parts.

mod bodies;
pub mod doc;
mod fluid;
mod load;
mod locate;
mod pipeline;
mod resolve;
pub mod schema;

pub use crate::setup::*;
pub use crate::setup::{CFL_ESTIMATE, IB_ESTIMATE};
pub use crate::sim::Loaded;
pub use bodies::SplitMix;
pub use load::{load, load_str, simulation};
