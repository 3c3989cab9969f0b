//! The scenario's pipeline: the default systems of its fluid model (from
//! `crate::systems::registry`), the systems its other fields imply, then
//! its own `systems` list, each built by the registry from its RON
//! parameters, with errors located inside those parameters.

use super::doc::{self, FieldPath, Kind};
use super::locate::{Locator, root};
use crate::error::{Location, ScenarioError};
use crate::fluid::Solver;
use crate::pipeline::{Pipeline, Stage};
use crate::registry::Registry;
use crate::setup::FluidModel;
use crate::units::Units;

/// The pipeline of a scenario: the defaults (when `use_defaults`), the
/// `implied` systems, then the file's `systems` (an entry naming a default
/// replaces it in place), each built from its parameters in `units`. The
/// fluid-step systems (`StokesStep`, `NavierStokesStep`) take `solver`
/// (the fluid's `solver` field) unless their entry names its own.
pub(super) fn build_pipeline(
    (fluid, solver): (&FluidModel, Option<Solver>),
    use_defaults: bool,
    implied: &[&str],
    nan_check: bool,
    loc: &Locator,
    registry: &Registry,
    units: &Units,
) -> Result<Pipeline, ScenarioError> {
    let sp = root().key("systems");
    // (name, params text, byte offset of the params text in the document)
    type Entry = (String, String, Option<(usize, FieldPath)>);
    let mut entries: Vec<Entry> = Vec::new();
    if use_defaults {
        for name in crate::systems::registry::default_systems(fluid) {
            entries.push((name.to_string(), "()".into(), None));
        }
    }
    for name in implied {
        entries.push((name.to_string(), "()".into(), None));
    }
    if let Some(node) = loc.doc.find(&sp) {
        let Kind::Seq { items } = &node.kind else {
            return Err(loc.at(
                &sp,
                "expected a list of systems `[Name, Name(param: value)]`",
            ));
        };
        for (i, it) in items.iter().enumerate() {
            let ip = sp.clone().index(i);
            let text = &loc.doc.src[it.start..it.end];
            let (name, params, off) = match it.name() {
                Some(n) => {
                    let open = text.find('(').unwrap_or(text.len());
                    (n.to_string(), text[open..].to_string(), it.start + open)
                }
                None if matches!(it.kind, Kind::Atom) => {
                    (text.to_string(), "()".to_string(), it.end)
                }
                None => return Err(loc.at(&ip, "expected a system `Name` or `Name(param: value)`")),
            };
            if registry.get(&name).is_none() {
                return Err(loc.at(
                    &ip,
                    format!(
                        "unknown system `{name}`; registered: {}",
                        registry.names().join(", ")
                    ),
                ));
            }
            let entry = (name.clone(), params, Some((off, ip)));
            match entries.iter().position(|e| e.0 == name && e.2.is_none()) {
                Some(k) => entries[k] = entry,
                None => entries.push(entry),
            }
        }
    }
    if let Some(solver) = solver {
        for (name, params, _) in entries.iter_mut() {
            if FLUID_STEPS.contains(&name.as_str()) {
                *params = with_solver(params, solver);
            }
        }
    }
    let mut pipeline = Pipeline::new();
    pipeline.nan_check = nan_check;
    for (name, params, at) in entries {
        let reg = registry.get(&name).ok_or_else(|| {
            loc.at(
                &sp,
                format!("the default system `{name}` is not registered"),
            )
        })?;
        let built = reg.build(&params, units).map_err(|e| match &at {
            Some((off, ip)) => {
                let abs =
                    e.at.map(|(l, c)| off + doc::offset_of(&params, l, c))
                        .unwrap_or(*off);
                let inner = loc.doc.path_at(abs);
                let path = if ip.is_prefix_of(&inner) {
                    inner
                } else {
                    ip.clone()
                };
                if loc
                    .sets
                    .iter()
                    .any(|(p, _)| p.is_prefix_of(&path) || path.is_prefix_of(p))
                {
                    loc.at(&path, e.message.clone())
                } else {
                    let (line, col) = doc::line_col(&loc.doc.src, abs);
                    ScenarioError::Invalid {
                        file: loc.file.to_path_buf(),
                        location: Location::File { line, col },
                        path: path.to_string(),
                        message: e.message.clone(),
                    }
                }
            }
            None => loc.at(&sp, format!("{name}: {}", e.message)),
        })?;
        pipeline.add(reg.stage, built.system, built.params);
    }
    if pipeline
        .schedule()
        .iter()
        .all(|(s, _, _)| *s != Stage::ClearForces)
        && !pipeline.is_empty()
    {
        // A pipeline without ClearForces would accumulate forces across steps.
        let has_forces = pipeline
            .schedule()
            .iter()
            .any(|(s, _, _)| *s == Stage::Forces);
        if has_forces {
            return Err(loc.at(
                &sp,
                "force systems need `ClearForces` in the pipeline (or default_systems: true)",
            ));
        }
    }
    Ok(pipeline)
}

/// The systems the fluid's `solver` field is for.
const FLUID_STEPS: [&str; 2] = ["StokesStep", "NavierStokesStep"];

/// The parameter list `params` (`(...)`) with `solver: <solver>` appended
/// unless it names a solver already. Appended at the end, so that the
/// byte offsets of the entry's own parameters (its error positions) stay.
fn with_solver(params: &str, solver: Solver) -> String {
    let names_one = params
        .match_indices("solver")
        .any(|(k, _)| params[k + 6..].trim_start().starts_with(':'));
    let body = params.trim_end();
    match body.strip_suffix(')') {
        Some(inner) if !names_one => {
            let sep = if inner.trim_end().ends_with('(') || inner.trim_end().ends_with(',') {
                ""
            } else {
                ", "
            };
            format!("{inner}{sep}solver: {solver:?})")
        }
        _ => params.to_string(),
    }
}
