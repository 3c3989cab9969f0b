//! The front end (cargo feature `cli`, on by default): the `cellflow`
//! command line, the printing of a resolved setup, the progress display and
//! the validation harness. `src/main.rs` is `cellflow::cli::main()`; a
//! user's own binary calls [`main_with`] with their registry and gets the
//! whole command line for their systems (examples/custom_force.rs);
//! [`main_from`] takes the arguments too, for tests. The engine builds without it
//! (`cargo build --no-default-features`).

mod args;
mod commands;
mod print;
pub mod progress;
mod report;
mod shipped;
pub mod signals;
pub mod sweep;
pub mod validate;

pub use commands::{main, main_from, main_with};
