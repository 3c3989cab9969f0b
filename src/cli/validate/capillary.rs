//! Red blood cells behind an advancing interface in a capillary (seed
//! §3.3.2–§3.3.3, Figs. 3.5, 3.6, 3.8, 3.9): the slug that forms behind the
//! meniscus, the hematocrit in the strips behind it, the effective viscosity
//! and the advancing velocity that follow.
//!
//! The runs, each a checkpointed run folder `run=<name>/` (continued when
//! the validation is run again; `--only FOLDER` runs one), are the points of
//! the shipped sweeps scenarios/sweeps/capillary.ron and capillary_68.ron
//! (`--quick`: capillary_quick.ron):
//!
//! - `n12_h64`: `scenarios/capillary_12.ron` as shipped, 64 points per
//!   10 µm, to 6.25 ms;
//! - `n12_tol1e-6`: the same at the fluid solve's tolerance 1e-6 (the
//!   default is 1e-8), a third of the cost: the check for
//!   `capillary_68.ron` and the next two, which run at 1e-6;
//! - `n12_kr2`: as `n12_tol1e-6` with the cell–cell and cell–wall
//!   repulsion kr doubled (Fig. 3.9);
//! - `n12_h80`: as `n12_tol1e-6` at 80 points per 10 µm, to 4 ms (the seed
//!   compares the two grids over the first 4 ms);
//! - `n12_implicit_10x`, `n12_implicit_100x`: as shipped with the
//!   semi-implicit coupling (`NavierStokesStep(solver: Direct, coupling:
//!   Implicit)`, docs/method.md B.2) at 10 and 100 times the seed's Δt,
//!   compared with `n12_h64`; `n12_implicit_100x_gmres1e-4` and `…1e-3`:
//!   the 100 × run with GMRES stopped at 1e-4 and 1e-3 instead of 1e-6,
//!   compared with it (what the coupling's tolerance costs in accuracy
//!   against its Δt);
//! - `n68`: `scenarios/capillary_68.ron`, 68 cells in a 20 µm capillary,
//!   to 10 ms (Fig. 3.6); `n68_implicit_100x`: the same with the
//!   semi-implicit coupling at 100 times the seed's Δt, compared with it;
//!   `n68_implicit_100x_gmres1e-4`: that with GMRES stopped at 1e-4,
//!   compared with it.
//!
//! The table (`capillary.md`/`.csv`) gives per run the final hematocrit in
//! the 4, 6 and 8 µm strips, ν_eff/ν and K/K₀ (the advancing velocity's
//! slow-down against a cell-free fluid, from `Hematocrit`), how many cells
//! are in the slug (centroid within 8 µm of the interface) at the start and
//! at the end, the tracked (red) cell's distance from the centre line at
//! the start and the end, the largest spring strain, the overlap counters,
//! the wall time, steps/s and the three costliest systems; then the
//! centroid differences of each run from the one it differs from by one
//! thing (tolerance, kr, grid) over their common sample times (cells
//! matched by id). Plots: `capillary.png`
//! (Fig. 3.8: ν_eff/ν and u against time for the three strips, for each
//! run) and the frames in each run's `png/`. `--quick`: the 12-cell case
//! at 32 and 40 points per 10 µm (and doubled kr at 32), Δt = 4e-5 ms, to
//! 1.5 ms, no frames.

use std::collections::BTreeMap;
use std::path::Path;

use super::{Options, Table, cell, read_columns, run_folder};
use crate::prelude::*;

/// Each run (a level of the `run` axis of the shipped sweeps
/// scenarios/sweeps/capillary.ron, capillary_68.ron and capillary_quick.ron)
/// and the run it differs from by one thing, compared in
/// `capillary_differences.md`: `n12_tol1e-6` runs the 12 cells at fluid
/// tolerance 1e-6 instead of the default 1e-8, as `capillary_68.ron` does,
/// and shows at full resolution that this changes the cells' positions by
/// far less than the grid does (3 times fewer Uzawa iterations); the runs
/// that change kr or the grid use it and are compared with it.
const RUNS: [(&str, Option<&str>); 14] = [
    ("n12_h64", None),
    ("n12_tol1e-6", Some("n12_h64")),
    ("n12_implicit_10x", Some("n12_h64")),
    ("n12_implicit_100x", Some("n12_h64")),
    ("n12_implicit_100x_gmres1e-4", Some("n12_implicit_100x")),
    ("n12_implicit_100x_gmres1e-3", Some("n12_implicit_100x")),
    ("n12_kr2", Some("n12_tol1e-6")),
    ("n12_h80", Some("n12_tol1e-6")),
    ("n68", None),
    ("n68_implicit_100x", Some("n68")),
    ("n68_implicit_100x_gmres1e-4", Some("n68_implicit_100x")),
    ("n12_h32", None),
    ("n12_h32_kr2", Some("n12_h32")),
    ("n12_h40", Some("n12_h32")),
];

/// A run of the validation: its name and comparison ([`RUNS`]), shipped
/// scenario, folder and overrides.
struct Spec {
    name: &'static str,
    against: Option<&'static str>,
    scenario: String,
    folder: String,
    sets: Vec<String>,
}

fn specs(quick: bool, registry: &Registry) -> Result<Vec<Spec>, String> {
    let names: &[&str] = if quick {
        &["capillary_quick"]
    } else {
        &["capillary", "capillary_68"]
    };
    super::planned(names, registry)?
        .into_iter()
        .map(|p| {
            let label = p.label("run").unwrap_or("");
            let &(name, against) = RUNS
                .iter()
                .find(|r| r.0 == label)
                .ok_or_else(|| format!("capillary: run `{label}` is not one of the case's"))?;
            Ok(Spec {
                name,
                against,
                scenario: p.scenario,
                folder: p.folder,
                sets: p.sets,
            })
        })
        .collect()
}

/// The strip widths of the shipped scenarios' `Hematocrit` [µm].
const WIDTHS: [u32; 3] = [4, 6, 8];

/// The column of quantity `q` (0 φ, 1 ν_eff/ν, 2 K/K₀, 3 u) of strip `w`
/// in [`Row::series`].
fn column(w: usize, q: usize) -> usize {
    3 + 4 * w + q
}

impl Row {
    /// (t [ms], quantity `q` of strip `w` in `scale` units) over the run,
    /// the non-finite values (u at t = 0) left out.
    fn history(&self, w: usize, q: usize, scale: f64) -> Vec<(f64, f64)> {
        self.series
            .iter()
            .filter(|r| r[column(w, q)].is_finite())
            .map(|r| (r[0] * 1e3, r[column(w, q)] * scale))
            .collect()
    }

    /// The last sample at or before time `t` [s].
    fn at(&self, t: f64) -> Option<&Vec<f64>> {
        self.series.iter().rev().find(|r| r[0] <= t * (1.0 + 1e-9))
    }
}

/// A cell is in the slug when its centroid is within this of the interface [m].
const SLUG: f64 = 8e-6;

struct Row {
    name: &'static str,
    against: Option<&'static str>,
    cells: usize,
    points_per_10um: f64,
    kr: f64,
    t_end: f64,
    steps: u64,
    /// Per strip width: final φ, ν_eff/ν, K/K₀.
    last: Vec<[f64; 3]>,
    /// Cells in the slug at the first and the last sample.
    slug: (usize, usize),
    /// The tracked cell's |y − H/2| at the first and the last sample [m].
    tracked: Option<(usize, f64, f64)>,
    max_strain: f64,
    /// Worst counts over all checks: nodes in other cells, beyond walls, beyond the window's ends; checks.
    overlap: [f64; 3],
    checks: u64,
    min_wall_gap: f64,
    /// The largest repulsion energy of any step [J/m] (0: no two bodies ever within d0).
    repulsion: f64,
    seconds: f64,
    /// The three costliest systems: (name, share of the step time).
    costliest: Vec<(String, f64)>,
    /// interface.csv: per sample t [s], step, x_interface, then per strip width
    /// φ, ν_eff/ν, K/K₀, u [m/s].
    series: Vec<Vec<f64>>,
    /// (t [ns], cell) → centroid [m], from cells.csv.
    centroids: BTreeMap<(u64, u64), DVec2>,
}

pub fn capillary(opts: &Options, registry: &Registry) -> Result<(), String> {
    let mut rows: Vec<Row> = Vec::new();
    for spec in specs(opts.quick, registry)? {
        let dir = opts.out.join(&spec.folder);
        let Some(sim) = run_folder(opts, &dir, &spec.scenario, &spec.sets, registry)? else {
            continue;
        };
        let row = analyse(spec.name, spec.against, &dir, &sim)?;
        let l8 = row.last.last().copied().unwrap_or([f64::NAN; 3]);
        opts.say(format_args!(
            "capillary {}: {:.2} ms, phi_8um {:.3}, nu_eff/nu {:.2}, K/K0 {:.3}, slug {} -> {} cells, max strain {:.2e}, overlaps {:?} in {} checks, {:.0} steps/s",
            row.name,
            row.t_end * 1e3,
            l8[0],
            l8[1],
            l8[2],
            row.slug.0,
            row.slug.1,
            row.max_strain,
            row.overlap,
            row.checks,
            row.steps as f64 / row.seconds.max(1e-9),
        ));
        rows.push(row);
        opts.tabulate(|| write_tables(&opts.out, &rows))?;
    }
    if rows.is_empty() {
        return Ok(());
    }
    super::save_plot(&opts.out.join("capillary.png"), |path| plot(path, &rows))
}

fn analyse(
    name: &'static str,
    against: Option<&'static str>,
    dir: &Path,
    sim: &Simulation,
) -> Result<Row, String> {
    let domain = &sim.res.domain;
    let mid = domain.origin.y + 0.5 * domain.size.y;
    let mut names: Vec<String> = vec!["t".into(), "step".into(), "x_interface".into()];
    for w in WIDTHS {
        for q in ["phi", "nu_ratio", "k_ratio", "u"] {
            names.push(format!("{q}_{w}um"));
        }
    }
    let cols: Vec<&str> = names.iter().map(String::as_str).collect();
    let series = read_columns(&dir.join("interface.csv"), None, &cols)?;
    let first = series.first().ok_or("interface.csv has no rows")?;
    let final_row = series.last().unwrap_or(first);
    let cells = read_columns(
        &dir.join("cells.csv"),
        None,
        &["step", "t", "cell", "cx", "cy", "max_strain"],
    )?;
    // samples keyed by time in whole nanoseconds, so that runs at
    // different Δt (the implicit coupling's) meet at their common times
    let ns = |t: f64| (t * 1e9).round() as u64;
    let centroids: BTreeMap<(u64, u64), DVec2> = cells
        .iter()
        .map(|r| ((ns(r[1]), r[2] as u64), DVec2::new(r[3], r[4])))
        .collect();
    // the interface at each sample time
    let interface: BTreeMap<u64, f64> = series.iter().map(|r| (ns(r[0]), r[2])).collect();
    let steps: Vec<u64> = {
        let mut s: Vec<u64> = cells.iter().map(|r| ns(r[1])).collect();
        s.dedup();
        s
    };
    let in_slug = |step: u64| -> usize {
        let Some(x1) = interface.get(&step) else {
            return 0;
        };
        centroids
            .range((step, 0)..=(step, u64::MAX))
            .filter(|(_, c)| x1 - c.x < SLUG)
            .count()
    };
    let (s0, s1) = (
        steps.first().copied().unwrap_or(0),
        steps.last().copied().unwrap_or(0),
    );
    let tracked = sim
        .setup
        .outputs
        .png
        .as_ref()
        .and_then(|p| p.highlight)
        .and_then(|k| {
            let k = k as u64;
            let y = |s: u64| centroids.get(&(s, k)).map(|c| (c.y - mid).abs());
            Some((k as usize, y(s0)?, y(s1)?))
        });
    let c = &sim.res.counters;
    let worst = |k: &str| {
        c.get(&format!("OverlapCheck.{k}"))
            .map_or(f64::NAN, |x| x.max)
    };
    let summary: serde_json::Value = std::fs::read(dir.join("summary.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    let timing: Vec<(String, f64)> = summary["timing"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|s| {
                    (
                        s["system"].as_str().unwrap_or("?").to_string(),
                        s["seconds"].as_f64().unwrap_or(0.0),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let total: f64 = timing.iter().map(|t| t.1).sum();
    let mut costliest = timing;
    costliest.sort_by(|a, b| b.1.total_cmp(&a.1));
    costliest.truncate(3);
    costliest.iter_mut().for_each(|t| t.1 /= total.max(1e-300));
    // the repulsion strength as the pipeline resolved it (SI)
    let kr = sim
        .pipeline
        .schedule()
        .iter()
        .find(|s| s.1 == "MorseRepulsion")
        .and_then(|s| {
            let rest = s.2.split("strength:").nth(1)?;
            rest.split([',', ')']).next()?.parse::<f64>().ok()
        })
        .unwrap_or(f64::NAN);
    Ok(Row {
        name,
        against,
        cells: cells.iter().filter(|r| r[0] as u64 == s0).count(),
        points_per_10um: 1e-5 / domain.h,
        kr,
        t_end: sim.res.clock.time,
        steps: sim.res.clock.step,
        last: (0..WIDTHS.len())
            .map(|w| [0, 1, 2].map(|q| final_row[column(w, q)]))
            .collect(),
        slug: (in_slug(s0), in_slug(s1)),
        tracked,
        max_strain: cells.iter().map(|r| r[5]).fold(0.0, f64::max),
        overlap: [
            worst("nodes_in_cells"),
            worst("nodes_beyond_walls"),
            worst("nodes_beyond_ends"),
        ],
        checks: c
            .get("OverlapCheck.nodes_in_cells")
            .map_or(0, |x| x.samples),
        min_wall_gap: c
            .get("OverlapCheck.min_wall_gap")
            .map_or(f64::NAN, |x| x.last),
        repulsion: c.get("energy.repulsion").map_or(f64::NAN, |x| x.max),
        seconds: sim.wall_seconds,
        costliest,
        series,
        centroids,
    })
}

/// Centroid distances between runs `a` and `b` over the (time, cell)
/// samples both have [m]: the mean, the largest, how many samples, and the
/// mean over the cells at the last step both have (differences grow once
/// the cells pack, so the mean over the run understates the end).
fn centroid_difference(a: &Row, b: &Row) -> (f64, f64, usize, f64) {
    let (mut sum, mut worst, mut n) = (0.0, 0.0_f64, 0usize);
    let mut last = (0u64, 0.0, 0usize);
    for (key, p) in &a.centroids {
        if let Some(q) = b.centroids.get(key) {
            let d = p.distance(*q);
            sum += d;
            worst = worst.max(d);
            n += 1;
            // keys are ordered by time: a later time starts a new last sample
            if key.0 != last.0 {
                last = (key.0, 0.0, 0);
            }
            last.1 += d;
            last.2 += 1;
        }
    }
    let mean = |s: f64, n: usize| if n > 0 { s / n as f64 } else { f64::NAN };
    (mean(sum, n), worst, n, mean(last.1, last.2))
}

/// The capillary table (a row per run), then the differences table.
fn write_tables(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut columns: Vec<(String, String)> = [
        ("run", "run"),
        ("cells", "cells"),
        ("points / 10 µm", "points_per_10um"),
        ("kr", "kr"),
        ("t [ms]", "t_end"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    for w in WIDTHS {
        columns.push((format!("φ {w} µm"), format!("phi_{w}um")));
    }
    columns.extend(
        [
            ("ν_eff/ν (8 µm)", "nu_ratio_8um"),
            ("K/K₀ (8 µm)", "k_ratio_8um"),
            ("slug cells start → end", ""),
            ("", "slug_start"),
            ("", "slug_end"),
            ("red cell off centre [µm] start → end", ""),
            ("", "tracked_start_m"),
            ("", "tracked_end_m"),
            ("max spring strain", "max_strain"),
            ("overlapping nodes (cells, walls, ends)", ""),
            ("", "nodes_in_cells"),
            ("", "nodes_beyond_walls"),
            ("", "nodes_beyond_ends"),
            ("checks", "checks"),
            ("verdict", "verdict"),
            ("min wall gap [µm]", "min_wall_gap_m"),
            ("max repulsion energy [J/m]", "repulsion_energy"),
            ("steps", "steps"),
            ("steps/s", "steps_per_second"),
            ("wall s", "seconds"),
            ("costliest systems", ""),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string())),
    );
    let headers: Vec<(&str, &str)> = columns
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let mut t = Table::new(
        "# capillary: red blood cells behind an interface advancing at U = 8/3 cm/s (Navier–Stokes, s* = 0.481)\n\n\
         φ: hematocrit in the strip of that width behind the interface at the end; ν_eff/ν = 1/(1 − φ/φm)², K/K₀ =\n\
         1 − φ/φm (φm = 0.6): the advancing velocity against a cell-free fluid (the seed: about one quarter). Slug: cells\n\
         whose centroid is within 8 µm of the interface. Red cell: the frames' tracked cell, its distance from the centre\n\
         line. Overlap: the worst count over all checks (0: none ever). Repulsion energy 0: no node ever came within d0 of\n\
         another body, so kr could not matter. The verdict checks the seed's claims (§3.3.2): a slug forms (more cells\n\
         in it at the end than at the start), the tracked cell moves toward the centre line, the max spring strain stays\n\
         below 0.5 %, and no node overlaps a cell, a wall or an end. The seed's K/K₀ of about ¼ is not checked: it\n\
         depends on φm, which the seed does not give.\n\n",
        &headers,
    );
    for r in rows {
        let mut cells = vec![
            cell(r.name, r.name),
            cell(r.cells, r.cells),
            cell(format!("{:.0}", r.points_per_10um), r.points_per_10um),
            cell(format!("{:.0e}", r.kr), r.kr),
            cell(format!("{:.2}", r.t_end * 1e3), r.t_end),
        ];
        cells.extend(r.last.iter().map(|l| cell(format!("{:.3}", l[0]), l[0])));
        let l8 = r.last.last().copied().unwrap_or([f64::NAN; 3]);
        let (ta, tb) = r.tracked.map_or((f64::NAN, f64::NAN), |t| (t.1, t.2));
        cells.extend([
            cell(format!("{:.2}", l8[1]), l8[1]),
            cell(format!("{:.3}", l8[2]), l8[2]),
            cell(format!("{} → {}", r.slug.0, r.slug.1), ""),
            cell("", r.slug.0),
            cell("", r.slug.1),
            cell(
                r.tracked.map_or("–".into(), |(k, a, b)| {
                    format!("cell {k}: {:.2} → {:.2}", a * 1e6, b * 1e6)
                }),
                "",
            ),
            cell("", ta),
            cell("", tb),
            cell(format!("{:.2e}", r.max_strain), r.max_strain),
            cell(
                format!("{}, {}, {}", r.overlap[0], r.overlap[1], r.overlap[2]),
                "",
            ),
            cell("", r.overlap[0]),
            cell("", r.overlap[1]),
            cell("", r.overlap[2]),
            cell(r.checks, r.checks),
            {
                let v = super::Verdict::default()
                    .check("slug", r.slug.1 > r.slug.0)
                    .check("max strain", r.max_strain < 5e-3)
                    .check("overlap", r.overlap.iter().all(|n| *n == 0.0));
                match r.tracked {
                    Some((_, a, b)) => v.check("migration", b < a),
                    None => v,
                }
            }
            .cell(),
            cell(format!("{:.3}", r.min_wall_gap * 1e6), r.min_wall_gap),
            cell(format!("{:.2e}", r.repulsion), r.repulsion),
            cell(r.steps, r.steps),
            cell(
                format!("{:.1}", r.steps as f64 / r.seconds.max(1e-9)),
                r.steps as f64 / r.seconds.max(1e-9),
            ),
            cell(format!("{:.0}", r.seconds), r.seconds),
            cell(
                r.costliest
                    .iter()
                    .map(|(n, s)| format!("{n} {:.1} %", 100.0 * s))
                    .collect::<Vec<_>>()
                    .join(", "),
                "",
            ),
        ]);
        t.row(&cells);
    }
    t.write(dir, "capillary")?;
    write_differences(dir, rows)
}

/// Each run against the run it differs from by one thing: centroid
/// differences over their shared samples, and φ and K/K₀ at the end.
fn write_differences(dir: &Path, rows: &[Row]) -> Result<(), String> {
    let mut d = Table::new(
        "# capillary: centroid differences between runs that differ by one thing\n\n\
         Over the sample times (every 0.01 ms) both runs have, cells matched by id: the fluid tolerance (1e-6 against\n\
         1e-8), the implicit coupling at 10 and 100 times the seed's Δt, its GMRES tolerance (1e-4 and 1e-3\n\
         against 1e-6), kr doubled (the seed's Fig. 3.9), 80 against 64 points per 10 µm (the seed compares them\n\
         over the first 4 ms).\n\n",
        &[
            ("run", "run"),
            ("against", "against"),
            ("samples", "samples"),
            ("until [ms]", "until_s"),
            ("mean difference [µm]", "mean_m"),
            ("largest [µm]", "max_m"),
            ("mean at the end [µm]", "mean_end_m"),
            ("Δφ 8 µm at the end", "dphi_8um"),
            ("ΔK/K₀ 8 µm at the end", "dk_ratio_8um"),
        ],
    );
    for r in rows {
        let Some(b) = rows.iter().find(|b| Some(b.name) == r.against) else {
            continue;
        };
        let (mean, worst, n, mean_end) = centroid_difference(r, b);
        let until = r.t_end.min(b.t_end);
        // both runs' 8 µm strip at the end of the shorter one
        let w8 = WIDTHS.len() - 1;
        let at = |row: &Row, q: usize| row.at(until).map_or(f64::NAN, |s| s[column(w8, q)]);
        let dphi = at(r, 0) - at(b, 0);
        let dk = at(r, 2) - at(b, 2);
        d.row(&[
            cell(r.name, r.name),
            cell(b.name, b.name),
            cell(n, n),
            cell(format!("{:.2}", until * 1e3), until),
            cell(format!("{:.3e}", mean * 1e6), mean),
            cell(format!("{:.3e}", worst * 1e6), worst),
            cell(format!("{:.3e}", mean_end * 1e6), mean_end),
            cell(format!("{dphi:+.4}"), dphi),
            cell(format!("{dk:+.4}"), dk),
        ]);
    }
    d.write(dir, "capillary_differences")
}

/// Fig. 3.8: ν_eff/ν (left) and the advancing velocity u (right) against
/// time for the three strips, one row of panels per run.
fn plot(path: &Path, rows: &[Row]) -> Result<(), String> {
    let root = super::canvas(path, (1400, 380 * rows.len() as u32))?;
    for (r, area) in rows.iter().zip(root.split_evenly((rows.len(), 1))) {
        let (left, right) = area.split_horizontally(700);
        let label = |q: usize, scale: f64| -> Vec<(String, Vec<(f64, f64)>)> {
            WIDTHS
                .iter()
                .enumerate()
                .map(|(k, w)| (format!("{w} µm"), r.history(k, q, scale)))
                .collect()
        };
        let nu = label(1, 1.0);
        let top = nu
            .iter()
            .flat_map(|s| s.1.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold(1.0_f64, f64::max);
        // ν_eff/ν = 1/(1 − φ/φm)² spikes as a strip nears φm: the axis
        // stops at 100, and the caption says where a curve goes above it
        let caption = if 1.1 * top > 100.0 {
            format!("{}: ν_eff/ν (axis cut at 100, peak {top:.0})", r.name)
        } else {
            format!("{}: effective viscosity", r.name)
        };
        super::histories(
            &left,
            &caption,
            0.0..(1.1 * top).min(100.0),
            ("t [ms]", "ν_eff / ν"),
            &nu,
        )?;
        let u = label(3, 1e2);
        // u = K/√t is unbounded at t → 0: scale to its value after 0.1 ms
        let top = u
            .iter()
            .flat_map(|s| s.1.iter().filter(|p| p.0 >= 0.1).map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold(0.0_f64, f64::max);
        super::histories(
            &right,
            &format!("{}: u = K/√t (the axis for t ≥ 0.1 ms)", r.name),
            0.0..(1.1 * top).max(1e-6),
            ("t [ms]", "u [cm/s]"),
            &u,
        )?;
    }
    root.present().map_err(|e| e.to_string())
}
