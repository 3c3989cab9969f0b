//! Resolving a parsed scenario: every range checked, every value in SI,
//! the rest shapes generated and the pipeline built. [`resolve`] reads as
//! the list of its stages; each stage checks and converts one part of the
//! file and names the field of any problem.

use std::collections::BTreeMap;

use super::bodies::{free_draining_limit, immersed_boundary_limit, resolve_bodies};
use super::doc::FieldPath;
use super::fluid::resolve_fluid;
use super::locate::{Locator, check, positive, root};
use super::pipeline::build_pipeline;
use super::schema::{Every, FluidSpec, ScenarioFile, WindowSpec};
use crate::components::{CellId, Follow, Material};
use crate::error::ScenarioError;
use crate::fluid::Flow;
use crate::registry::Registry;
use crate::resources::Domain;
use crate::setup::{
    Body, FluidModel, OutputsSetup, PngSetup, Schedule, Setup, TimeSetup, UnitsReport,
};
use crate::setup::{CFL_ESTIMATE, IB_ESTIMATE};
use crate::sim::Loaded;
use crate::units::{Dim, Units};

/// Checks and converts a parsed scenario, `text` being its source with the
/// `overrides` applied.
pub(super) fn resolve(
    f: ScenarioFile,
    loc: &Locator,
    registry: &Registry,
    text: String,
    overrides: Vec<String>,
) -> Result<Loaded, ScenarioError> {
    check_name(&f.name, loc)?;
    let u = Units::resolve(&f.units)
        .map_err(|(field, msg)| loc.at(&root().key("units").key(field), msg))?;
    let domain = resolve_domain(&f, loc, &u)?;
    let solver = match &f.fluid {
        FluidSpec::Stokes { solver, .. } | FluidSpec::NavierStokes { solver, .. } => *solver,
        FluidSpec::FreeDraining { .. } => None,
    };
    let fluid = resolve_fluid(f.fluid, &domain, loc, &u)?;
    let materials = resolve_materials(&f, loc, &u)?;
    let bodies = resolve_bodies(&f.bodies, &domain, &materials, loc, &u)?;
    let time = resolve_time(&f, loc, &u)?;
    let stability = stability(&fluid, &bodies, &domain, &time, loc)?;
    // cells are numbered over `Cell` bodies in order (window, png highlight)
    let cell_count = bodies.iter().filter(|b| matches!(b, Body::Cell(_))).count();
    let outputs = resolve_outputs(&f, cell_count, loc, &u)?;
    let window = resolve_window(&f.window, &fluid, &domain, cell_count, loc)?;
    // the systems the scenario's other fields imply, beside the defaults
    let implied: &[&str] = if window.is_some() {
        &["AdvanceDomain"]
    } else {
        &[]
    };
    let pipeline = build_pipeline(
        (&fluid, solver),
        f.default_systems,
        implied,
        f.nan_check,
        loc,
        registry,
        &u,
    )?;
    let setup = Setup {
        name: f.name,
        description: f.description,
        file: loc.file.to_path_buf(),
        text,
        overrides,
        units: UnitsReport::new(&u, crate::units::UnitNames::of(&f.units)),
        domain,
        fluid,
        window,
        bodies,
        time,
        outputs,
        nan_check: f.nan_check,
        stability,
    };
    Ok(Loaded { setup, pipeline })
}

/// The name is a folder name (it names the output folder).
fn check_name(name: &str, loc: &Locator) -> Result<(), ScenarioError> {
    // `.` and `..` are folders already (the default output folder is
    // out/<name>): the run would land in out/ or the current folder
    check(
        !name.is_empty()
            && name.chars().any(|c| c != '.')
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)),
        loc,
        root().key("name"),
        || {
            format!(
                "expected a folder name (letters, digits, `-`, `_`, `.`; not only dots), got \"{}\"",
                name
            )
        },
    )?;
    Ok(())
}

fn resolve_domain(f: &ScenarioFile, loc: &Locator, u: &Units) -> Result<Domain, ScenarioError> {
    let p = root();
    // domain
    let dp = p.clone().key("domain");
    let size = f.domain.size * u.length;
    positive(f.domain.size.x, loc, dp.clone().key("size"))?;
    positive(f.domain.size.y, loc, dp.clone().key("size"))?;
    positive(f.domain.h, loc, dp.clone().key("h"))?;
    let h = f.domain.h * u.length;
    let mut cells = [0usize; 2];
    for (d, len) in [size.x, size.y].into_iter().enumerate() {
        let c = len / h;
        let axis = ["x (length)", "y (height)"][d];
        check(
            (c - c.round()).abs() < 1e-6 * c.max(1.0) && c.round() >= 4.0,
            loc,
            dp.clone().key("h"),
            || {
                format!(
                    "the domain's {axis} must be a whole number (at least 4) of h; it is {c:.6} h"
                )
            },
        )?;
        cells[d] = c.round() as usize;
    }
    let domain = Domain {
        size,
        h,
        cells,
        periodic: [f.domain.periodic.0, f.domain.periodic.1],
        origin: f.domain.origin * u.length,
        shifts: 0,
    };
    Ok(domain)
}

fn resolve_materials(
    f: &ScenarioFile,
    loc: &Locator,
    u: &Units,
) -> Result<BTreeMap<String, Material>, ScenarioError> {
    let p = root();
    // materials
    let mut materials = BTreeMap::new();
    for (name, m) in &f.materials {
        let mp = p.clone().key("materials").key(name);
        for (field, x) in [
            ("stretch_stiffness", m.stretch_stiffness),
            ("bending_stiffness", m.bending_stiffness),
            ("area_stiffness", m.area_stiffness),
        ] {
            check(
                x.is_finite() && x >= 0.0,
                loc,
                mp.clone().key(field),
                || format!("expected a stiffness >= 0, got {x}"),
            )?;
        }
        materials.insert(
            name.clone(),
            Material {
                stretch_stiffness: u.si(Dim::Force, m.stretch_stiffness),
                bending_stiffness: u.si(Dim::Force, m.bending_stiffness),
                area_stiffness: u.si(Dim::Force, m.area_stiffness),
            },
        );
    }
    Ok(materials)
}

fn resolve_time(f: &ScenarioFile, loc: &Locator, u: &Units) -> Result<TimeSetup, ScenarioError> {
    let p = root();
    // time
    let tp = p.clone().key("time");
    positive(f.time.dt, loc, tp.clone().key("dt"))?;
    if let Some(s) = f.time.stop {
        positive(s, loc, tp.clone().key("stop"))?;
    }
    if let Some(n) = f.time.max_steps {
        check(n >= 1, loc, tp.clone().key("max_steps"), || {
            "expected at least 1 step".into()
        })?;
    }
    check(
        f.time.stop.is_some() || f.time.max_steps.is_some(),
        loc,
        tp.clone(),
        || "missing stop criterion: expected `stop` (simulated time) or `max_steps`".into(),
    )?;
    let time = TimeSetup {
        dt: u.si(Dim::Time, f.time.dt),
        stop: f.time.stop.map(|s| u.si(Dim::Time, s)),
        max_steps: f.time.max_steps,
    };
    Ok(time)
}

/// The stability limits of the step: the free-draining limit (a step past
/// it is refused), the immersed-boundary estimate and the advection limit
/// (a step past them is warned about by `check` and `run`, refused with
/// `--strict`).
fn stability(
    fluid: &FluidModel,
    bodies: &[Body],
    domain: &Domain,
    time: &TimeSetup,
    loc: &Locator,
) -> Result<BTreeMap<String, f64>, ScenarioError> {
    let tp = root().key("time");
    // stability of the explicit membrane update
    let mut stability = BTreeMap::new();
    let viscosity = match *fluid {
        FluidModel::Stokes { viscosity, .. } | FluidModel::NavierStokes { viscosity, .. } => {
            Some(viscosity)
        }
        FluidModel::FreeDraining { .. } => None,
    };
    if let Some(mu) = viscosity
        && let Some(limit) = immersed_boundary_limit(bodies, mu, domain.h)
    {
        stability.insert(IB_ESTIMATE.to_string(), limit);
    }
    // the advection sub-steps NavierStokesStep takes by default (CFL 0.5,
    // at most 1000 a step) at the undisturbed flow's largest speed
    if let FluidModel::NavierStokes { boundary, .. } = fluid {
        let rows = domain.cells[1];
        let speed = (0..=rows)
            .map(|j| {
                boundary
                    .flow
                    .velocity(j as f64 * domain.h, domain.size.y)
                    .length()
            })
            .fold(0.0_f64, f64::max);
        if speed > 0.0 {
            stability.insert(CFL_ESTIMATE.to_string(), 1000.0 * 0.5 * domain.h / speed);
        }
    }
    if let FluidModel::FreeDraining { drag } = *fluid
        && let Some(limit) = free_draining_limit(bodies, drag)
    {
        stability.insert("free-draining membrane (explicit Euler)".to_string(), limit);
        check(time.dt <= limit, loc, tp.clone().key("dt"), || {
            format!(
                "dt = {:e} s exceeds the explicit stability limit {limit:e} s of the membrane forces with drag {drag:e} Pa*s",
                time.dt
            )
        })?;
    }
    Ok(stability)
}

fn resolve_outputs(
    f: &ScenarioFile,
    cell_count: usize,
    loc: &Locator,
    u: &Units,
) -> Result<OutputsSetup, ScenarioError> {
    let p = root();
    // outputs
    let op = p.clone().key("outputs");
    let sched = |e: Every, path: FieldPath| -> Result<Schedule, ScenarioError> {
        match e {
            Every::Steps(n) => {
                check(n >= 1, loc, path.clone(), || {
                    "expected Steps(n) with n >= 1".into()
                })?;
                Ok(Schedule::Steps(n))
            }
            Every::Time(t) => {
                positive(t, loc, path.clone())?;
                Ok(Schedule::Time(u.si(Dim::Time, t)))
            }
            Every::Times(at) => {
                check(
                    !at.is_empty()
                        && at.iter().all(|t| t.is_finite() && *t >= 0.0)
                        && at.windows(2).all(|w| w[0] < w[1]),
                    loc,
                    path.clone(),
                    || {
                        "expected Times([t1, t2, ...]): at least one time, none negative, ascending"
                            .into()
                    },
                )?;
                Ok(Schedule::Times(
                    at.iter().map(|t| u.si(Dim::Time, *t)).collect(),
                ))
            }
        }
    };
    let outputs = OutputsSetup {
        rest_shapes: f.outputs.rest_shapes,
        csv: f
            .outputs
            .csv
            .clone()
            .map(|c| sched(c.every, op.clone().key("csv").key("every")))
            .transpose()?,
        vtk: f
            .outputs
            .vtk
            .clone()
            .map(|c| sched(c.every, op.clone().key("vtk").key("every")))
            .transpose()?,
        png: match f.outputs.png.clone() {
            Some(c) => {
                check(
                    (64..=8192).contains(&c.width),
                    loc,
                    op.clone().key("png").key("width"),
                    || format!("expected a width of 64 to 8192 pixels, got {}", c.width),
                )?;
                if let Some(k) = c.highlight {
                    check(
                        k < cell_count,
                        loc,
                        op.clone().key("png").key("highlight"),
                        || {
                            format!(
                                "expected a cell index below {cell_count} (the scenario's cells, from 0)"
                            )
                        },
                    )?;
                }
                Some(PngSetup {
                    every: sched(c.every, op.clone().key("png").key("every"))?,
                    width: c.width,
                    highlight: c.highlight.map(|k| k as u32),
                    field: c.field,
                    arrows: c.arrows,
                    cells: c.cells,
                })
            }
            None => None,
        },
        checkpoint: f
            .outputs
            .checkpoint
            .clone()
            .map(|c| sched(c.every, op.clone().key("checkpoint").key("every")))
            .transpose()?,
    };
    Ok(outputs)
}

fn resolve_window(
    window: &WindowSpec,
    fluid: &FluidModel,
    domain: &Domain,
    cell_count: usize,
    loc: &Locator,
) -> Result<Option<Follow>, ScenarioError> {
    let p = root();
    // moving window
    let wp = p.clone().key("window");
    let window = match *window {
        WindowSpec::Fixed => None,
        WindowSpec::FollowCell { cell } => {
            check(cell < cell_count, loc, wp.clone().key("cell"), || {
                format!("expected a cell index below {cell_count} (the scenario's cells, from 0)")
            })?;
            check(!domain.periodic[0], loc, wp.clone(), || {
                "a moving window needs a domain that is not periodic in x".into()
            })?;
            Some(Follow::Cell(CellId(cell as u32)))
        }
        WindowSpec::FollowInterface => {
            let speed = match fluid.boundary().map(|b| b.flow) {
                Some(Flow::Interface { speed }) => speed,
                _ => {
                    return Err(loc.at(
                        &wp,
                        "following an interface needs the fluid's `flow: Interface(speed: U)`",
                    ));
                }
            };
            Some(Follow::Interface {
                speed,
                start: domain.origin.x + domain.size.x,
            })
        }
    };
    Ok(window)
}
