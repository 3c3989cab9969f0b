//! The compound vesicle in shear (seed §2.3.2, Fig. 2.7; validation.md §3):
//! a vesicle with a rigid disk at its centre tank-treads at an inclination
//! that falls as the disk's filling fraction φ grows.
//!
//! Each (s*, φ) is a run folder (`s=0.84_phi=0.1/`, checkpointed, continued
//! when the validation is run again) of `scenarios/compound_vesicle_shear.ron`,
//! a point of the shipped sweep scenarios/sweeps/compound_vesicle_shear.ron
//! (`--quick`: compound_vesicle_shear_quick.ron), with `SteadyState` (window one strain unit, three windows within 0.5° and
//! 2 %, not before three strain units) and `OverlapCheck`; the run stops when
//! steady or at its 10 strain units. The reported ψ, v_tt and the disk's
//! Ω/Gs are means over the last three strain units, with the range of ψ over
//! them (the seed's error bars).

use std::path::Path;

use super::{
    Options, SETTLED_COLUMNS, Settled, Table, capillary_number, cell, read_columns, run_folder,
    stats,
};
use crate::prelude::*;

/// (s*, φ, ψ [deg], v_tt, Ω/Gs) at Ca = 10 (B).
const REFERENCE: [(f64, f64, f64, f64, f64); 10] = [
    (0.84, 0.0, 27.67, 0.780, f64::NAN),
    (0.84, 0.05, 26.03, 0.752, -0.345),
    (0.84, 0.10, 23.82, 0.715, -0.310),
    (0.84, 0.15, 20.98, 0.672, -0.274),
    (0.84, 0.20, 17.49, 0.627, -0.243),
    (0.95, 0.0, 34.75, 0.921, f64::NAN),
    (0.95, 0.05, 33.33, 0.904, -0.427),
    (0.95, 0.10, 31.44, 0.883, -0.407),
    (0.95, 0.15, 28.94, 0.856, -0.384),
    (0.95, 0.20, 25.61, 0.822, -0.357),
];

fn reference(s: f64, phi: f64) -> Option<(f64, f64, f64)> {
    REFERENCE
        .iter()
        .find(|r| (r.0 - s).abs() < 1e-9 && (r.1 - phi).abs() < 1e-9)
        .map(|r| (r.2, r.3, r.4))
}

struct Row {
    s: f64,
    phi: f64,
    /// The bending capillary number µ Gs R0³ / κ_c, κ_c = kb l0 / 4.
    ca: f64,
    /// ψ, v_tt over the last three strain units.
    settled: Settled,
    omega: f64,
    nodes_in_particle: f64,
    min_gap: f64,
    seconds: f64,
}

pub fn shear(opts: &Options, registry: &Registry) -> Result<(), String> {
    let name = if opts.quick {
        "compound_vesicle_shear_quick"
    } else {
        "compound_vesicle_shear"
    };
    let mut rows = Vec::new();
    for p in super::planned(&[name], registry)? {
        let (s, phi) = (
            p.number("bodies[0].swelling_ratio", f64::NAN)?,
            p.number("bodies[0].filling_fraction", f64::NAN)?,
        );
        let dir = opts.out.join(&p.folder);
        let Some(sim) = run_folder(opts, &dir, &p.scenario, &p.sets, registry)? else {
            continue;
        };
        let row = analyse(s, phi, &dir, &sim)?;
        let r = reference(s, phi);
        opts.say(format_args!(
                "compound_vesicle_shear s* = {s}, phi = {phi}: psi = {:.2} deg [{:.2}, {:.2}] (reference {:.2} at Ca = 10), v_tt = {:.3}, Omega/Gs = {:.3}, Ca = {:.1}, {:.1} strain units{}",
                row.settled.psi,
                row.settled.psi_lo,
                row.settled.psi_hi,
                r.map_or(f64::NAN, |r| r.0),
                row.settled.vtt,
                row.omega,
                row.ca,
                row.settled.strain,
                if row.settled.steady { " (steady)" } else { "" }
            ));
        rows.push(row);
        opts.tabulate(|| write_tables(&opts.out, &rows))?;
    }
    super::save_plot(&opts.out.join("compound_vesicle_shear.png"), |path| {
        plot(path, &rows)
    })
}

fn analyse(s: f64, phi: f64, dir: &Path, sim: &Simulation) -> Result<Row, String> {
    let gs = sim.res.params.shear_rate.unwrap_or(1.0);
    let settled = Settled::of(dir, sim, 3.0)?;
    let parts = read_columns(
        &dir.join("particles.csv"),
        Some(("particle", "0")),
        &["t", "omega"],
    )?;
    let from = settled.from;
    let c = &sim.res.counters;
    Ok(Row {
        s,
        phi,
        ca: capillary_number(sim),
        settled,
        omega: stats(parts.iter().filter(|r| r[0] > from).map(|r| r[1] / gs)).0,
        nodes_in_particle: c
            .get("OverlapCheck.nodes_in_particles")
            .map_or(f64::NAN, |x| x.max),
        min_gap: c
            .get("OverlapCheck.min_particle_gap")
            .map_or(f64::NAN, |x| x.last),
        seconds: sim.wall_seconds,
    })
}

fn write_tables(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut t = Table::new(
        "# compound_vesicle_shear: vesicle with a rigid disk at its centre in shear (Stokes)\n\n\
         ψ: inclination of the long axis (second area moments), mean over the last 3 strain units, with its\n\
         range there; v_tt: mean tangential membrane velocity / (Gs R0/2); Ω: the disk's angular velocity.\n\
         Reference: docs/references.md §3 (an inextensible vesicle with bending at Ca = 10 in unbounded shear, by\n\
         boundary integrals; these runs have the seed's Ca, about 19). Tolerance: ±3° on ψ (a spring membrane is\n\
         slightly extensible and its interface smeared over 2h); the verdict also asks for a settled run.\n\n",
        &[
            &[("s*", "s"), ("φ", "phi"), ("Ca", "ca")][..],
            &SETTLED_COLUMNS,
            &[
                ("v_tt", "vtt"),
                ("reference v_tt", "ref_vtt"),
                ("Ω/Gs", "omega_over_gs"),
                ("reference Ω/Gs", "ref_omega"),
                ("verdict", "verdict"),
                ("max spring strain", "max_strain"),
                ("nodes in disk (max)", "nodes_in_particle"),
                ("min gap [µm]", "min_gap_m"),
                ("wall s", "seconds"),
            ],
        ]
        .concat(),
    );
    for r in rows {
        let (rp, rv, ro) = reference(r.s, r.phi).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let st = &r.settled;
        let mut cells = vec![
            cell(r.s, r.s),
            cell(r.phi, r.phi),
            cell(format!("{:.1}", r.ca), r.ca),
        ];
        cells.extend(st.cells(rp));
        cells.extend([
            cell(format!("{:.3}", st.vtt), st.vtt),
            cell(format!("{rv:.3}"), rv),
            cell(format!("{:.3}", r.omega), r.omega),
            cell(format!("{ro:.3}"), ro),
            {
                let v = if rp.is_nan() {
                    super::Verdict::default().note("no reference")
                } else {
                    super::Verdict::default().check("ψ", (st.psi - rp).abs() <= 3.0)
                };
                if st.steady { v } else { v.note("not settled") }
            }
            .cell(),
            cell(format!("{:.2e}", st.max_strain), st.max_strain),
            cell(r.nodes_in_particle, r.nodes_in_particle),
            cell(format!("{:.3}", r.min_gap * 1e6), r.min_gap),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
        t.row(&cells);
    }
    t.write(dir, "compound_vesicle_shear")
}

/// ψ against φ (with the range bars) beside the reference, and ψ(strain) of each run.
fn plot(path: &Path, rows: &[Row]) -> Result<(), String> {
    use plotters::prelude::*;
    let root = super::canvas(path, (1000, 900))?;
    let (top, bottom) = root.split_vertically(450);
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let mut chart = super::chart(
        &top,
        "compound vesicle in shear: inclination vs filling fraction",
        -0.01..0.22,
        10.0..40.0,
        ("φ", "ψ [deg]"),
    )?;
    for (s, c) in [(0.84, RED), (0.95, BLUE)] {
        let refs: Vec<(f64, f64)> = REFERENCE
            .iter()
            .filter(|r| r.0 == s)
            .map(|r| (r.1, r.2))
            .collect();
        chart
            .draw_series(LineSeries::new(refs.iter().copied(), c.stroke_width(1)))
            .map_err(e)?
            .label(format!(
                "reference s* = {s}: vesicle, Ca = 10 (boundary integral)"
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        let mine: Vec<&Row> = rows.iter().filter(|r| r.s == s).collect();
        if mine.is_empty() {
            continue;
        }
        chart
            .draw_series(mine.iter().map(|r| {
                PathElement::new(
                    vec![(r.phi, r.settled.psi_lo), (r.phi, r.settled.psi_hi)],
                    c.stroke_width(2),
                )
            }))
            .map_err(e)?
            .label(format!("cellflow s* = {s}"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        chart
            .draw_series(
                mine.iter()
                    .map(|r| Circle::new((r.phi, r.settled.psi), 4, c.filled())),
            )
            .map_err(e)?;
    }
    super::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    let series: Vec<(String, Vec<(f64, f64)>)> = rows
        .iter()
        .map(|r| {
            (
                format!("s* = {}, φ = {}", r.s, r.phi),
                r.settled.history.clone(),
            )
        })
        .collect();
    super::histories(
        &bottom,
        "ψ over time",
        0.0..50.0,
        ("strain Gs t", "ψ [deg]"),
        &series,
    )?;
    root.present().map_err(|e| e.to_string())
}
