//! A red blood cell tank-treading in shear between walls (seed §3.3.1,
//! Fig. 3.4; validation.md §4): the steady inclination ψ and tank-treading
//! velocity against the swelling ratio s*, for the seed's three boundary
//! cases of the window's ends.
//!
//! The runs are the points of shipped sweeps (scenarios/sweeps/), each a
//! run folder of `scenarios/tank_treading.ron` named by its axis values
//! (checkpointed, continued when the validation is run again; `--only
//! FOLDER` runs one of them, so two processes can share the list; `cellflow
//! sweep` runs the same files, on a cluster too). `SteadyState` in the
//! scenario ends each run once ψ and v_tt have settled; the reported values
//! are the mean over the last strain unit, with the range of ψ there.
//!
//! The run list, in this order:
//! - `tank_treading_implicit_fig34.ron` is Fig. 3.4: cases II, I, III,
//!   each at s* = 0.6, 0.7, 0.8, 0.9, with the semi-implicit coupling at
//!   200 × the seed's Δt ([`IMPLICIT_DT`]; folders
//!   `implicit=2e-3_case=II_s=0.7` …), about ten minutes a run where an
//!   explicit one takes hours;
//! - `tank_treading_implicit.ron` runs case II at s* = 0.7 with that
//!   coupling at 10, 50 and 200 × the seed's Δt (folders
//!   `implicit_dt=1e-4` …);
//! - `tank_treading_checks.ron` runs the seed's explicit coupling on case
//!   II: s* = 0.7 at Δt = 2e-5 ms, twice the seed's ([`FULL_DT`], folder
//!   `s=0.7_dt=2e-5`), and at the seed's 1e-5 ms (the check that the
//!   larger step changes nothing), s* = 0.9 at 2e-5 ms, and the nearly
//!   circular s* = 0.99 (which should turn like the rigid cylinder,
//!   v_tt/(γ̇R0/2) = 0.511).
//!
//! Each implicit run is held, settled, to the explicit run of its case and
//! s* at 2e-5 ms where there is one (ψ within 0.1°, v_tt within 0.5 %; the
//! lines under the table): the Δt ladder and Fig. 3.4's runs at s* = 0.7
//! and 0.9. The explicit Fig. 3.4 of the seed, every case and s* at
//! 2e-5 ms (about 40 hours of a core), is the shipped sweep
//! `tank_treading.ron`, for `cellflow sweep` on a cluster; its folders
//! are not this validation's. The plot draws the implicit runs as
//! triangles in their case's colour, the explicit ones at 2e-5 ms as dots,
//! the seed-Δt run as a cross and the Δt ladder's other runs as cyan
//! triangles; below, ψ over time, one colour per s* (the runs at one s*,
//! whatever their case, coupling or Δt, lie on one line). Under the
//! table: the Δt check and, for each s* that case II
//! and another case have both finished, how closely the other case follows
//! case II ([`case_agreement`]).
//! `--quick` is `tank_treading_quick.ron`, the coarse tier of
//! `tests/tank_treading.rs` (h = 0.25 µm, a 20 µm window, Δt = 4e-5 ms,
//! 4 strain units, case II) over s* = 0.6, 0.7, 0.8, 0.9.

use std::path::Path;

use super::{
    Options, SETTLED_COLUMNS, Settled, Table, capillary_number, cell, read_columns, run_folder,
};
use crate::prelude::*;

/// (s*, ψ [deg], v_tt/(γ̇R0/2)) at 2R0/H = 0.8, Ca = 10 (validation.md §4).
const REFERENCE: [(f64, f64, f64); 4] = [
    (0.6, 15.15, 0.482),
    (0.7, 18.31, 0.532),
    (0.8, 22.00, 0.568),
    (0.9, 27.13, 0.577),
];

/// v_tt/(γ̇R0/2) of a rigid cylinder at 2R0/H = 0.8 (validation.md §1, §4).
const RIGID_CYLINDER: f64 = 0.511;

fn reference(s: f64) -> (f64, f64) {
    if (s - 0.99).abs() < 1e-9 {
        return (f64::NAN, RIGID_CYLINDER);
    }
    REFERENCE
        .iter()
        .find(|r| (r.0 - s).abs() < 1e-9)
        .map_or((f64::NAN, f64::NAN), |r| (r.1, r.2))
}

/// The Δt [ms] of the explicit runs (tank_treading_checks.ron, and the
/// seed's Fig. 3.4 in tank_treading.ron): twice the seed's 1e-5 ms, which
/// halves their cost (a run is 1–2 million steps). Case II at s* = 0.7
/// is also run at the seed's Δt, the check that the larger step changes
/// nothing beyond the stated tolerances. Δt = 3e-5 ms is at the stability
/// edge and 4e-5 ms blows up at h = 0.125 µm (explicit membrane forces).
/// The springs set that limit: at 4e-5 ms the seed's membrane blows up at
/// step 148, and so it does with the area stiffness ks or the bending kb
/// cut tenfold (steps 133 and 66), while with the spring kl cut tenfold it
/// runs 3000 steps unharmed. A semi-implicit area penalty would not
/// lengthen the step; the semi-implicit coupling (`coupling: Implicit`,
/// tank_treading_implicit.ron) takes the springs, bending and area at the
/// new positions, with the fluid, and runs at 10–200 × the seed's Δt.
const FULL_DT: f64 = 2e-5;

/// The seed's Δt [ms] (the scenario file's).
const SEED_DT: f64 = 1e-5;

/// The Δt [ms] of Fig. 3.4's runs with the semi-implicit coupling
/// (scenarios/sweeps/tank_treading_implicit_fig34.ron): 200 × the seed's,
/// the largest of the Δt ladder on case II at s* = 0.7
/// (tank_treading_implicit.ron), within 0.013° and 0.16 % of the explicit
/// run there, against 0.1° and 0.5 % asked; about ten minutes a run
/// against hours.
const IMPLICIT_DT: f64 = 2e-3;

/// One run of the case: its boundary case, s*, Δt [ms], folder and
/// overrides.
struct Run {
    case: &'static str,
    s: f64,
    dt: f64,
    /// The fluid system couples implicitly (tank_treading_implicit.ron).
    implicit: bool,
    folder: String,
    sets: Vec<String>,
}

/// Every run, in the order they are run: the points of the shipped sweeps
/// `tank_treading_implicit_fig34` (Fig. 3.4), `tank_treading_implicit` and
/// `tank_treading_checks`, or with `--quick` `tank_treading_quick` (the
/// coarse tier over s*).
fn runs(quick: bool, registry: &Registry) -> Result<Vec<Run>, String> {
    let names: &[&str] = if quick {
        &["tank_treading_quick"]
    } else {
        &[
            "tank_treading_implicit_fig34",
            "tank_treading_implicit",
            "tank_treading_checks",
        ]
    };
    super::planned(names, registry)?
        .into_iter()
        .map(|p| {
            Ok(Run {
                case: match p.label("case") {
                    Some("I") => "I",
                    Some("III") => "III",
                    _ => "II",
                },
                s: p.number("bodies[0].swelling_ratio", 0.7)?,
                dt: p.number("time.dt", SEED_DT)?,
                implicit: p.sets.iter().any(|s| s.contains("coupling: Implicit")),
                folder: p.folder,
                sets: p.sets,
            })
        })
        .collect()
}

struct Row {
    case: &'static str,
    s: f64,
    dt: f64,
    implicit: bool,
    ca: f64,
    /// ψ, v_tt over the last strain unit.
    settled: Settled,
    area_error: f64,
    min_wall_gap: f64,
    steps_per_second: f64,
    seconds: f64,
    /// The run folder.
    dir: std::path::PathBuf,
}

pub fn tank_treading(opts: &Options, registry: &Registry) -> Result<(), String> {
    let mut rows = Vec::new();
    for Run {
        case,
        s,
        dt,
        implicit,
        folder,
        sets,
    } in runs(opts.quick, registry)?
    {
        let dir = opts.out.join(&folder);
        let Some(sim) = run_folder(opts, &dir, "tank_treading", &sets, registry)? else {
            continue;
        };
        let row = analyse(case, s, dt, implicit, &dir, &sim)?;
        let (rp, rv) = reference(s);
        let rp = if rp.is_nan() {
            "none".to_string()
        } else {
            format!("{rp:.2}")
        };
        opts.say(format_args!(
            "tank_treading case {case}, s* = {s}, dt = {dt:e} ms: psi = {:.2} deg [{:.2}, {:.2}] (reference {rp}), v_tt = {:.3} (reference {rv:.3}), Ca = {:.2}, {:.1} strain units{}, max strain {:.2e}, {:.0} steps/s",
            row.settled.psi,
            row.settled.psi_lo,
            row.settled.psi_hi,
            row.settled.vtt,
            row.ca,
            row.settled.strain,
            if row.settled.steady { " (steady)" } else { "" },
            row.settled.max_strain,
            row.steps_per_second,
        ));
        rows.push(row);
        opts.tabulate(|| write_table(&opts.out, &rows))?;
    }
    for line in checks(&rows)? {
        opts.say(format_args!("tank_treading: {line}"));
    }
    super::save_plot(&opts.out.join("tank_treading.png"), |path| {
        plot(path, &rows)
    })
}

fn analyse(
    case: &'static str,
    s: f64,
    dt: f64,
    implicit: bool,
    dir: &Path,
    sim: &Simulation,
) -> Result<Row, String> {
    let area = read_columns(
        &dir.join("cells.csv"),
        Some(("cell", "0")),
        &["area_rel_err"],
    )?;
    Ok(Row {
        case,
        s,
        dt,
        implicit,
        ca: capillary_number(sim),
        settled: Settled::of(dir, sim, 1.0)?,
        area_error: area.iter().map(|r| r[0].abs()).fold(0.0, f64::max),
        min_wall_gap: sim
            .res
            .counters
            .get("OverlapCheck.min_wall_gap")
            .map_or(f64::NAN, |x| x.last),
        steps_per_second: sim.res.clock.step as f64 / sim.wall_seconds.max(1e-9),
        seconds: sim.wall_seconds,
        dir: dir.to_path_buf(),
    })
}

fn write_table(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut t = Table::new(
        "# tank_treading: one RBC tank-treading in shear between walls, 2R0/H = 0.8 (Navier–Stokes)\n\n\
         ψ: inclination of the long axis (second area moments), mean over the last strain unit, with its range there;\n\
         v_tt: mean tangential node velocity relative to the centroid's (the shape does not turn at a steady angle),\n\
         over the last strain unit, / (γ̇R0/2). Cases: I 112 × 7 µm, II 80 × 7 µm Dirichlet ends, III 80 × 7 µm\n\
         do-nothing left end. Reference: docs/references.md §4, an inextensible vesicle with bending at Ca = 10 by\n\
         boundary integrals (these runs: the seed's spring membrane, Ca in its column); s* = 0.99 against the rigid\n\
         cylinder's 0.511. Tolerances (the reference's for the seed's spring cell): ±3° on ψ, ±10 % on v_tt; the\n\
         verdict also asks for a run that settled (SteadyState), else it says how far it got.\n\n",
        &[
            &[
                ("case", "case"),
                ("s*", "s"),
                ("Δt [ms]", "dt_ms"),
                ("coupling", "coupling"),
                ("Ca", "ca"),
            ][..],
            &SETTLED_COLUMNS,
            &[
                ("v_tt", "vtt"),
                ("reference v_tt", "ref_vtt"),
                ("v_tt/ref − 1", ""),
                ("verdict", "verdict"),
                ("max spring strain", "max_strain"),
                ("max area error", "area_error"),
                ("min wall gap [µm]", "min_wall_gap_m"),
                ("steps/s", "steps_per_second"),
                ("wall s", "seconds"),
            ],
        ]
        .concat(),
    );
    for r in rows {
        let (rp, rv) = reference(r.s);
        let st = &r.settled;
        let mut cells = vec![
            cell(r.case, r.case),
            cell(r.s, r.s),
            cell(format!("{:e}", r.dt), r.dt),
            cell(coupling(r), coupling(r)),
            cell(format!("{:.2}", r.ca), r.ca),
        ];
        cells.extend(st.cells(rp));
        cells.extend([
            cell(format!("{:.3}", st.vtt), st.vtt),
            cell(format!("{rv:.3}"), rv),
            cell(format!("{:+.1} %", 100.0 * (st.vtt / rv - 1.0)), ""),
            verdict(r).cell(),
            cell(format!("{:.2e}", st.max_strain), st.max_strain),
            cell(format!("{:.1e}", r.area_error), r.area_error),
            cell(format!("{:.3}", r.min_wall_gap * 1e6), r.min_wall_gap),
            cell(format!("{:.0}", r.steps_per_second), r.steps_per_second),
            cell(format!("{:.0}", r.seconds), r.seconds),
        ]);
        t.row(&cells);
    }
    for line in checks(rows)? {
        t.md.push_str(&format!("\n{line}\n"));
    }
    t.write(dir, "tank_treading")
}

/// A row against the tolerances: ψ within 3° (where there is a reference
/// ψ) and v_tt within 10 %, of a run that settled.
fn verdict(r: &Row) -> super::Verdict {
    let (rp, rv) = reference(r.s);
    let st = &r.settled;
    let mut v = super::Verdict::default();
    if !rp.is_nan() {
        v = v.check("ψ", (st.psi - rp).abs() <= 3.0);
    }
    if !rv.is_nan() {
        v = v.check("v_tt", (st.vtt / rv - 1.0).abs() <= 0.10);
    }
    if st.steady {
        v
    } else {
        v.note(format!("not settled after {:.1} strain units", st.strain))
    }
}

fn coupling(r: &Row) -> &'static str {
    if r.implicit { "implicit" } else { "explicit" }
}

/// The lines under the table: the Δt check, the implicit runs against the
/// explicit one, the boundary cases' agreement.
fn checks(rows: &[Row]) -> Result<Vec<String>, String> {
    let mut lines: Vec<String> = dt_check(rows)?.into_iter().collect();
    lines.extend(implicit_check(rows));
    lines.extend(case_agreement(rows)?);
    Ok(lines)
}

/// Each implicit coupling's run against the explicit run of its case and
/// s* at the full runs' Δt, where there is one (case II at s* = 0.7 and
/// 0.9, tank_treading_checks.ron), settled: ψ within 0.1° and v_tt within
/// 0.5 % (the issue "Time steps past the explicit limit").
fn implicit_check(rows: &[Row]) -> Vec<String> {
    rows.iter()
        .filter(|r| r.implicit)
        .filter_map(|r| {
            let base = rows
                .iter()
                .find(|b| !b.implicit && b.case == r.case && b.s == r.s && b.dt == FULL_DT)?;
            let (dpsi, dv) = (
                r.settled.psi - base.settled.psi,
                r.settled.vtt / base.settled.vtt - 1.0,
            );
            let pass = dpsi.abs() <= 0.1 && dv.abs() <= 0.005 && r.settled.steady;
            Some(format!(
                "Implicit coupling, case {}, s* = {}, Δt = {:e} ms ({} × the seed's), against the explicit run at {:e} ms: \
                 settled ψ differs by {dpsi:+.3}°, v_tt by {:+.2} % (tolerances ±0.1°, ±0.5 %): {}.",
                r.case,
                r.s,
                r.dt,
                (r.dt / SEED_DT).round(),
                base.dt,
                100.0 * dv,
                if pass { "pass" } else { "**FAIL**" }
            ))
        })
        .collect()
}

/// The Δt check: case II at s* = 0.7 at the full runs' Δt against the
/// seed's, over their shared times and settled (once both have ended).
fn dt_check(rows: &[Row]) -> Result<Option<String>, String> {
    let find = |dt: f64| {
        rows.iter()
            .find(|r| !r.implicit && r.case == "II" && (r.s - 0.7).abs() < 1e-9 && r.dt == dt)
    };
    let (Some(a), Some(b)) = (find(FULL_DT), find(SEED_DT)) else {
        return Ok(None);
    };
    let f = follow(a, b)?;
    Ok(Some(format!(
        "Δt check, case II, s* = 0.7, Δt = {:e} against {:e} ms: over their {} shared times (to {:.2} strain units) \
         max |Δψ| = {:.1e}°, max |Δv_tt| = {:.1e} γ̇R0/2; settled ψ differ by {:+.1e}°, v_tt by {:+.1e} % \
         (tolerances ±3°, ±10 % against the reference).",
        a.dt,
        b.dt,
        f.shared,
        f.to,
        f.psi,
        f.vtt,
        a.settled.psi - b.settled.psi,
        100.0 * (a.settled.vtt / b.settled.vtt - 1.0)
    )))
}

/// How closely one run follows another: over the outputs at the same times
/// (cell 0's rows of cells.csv, times matched to a tenth of the smaller Δt),
/// how many there are, the strain of the last, and the largest |Δψ| [deg]
/// and |Δv_tt| [γ̇R0/2].
struct Followed {
    shared: usize,
    to: f64,
    psi: f64,
    vtt: f64,
}

/// How closely run `a` follows run `b` ([`Followed`]).
fn follow(a: &Row, b: &Row) -> Result<Followed, String> {
    let cols = ["t", "angle", "tt_velocity"];
    let read = |d: &Path| read_columns(&d.join("cells.csv"), Some(("cell", "0")), &cols);
    let (xs, ys) = (read(&a.dir)?, read(&b.dir)?);
    // Δt in ms, t in s
    let tol = 0.1e-3 * a.dt.min(b.dt);
    let mut f = Followed {
        shared: 0,
        to: 0.0,
        psi: 0.0,
        vtt: 0.0,
    };
    let mut j = 0;
    for (i, x) in xs.iter().enumerate() {
        while ys.get(j).is_some_and(|y| y[0] < x[0] - tol) {
            j += 1;
        }
        let Some(y) = ys.get(j) else { break };
        if (y[0] - x[0]).abs() <= tol {
            f.shared += 1;
            // the history holds the same rows of cells.csv, as (strain, ψ)
            f.to = a.settled.history.get(i).map_or(f.to, |h| h.0);
            f.psi = f.psi.max((x[1] - y[1]).abs().to_degrees());
            f.vtt = f.vtt.max((x[2] - y[2]).abs());
        }
    }
    Ok(f)
}

/// Cases I and III against case II at the same s* and Δt: the largest
/// differences of ψ and v_tt over the outputs the two runs share (the same
/// times: every 1000 steps from step 0), and of their settled means.
///
/// The cases differ only at the window's ends, 36 µm or more from the
/// cell. Along a channel a Stokes disturbance decays like e^(−4.21 x/H)
/// (the slowest Papkovich–Fadle mode), so what an end does reaches the
/// cell and comes back weakened by e^(−2 · 4.21 · 36/7) ≈ 1e-19: the three
/// cases are one problem up to the fluid solver's tolerance, and should
/// agree to 1e-6° and 1e-6 γ̇R0/2 (the bound `tests/tank_treading.rs`
/// asserts on a coarse grid in a 40 µm window).
fn case_agreement(rows: &[Row]) -> Result<Vec<String>, String> {
    let mut lines = Vec::new();
    for r in rows.iter().filter(|r| r.case != "II") {
        let Some(base) = rows
            .iter()
            .find(|b| b.case == "II" && b.s == r.s && b.dt == r.dt && b.implicit == r.implicit)
        else {
            continue;
        };
        let f = follow(r, base)?;
        lines.push(format!(
            "Case {} against II, s* = {}, Δt = {:e} ms: over their {} shared outputs (to {:.2} strain units) \
             max |Δψ| = {:.1e}°, max |Δv_tt| = {:.1e} γ̇R0/2; settled ψ differ by {:+.1e}°, v_tt by {:+.1e} \
             (stated agreement: 1e-6° and 1e-6).",
            r.case,
            r.s,
            r.dt,
            f.shared,
            f.to,
            f.psi,
            f.vtt,
            r.settled.psi - base.settled.psi,
            r.settled.vtt - base.settled.vtt,
        ));
    }
    Ok(lines)
}

/// ψ and v_tt against s* (Fig. 3.4) for each case beside the reference, and
/// ψ(strain) of each run.
fn plot(path: &Path, rows: &[Row]) -> Result<(), String> {
    use plotters::prelude::*;
    let root = super::canvas(path, (1400, 900))?;
    let (top, bottom) = root.split_vertically(450);
    let (left, right) = top.split_horizontally(700);
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let panels: [(&_, &str, std::ops::Range<f64>, &str, usize); 2] = [
        (
            &left,
            "inclination vs swelling ratio",
            0.0..40.0,
            "ψ [deg]",
            1,
        ),
        (
            &right,
            "tank-treading velocity vs swelling ratio",
            0.3..0.8,
            "v_tt / (γ̇R0/2)",
            2,
        ),
    ];
    for (area, caption, y, label, k) in panels {
        let mut chart = super::chart(area, caption, 0.55..1.02, y, ("s*", label))?;
        let refs: Vec<(f64, f64)> = REFERENCE
            .iter()
            .map(|r| (r.0, if k == 1 { r.1 } else { r.2 }))
            .collect();
        chart
            .draw_series(LineSeries::new(refs.iter().copied(), BLACK.stroke_width(1)))
            .map_err(e)?
            .label("reference: vesicle, Ca = 10 (boundary integral)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        if k == 2 {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (0.99, RIGID_CYLINDER),
                    6,
                    BLACK,
                )))
                .map_err(e)?
                .label("rigid cylinder")
                .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK));
        }
        fig34(&mut chart, rows, k)?;
        // the implicit coupling's Δt ladder (case II, s* = 0.7): cyan
        // triangles
        let implicit: Vec<&Row> = rows
            .iter()
            .filter(|r| r.implicit && r.dt != IMPLICIT_DT)
            .collect();
        if !implicit.is_empty() {
            chart
                .draw_series(implicit.iter().map(|r| {
                    TriangleMarker::new((r.s, panel_value(r, k)), 7, CYAN.stroke_width(2))
                }))
                .map_err(e)?
                .label(format!(
                    "implicit coupling, Δt {} × the seed's",
                    ladder(&implicit)
                ))
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 5, CYAN.stroke_width(2)));
        }
        // the runs at another Δt (the seed's): crosses
        let other: Vec<&Row> = rows
            .iter()
            .filter(|r| r.dt != FULL_DT && !r.implicit)
            .collect();
        if !other.is_empty() {
            chart
                .draw_series(
                    other
                        .iter()
                        .map(|r| Cross::new((r.s, panel_value(r, k)), 7, MAGENTA.stroke_width(2))),
                )
                .map_err(e)?
                .label(format!("Δt = {:e} ms", other[0].dt))
                .legend(|(x, y)| Cross::new((x + 10, y), 5, MAGENTA.stroke_width(2)));
        }
        super::legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    }
    // one colour per s*: its runs (every case, coupling and Δt) lie on one line
    let mut by_s: Vec<(f64, Vec<&Row>)> = Vec::new();
    for r in rows {
        match by_s.iter_mut().find(|g| g.0 == r.s) {
            Some(g) => g.1.push(r),
            None => by_s.push((r.s, vec![r])),
        }
    }
    by_s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let groups: Vec<(String, Vec<&[(f64, f64)]>)> = by_s
        .iter()
        .map(|(s, runs)| {
            let mut cases: Vec<&str> = runs.iter().map(|r| r.case).collect();
            cases.sort_unstable();
            cases.dedup();
            let mut dts: Vec<f64> = runs.iter().map(|r| r.dt).collect();
            dts.sort_by(f64::total_cmp);
            dts.dedup();
            let dts: Vec<String> = dts.iter().map(|d| format!("{d:e}")).collect();
            let plural = |n: usize| if n == 1 { "" } else { "s" };
            let label = format!(
                "s* = {s}: {} run{} (case{} {}; Δt {} ms)",
                runs.len(),
                plural(runs.len()),
                plural(cases.len()),
                cases.join(", "),
                dts.join(", ")
            );
            let lines = runs.iter().map(|r| r.settled.history.as_slice()).collect();
            (label, lines)
        })
        .collect();
    super::grouped_histories(
        &bottom,
        "ψ over time, one colour per s* (its runs, every case and Δt, lie on one line)",
        0.0..40.0,
        ("strain γ̇t", "ψ [deg]"),
        &groups,
    )?;
    root.present().map_err(|e| e.to_string())
}

/// A run's settled value on panel `k` (1: ψ, 2: v_tt).
fn panel_value(r: &Row, k: usize) -> f64 {
    if k == 1 { r.settled.psi } else { r.settled.vtt }
}

/// The runs' Δt as multiples of the seed's, in increasing order: "10 and
/// 50", "10, 50 and 100".
fn ladder(runs: &[&Row]) -> String {
    let mut m: Vec<u64> = runs
        .iter()
        .map(|r| (r.dt / SEED_DT).round() as u64)
        .collect();
    m.sort_unstable();
    m.dedup();
    let m: Vec<String> = m.iter().map(u64::to_string).collect();
    match m.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        _ => m.concat(),
    }
}

/// Fig. 3.4's runs on panel `k` (1: ψ, 2: v_tt), each case in its colour:
/// the explicit ones at [`FULL_DT`] as dots (with ψ's range over the last
/// strain unit), the implicit ones at [`IMPLICIT_DT`] as triangles.
fn fig34<DB: plotters::prelude::DrawingBackend>(
    chart: &mut super::super::report::Chart<'_, DB>,
    rows: &[Row],
    k: usize,
) -> Result<(), String> {
    use plotters::prelude::*;
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    // the cases agree to far below a dot's size: drawn in turn, each smaller
    // than the last, so that coinciding dots show as rings
    let cases = [("I", RED, 7), ("II", BLUE, 5), ("III", GREEN, 3)];
    let fig34 = [
        (false, FULL_DT, ", explicit, 2 × the seed's Δt", 0),
        (true, IMPLICIT_DT, ", implicit, 200 × the seed's Δt", 3),
    ];
    for (implicit, dt, what, bigger) in fig34 {
        for (case, c, size) in cases {
            let mine: Vec<&Row> = rows
                .iter()
                .filter(|r| r.case == case && r.dt == dt && r.implicit == implicit)
                .collect();
            if mine.is_empty() {
                continue;
            }
            if k == 1 && !implicit {
                chart
                    .draw_series(mine.iter().map(|r| {
                        PathElement::new(
                            vec![(r.s, r.settled.psi_lo), (r.s, r.settled.psi_hi)],
                            c.stroke_width(2),
                        )
                    }))
                    .map_err(e)?;
            }
            let size = size + bigger;
            let label = format!(
                "cellflow case {case}, spring cell, Ca = {:.2}{what}",
                mine[0].ca
            );
            if implicit {
                chart
                    .draw_series(mine.iter().map(|r| {
                        TriangleMarker::new((r.s, panel_value(r, k)), size, c.stroke_width(2))
                    }))
                    .map_err(e)?
                    .label(label)
                    .legend(move |(x, y)| {
                        TriangleMarker::new((x + 10, y), size, c.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(
                        mine.iter()
                            .map(|r| Circle::new((r.s, panel_value(r, k)), size, c.filled())),
                    )
                    .map_err(e)?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 10, y), size, c.filled()));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A finished run's row: case `case` at s* = 0.7 in folder `dir`, with
    /// settled ψ `psi` and v_tt `vtt` and a history of `outputs` samples.
    fn row(case: &'static str, dir: &Path, psi: f64, vtt: f64, outputs: usize) -> Row {
        Row {
            case,
            s: 0.7,
            dt: FULL_DT,
            implicit: false,
            ca: 0.25,
            settled: Settled {
                strain: 1.0,
                steady: true,
                from: 0.0,
                psi,
                psi_lo: psi,
                psi_hi: psi,
                vtt,
                max_strain: 0.0,
                history: (0..outputs).map(|i| (0.5 * i as f64, psi)).collect(),
            },
            area_error: 0.0,
            min_wall_gap: 0.0,
            steps_per_second: 1.0,
            seconds: 1.0,
            dir: dir.to_path_buf(),
        }
    }

    /// `dir/cells.csv` with rows (t, cell, angle, tt_velocity).
    fn write_cells(dir: &Path, rows: &[(f64, u32, f64, f64)]) {
        std::fs::create_dir_all(dir).unwrap();
        let mut text = String::from("t,cell,angle,tt_velocity\n");
        for (t, c, a, v) in rows {
            text.push_str(&format!("{t},{c},{a},{v}\n"));
        }
        std::fs::write(dir.join("cells.csv"), text).unwrap();
    }

    /// The agreement of case III with case II is taken over the outputs at
    /// the same times (another cell's rows are left out), as the largest differences of ψ and v_tt, beside the
    /// difference of the settled means; a case without a case-II run at its
    /// s* and Δt gets no line.
    #[test]
    fn case_agreement_compares_the_shared_outputs_with_case_two() {
        let root = std::env::temp_dir().join(format!("cellflow-tt-agree-{}", std::process::id()));
        let (two, three) = (root.join("II"), root.join("III"));
        write_cells(
            &two,
            &[
                (0.0, 0, 0.0, -0.6),
                (0.0, 1, 9.0, 9.0),
                (1.0, 0, 0.1, -0.55),
                (2.0, 0, 0.2, -0.5),
                (3.0, 0, 0.3, -0.5),
            ],
        );
        write_cells(
            &three,
            &[
                (0.0, 0, 0.0, -0.6),
                (1.0, 0, 0.101, -0.55),
                (2.0, 0, 0.198, -0.5001),
                (2.5, 0, 5.0, 5.0),
            ],
        );
        let rows = [
            row("II", &two, 11.0, 0.5, 4),
            row("III", &three, 11.5, 0.49, 4),
        ];
        let lines = case_agreement(&rows).unwrap();
        std::fs::remove_dir_all(&root).unwrap();
        // three shared outputs, to t = 2 (strain 1.0 in the history); the
        // largest differences are 0.002 rad at t = 2 and 1e-4 there
        assert_eq!(
            lines,
            [format!(
                "Case III against II, s* = 0.7, Δt = 2e-5 ms: over their 3 shared outputs (to 1.00 strain units) \
                 max |Δψ| = {:.1e}°, max |Δv_tt| = 1.0e-4 γ̇R0/2; settled ψ differ by +5.0e-1°, v_tt by -1.0e-2 \
                 (stated agreement: 1e-6° and 1e-6).",
                0.002_f64.to_degrees()
            )]
        );
        // no case-II run at the other case's s*: no line, no file read
        let mut other = row("III", &root.join("gone"), 11.0, 0.5, 4);
        other.s = 0.8;
        let lone = [row("II", &root.join("gone"), 11.0, 0.5, 4), other];
        assert!(case_agreement(&lone).unwrap().is_empty());
    }

    /// The plot's legend names the ladder's Δt as the runs have them, in
    /// order and once each (the legend said "10 and 50" whatever was run).
    #[test]
    fn the_ladder_legend_names_the_runs_time_steps() {
        let dir = std::env::temp_dir();
        let at = |dt: f64| {
            let mut r = row("II", &dir, 18.88, 0.495, 3);
            r.dt = dt;
            r
        };
        let (a, b, c) = (at(5e-4), at(1e-4), at(2e-3));
        assert_eq!(ladder(&[&a, &b]), "10 and 50");
        assert_eq!(ladder(&[&c, &a, &b, &a]), "10, 50 and 200");
        assert_eq!(ladder(&[&b]), "10");
    }

    /// Runs at different Δt (the Δt check) are matched by time, to a tenth
    /// of the smaller Δt: the seed-Δt run's outputs every 1e-5 s against the
    /// full run's every 2e-5 s share every other one, whatever the round-off
    /// in the written times; the ones between are not compared.
    #[test]
    fn runs_at_different_time_steps_are_compared_at_their_shared_times() {
        let root = std::env::temp_dir().join(format!("cellflow-tt-follow-{}", std::process::id()));
        let (full, seed) = (root.join("full"), root.join("seed"));
        let full_rows: Vec<_> = (0..5)
            .map(|k| (k as f64 * 2e-5, 0, 0.1 * k as f64, -0.5))
            .collect();
        let seed_rows: Vec<_> = (0..9)
            .map(|k| {
                let t = k as f64 * 1e-5 * (1.0 + 1e-12);
                match k {
                    // shared with the full run at t = 4e-5 s: off by 0.003 rad
                    4 => (t, 0, 0.2 + 0.003, -0.5),
                    // shared at 6e-5 s: v_tt off by 2e-4
                    6 => (t, 0, 0.3, -0.5002),
                    _ if k % 2 == 0 => (t, 0, 0.1 * (k / 2) as f64, -0.5),
                    // between the full run's outputs: far off, never compared
                    _ => (t, 0, 7.0, 7.0),
                }
            })
            .collect();
        write_cells(&full, &full_rows);
        write_cells(&seed, &seed_rows);
        let mut b = row("II", &seed, 11.0, 0.5, 9);
        b.dt = SEED_DT;
        let f = follow(&row("II", &full, 11.0, 0.5, 5), &b).unwrap();
        std::fs::remove_dir_all(&root).unwrap();
        assert_eq!((f.shared, f.to), (5, 2.0));
        assert!((f.psi - 0.003_f64.to_degrees()).abs() < 1e-12, "{}", f.psi);
        assert!((f.vtt - 2e-4).abs() < 1e-12, "{}", f.vtt);
    }

    /// The implicit runs are judged against the explicit run of their case
    /// and s* at the full runs' Δt: within 0.1° and 0.5 % passes, beyond
    /// either fails; an implicit run at a case or s* with no explicit run
    /// gets no line.
    #[test]
    fn implicit_check_holds_the_implicit_runs_to_the_explicit_one() {
        let dir = std::env::temp_dir();
        let base = row("II", &dir, 18.88, 0.495, 3);
        let implicit = |dt: f64, psi: f64, vtt: f64| Row {
            dt,
            implicit: true,
            ..row("II", &dir, psi, vtt, 3)
        };
        // Fig. 3.4's implicit runs at another case or s*: no explicit run
        let other_case = Row {
            dt: 2e-3,
            implicit: true,
            ..row("III", &dir, 18.864, 0.4940, 3)
        };
        let other_s = Row {
            s: 0.8,
            ..implicit(2e-3, 22.0, 0.568)
        };
        let rows = [
            base,
            implicit(2e-3, 18.864, 0.4940),
            other_case,
            implicit(5e-4, 18.75, 0.495),
            other_s,
            implicit(1e-4, 18.88, 0.4970),
        ];
        let lines = implicit_check(&rows);
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert!(
            lines[0].contains("200 × the seed's") && lines[0].ends_with("pass."),
            "{}",
            lines[0]
        );
        assert!(
            lines[1].contains("-0.130°") && lines[1].contains("FAIL"),
            "{}",
            lines[1]
        );
        assert!(
            lines[2].contains("+0.40 %") && lines[2].ends_with("pass."),
            "{}",
            lines[2]
        );
        // without the explicit run there is nothing to judge by
        assert!(implicit_check(&rows[1..]).is_empty());
    }
}
