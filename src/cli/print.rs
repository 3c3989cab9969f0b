//! What the command line prints: the resolved setup (`check`), the
//! registered systems (`systems`) and the per-system timing table.

use crate::prelude::*;
use crate::scenario::{Body, FluidModel, Loaded};

pub fn print_timing(sim: &Simulation) {
    let rows = sim.pipeline.timings();
    let total: f64 = rows.iter().map(|r| r.timing.seconds).sum();
    let steps = sim.res.clock.step;
    eprintln!(
        "\n{steps} steps in {:.3} s ({:.1} steps/s)",
        sim.wall_seconds,
        steps as f64 / sim.wall_seconds.max(1e-12)
    );
    eprintln!(
        "{:<24} {:>10} {:>12} {:>8} {:>14}",
        "system", "calls", "time [s]", "share", "items/s"
    );
    for r in rows {
        let t = r.timing;
        let rate = if t.seconds > 0.0 && t.items > 0 {
            format!("{:.3e}", t.items as f64 / t.seconds)
        } else {
            "-".into()
        };
        eprintln!(
            "{:<24} {:>10} {:>12.4} {:>7.1}% {:>14}",
            r.system,
            t.calls,
            t.seconds,
            100.0 * t.seconds / total.max(1e-300),
            rate
        );
    }
}

pub fn print_systems(registry: &Registry) {
    for r in registry.iter() {
        println!("{}  [stage {}]", r.name, r.stage);
        println!("    {}", r.doc);
        println!("    defaults (SI): {}", r.defaults());
        for p in r.params {
            println!("    - {} [{}]: {}", p.name, p.dim.si_unit(), p.doc);
        }
    }
}

pub fn print_setup(loaded: &Loaded) {
    let s = &loaded.setup;
    let d = &s.domain;
    println!("scenario   {} ({})", s.name, s.file.display());
    if !s.description.is_empty() {
        println!("           {}", s.description);
    }
    for o in &s.overrides {
        println!("override   {o}");
    }
    println!(
        "domain     {:e} x {:e} m, origin ({:e}, {:e}) m, periodic x: {}, y: {}",
        d.size.x, d.size.y, d.origin.x, d.origin.y, d.periodic[0], d.periodic[1]
    );
    let n = d.nodes();
    println!(
        "grid       h = {:e} m, {} x {} cells, {} x {} velocity nodes",
        d.h, d.cells[0], d.cells[1], n[0], n[1]
    );
    println!("fluid      {}", describe_fluid(&s.fluid, &s.domain));
    if let Some(w) = &s.window {
        let what = match w {
            crate::components::Follow::Cell(id) => format!("the centroid of cell {}", id.0),
            crate::components::Follow::Interface { speed, start } => {
                format!("an interface at x = {start:e} m + {speed:e} m/s t")
            }
        };
        println!(
            "window     moves right with {what}, 2h = {:e} m at a time (AdvanceDomain)",
            2.0 * d.h
        );
    }
    let t = &s.time;
    println!(
        "time       dt = {:e} s, stop = {}, max_steps = {}, {} steps",
        t.dt,
        t.stop.map_or("-".into(), |x| format!("{x:e} s")),
        t.max_steps.map_or("-".into(), |x| x.to_string()),
        t.total_steps()
    );
    for (name, limit) in &s.stability {
        println!(
            "stability  {name}: dt <= {limit:e} s (dt is {:.3} of it)",
            t.dt / limit
        );
    }
    println!("bodies     {}", s.bodies.len());
    for (i, b) in s.bodies.iter().enumerate() {
        match b {
            Body::Cell(c) => {
                println!(
                    "  [{i}] cell   material {}, R0 = {:e} m, N = {}, s* = {}, centre ({:e}, {:e}) m; rest shape: {} iterations, area error {:.2e}, perimeter error {:.2e}",
                    c.material_name,
                    c.radius,
                    c.nodes,
                    c.swelling_ratio,
                    c.centre.x,
                    c.centre.y,
                    c.rest_shape.iterations,
                    c.rest_shape.area_error,
                    c.rest_shape.perimeter_error
                );
                if !c.rest_shape.converged() {
                    println!("         {}", rest_shape_short(&c.rest_shape));
                }
            }
            Body::Particle(p) => println!(
                "  [{i}] particle {:?}, centre ({:e}, {:e}) m, density {} kg/m^3",
                p.shape, p.centre.x, p.centre.y, p.density
            ),
        }
    }
    let o = &s.outputs;
    println!(
        "outputs    csv: {:?}, vtk: {:?}, png: {:?}",
        o.csv, o.vtk, o.png
    );
    println!("pipeline   (run order)");
    print!("{}", loaded.pipeline);
}

/// One line per fluid model for `check`, in SI.
fn describe_fluid(f: &FluidModel, d: &crate::resources::Domain) -> String {
    use crate::fluid::{Flow, XBoundary};
    let bc = |b: &crate::fluid::Boundary, undisturbed: bool| {
        let x = match b.x {
            XBoundary::Periodic => "periodic",
            XBoundary::Dirichlet => "Dirichlet at both ends",
            XBoundary::DoNothingLeft => "do-nothing left end, Dirichlet right end",
        };
        let flow = match b.flow {
            Flow::Rest => "rest".to_string(),
            Flow::Shear { rate } => format!(
                "shear {rate:e} 1/s (walls at -/+ {:e} m/s)",
                0.5 * rate * d.size.y
            ),
            Flow::Poiseuille { centre_speed } => {
                format!("Poiseuille, centre-line {centre_speed:e} m/s")
            }
            Flow::Uniform { speed } => format!("uniform {speed:e} m/s (walls sliding)"),
            Flow::Interface { speed } => {
                format!("an interface advancing at {speed:e} m/s on the right end, walls at rest")
            }
        };
        let mut s = format!(
            "\n           x: {x}; y: {}; undisturbed flow: {flow}; initial field: {}",
            if b.periodic_y { "periodic" } else { "walls" },
            if undisturbed {
                "the undisturbed flow"
            } else {
                "rest"
            }
        );
        if b.body_force != glam::DVec2::ZERO {
            s += &format!(
                "\n           body force ({:e}, {:e}) N/m^3",
                b.body_force.x, b.body_force.y
            );
        }
        s += &format!(
            "\n           pressure on {} x {} coarse nodes (P1-iso-P2 / P1)",
            d.cells[0] / 2 + usize::from(!d.periodic[0]),
            d.cells[1] / 2 + usize::from(!d.periodic[1])
        );
        s
    };
    match f {
        FluidModel::FreeDraining { drag } => {
            format!("FreeDraining, drag {drag:e} Pa*s (no fluid solve)")
        }
        FluidModel::Stokes {
            viscosity,
            boundary,
            undisturbed,
        } => {
            format!(
                "Stokes, mu = {viscosity:e} Pa*s{}",
                bc(boundary, *undisturbed)
            )
        }
        FluidModel::NavierStokes {
            density,
            viscosity,
            boundary,
            undisturbed,
        } => format!(
            "NavierStokes, rho = {density:e} kg/m^3, mu = {viscosity:e} Pa*s{}",
            bc(boundary, *undisturbed)
        ),
    }
}

/// What a rest shape that stopped short of its tolerance says.
pub fn rest_shape_short(r: &crate::membrane::RestShape) -> String {
    format!(
        "warning: the rest shape stopped short of its tolerance {:e} (residual {:.2e}) at the bound of {} iterations for {} nodes ({} node-iterations)",
        crate::membrane::REST_SHAPE_TOLERANCE,
        r.residual,
        r.iterations,
        r.nodes.len(),
        crate::membrane::REST_SHAPE_WORK
    )
}

/// `n` bytes in binary units, to three figures.
pub fn bytes(n: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut x = n as f64;
    let mut k = 0;
    while x >= 1024.0 && k + 1 < units.len() {
        x /= 1024.0;
        k += 1;
    }
    if k == 0 {
        format!("{n} B")
    } else {
        format!("{x:.3} {}", units[k])
    }
}
