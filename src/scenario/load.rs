//! Loading a scenario: read the file, apply the `--set` overrides one at a
//! time (each re-parsed, so a bad value is named by its argument), parse the
//! typed schema, then resolve.

use std::path::Path;

use super::doc::{self, Doc, FieldPath};
use super::locate::Locator;
use super::resolve::resolve;
use super::schema::ScenarioFile;
use crate::error::{Location, ScenarioError};
use crate::registry::{Registry, ron_options};
use crate::sim::{Loaded, Simulation};

/// Loads a scenario file (with `--set` overrides) using `registry` and
/// spawns its simulation; an error setting a system up is reported against
/// the file's `systems`.
pub fn simulation(
    file: &Path,
    sets: &[String],
    registry: &Registry,
) -> Result<Simulation, ScenarioError> {
    let loaded = load(file, sets, registry)?;
    Simulation::new(loaded).map_err(|e| ScenarioError::Invalid {
        file: file.to_path_buf(),
        location: Location::Whole,
        path: "systems".into(),
        message: e.to_string(),
    })
}

/// Reads, overrides, validates and resolves a scenario file.
///
/// `sets` are `PATH=VALUE` strings, the value in RON syntax and the file's units.
pub fn load(file: &Path, sets: &[String], registry: &Registry) -> Result<Loaded, ScenarioError> {
    // a FIFO or a device would block the read or never end: only a file
    let read_error = |source| ScenarioError::Read {
        file: file.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(file).map_err(read_error)?;
    if !meta.is_file() {
        return Err(read_error(std::io::Error::other(
            "not a regular file (a folder, a FIFO or a device); expected a scenario file",
        )));
    }
    let src = std::fs::read_to_string(file).map_err(|source| ScenarioError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    load_str(file, &src, sets, registry)
}

/// [`load`] from text already read; `file` names it in errors.
pub fn load_str(
    file: &Path,
    src: &str,
    sets: &[String],
    registry: &Registry,
) -> Result<Loaded, ScenarioError> {
    let invalid = |location, path: String, message: String| ScenarioError::Invalid {
        file: file.to_path_buf(),
        location,
        path,
        message,
    };
    // 0. the nesting depth, before a recursive parser (ron's) meets it
    if let Err(e) = Doc::parse(src)
        && e.too_deep
    {
        let (line, col) = doc::line_col(src, e.offset);
        return Err(invalid(
            Location::File { line, col },
            String::new(),
            e.message,
        ));
    }
    // 1. the file as written
    parse_typed(src).map_err(|(off, msg, _)| {
        let (line, col) = doc::line_col(src, off);
        let path = Doc::parse(src)
            .map(|d| d.path_at(off).to_string())
            .unwrap_or_default();
        invalid(Location::File { line, col }, path, msg)
    })?;
    // 2. overrides, one at a time, each re-checked
    let mut text = src.to_string();
    let mut applied = Vec::new();
    for arg in sets {
        let here = |path: String, msg: String| invalid(Location::Set(arg.clone()), path, msg);
        let (p, v) = arg
            .split_once('=')
            .ok_or_else(|| here(String::new(), "expected PATH=VALUE".into()))?;
        let path =
            FieldPath::parse(p).map_err(|m| here(p.trim().into(), format!("bad path: {m}")))?;
        // one value of the field, not text spliced in (`5, stop: 1e-3`
        // would set a second field)
        let value = v.trim();
        Doc::parse(value).map_err(|e| {
            here(
                path.to_string(),
                format!("bad value `{value}`: expected one value ({})", e.message),
            )
        })?;
        let d = Doc::parse(&text).map_err(|e| here(String::new(), e.message))?;
        let next = d
            .with_value(&path, value)
            .map_err(|m| here(path.to_string(), format!("unknown path: {m}")))?;
        parse_typed(&next).map_err(|(_, msg, unknown)| {
            if unknown {
                here(path.to_string(), format!("unknown path: {msg}"))
            } else {
                here(path.to_string(), format!("bad value `{}`: {msg}", v.trim()))
            }
        })?;
        text = next;
        applied.push((path, arg.clone()));
    }
    let d = Doc::parse(&text).map_err(|e| {
        let (line, col) = doc::line_col(&text, e.offset);
        invalid(Location::File { line, col }, String::new(), e.message)
    })?;
    let typed =
        parse_typed(&text).map_err(|(_, m, _)| invalid(Location::Whole, String::new(), m))?;
    let loc = Locator {
        file,
        doc: &d,
        sets: &applied,
    };
    resolve(typed, &loc, registry, text.clone(), sets.to_vec())
}

/// Parses the typed schema; the error is (byte offset, message, whether it
/// is an unknown field).
fn parse_typed(text: &str) -> Result<ScenarioFile, (usize, String, bool)> {
    ron_options().from_str::<ScenarioFile>(text).map_err(|e| {
        let off = doc::offset_of(text, e.span.start.line, e.span.start.col);
        let unknown = matches!(e.code, ron::Error::NoSuchStructField { .. });
        (off, e.code.to_string(), unknown)
    })
}
