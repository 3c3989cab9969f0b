//! The compound vesicle in Poiseuille flow (seed §2.3.2, §2.4, Figs.
//! 2.8–2.10). With Stokes, from 3 µm above the bottom wall the vesicle
//! migrates toward the centre line, pushing its disk (which alone could not
//! cross streamlines in creeping flow); once there the disk moves
//! horizontally. With Navier–Stokes (ρ = 1 g/cm³) the seed reports the
//! membrane pulled to the centre and a large disk to its own off-centre
//! equilibrium, oscillating between the two symmetric positions.
//!
//! One run folder per φ = 0.2, 0.3, 0.4 and model
//! (`model=Stokes_tol1e-4_phi=0.2/`, `model=NavierStokes_phi=0.2/`;
//! checkpointed) of `scenarios/compound_vesicle_poiseuille.ron`: the points
//! of the shipped sweep scenarios/sweeps/compound_vesicle_poiseuille.ron
//! (`--quick`: compound_vesicle_poiseuille_quick.ron). The table gives the heights
//! of the disk and of the membrane's centroid at the end, the disk's range
//! of heights over the last 2 ms (an oscillation shows there), the time the
//! disk takes to come within 0.5 µm of the centre line, its final
//! velocity's angle to the flow, and the overlap counters; the plot, the
//! disk's height against time (Figs. 2.8, 2.10).

use std::path::Path;

use super::{Options, Table, cell, read_columns, run_folder};
use crate::prelude::*;

/// The fluid model of a run: Stokes (`StokesStep`, one-shot Uzawa at this
/// tolerance) or Navier–Stokes (`NavierStokesStep` with its defaults, the
/// particle by the rigid-body projection; ρ = 1 g/cm³).
#[derive(Clone, Copy, PartialEq)]
enum Model {
    Stokes(f64),
    NavierStokes,
}

impl Model {
    /// From a level of the sweeps' `model` axis: `Stokes_tol1e-4`,
    /// `NavierStokes`.
    fn of(label: &str) -> Result<Self, String> {
        if label == "NavierStokes" {
            return Ok(Model::NavierStokes);
        }
        label
            .strip_prefix("Stokes_tol")
            .and_then(|t| t.parse().ok())
            .map(Model::Stokes)
            .ok_or_else(|| {
                format!("model `{label}`: expected Stokes_tol<tolerance> or NavierStokes")
            })
    }

    fn label(self) -> String {
        match self {
            Model::Stokes(tol) => format!("Stokes, tolerance {tol:e}"),
            Model::NavierStokes => "Navier–Stokes".into(),
        }
    }
}

struct Row {
    phi: f64,
    model: Model,
    t_end: f64,
    particle_y: f64,
    /// The disk's lowest and highest height over the last 2 ms [µm].
    late: (f64, f64),
    cell_y: f64,
    /// When the disk first came within 0.5 µm of the centre line [s].
    t_centre: Option<f64>,
    /// atan(|vy| / vx) of the disk at the end [deg].
    heading: f64,
    nodes_in_particle: f64,
    min_gap: f64,
    iterations: f64,
    seconds: f64,
    /// (t [ms], disk height [µm]).
    history: Vec<(f64, f64)>,
}

pub fn poiseuille(opts: &Options, registry: &Registry) -> Result<(), String> {
    let name = if opts.quick {
        "compound_vesicle_poiseuille_quick"
    } else {
        "compound_vesicle_poiseuille"
    };
    let mut rows = Vec::new();
    for p in super::planned(&[name], registry)? {
        let phi = p.number("bodies[0].filling_fraction", f64::NAN)?;
        let model = Model::of(p.label("model").unwrap_or(""))?;
        let dir = opts.out.join(&p.folder);
        let Some(sim) = run_folder(opts, &dir, &p.scenario, &p.sets, registry)? else {
            continue;
        };
        let row = analyse(phi, model, &dir, &sim)?;
        opts.say(format_args!(
            "compound_vesicle_poiseuille phi = {phi}, {}, after {:.2} ms (centre line 5 um): disk at {:.3} um ({:.3}-{:.3} over the last 2 ms; first within 0.5 um of the centre line at {}), membrane centroid at {:.3} um, disk heading {:.2} deg",
            model.label(),
            row.t_end * 1e3,
            row.particle_y,
            row.late.0,
            row.late.1,
            row.t_centre
                .map_or("never".into(), |t| format!("{:.2} ms", t * 1e3)),
            row.cell_y,
            row.heading
        ));
        rows.push(row);
        opts.tabulate(|| write_tables(&opts.out, &rows))?;
    }
    super::save_plot(&opts.out.join("compound_vesicle_poiseuille.png"), |path| {
        plot(path, &rows)
    })
}

fn analyse(phi: f64, model: Model, dir: &Path, sim: &Simulation) -> Result<Row, String> {
    let h = sim.res.domain.size.y;
    let y0 = sim.res.domain.origin.y;
    let parts = read_columns(
        &dir.join("particles.csv"),
        Some(("particle", "0")),
        &["t", "gy", "vx", "vy"],
    )?;
    let cells = read_columns(&dir.join("cells.csv"), Some(("cell", "0")), &["t", "cy"])?;
    let last = parts.last().ok_or("no particle rows")?;
    let c = &sim.res.counters;
    Ok(Row {
        phi,
        model,
        t_end: last[0],
        particle_y: (last[1] - y0) * 1e6,
        cell_y: cells.last().map_or(f64::NAN, |r| (r[1] - y0) * 1e6),
        t_centre: parts
            .iter()
            .find(|r| (r[1] - y0 - 0.5 * h).abs() < 0.5e-6)
            .map(|r| r[0]),
        heading: last[3].abs().atan2(last[2]).to_degrees(),
        nodes_in_particle: c
            .get("OverlapCheck.nodes_in_particles")
            .map_or(f64::NAN, |x| x.max),
        min_gap: c
            .get("OverlapCheck.min_particle_gap")
            .map_or(f64::NAN, |x| x.last),
        late: parts.iter().filter(|r| r[0] >= last[0] - 2e-3).fold(
            (f64::INFINITY, f64::NEG_INFINITY),
            |(lo, hi), r| {
                let y = (r[1] - y0) * 1e6;
                (lo.min(y), hi.max(y))
            },
        ),
        iterations: c
            .get("StokesStep.iterations")
            .or(c.get("NavierStokesStep.iterations"))
            .map_or(0.0, |x| x.mean()),
        seconds: sim.wall_seconds,
        history: parts
            .iter()
            .map(|r| (r[0] * 1e3, (r[1] - y0) * 1e6))
            .collect(),
    })
}

fn write_tables(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut t = Table::new(
        "# compound_vesicle_poiseuille: compound vesicle (s* = 0.9) from 3 µm above the wall, Poiseuille 1 cm/s\n\n\
         Heights above the bottom wall (centre line at 5 µm). The seed: with Stokes (Fig. 2.8) the vesicle migrates to the\n\
         centre line carrying the disk, which then moves horizontally; with Navier–Stokes (§2.4, Fig. 2.10) the membrane\n\
         is pulled to the centre and a large disk to an off-centre equilibrium, oscillating between the two symmetric ones.\n\
         The verdict checks the seed's claims: the membrane's centroid within 0.5 µm of the centre line at the end (both\n\
         models), and with Stokes the disk having come within 0.5 µm of it and heading within 2° of the flow; no\n\
         membrane node ever inside the disk. The oscillation of §2.4 is not checked (none is seen within 10 ms).\n\n",
        &[
            ("φ", "phi"),
            ("model", "model"),
            ("t [ms]", "t_end"),
            ("disk height [µm]", "particle_y_um"),
            ("over the last 2 ms", ""),
            ("", "late_lo_um"),
            ("", "late_hi_um"),
            ("membrane centroid [µm]", "cell_y_um"),
            ("disk within 0.5 µm of the centre at", "t_centre"),
            ("disk heading [deg]", "heading_deg"),
            ("nodes in disk (max)", "nodes_in_particle"),
            ("min gap [µm]", "min_gap_m"),
            ("verdict", "verdict"),
            ("solver its/step", "iterations"),
            ("wall s", "seconds"),
        ],
    );
    for r in rows {
        t.row(&[
            cell(r.phi, r.phi),
            cell(r.model.label(), r.model.label()),
            cell(format!("{:.2}", r.t_end * 1e3), r.t_end),
            cell(format!("{:.3}", r.particle_y), r.particle_y),
            cell(format!("{:.3}–{:.3}", r.late.0, r.late.1), ""),
            cell("", r.late.0),
            cell("", r.late.1),
            cell(format!("{:.3}", r.cell_y), r.cell_y),
            cell(
                r.t_centre
                    .map_or("–".into(), |t| format!("{:.2} ms", t * 1e3)),
                r.t_centre.map_or(String::new(), |t| t.to_string()),
            ),
            cell(format!("{:.2}", r.heading), r.heading),
            cell(r.nodes_in_particle, r.nodes_in_particle),
            cell(format!("{:.3}", r.min_gap * 1e6), r.min_gap),
            verdict(r).cell(),
            cell(format!("{:.1}", r.iterations), r.iterations),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
    }
    t.write(dir, "compound_vesicle_poiseuille")
}

/// A row against the seed's claims (the table's preamble says which).
fn verdict(r: &Row) -> super::Verdict {
    let v = super::Verdict::default()
        .check("membrane at the centre line", (r.cell_y - 5.0).abs() <= 0.5)
        .check("no node in the disk", r.nodes_in_particle == 0.0);
    match r.model {
        Model::Stokes(_) => v
            .check("disk reached the centre line", r.t_centre.is_some())
            .check("disk heading", r.heading.abs() <= 2.0),
        Model::NavierStokes => v,
    }
}

/// The disk's height against time for each run (Fig. 2.8).
fn plot(path: &Path, rows: &[Row]) -> Result<(), String> {
    use plotters::prelude::*;
    let root = super::canvas(path, (1000, 500))?;
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let t_end = rows
        .iter()
        .filter_map(|r| r.history.last().map(|h| h.0))
        .fold(1.0_f64, f64::max);
    let mut chart = super::chart(
        &root,
        "compound vesicle in Poiseuille flow: height of the disk",
        0.0..t_end,
        2.0..6.0,
        ("t [ms]", "height above the wall [µm]"),
    )?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, 5.0), (t_end, 5.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?
        .label("centre line")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    let palette = super::PALETTE;
    for (k, r) in rows.iter().enumerate() {
        let c = palette[k % palette.len()];
        chart
            .draw_series(LineSeries::new(
                r.history.iter().copied(),
                c.stroke_width(2),
            ))
            .map_err(e)?
            .label(format!("φ = {}, {}", r.phi, r.model.label()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    super::legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(|e| e.to_string())
}
