//! The fluid model and its boundary conditions, resolved: the flow, the
//! ends in x and the driving body force.

use glam::DVec2;

use super::doc::FieldPath;
use super::locate::{Locator, check, positive, root};
use super::schema::{FlowSpec, FluidSpec, InitialSpec, LeftSpec};
use crate::error::ScenarioError;
use crate::fluid::{Boundary, Flow, XBoundary};
use crate::resources::Domain;
use crate::setup::FluidModel;
use crate::units::{Dim, Units};

/// The fluid model of `spec` on `domain` (the P1-iso-P2 mesh needs an even
/// number of cells per direction).
pub(super) fn resolve_fluid(
    spec: FluidSpec,
    domain: &Domain,
    loc: &Locator,
    u: &Units,
) -> Result<FluidModel, ScenarioError> {
    let p = root();
    let dp = p.clone().key("domain");
    // fluid
    let fp = p.clone().key("fluid");
    let fluid = match spec {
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
            ..
        } => {
            positive(viscosity, loc, fp.clone().key("viscosity"))?;
            let viscosity = u.si(Dim::Viscosity, viscosity);
            FluidModel::Stokes {
                viscosity,
                boundary: fluid_boundary(domain, viscosity, flow, left, loc, &fp, u)?,
                undisturbed: initial == InitialSpec::Undisturbed,
            }
        }
        FluidSpec::NavierStokes {
            density,
            viscosity,
            flow,
            left,
            initial,
            ..
        } => {
            positive(density, loc, fp.clone().key("density"))?;
            positive(viscosity, loc, fp.clone().key("viscosity"))?;
            let viscosity = u.si(Dim::Viscosity, viscosity);
            FluidModel::NavierStokes {
                density: u.si(Dim::Density, density),
                viscosity,
                boundary: fluid_boundary(domain, viscosity, flow, left, loc, &fp, u)?,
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
    Ok(fluid)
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
