//! The compound vesicle in shear (seed §2.3.2, Fig. 2.7; validation.md §3):
//! a vesicle with a rigid disk at its centre tank-treads at an inclination
//! that falls as the disk's filling fraction φ grows.
//!
//! Each (s*, φ) is a run folder (`s0.84_phi0.10/`, checkpointed, continued
//! when the validation is run again) of `scenarios/compound_vesicle_shear.ron`
//! with `SteadyState` (window one strain unit, three windows within 0.5° and
//! 2 %, not before three strain units) and `OverlapCheck`; the run stops when
//! steady or at its 10 strain units. The reported ψ, v_tt and the disk's
//! Ω/Gs are means over the last three strain units, with the range of ψ over
//! them (the seed's error bars).

use std::path::Path;

use super::{Options, Table, cell, read_columns, run_folder};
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
    /// Simulated time [strain units] and whether SteadyState ended the run.
    strain: f64,
    steady: bool,
    psi: f64,
    psi_lo: f64,
    psi_hi: f64,
    vtt: f64,
    omega: f64,
    max_strain: f64,
    nodes_in_particle: f64,
    min_gap: f64,
    seconds: f64,
    /// (strain, ψ [deg]) history.
    history: Vec<(f64, f64)>,
}

pub fn shear(opts: &Options, registry: &Registry) -> Result<(), String> {
    let (swelling, fractions, extra): (&[f64], &[f64], &[&str]) = if opts.quick {
        (&[0.84], &[0.05, 0.2], &["domain.h=0.25", "time.stop=100.0"])
    } else {
        (&[0.84, 0.95], &[0.05, 0.1, 0.15, 0.2], &[])
    };
    let mut rows = Vec::new();
    for &s in swelling {
        for &phi in fractions {
            let dir = opts.out.join(format!("s{s:.2}_phi{phi:.2}"));
            let mut sets = vec![
                format!("bodies[0].swelling_ratio={s}"),
                format!("bodies[0].filling_fraction={phi}"),
                "systems=[StokesStep(tolerance: 1e-5, max_iterations: 3000), \
                 SteadyState(windows: 3, angle_tolerance: 0.008726646259971648, \
                 velocity_tolerance: 0.02, min_time: 60.0), OverlapCheck(every: 200)]"
                    .to_string(),
            ];
            sets.extend(extra.iter().map(|x| x.to_string()));
            let sim = run_folder(&dir, "compound_vesicle_shear", &sets, registry)?;
            let row = analyse(s, phi, &dir, &sim)?;
            let r = reference(s, phi);
            eprintln!(
                "compound_vesicle_shear s* = {s}, phi = {phi}: psi = {:.2} deg [{:.2}, {:.2}] (reference {:.2} at Ca = 10), v_tt = {:.3}, Omega/Gs = {:.3}, Ca = {:.1}, {:.1} strain units{}",
                row.psi,
                row.psi_lo,
                row.psi_hi,
                r.map_or(f64::NAN, |r| r.0),
                row.vtt,
                row.omega,
                row.ca,
                row.strain,
                if row.steady { " (steady)" } else { "" }
            );
            rows.push(row);
            write_tables(&opts.out, &rows)?;
        }
    }
    plot(&opts.out.join("compound_vesicle_shear.png"), &rows)
}

fn analyse(s: f64, phi: f64, dir: &Path, sim: &Simulation) -> Result<Row, String> {
    let gs = sim.res.params.shear_rate.unwrap_or(1.0);
    let mut ca = f64::NAN;
    sim.for_each_cell(|_, m| {
        let kappa = m.material.bending_stiffness * m.rest_length / 4.0;
        ca = sim.res.params.viscosity * gs * m.radius.powi(3) / kappa;
    });
    let cells = read_columns(
        &dir.join("cells.csv"),
        ("cell", "0"),
        &["t", "angle", "tt_velocity", "max_strain"],
    )?;
    let parts = read_columns(
        &dir.join("particles.csv"),
        ("particle", "0"),
        &["t", "omega"],
    )?;
    let t_end = cells.last().map_or(0.0, |r| r[0]);
    let from = t_end - 3.0 / gs;
    let tail: Vec<&Vec<f64>> = cells.iter().filter(|r| r[0] > from).collect();
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        s / n.max(1) as f64
    };
    let deg = |r: &Vec<f64>| r[1].to_degrees();
    let c = &sim.res.counters;
    Ok(Row {
        s,
        phi,
        ca,
        strain: t_end * gs,
        steady: matches!(c.get("SteadyState.time"), Some(x) if x.samples > 0),
        psi: mean(&mut tail.iter().map(|r| deg(r))),
        psi_lo: tail.iter().map(|r| deg(r)).fold(f64::INFINITY, f64::min),
        psi_hi: tail
            .iter()
            .map(|r| deg(r))
            .fold(f64::NEG_INFINITY, f64::max),
        // clockwise tank-treading is negative in cells.csv; the reference gives magnitudes
        vtt: mean(&mut tail.iter().map(|r| r[2])).abs(),
        omega: mean(&mut parts.iter().filter(|r| r[0] > from).map(|r| r[1] / gs)),
        max_strain: cells.iter().map(|r| r[3]).fold(0.0, f64::max),
        nodes_in_particle: c
            .get("OverlapCheck.nodes_in_particles")
            .map_or(f64::NAN, |x| x.max),
        min_gap: c
            .get("OverlapCheck.min_particle_gap")
            .map_or(f64::NAN, |x| x.last),
        seconds: sim.wall_seconds,
        history: cells.iter().map(|r| (r[0] * gs, deg(r))).collect(),
    })
}

fn write_tables(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut t = Table::new(
        "# compound_vesicle_shear: vesicle with a rigid disk at its centre in shear (Stokes)\n\n\
         ψ: inclination of the long axis (second area moments), mean over the last 3 strain units, with its\n\
         range there; v_tt: mean tangential membrane velocity / (Gs R0/2); Ω: the disk's angular velocity.\n\
         Reference: reference/validation.md §3 (boundary integral, inextensible, Ca = 10, unbounded shear).\n\n",
        &[
            ("s*", "s"),
            ("φ", "phi"),
            ("Ca", "ca"),
            ("strain units", "strain_units"),
            ("", "steady"),
            ("ψ [deg] (range)", "psi_deg"),
            ("", "psi_lo"),
            ("", "psi_hi"),
            ("reference ψ", "ref_psi"),
            ("ψ − ref", ""),
            ("v_tt", "vtt"),
            ("ref", "ref_vtt"),
            ("Ω/Gs", "omega_over_gs"),
            ("ref", "ref_omega"),
            ("max spring strain", "max_strain"),
            ("nodes in disk (max)", "nodes_in_particle"),
            ("min gap [µm]", "min_gap_m"),
            ("wall s", "seconds"),
        ],
    );
    for r in rows {
        let (rp, rv, ro) = reference(r.s, r.phi).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let steady = if r.steady { " (steady)" } else { "" };
        t.row(&[
            cell(r.s, r.s),
            cell(r.phi, r.phi),
            cell(format!("{:.1}", r.ca), r.ca),
            cell(format!("{:.1}{steady}", r.strain), r.strain),
            cell("", r.steady),
            cell(
                format!("{:.2} ({:.2}–{:.2})", r.psi, r.psi_lo, r.psi_hi),
                r.psi,
            ),
            cell("", r.psi_lo),
            cell("", r.psi_hi),
            cell(format!("{rp:.2}"), rp),
            cell(format!("{:+.2}", r.psi - rp), ""),
            cell(format!("{:.3}", r.vtt), r.vtt),
            cell(format!("{rv:.3}"), rv),
            cell(format!("{:.3}", r.omega), r.omega),
            cell(format!("{ro:.3}"), ro),
            cell(format!("{:.2e}", r.max_strain), r.max_strain),
            cell(r.nodes_in_particle, r.nodes_in_particle),
            cell(format!("{:.3}", r.min_gap * 1e6), r.min_gap),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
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
            .label(format!("reference s* = {s} (Ca = 10)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        let mine: Vec<&Row> = rows.iter().filter(|r| r.s == s).collect();
        if mine.is_empty() {
            continue;
        }
        chart
            .draw_series(mine.iter().map(|r| {
                PathElement::new(
                    vec![(r.phi, r.psi_lo), (r.phi, r.psi_hi)],
                    c.stroke_width(2),
                )
            }))
            .map_err(e)?
            .label(format!("cellflow s* = {s}"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        chart
            .draw_series(
                mine.iter()
                    .map(|r| Circle::new((r.phi, r.psi), 4, c.filled())),
            )
            .map_err(e)?;
    }
    super::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    let strain_end = rows
        .iter()
        .filter_map(|r| r.history.last().map(|h| h.0))
        .fold(1.0_f64, f64::max);
    let mut chart = super::chart(
        &bottom,
        "ψ over time",
        0.0..strain_end,
        0.0..50.0,
        ("strain Gs t", "ψ [deg]"),
    )?;
    let palette = [
        RED,
        BLUE,
        GREEN,
        MAGENTA,
        CYAN,
        BLACK,
        RGBColor(255, 128, 0),
        RGBColor(128, 0, 255),
    ];
    for (k, r) in rows.iter().enumerate() {
        let c = palette[k % palette.len()];
        chart
            .draw_series(LineSeries::new(r.history.iter().copied(), c))
            .map_err(e)?
            .label(format!("s* = {}, φ = {}", r.s, r.phi))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    super::legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(|e| e.to_string())
}
