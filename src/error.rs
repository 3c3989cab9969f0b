//! The library's error types: bad input ([`ScenarioError`]) and a failed
//! simulation ([`SimError`]). Both print as one line.

use std::path::PathBuf;

/// Where a scenario problem is: a place in the file, a `--set` argument, or the file as a whole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// 1-based line and column in the scenario file.
    File { line: usize, col: usize },
    /// The `--set PATH=VALUE` argument that introduced the value.
    Set(String),
    /// No finer position applies.
    Whole,
}

/// Bad input: a scenario that cannot be read, parsed or accepted, or an
/// output folder that cannot be written. The CLI exits with code 2.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// `file:line:col: path: message`
    #[error("{}", format_invalid(.file, .location, .path, .message))]
    Invalid {
        file: PathBuf,
        location: Location,
        /// The field path (`bodies[0].centre`), empty for the whole scenario.
        path: String,
        /// What was wrong and what was expected.
        message: String,
    },
    #[error("{}: cannot read the scenario file: {source}", .file.display())]
    Read {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot write the output folder: {source}", .dir.display())]
    Output {
        dir: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "{}: in use by process {pid}, which is running it (see its run.lock); wait for it to end, or stop it first",
        .dir.display()
    )]
    Busy { dir: PathBuf, pid: u32 },
    #[error(
        "{}: holds a run ({status}); continue it with `cellflow run --resume {}`, choose another --out, or add --overwrite to clear the folder first",
        .dir.display(),
        .dir.display()
    )]
    Occupied { dir: PathBuf, status: String },
}

fn format_invalid(file: &std::path::Path, loc: &Location, path: &str, msg: &str) -> String {
    let place = match loc {
        Location::File { line, col } => format!("{}:{line}:{col}", file.display()),
        Location::Set(arg) => format!("{}: --set {arg}", file.display()),
        Location::Whole => file.display().to_string(),
    };
    if path.is_empty() {
        format!("{place}: {msg}")
    } else {
        format!("{place}: {path}: {msg}")
    }
}

/// A simulation that cannot go on. The CLI exits with code 1.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("non-finite value in {entity} after system {system} at step {step}")]
    NonFinite {
        system: String,
        entity: String,
        step: u64,
    },
    #[error(
        "{system} did not converge at step {step}: {iterations} iterations, residual {residual:e}"
    )]
    SolverDiverged {
        system: String,
        step: u64,
        iterations: usize,
        residual: f64,
    },
    #[error("{system}: {message}")]
    Setup { system: String, message: String },
    #[error("{system} at step {step}: {message}")]
    Step {
        system: String,
        step: u64,
        message: String,
    },
    #[error("writing outputs: {0}")]
    Output(String),
}

impl From<std::io::Error> for SimError {
    fn from(e: std::io::Error) -> Self {
        SimError::Output(e.to_string())
    }
}
