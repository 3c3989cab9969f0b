//! Scenario files: parse, apply `--set` overrides, validate, convert to SI.
//!
//! [`load`] turns a RON file into a [`Loaded`] scenario: the resolved
//! [`Setup`] (SI, every range checked, rest shapes generated) and the
//! [`Pipeline`] of systems built by the [`Registry`]. Every problem is a
//! [`ScenarioError`] naming the file, line:column (or the `--set` argument),
//! the field path and what was expected.

pub mod doc;
pub mod registry;
pub mod schema;
pub mod units;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec2;
use serde::Serialize;

use crate::components::{CellId, Follow, Material, ParticleShape};
use crate::error::{Location, ScenarioError};
use crate::fluid::{Boundary, Flow, XBoundary};
use crate::membrane::{RestShape, ShapeCache};
use crate::pipeline::{Pipeline, Stage};
use crate::resources::Domain;
use doc::{Doc, FieldPath, Kind};
use registry::Registry;
use schema::{
    BodySpec, Every, FlowSpec, FluidSpec, InitialSpec, LeftSpec, ScenarioFile, ShapeSpec,
    WindowSpec,
};
use units::{Dim, Units};

/// RON options used for every scenario text: `implicit_some`, so an optional
/// field is written as its value (`stop: 2e-3`, not `stop: Some(2e-3)`).
pub fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// The fluid model, resolved.
#[derive(Clone, Debug, Serialize)]
pub enum FluidModel {
    FreeDraining {
        /// γ [Pa·s]
        drag: f64,
    },
    Stokes {
        /// µ [Pa·s]
        viscosity: f64,
        boundary: Boundary,
        /// Whether the initial field is the undisturbed flow (else rest).
        undisturbed: bool,
    },
    NavierStokes {
        /// ρ [kg/m³]
        density: f64,
        /// µ [Pa·s]
        viscosity: f64,
        boundary: Boundary,
        undisturbed: bool,
    },
}

impl FluidModel {
    /// The boundary conditions of a fluid solve (`None` for free draining).
    pub fn boundary(&self) -> Option<&Boundary> {
        match self {
            FluidModel::FreeDraining { .. } => None,
            FluidModel::Stokes { boundary, .. } | FluidModel::NavierStokes { boundary, .. } => {
                Some(boundary)
            }
        }
    }
}

/// A cell, resolved: its generated rest shape placed at its centre and angle.
#[derive(Clone, Debug, Serialize)]
pub struct CellSetup {
    pub material_name: String,
    pub material: Material,
    /// R0 \[m\]
    pub radius: f64,
    pub nodes: usize,
    pub swelling_ratio: f64,
    pub centre: DVec2,
    pub angle: f64,
    /// How the rest shape was generated.
    pub rest_shape: RestShape,
    /// Node positions in the lab frame \[m\].
    #[serde(skip)]
    pub positions: Vec<DVec2>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ParticleSetup {
    pub shape: ParticleShape,
    pub centre: DVec2,
    pub angle: f64,
    /// ρs [kg/m³]
    pub density: f64,
}

#[derive(Clone, Debug, Serialize)]
pub enum Body {
    Cell(CellSetup),
    Particle(ParticleSetup),
}

/// When an output is written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Schedule {
    Steps(u64),
    /// Simulated time \[s\].
    Time(f64),
    /// At these simulated times \[s\], ascending: the step ending at or
    /// first after each.
    Times(Vec<f64>),
}

impl Schedule {
    /// Whether a sample is due after the step that ended at (`step`, `time`),
    /// `dt` being the step.
    pub fn due(&self, step: u64, time: f64, dt: f64) -> bool {
        match *self {
            Schedule::Steps(n) => step.is_multiple_of(n),
            // due when a multiple of `every` lies in (t − dt, t]
            Schedule::Time(every) => {
                let k = (time / every + 1e-9).floor();
                k * every > time - dt + 1e-12 * every
            }
            // due when a listed time lies in (t − dt, t]
            Schedule::Times(ref at) => at
                .iter()
                .any(|&a| a <= time + 1e-9 * dt && a > time - dt + 1e-9 * dt),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct OutputsSetup {
    pub rest_shapes: bool,
    pub csv: Option<Schedule>,
    pub vtk: Option<Schedule>,
    /// (schedule, width, the cell drawn in red).
    pub png: Option<(Schedule, u32, Option<u32>)>,
    /// When `checkpoint.bin` is written (None: by wall time).
    pub checkpoint: Option<Schedule>,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct TimeSetup {
    /// Δt \[s\]
    pub dt: f64,
    /// Stop time \[s\].
    pub stop: Option<f64>,
    pub max_steps: Option<u64>,
}

impl TimeSetup {
    /// The step count the stop criteria give (the smaller of the two).
    pub fn total_steps(&self) -> u64 {
        let by_time = self
            .stop
            .map(|t| (t / self.dt - 1e-9).ceil().max(0.0) as u64);
        match (by_time, self.max_steps) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => 0,
        }
    }
}

/// A validated scenario in SI.
#[derive(Clone, Debug, Serialize)]
pub struct Setup {
    pub name: String,
    pub description: String,
    /// The file it came from.
    pub file: PathBuf,
    /// The scenario text with overrides applied (written to `scenario.ron`).
    #[serde(skip)]
    pub text: String,
    /// The `--set` arguments applied, in order.
    pub overrides: Vec<String>,
    pub units: UnitsReport,
    pub domain: Domain,
    pub fluid: FluidModel,
    /// What the window follows, when it moves.
    pub window: Option<Follow>,
    pub bodies: Vec<Body>,
    pub time: TimeSetup,
    pub outputs: OutputsSetup,
    pub nan_check: bool,
    /// Stability estimates: name → largest stable Δt \[s\].
    pub stability: BTreeMap<String, f64>,
}

/// The conversion factors used, for the record.
#[derive(Clone, Debug, Serialize)]
pub struct UnitsReport {
    pub length: f64,
    pub time: f64,
    pub velocity: f64,
    pub rate: f64,
    pub density: f64,
    pub viscosity: f64,
    pub force: f64,
}

/// A loaded scenario: its setup and its pipeline.
pub struct Loaded {
    pub setup: Setup,
    pub pipeline: Pipeline,
}

/// Builds errors that point into the file, or at the `--set` that set a value.
struct Locator<'a> {
    file: &'a Path,
    doc: &'a Doc,
    /// (path, argument) of each override.
    sets: &'a [(FieldPath, String)],
}

impl Locator<'_> {
    fn at(&self, path: &FieldPath, message: impl Into<String>) -> ScenarioError {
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

fn root() -> FieldPath {
    FieldPath::default()
}

/// Reads, overrides, validates and resolves a scenario file.
///
/// `sets` are `PATH=VALUE` strings, the value in RON syntax and the file's units.
pub fn load(file: &Path, sets: &[String], registry: &Registry) -> Result<Loaded, ScenarioError> {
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
        let d = Doc::parse(&text).map_err(|e| here(String::new(), e.message))?;
        let next = d
            .with_value(&path, v.trim())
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

fn check(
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

fn positive(x: f64, loc: &Locator, path: FieldPath) -> Result<(), ScenarioError> {
    check(x.is_finite() && x > 0.0, loc, path, || {
        format!("expected a positive number, got {x}")
    })
}

fn resolve(
    f: ScenarioFile,
    loc: &Locator,
    registry: &Registry,
    text: String,
    overrides: Vec<String>,
) -> Result<Loaded, ScenarioError> {
    let p = root();
    check(
        !f.name.is_empty()
            && f.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)),
        loc,
        p.clone().key("name"),
        || {
            format!(
                "expected a folder name (letters, digits, `-`, `_`, `.`), got \"{}\"",
                f.name
            )
        },
    )?;
    let u = Units::resolve(&f.units)
        .map_err(|(field, msg)| loc.at(&p.clone().key("units").key(field), msg))?;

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

    // fluid
    let fp = p.clone().key("fluid");
    let fluid = match f.fluid {
        FluidSpec::FreeDraining { drag } => {
            positive(drag, loc, fp.clone().key("drag"))?;
            FluidModel::FreeDraining {
                drag: u.si(Dim::Viscosity, drag),
            }
        }
        FluidSpec::Stokes {
            viscosity,
            flow,
            left,
            initial,
        } => {
            positive(viscosity, loc, fp.clone().key("viscosity"))?;
            let viscosity = u.si(Dim::Viscosity, viscosity);
            FluidModel::Stokes {
                viscosity,
                boundary: fluid_boundary(&domain, viscosity, flow, left, loc, &fp, &u)?,
                undisturbed: initial == InitialSpec::Undisturbed,
            }
        }
        FluidSpec::NavierStokes {
            density,
            viscosity,
            flow,
            left,
            initial,
        } => {
            positive(density, loc, fp.clone().key("density"))?;
            positive(viscosity, loc, fp.clone().key("viscosity"))?;
            let viscosity = u.si(Dim::Viscosity, viscosity);
            FluidModel::NavierStokes {
                density: u.si(Dim::Density, density),
                viscosity,
                boundary: fluid_boundary(&domain, viscosity, flow, left, loc, &fp, &u)?,
                undisturbed: initial == InitialSpec::Undisturbed,
            }
        }
    };
    if fluid.boundary().is_some() {
        check(
            domain.cells.iter().all(|c| c % 2 == 0),
            loc,
            dp.clone().key("h"),
            || {
                format!(
                    "the P1-iso-P2 fluid mesh needs an even number of cells per direction; the grid is {} x {} cells",
                    domain.cells[0], domain.cells[1]
                )
            },
        )?;
    }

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

    // bodies
    let mut shapes = ShapeCache::default();
    let mut bodies = Vec::new();
    for (i, b) in f.bodies.iter().enumerate() {
        let bp = p.clone().key("bodies").index(i);
        let mut ctx = BodyCtx {
            loc,
            units: &u,
            domain: &domain,
            materials: &materials,
            shapes: &mut shapes,
            path: bp.clone(),
        };
        match b {
            BodySpec::Cell {
                material,
                radius,
                nodes,
                swelling_ratio,
                centre,
                angle,
                stretch,
            } => {
                let cell = ctx.cell(
                    material,
                    *radius,
                    *nodes,
                    *swelling_ratio,
                    *centre,
                    *angle,
                    *stretch,
                )?;
                bodies.push(Body::Cell(cell));
            }
            BodySpec::CellArray {
                material,
                radius,
                nodes,
                swelling_ratio,
                region,
                rows,
                columns,
                count,
                jitter,
                angle_jitter,
                seed,
            } => {
                let slots = rows * columns;
                let count = count.unwrap_or(slots);
                check(
                    *rows >= 1 && *columns >= 1 && count >= 1 && count <= slots,
                    loc,
                    bp.clone().key("count"),
                    || format!("expected 1 to rows x columns = {slots} cells, got {count}"),
                )?;
                check(
                    (0.0..=1.0).contains(jitter),
                    loc,
                    bp.clone().key("jitter"),
                    || format!("expected a jitter in [0, 1], got {jitter}"),
                )?;
                check(
                    angle_jitter.is_finite() && *angle_jitter >= 0.0,
                    loc,
                    bp.clone().key("angle_jitter"),
                    || format!("expected a non-negative angle, got {angle_jitter}"),
                )?;
                let (lo, hi) = *region;
                check(
                    hi.x > lo.x && hi.y > lo.y,
                    loc,
                    bp.clone().key("region"),
                    || "expected ((x0, y0), (x1, y1)) with x1 > x0 and y1 > y0".into(),
                )?;
                // the rest shape's extent (file units), turned by up to angle_jitter
                let probe = ctx.cell(
                    material,
                    *radius,
                    *nodes,
                    *swelling_ratio,
                    (lo + hi) * 0.5,
                    0.0,
                    (1.0, 1.0),
                )?;
                let extent = probe
                    .rest_shape
                    .nodes
                    .iter()
                    .fold(DVec2::ZERO, |m, q| m.max(q.abs()))
                    * 2.0
                    / u.length;
                let (c, sn) = (
                    angle_jitter.min(std::f64::consts::FRAC_PI_2).cos(),
                    angle_jitter.min(std::f64::consts::FRAC_PI_2).sin(),
                );
                let turned = DVec2::new(extent.x * c + extent.y * sn, extent.x * sn + extent.y * c);
                let slot = (hi - lo) / DVec2::new(*columns as f64, *rows as f64);
                let margin = (slot - turned) * 0.5;
                check(
                    margin.x >= 0.0 && margin.y >= 0.0,
                    loc,
                    bp.clone().key("region"),
                    || {
                        format!(
                            "the slots are {:.3} x {:.3} but a cell (turned by up to angle_jitter) needs {:.3} x {:.3}: use fewer rows or columns, a larger region or a smaller angle_jitter",
                            slot.x, slot.y, turned.x, turned.y
                        )
                    },
                )?;
                for (k, centre, angle) in cell_array_placement(
                    *rows,
                    *columns,
                    count,
                    lo,
                    slot,
                    margin * *jitter,
                    *angle_jitter,
                    *seed,
                ) {
                    ctx.path = bp.clone().key("cells").index(k);
                    let cell = ctx.cell(
                        material,
                        *radius,
                        *nodes,
                        *swelling_ratio,
                        centre,
                        angle,
                        (1.0, 1.0),
                    )?;
                    bodies.push(Body::Cell(cell));
                }
            }
            BodySpec::Particle {
                shape,
                centre,
                angle,
                density,
            } => {
                let particle = ctx.particle(shape, *centre, *angle, *density, "shape")?;
                bodies.push(Body::Particle(particle));
            }
            BodySpec::CompoundVesicle {
                material,
                radius,
                nodes,
                swelling_ratio,
                filling_fraction,
                centre,
                angle,
                particle_density,
            } => {
                check(
                    filling_fraction.is_finite()
                        && *filling_fraction > 0.0
                        && *filling_fraction < 0.9,
                    loc,
                    bp.clone().key("filling_fraction"),
                    || format!("expected a filling fraction in (0, 0.9), got {filling_fraction}"),
                )?;
                let cell = ctx.cell(
                    material,
                    *radius,
                    *nodes,
                    *swelling_ratio,
                    *centre,
                    *angle,
                    (1.0, 1.0),
                )?;
                // the disk of area φ times the membrane's enclosed (target) area, in file units
                let a = (filling_fraction * cell.rest_shape.target_area / std::f64::consts::PI)
                    .sqrt()
                    / u.length;
                let shape = ShapeSpec::Disk { radius: a };
                let particle =
                    ctx.particle(&shape, *centre, 0.0, *particle_density, "filling_fraction")?;
                let gap = cell
                    .positions
                    .iter()
                    .map(|x| (*x - particle.centre).length())
                    .fold(f64::MAX, f64::min)
                    - a * u.length;
                check(
                    gap > 2.0 * domain.h,
                    loc,
                    bp.clone().key("filling_fraction"),
                    || {
                        format!(
                            "the particle (radius {:.4e} m) comes within {gap:.3e} m of the membrane; expected more than 2h = {:.3e} m",
                            a * u.length,
                            2.0 * domain.h
                        )
                    },
                )?;
                bodies.push(Body::Cell(cell));
                bodies.push(Body::Particle(particle));
            }
        }
    }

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

    // stability of the explicit membrane update
    let mut stability = BTreeMap::new();
    if let FluidModel::FreeDraining { drag } = fluid
        && let Some(limit) = free_draining_limit(&bodies, drag)
    {
        stability.insert("free-draining membrane (explicit Euler)".to_string(), limit);
        check(time.dt <= limit, loc, tp.clone().key("dt"), || {
            format!(
                "dt = {:e} s exceeds the explicit stability limit {limit:e} s of the membrane forces with drag {drag:e} Pa*s",
                time.dt
            )
        })?;
    }

    // outputs
    // cells are numbered over `Cell` bodies in order (window, png highlight)
    let cell_count = bodies.iter().filter(|b| matches!(b, Body::Cell(_))).count();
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
            .map(|c| sched(c.every, op.clone().key("csv").key("every")))
            .transpose()?,
        vtk: f
            .outputs
            .vtk
            .map(|c| sched(c.every, op.clone().key("vtk").key("every")))
            .transpose()?,
        png: match f.outputs.png {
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
                Some((
                    sched(c.every, op.clone().key("png").key("every"))?,
                    c.width,
                    c.highlight.map(|k| k as u32),
                ))
            }
            None => None,
        },
        checkpoint: f
            .outputs
            .checkpoint
            .map(|c| sched(c.every, op.clone().key("checkpoint").key("every")))
            .transpose()?,
    };

    // moving window
    let wp = p.clone().key("window");
    let window = match f.window {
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

    // the systems the scenario's other fields imply, beside the defaults
    let implied: &[&str] = if window.is_some() {
        &["AdvanceDomain"]
    } else {
        &[]
    };
    let pipeline = build_pipeline(
        &fluid,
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
        units: UnitsReport {
            length: u.length,
            time: u.time,
            velocity: u.velocity,
            rate: u.rate,
            density: u.density,
            viscosity: u.viscosity,
            force: u.force,
        },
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

/// SplitMix64 (Steele, Lea & Flood 2014): the seeded draws of generated
/// placements (and of the tests' random inputs). The same seed gives the
/// same draws on every machine.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The cells of a `CellArray`: (slot index, centre, angle), in slot order
/// (row by row from the lower left). The slots that get a cell are the first
/// `count` of a Fisher–Yates shuffle; then each cell draws its angle in
/// ±`angle_jitter` and its offset in ±`offset` from its slot's centre.
#[allow(clippy::too_many_arguments)]
fn cell_array_placement(
    rows: usize,
    columns: usize,
    count: usize,
    lo: DVec2,
    slot: DVec2,
    offset: DVec2,
    angle_jitter: f64,
    seed: u64,
) -> Vec<(usize, DVec2, f64)> {
    let mut rng = SplitMix(seed);
    let mut order: Vec<usize> = (0..rows * columns).collect();
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let mut chosen = order[..count].to_vec();
    chosen.sort_unstable();
    chosen
        .into_iter()
        .map(|k| {
            let (i, j) = (k % columns, k / columns);
            let angle = angle_jitter * rng.uniform(-1.0, 1.0);
            let d = DVec2::new(
                offset.x * rng.uniform(-1.0, 1.0),
                offset.y * rng.uniform(-1.0, 1.0),
            );
            let centre = lo + slot * DVec2::new(i as f64 + 0.5, j as f64 + 0.5) + d;
            (k, centre, angle)
        })
        .collect()
}

/// What resolving a body needs.
struct BodyCtx<'a> {
    loc: &'a Locator<'a>,
    units: &'a Units,
    domain: &'a Domain,
    materials: &'a BTreeMap<String, Material>,
    shapes: &'a mut ShapeCache,
    /// The body's path, `bodies[i]`.
    path: FieldPath,
}

impl BodyCtx<'_> {
    /// A cell from its spec fields (file units): its rest shape placed at
    /// `centre`, rotated by `angle`, scaled by `stretch` along its own axes.
    #[allow(clippy::too_many_arguments)]
    fn cell(
        &mut self,
        material: &str,
        radius: f64,
        nodes: usize,
        swelling_ratio: f64,
        centre: DVec2,
        angle: f64,
        stretch: (f64, f64),
    ) -> Result<CellSetup, ScenarioError> {
        let (loc, u, bp) = (self.loc, self.units, &self.path);
        let mat = *self.materials.get(material).ok_or_else(|| {
            let known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
            loc.at(
                &bp.clone().key("material"),
                format!(
                    "unknown material \"{material}\"; defined: {}",
                    if known.is_empty() {
                        "none".into()
                    } else {
                        known.join(", ")
                    }
                ),
            )
        })?;
        positive(radius, loc, bp.clone().key("radius"))?;
        check(nodes >= 8, loc, bp.clone().key("nodes"), || {
            format!("expected at least 8 nodes, got {nodes}")
        })?;
        check(
            swelling_ratio.is_finite() && swelling_ratio > 0.0 && swelling_ratio <= 1.0,
            loc,
            bp.clone().key("swelling_ratio"),
            || format!("expected a swelling ratio in (0, 1], got {swelling_ratio}"),
        )?;
        let r0 = radius * u.length;
        let shape = self.shapes.get(nodes, r0, swelling_ratio, &mat).clone();
        let c = centre * u.length;
        let rot = DVec2::from_angle(angle);
        for (k, x) in [stretch.0, stretch.1].into_iter().enumerate() {
            positive(x, loc, bp.clone().key("stretch").index(k))?;
        }
        let stretch = DVec2::new(stretch.0, stretch.1);
        let positions: Vec<DVec2> = shape
            .nodes
            .iter()
            .map(|q| c + rot.rotate(*q * stretch))
            .collect();
        check_inside(
            self.domain,
            &positions,
            loc,
            bp.clone().key("centre"),
            "cell",
        )?;
        Ok(CellSetup {
            material_name: material.to_string(),
            material: mat,
            radius: r0,
            nodes,
            swelling_ratio,
            centre: c,
            angle,
            rest_shape: shape,
            positions,
        })
    }

    /// A rigid particle from its spec fields (file units); `shape_field`
    /// names the field a bad shape is reported at.
    fn particle(
        &mut self,
        shape: &ShapeSpec,
        centre: DVec2,
        angle: f64,
        density: Option<f64>,
        shape_field: &str,
    ) -> Result<ParticleSetup, ScenarioError> {
        let (loc, u, bp) = (self.loc, self.units, &self.path);
        let sp = bp.clone().key(shape_field);
        let shape = match *shape {
            ShapeSpec::Disk { radius } => {
                positive(radius, loc, sp.clone().key("radius"))?;
                ParticleShape::Disk {
                    radius: radius * u.length,
                }
            }
            ShapeSpec::Ellipse {
                semi_major,
                semi_minor,
            } => {
                positive(semi_major, loc, sp.clone().key("semi_major"))?;
                positive(semi_minor, loc, sp.clone().key("semi_minor"))?;
                ParticleShape::Ellipse {
                    semi_major: semi_major * u.length,
                    semi_minor: semi_minor * u.length,
                }
            }
        };
        let c = centre * u.length;
        check_inside(
            self.domain,
            &shape.outline(c, angle, 64),
            loc,
            bp.clone().key("centre"),
            "particle",
        )?;
        let density = match density {
            Some(d) => {
                positive(d, loc, bp.clone().key("density"))?;
                u.si(Dim::Density, d)
            }
            None => 1000.0,
        };
        Ok(ParticleSetup {
            shape,
            centre: c,
            angle,
            density,
        })
    }
}

/// The fluid's boundary conditions from the domain's periodicity and the
/// fluid spec, with the body force that drives a periodic Poiseuille channel.
fn fluid_boundary(
    domain: &Domain,
    viscosity: f64,
    flow: FlowSpec,
    left: LeftSpec,
    loc: &Locator,
    fp: &FieldPath,
    u: &Units,
) -> Result<Boundary, ScenarioError> {
    let flow = match flow {
        FlowSpec::Rest => Flow::Rest,
        FlowSpec::Shear { rate } => {
            check(
                rate.is_finite(),
                loc,
                fp.clone().key("flow").key("rate"),
                || format!("expected a finite shear rate, got {rate}"),
            )?;
            Flow::Shear {
                rate: u.si(Dim::Rate, rate),
            }
        }
        FlowSpec::Poiseuille { centre_speed } => {
            check(
                centre_speed.is_finite(),
                loc,
                fp.clone().key("flow").key("centre_speed"),
                || format!("expected a finite speed, got {centre_speed}"),
            )?;
            Flow::Poiseuille {
                centre_speed: u.si(Dim::Velocity, centre_speed),
            }
        }
        FlowSpec::Uniform { speed } => {
            check(
                speed.is_finite(),
                loc,
                fp.clone().key("flow").key("speed"),
                || format!("expected a finite speed, got {speed}"),
            )?;
            Flow::Uniform {
                speed: u.si(Dim::Velocity, speed),
            }
        }
        FlowSpec::Interface { speed } => {
            check(
                speed.is_finite() && speed > 0.0,
                loc,
                fp.clone().key("flow").key("speed"),
                || {
                    format!(
                        "expected a positive speed (the interface advances to the right), got {speed}"
                    )
                },
            )?;
            check(!domain.periodic[0], loc, fp.clone().key("flow"), || {
                "an interface bounds the window on the right: x must not be periodic".into()
            })?;
            Flow::Interface {
                speed: u.si(Dim::Velocity, speed),
            }
        }
    };
    check(
        flow == Flow::Rest || !domain.periodic[1],
        loc,
        fp.clone().key("flow"),
        || {
            "a shear, Poiseuille or uniform flow needs walls in y (domain.periodic: (_, false))"
                .into()
        },
    )?;
    let x = match (domain.periodic[0], left) {
        (true, LeftSpec::Dirichlet) => XBoundary::Periodic,
        (true, LeftSpec::DoNothing) => {
            return Err(loc.at(
                &fp.clone().key("left"),
                "a do-nothing left end needs a domain that is not periodic in x",
            ));
        }
        (false, LeftSpec::Dirichlet) => XBoundary::Dirichlet,
        (false, LeftSpec::DoNothing) => XBoundary::DoNothingLeft,
    };
    let body_force = match (x, flow) {
        (XBoundary::Periodic, Flow::Poiseuille { centre_speed }) => DVec2::new(
            8.0 * viscosity * centre_speed / (domain.size.y * domain.size.y),
            0.0,
        ),
        _ => DVec2::ZERO,
    };
    Ok(Boundary {
        x,
        periodic_y: domain.periodic[1],
        flow,
        body_force,
    })
}

fn check_inside(
    domain: &Domain,
    pts: &[DVec2],
    loc: &Locator,
    path: FieldPath,
    what: &str,
) -> Result<(), ScenarioError> {
    let lo = domain.origin;
    let hi = domain.origin + domain.size;
    check(pts.iter().all(|q| domain.contains(*q)), loc, path, || {
        format!(
            "the {what} reaches outside the domain [{:.4e}, {:.4e}] x [{:.4e}, {:.4e}] m; expected it fully inside",
            lo.x, hi.x, lo.y, hi.y
        )
    })
}

/// Largest stable forward-Euler step of free-draining membranes: 2γ/λ_max,
/// with λ_max bounded by the spring (4 k_l/l0²), bending (16 k_b/l0², from
/// tan²(θ/2) ≈ θ²/4 and θ ≈ (δ_{i−1} − 2δ_i + δ_{i+1})/l0) and area
/// (k_s N l0²/se²) Hessians.
fn free_draining_limit(bodies: &[Body], drag: f64) -> Option<f64> {
    bodies
        .iter()
        .filter_map(|b| match b {
            Body::Cell(c) => {
                let l0 = c.rest_shape.rest_length;
                let se = c.rest_shape.target_area;
                let m = &c.material;
                let lam = 4.0 * m.stretch_stiffness / (l0 * l0)
                    + 16.0 * m.bending_stiffness / (l0 * l0)
                    + m.area_stiffness * c.nodes as f64 * l0 * l0 / (se * se);
                Some(2.0 * drag / lam)
            }
            Body::Particle(_) => None,
        })
        .reduce(f64::min)
}

/// The default systems of a fluid model, in order.
pub fn default_systems(fluid: &FluidModel) -> &'static [&'static str] {
    match fluid {
        FluidModel::FreeDraining { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "FreeDrainingVelocity",
            "IntegrateMembranes",
        ],
        FluidModel::Stokes { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "MorseRepulsion",
            "SpreadForces",
            "StokesStep",
            "InterpolateVelocity",
            "IntegrateMembranes",
        ],
        FluidModel::NavierStokes { .. } => &[
            "ClearForces",
            "SpringForce",
            "BendingForce",
            "AreaPenalty",
            "MorseRepulsion",
            "SpreadForces",
            "NavierStokesStep",
            "InterpolateVelocity",
            "IntegrateMembranes",
        ],
    }
}

fn build_pipeline(
    fluid: &FluidModel,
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
        for name in default_systems(fluid) {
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

#[cfg(test)]
mod tests {
    use super::Schedule;

    /// The steps (of Δt = 1e-5 s from t = 0) at which `s` is due, to step `n`.
    fn due_steps(s: &Schedule, n: u64) -> Vec<u64> {
        let dt = 1e-5;
        (1..=n).filter(|&k| s.due(k, k as f64 * dt, dt)).collect()
    }

    /// Each listed time is met exactly once, by the step ending at it or
    /// first after it; a time on a step boundary (within round-off of
    /// k Δt) belongs to that step, not the next.
    #[test]
    fn times_are_each_due_once_at_the_first_step_reaching_them() {
        let s = Schedule::Times(vec![1e-5, 1.8e-4, 1.85e-4, 3.0e-4, 5.37e-4]);
        assert_eq!(due_steps(&s, 100), vec![1, 18, 19, 30, 54]);
    }

    /// `Time(every)` and the equivalent list agree.
    #[test]
    fn a_regular_list_matches_time_every() {
        let list = Schedule::Times((1..=12).map(|k| k as f64 * 2.5e-5).collect());
        let every = Schedule::Time(2.5e-5);
        assert_eq!(due_steps(&list, 30), due_steps(&every, 30));
    }
}
