//! Where a problem is: every scenario error names the file and line:column
//! of the offending value, or the `--set` argument that set it, with the
//! field path and what was expected.

use std::path::Path;

use super::doc::{Doc, FieldPath};
use crate::error::{Location, ScenarioError};

/// Builds errors that point into the file, or at the `--set` that set a value.
pub(super) struct Locator<'a> {
    pub(super) file: &'a Path,
    pub(super) doc: &'a Doc,
    /// (path, argument) of each override.
    pub(super) sets: &'a [(FieldPath, String)],
}

impl Locator<'_> {
    pub(super) fn at(&self, path: &FieldPath, message: impl Into<String>) -> ScenarioError {
        let set = self
            .sets
            .iter()
            .rev()
            .find(|(p, _)| p.is_prefix_of(path) || path.is_prefix_of(p));
        let location = match set {
            Some((p, arg)) if p.is_prefix_of(path) => Location::Set(arg.clone()),
            _ => {
                let (line, col) = self.doc.position_of(path);
                Location::File { line, col }
            }
        };
        ScenarioError::Invalid {
            file: self.file.to_path_buf(),
            location,
            path: path.to_string(),
            message: message.into(),
        }
    }
}

pub(super) fn root() -> FieldPath {
    FieldPath::default()
}

pub(super) fn check(
    ok: bool,
    loc: &Locator,
    path: FieldPath,
    msg: impl FnOnce() -> String,
) -> Result<(), ScenarioError> {
    if ok {
        Ok(())
    } else {
        Err(loc.at(&path, msg()))
    }
}

pub(super) fn positive(x: f64, loc: &Locator, path: FieldPath) -> Result<(), ScenarioError> {
    check(x.is_finite() && x > 0.0, loc, path, || {
        format!("expected a positive number, got {x}")
    })
}
