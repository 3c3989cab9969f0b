//! What the command line prints: the resolved setup (`check`), the
//! registered systems (`systems`) and the per-system timing table.

use crate::prelude::*;
use crate::rigid::ParticleShape;
use crate::scenario::{Body, FluidModel, Loaded};
use crate::setup::{Schedule, UnitsReport};
use crate::units::Dim;

/// The per-system timing table that ends a run, on stdout (progress and
/// messages go to stderr).
pub fn print_timing(sim: &Simulation) {
    let rows = sim.pipeline.timings();
    let total: f64 = rows.iter().map(|r| r.timing.seconds).sum();
    let steps = sim.res.clock.step;
    let median = sim.step_times.median().map_or(String::new(), |m| {
        format!("; median step {:.3} ms", m * 1e3)
    });
    println!(
        "\n{steps} steps in {:.3} s ({:.1} steps/s{median})",
        sim.wall_seconds,
        steps as f64 / sim.wall_seconds.max(1e-12)
    );
    println!(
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
        println!(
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

/// The resolved setup, for `check`: every value in the scenario's own
/// units, rounded to four significant figures.
pub fn print_setup(loaded: &Loaded, registry: &Registry) {
    let s = &loaded.setup;
    let u = &s.units;
    let d = &s.domain;
    let len = |x: f64| u.show(Dim::Length, x);
    let point = |p: DVec2| {
        format!(
            "({}, {}) {}",
            u.value(Dim::Length, p.x),
            u.value(Dim::Length, p.y),
            u.names.length
        )
    };
    println!("scenario   {} ({})", s.name, s.file.display());
    if !s.description.is_empty() {
        println!("           {}", s.description);
    }
    for o in &s.overrides {
        println!("override   {o}");
    }
    let periodic = match d.periodic {
        [true, true] => "periodic in x and y",
        [true, false] => "periodic in x",
        [false, true] => "periodic in y",
        [false, false] => "not periodic",
    };
    println!(
        "domain     {} x {}, lower left corner at {}, {periodic}",
        u.value(Dim::Length, d.size.x),
        len(d.size.y),
        point(d.origin)
    );
    let n = d.nodes();
    println!(
        "grid       h = {}, {} x {} cells, {} x {} velocity nodes",
        len(d.h),
        d.cells[0],
        d.cells[1],
        n[0],
        n[1]
    );
    println!("fluid      {}", describe_fluid(&s.fluid, d, u));
    if let Some(w) = &s.window {
        let what = match w {
            crate::components::Follow::Cell(id) => format!("the centroid of cell {}", id.0),
            crate::components::Follow::Interface { speed, start } => format!(
                "an interface at x = {} + {} t",
                len(*start),
                u.show(Dim::Velocity, *speed)
            ),
        };
        println!(
            "window     moves right with {what}, 2h = {} at a time (AdvanceDomain)",
            len(2.0 * d.h)
        );
    }
    let t = &s.time;
    let time = |x: f64| u.show(Dim::Time, x);
    let mut until = Vec::new();
    if let Some(stop) = t.stop {
        until.push(format!("to t = {}", time(stop)));
    }
    if let Some(m) = t.max_steps {
        until.push(format!("at most {m} steps"));
    }
    println!(
        "time       dt = {}, {}: {} steps",
        time(t.dt),
        until.join(", "),
        t.total_steps()
    );
    let lifted = loaded.pipeline.lifted_limits();
    for (name, limit) in &s.stability {
        let by = lifted
            .iter()
            .find(|(l, _)| *l == name.as_str())
            .map(|(_, system)| format!("; lifted: {system} couples implicitly"))
            .unwrap_or_default();
        println!(
            "stability  {name}: dt <= {} (dt is {} of it{by})",
            time(*limit),
            crate::units::round_sig(t.dt / limit, 2)
        );
    }
    if let Some((_, system)) = lifted.first() {
        let forces = loaded.pipeline.force_linearisation();
        println!(
            "coupling   {system}: implicit in {}; explicit (no Jacobian): {}",
            list_or_none(&forces.implicit),
            list_or_none(&forces.explicit)
        );
    }
    println!("bodies     {}", s.bodies.len());
    for (i, b) in s.bodies.iter().enumerate() {
        match b {
            Body::Cell(c) => {
                println!(
                    "  [{i}] cell of material {}, R0 = {}, {} nodes, s* = {}, centre {}; rest shape in {} iterations, area error {:.1e}, perimeter error {:.1e}",
                    c.material_name,
                    len(c.radius),
                    c.nodes,
                    crate::units::round_sig(c.swelling_ratio, 4),
                    point(c.centre),
                    c.rest_shape.iterations,
                    c.rest_shape.area_error,
                    c.rest_shape.perimeter_error
                );
                if !c.rest_shape.converged() {
                    println!("         {}", rest_shape_short(&c.rest_shape));
                }
            }
            Body::Particle(p) => {
                let shape = match p.shape {
                    ParticleShape::Disk { radius } => format!("disk of radius {}", len(radius)),
                    ParticleShape::Ellipse {
                        semi_major,
                        semi_minor,
                    } => format!(
                        "ellipse of semi-axes {} x {}",
                        u.value(Dim::Length, semi_major),
                        len(semi_minor)
                    ),
                };
                println!(
                    "  [{i}] rigid {shape}, centre {}, at {}°, density {}",
                    point(p.centre),
                    crate::units::round_sig(p.angle.to_degrees(), 4),
                    u.show(Dim::Density, p.density)
                );
            }
        }
    }
    for line in describe_outputs(&s.outputs, u) {
        println!("outputs    {line}");
    }
    println!("pipeline   (run order; parameters in the scenario's units)");
    for (i, (stage, name, params)) in loaded.pipeline.schedule().into_iter().enumerate() {
        println!(
            "{:>3}. {:<12} {:<22} {}",
            i + 1,
            stage.to_string(),
            name,
            params_in_units(params, registry.get(name).map_or(&[], |r| r.params), u)
        );
    }
    if loaded.pipeline.nan_check {
        println!("     (NanCheck after each system)");
    }
}

/// When each output is written, in words.
fn describe_outputs(o: &crate::setup::OutputsSetup, u: &UnitsReport) -> Vec<String> {
    let when = |s: &Schedule| match s {
        Schedule::Steps(1) => "every step".to_string(),
        Schedule::Steps(n) => format!("every {n} steps"),
        Schedule::Time(t) => format!("every {} of simulated time", u.show(Dim::Time, *t)),
        Schedule::Times(at) => {
            let at: Vec<String> = at.iter().map(|t| u.value(Dim::Time, *t)).collect();
            format!("at t = {} {}", at.join(", "), u.names.time)
        }
    };
    let mut lines = Vec::new();
    match &o.csv {
        Some(s) => lines.push(format!(
            "CSV time series (cells, particles, domain) {}",
            when(s)
        )),
        None => lines.push("no CSV time series".into()),
    }
    if let Some(s) = &o.vtk {
        lines.push(format!("VTK fields and membranes (vtk/) {}", when(s)));
    }
    if let Some(p) = &o.png {
        let cells = match p.highlight {
            Some(k) => format!(", cell {k} drawn in red"),
            None => String::new(),
        };
        lines.push(format!(
            "PNG frames (png/) {}, {} px wide, {}{}{cells}",
            when(&p.every),
            p.width,
            p.field.describe(),
            if p.arrows {
                " with velocity arrows"
            } else {
                ""
            }
        ));
    }
    if o.rest_shapes {
        lines.push("each cell's rest shape (rest_shape_<k>.png, rest_shapes.json)".into());
    }
    match &o.checkpoint {
        Some(s) => lines.push(format!("checkpoint.bin {}", when(s))),
        None => lines.push("checkpoint.bin every few minutes of wall time, and at the end".into()),
    }
    lines.push("summary.json, manifest.json and scenario.ron at the start and the end".into());
    lines
}

/// A system's parameters (RON, in SI, as the pipeline keeps them) with
/// every dimensional number in the scenario's units, every number rounded
/// to six significant figures, and a space after each `:` and `,`.
fn params_in_units(params: &str, docs: &[ParamDoc], u: &UnitsReport) -> String {
    let chars: Vec<char> = params.chars().collect();
    let mut out = String::new();
    let (mut depth, mut key, mut i) = (0usize, String::new(), 0);
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    while i < chars.len() {
        let c = chars[i];
        let after_word = i > 0 && (is_word(chars[i - 1]) || chars[i - 1] == '.');
        if (c.is_ascii_digit() || (c == '-' && chars.get(i + 1).is_some_and(char::is_ascii_digit)))
            && !after_word
        {
            let start = i;
            i += 1;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric()
                    || chars[i] == '.'
                    || (matches!(chars[i], '+' | '-') && matches!(chars[i - 1], 'e' | 'E')))
            {
                i += 1;
            }
            let token: String = chars[start..i].iter().collect();
            let dim = docs
                .iter()
                .find(|p| depth >= 1 && p.name == key)
                .map_or(Dim::None, |p| p.dim);
            match token.parse::<f64>() {
                Ok(x) if dim != Dim::None => {
                    out += &crate::units::round_sig(x / u.factor(dim), 6);
                }
                Ok(x) if token.contains(['.', 'e', 'E']) => out += &crate::units::round_sig(x, 6),
                _ => out += &token,
            }
            continue;
        }
        if is_word(c) && !after_word {
            let start = i;
            while i < chars.len() && is_word(chars[i]) {
                i += 1;
            }
            let word: String = chars[start..i].iter().collect();
            if chars.get(i) == Some(&':') && depth == 1 {
                key = word.clone();
            }
            out += &word;
            continue;
        }
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        out.push(c);
        if matches!(c, ':' | ',') {
            out.push(' ');
        }
        i += 1;
    }
    out
}

/// One line per fluid model for `check`, in the scenario's units.
fn describe_fluid(f: &FluidModel, d: &crate::resources::Domain, u: &UnitsReport) -> String {
    use crate::fluid::{Flow, XBoundary};
    let bc = |b: &crate::fluid::Boundary, undisturbed: bool| {
        let x = match b.x {
            XBoundary::Periodic => "periodic",
            XBoundary::Dirichlet => "Dirichlet at both ends",
            XBoundary::DoNothingLeft => "do-nothing left end, Dirichlet right end",
        };
        let speed = |v: f64| u.show(Dim::Velocity, v);
        let flow = match b.flow {
            Flow::Rest => "rest".to_string(),
            Flow::Shear { rate } => format!(
                "shear {} (walls at -/+ {})",
                u.show(Dim::Rate, rate),
                speed(0.5 * rate * d.size.y)
            ),
            Flow::Poiseuille { centre_speed } => {
                format!("Poiseuille, {} on the centre line", speed(centre_speed))
            }
            Flow::Uniform { speed: v } => format!("uniform {} (walls sliding)", speed(v)),
            Flow::Interface { speed: v } => {
                format!(
                    "an interface advancing at {} on the right end, walls at rest",
                    speed(v)
                )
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
                "\n           body force ({}, {}) N/m^3",
                crate::units::round_sig(b.body_force.x, 4),
                crate::units::round_sig(b.body_force.y, 4)
            );
        }
        s += &format!(
            "\n           pressure on {} x {} coarse nodes (P1-iso-P2 / P1)",
            d.cells[0] / 2 + usize::from(!d.periodic[0]),
            d.cells[1] / 2 + usize::from(!d.periodic[1])
        );
        s
    };
    let mu = |m: f64| u.show(Dim::Viscosity, m);
    match f {
        FluidModel::FreeDraining { drag } => {
            format!("FreeDraining, drag {} (no fluid solve)", mu(*drag))
        }
        FluidModel::Stokes {
            viscosity,
            boundary,
            undisturbed,
        } => format!(
            "Stokes, mu = {}{}",
            mu(*viscosity),
            bc(boundary, *undisturbed)
        ),
        FluidModel::NavierStokes {
            density,
            viscosity,
            boundary,
            undisturbed,
        } => format!(
            "NavierStokes, rho = {}, mu = {}{}",
            u.show(Dim::Density, *density),
            mu(*viscosity),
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
        format!("{} {}", crate::units::round_sig(x, 3), units[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{UnitNames, UnitPreset, Units, UnitsSpec};

    /// A system's SI parameters printed in the scenario's units: lengths in
    /// µm inside a list too (the Hematocrit widths), 1/m as 1/µm, numbers
    /// without a dimension rounded but kept, enum values and booleans as
    /// they are, a space after each `:` and `,`.
    #[test]
    fn parameters_are_shown_in_the_scenario_s_units() {
        let spec = UnitsSpec {
            base: UnitPreset::Seed,
            ..Default::default()
        };
        let u = UnitsReport::new(&Units::resolve(&spec).unwrap(), UnitNames::of(&spec));
        let docs = [
            ParamDoc {
                name: "widths",
                dim: Dim::Length,
                doc: "",
            },
            ParamDoc {
                name: "steepness",
                dim: Dim::InverseLength,
                doc: "",
            },
        ];
        let shown = params_in_units(
            "(widths:[4e-6,6e-6],strength:1e-9,solver:Uzawa,steepness:1000000.0,tolerance:0.0072699999999999996,walls:true)",
            &docs,
            &u,
        );
        assert_eq!(
            shown,
            "(widths: [4, 6], strength: 1e-9, solver: Uzawa, steepness: 1, tolerance: 0.00727, walls: true)"
        );
    }
}

/// `a, b, c`, or `none`.
fn list_or_none(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}
