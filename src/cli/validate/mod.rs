//! `cellflow validate CASE`: a seed case run at full resolution and compared
//! with its reference, writing a Markdown and CSV table and a PNG plot to the
//! output folder. Tables are rewritten (atomically) after every run, so an
//! interrupted validation keeps the rows it finished. Long runs are run
//! folders of their own under the output folder, checkpointed like any run:
//! running the same validation again continues them where they stopped.
//!
//! Cases:
//! - `jeffery_circle`: the rotation rate of a circle centred between walls in
//!   shear against confinement (seed Fig. 2.3; reference/validation.md §1),
//!   for a = 0.1, 0.15, 0.2, 0.25 at h = 1/64 and 1/128, in the seed's
//!   periodic length L = 2 and in L = 4 (`--quick`: a = 0.1, 0.15 at h = 1/32
//!   and 1/64, L = 2).
//! - `jeffery_ellipse`: the ellipse 0.1 × 0.05 from θ0 = π/4 through one
//!   orbit at h = 1/128 and half an orbit at 1/192 (the second half repeats
//!   the first by symmetry; the 1/128 run is also measured over its first
//!   half): |ω|max, |ω|min, the period and θ(t) against Jeffery (seed
//!   Fig. 2.4; validation.md §2). `--quick`: h = 1/32 and 1/64, half an
//!   orbit.
//! - `compound_vesicle_shear`: the tank-treading inclination of a vesicle
//!   with a disk inside, s* = 0.84 and 0.95, φ = 0.05–0.2 (seed Fig. 2.7;
//!   validation.md §3), each run stopped by `SteadyState`. `--quick`:
//!   s* = 0.84, φ = 0.05 and 0.2 on a grid twice as coarse, 5 strain units.
//! - `compound_vesicle_poiseuille`: the migration of a compound vesicle from
//!   near the wall to the centre line, φ = 0.2, 0.3, 0.4 (seed Figs.
//!   2.8–2.10), Stokes and Navier–Stokes, to 10 ms. `--quick`: φ = 0.2 and
//!   0.3 on a grid twice as coarse, φ = 0.2 again at solver tolerance 1e-3
//!   and with Navier–Stokes.
//! - `tank_treading`: a red blood cell tank-treading in shear between walls,
//!   2R0/H = 0.8, the steady inclination and tank-treading velocity against
//!   s* = 0.6–0.9 (and 0.99 against the rigid cylinder) for the seed's
//!   boundary cases I–III (seed Fig. 3.4; validation.md §4), each run
//!   stopped by `SteadyState`, at twice the seed's Δt (case II, s* = 0.7
//!   also at the seed's: the check). `--quick`: case II at s* = 0.7 on a grid
//!   twice as coarse in a 20 µm window.
//! - `capillary`: red blood cells behind an interface advancing in a
//!   capillary (seed Figs. 3.5–3.9; SPEC §11 rows 7–9): 12 cells at 64 and
//!   80 points per 10 µm and with doubled repulsion, 68 cells in a 20 µm
//!   channel; hematocrit, ν_eff/ν and the advancing velocity against time.
//!   `--quick`: 12 cells at 32 and 40 points per 10 µm to 1.5 ms.

mod capillary;
mod compound;
mod jeffery;
mod poiseuille;
mod tank_treading;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::output::{Outputs, scenario_hash};
use crate::prelude::*;
use crate::scenario::Loaded;

pub use jeffery::fitted_extremes;

/// The cases `validate` knows.
pub const CASES: &[&str] = &[
    "jeffery_circle",
    "jeffery_ellipse",
    "compound_vesicle_shear",
    "compound_vesicle_poiseuille",
    "tank_treading",
    "capillary",
];

/// The shipped scenarios the cases start from, built into the binary.
const SCENARIOS: &[(&str, &str)] = &[
    (
        "jeffery_circle",
        include_str!("../../../scenarios/jeffery_circle.ron"),
    ),
    (
        "jeffery_ellipse",
        include_str!("../../../scenarios/jeffery_ellipse.ron"),
    ),
    (
        "compound_vesicle_shear",
        include_str!("../../../scenarios/compound_vesicle_shear.ron"),
    ),
    (
        "compound_vesicle_poiseuille",
        include_str!("../../../scenarios/compound_vesicle_poiseuille.ron"),
    ),
    (
        "tank_treading",
        include_str!("../../../scenarios/tank_treading.ron"),
    ),
    (
        "capillary_12",
        include_str!("../../../scenarios/capillary_12.ron"),
    ),
    (
        "capillary_68",
        include_str!("../../../scenarios/capillary_68.ron"),
    ),
];

/// What a validation run is asked to do.
pub struct Options {
    pub out: PathBuf,
    /// The coarse version (minutes instead of hours).
    pub quick: bool,
    /// Run only the run folder of this name (others that have ended are
    /// still read back into the table): lets several processes share a
    /// case's runs.
    pub only: Option<String>,
    /// Set (by Ctrl-C or SIGTERM) to stop the running run after its current step, with
    /// a checkpoint; the validation then ends with an error saying so.
    pub interrupt: &'static AtomicBool,
    /// Run nothing: only read back the runs that have ended (the first
    /// pass of [`check_only`]).
    peek: bool,
    /// The run folders the case went through, in order.
    folders: std::cell::RefCell<Vec<String>>,
    /// The fluid solver every run takes (`--solver`; `fluid.solver`), or
    /// the scenarios' own.
    pub solver: Option<crate::fluid::Solver>,
}

impl Options {
    /// Options that run the case (all of it, or the folder `only`).
    pub fn new(
        out: PathBuf,
        quick: bool,
        only: Option<String>,
        interrupt: &'static AtomicBool,
    ) -> Self {
        Options {
            out,
            quick,
            only,
            interrupt,
            peek: false,
            folders: Default::default(),
            solver: None,
        }
    }

    /// Writes a case's tables with `write`, after each of its rows,
    /// so that an interrupted validation leaves the rows it has. With
    /// `--only`, the run's pass writes nothing before it has reached the
    /// folder `only`: the rows up to there are only the ended runs before it
    /// in the order, and the first pass of [`check_only`] has already
    /// tabulated every ended run, those after it too.
    pub fn tabulate(&self, write: impl FnOnce() -> Result<(), String>) -> Result<(), String> {
        let reached = |only: &String| self.folders.borrow().contains(only);
        if self.peek || self.only.as_ref().is_none_or(reached) {
            write()
        } else {
            Ok(())
        }
    }

    /// Prints a validation's line (a run's result, an agreement) to stderr;
    /// the first pass of [`check_only`] says nothing, so that each line is
    /// printed once.
    pub fn say(&self, line: std::fmt::Arguments) {
        if !self.peek {
            eprintln!("{line}");
        }
    }
}

/// With `--only FOLDER`: a first pass over `case` that runs nothing, so
/// that the table and plot list every run that has ended before FOLDER's
/// run (hours, perhaps) begins, and an error naming the case's run folders
/// if FOLDER is not one of them. Without `--only`, nothing.
pub fn check_only(case: &str, opts: &Options, registry: &Registry) -> Result<(), String> {
    let Some(only) = &opts.only else {
        return Ok(());
    };
    if !CASES.contains(&case) {
        return run(case, opts, registry);
    }
    let peek = Options {
        peek: true,
        solver: opts.solver,
        ..Options::new(
            opts.out.clone(),
            opts.quick,
            opts.only.clone(),
            opts.interrupt,
        )
    };
    run(case, &peek, registry)?;
    let folders = peek.folders.into_inner();
    if folders.contains(only) {
        return Ok(());
    }
    Err(if folders.is_empty() {
        format!("--only {only}: case `{case}` has no run folders")
    } else {
        format!(
            "--only {only}: case `{case}`{} has no run folder of that name; its folders: {}",
            if opts.quick { " --quick" } else { "" },
            folders.join(", ")
        )
    })
}

/// Runs `case`, printing a line per run; the table and plot go to `opts.out`.
pub fn run(case: &str, opts: &Options, registry: &Registry) -> Result<(), String> {
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: {e}", opts.out.display()))?;
    if case == "jeffery_circle" && opts.only.is_some() {
        // its runs are minutes, in memory, with no folders to choose from
        return if opts.peek {
            Ok(())
        } else {
            Err("jeffery_circle has no run folders".into())
        };
    }
    match case {
        "jeffery_circle" => jeffery::circle(opts, registry),
        "jeffery_ellipse" => jeffery::ellipse(opts, registry),
        "compound_vesicle_shear" => compound::shear(opts, registry),
        "compound_vesicle_poiseuille" => poiseuille::poiseuille(opts, registry),
        "tank_treading" => tank_treading::tank_treading(opts, registry),
        "capillary" => capillary::capillary(opts, registry),
        _ => Err(format!(
            "unknown case `{case}`; known: {}",
            CASES.join(", ")
        )),
    }
}

/// The columns `cols` (by header name) of the rows of CSV file `path`, as
/// numbers: every row, or with `filter = Some((key, value))` those whose
/// column `key` reads `value` (e.g. the rows of cell 0).
fn read_columns(
    path: &Path,
    filter: Option<(&str, &str)>,
    cols: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let index = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column `{name}`", path.display()))
    };
    let key = filter.map(|(k, v)| index(k).map(|i| (i, v))).transpose()?;
    let idx: Vec<usize> = cols.iter().map(|c| index(c)).collect::<Result<_, _>>()?;
    let mut out = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != header.len() || key.is_some_and(|(k, v)| f[k] != v) {
            continue;
        }
        let row = idx
            .iter()
            .map(|i| {
                f[*i]
                    .parse::<f64>()
                    .map_err(|e| format!("{}: {e} in `{line}`", path.display()))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        out.push(row);
    }
    Ok(out)
}

/// A Markdown and a CSV table built together, so their columns cannot
/// drift apart: a column is (Markdown header, CSV header) and a cell
/// (Markdown text, CSV text); an empty header leaves the column out of that
/// format.
struct Table {
    md: String,
    csv: String,
    columns: Vec<(bool, bool)>,
}

/// A table cell: `md` shown in the Markdown table, `csv` written to the CSV.
fn cell(md: impl std::fmt::Display, csv: impl std::fmt::Display) -> (String, String) {
    (md.to_string(), csv.to_string())
}

impl Table {
    /// A table under the Markdown `preamble` (title and notes).
    fn new(preamble: &str, columns: &[(&str, &str)]) -> Self {
        let md_cols: Vec<&str> = columns
            .iter()
            .map(|c| c.0)
            .filter(|h| !h.is_empty())
            .collect();
        let csv_cols: Vec<&str> = columns
            .iter()
            .map(|c| c.1)
            .filter(|h| !h.is_empty())
            .collect();
        Table {
            md: format!(
                "{preamble}| {} |\n|{}\n",
                md_cols.join(" | "),
                "---|".repeat(md_cols.len())
            ),
            csv: format!("{}\n", csv_cols.join(",")),
            columns: columns
                .iter()
                .map(|c| (!c.0.is_empty(), !c.1.is_empty()))
                .collect(),
        }
    }

    fn row(&mut self, cells: &[(String, String)]) {
        let pick = |md: bool| -> Vec<&str> {
            cells
                .iter()
                .zip(&self.columns)
                .filter(|(_, c)| if md { c.0 } else { c.1 })
                .map(|(v, _)| if md { v.0.as_str() } else { v.1.as_str() })
                .collect()
        };
        let (m, c) = (pick(true).join(" | "), pick(false).join(","));
        self.md.push_str(&format!("| {m} |\n"));
        self.csv.push_str(&format!("{c}\n"));
    }

    /// `dir/name.md` and `dir/name.csv`, atomically.
    fn write(&self, dir: &Path, name: &str) -> Result<(), String> {
        for (ext, text) in [("md", &self.md), ("csv", &self.csv)] {
            let path = dir.join(format!("{name}.{ext}"));
            crate::output::write_atomic(&path, text.as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(())
    }
}

/// Draws a plot into `path` atomically ([`crate::output::replace_atomic`]):
/// `draw` renders into the file it is given. Errors name `path`.
fn save_plot(path: &Path, draw: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    crate::output::replace_atomic(path, |tmp| draw(tmp).map_err(std::io::Error::other))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The mean, smallest and largest of `values` (NaN for none).
fn stats(values: impl Iterator<Item = f64>) -> (f64, f64, f64) {
    let (sum, n, lo, hi) = values.fold(
        (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY),
        |(s, n, lo, hi), x| (s + x, n + 1, lo.min(x), hi.max(x)),
    );
    if n == 0 {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (sum / n as f64, lo, hi)
    }
}

/// How a tank-treading cell settled: the last `strain_units` of cell 0's
/// rows in cells.csv, for the shear cases.
struct Settled {
    /// Simulated time [strain units] and whether SteadyState ended the run.
    strain: f64,
    steady: bool,
    /// The tail: the rows after this time [s].
    from: f64,
    /// ψ [deg]: mean, smallest and largest over the tail.
    psi: f64,
    psi_lo: f64,
    psi_hi: f64,
    /// |v_tt| / (γ̇R0/2), mean over the tail (clockwise tank-treading is
    /// negative in cells.csv; the references give magnitudes).
    vtt: f64,
    /// Largest spring strain over the whole run.
    max_strain: f64,
    /// (strain, ψ [deg]) history.
    history: Vec<(f64, f64)>,
}

/// The columns of [`Settled::cells`].
const SETTLED_COLUMNS: [(&str, &str); 7] = [
    ("strain units", "strain_units"),
    ("", "steady"),
    ("ψ [deg] (range)", "psi_deg"),
    ("", "psi_lo"),
    ("", "psi_hi"),
    ("reference ψ", "ref_psi"),
    ("ψ − ref", ""),
];

impl Settled {
    /// From run folder `dir` of `sim`, over the last `strain_units`.
    fn of(dir: &Path, sim: &Simulation, strain_units: f64) -> Result<Self, String> {
        let gs = sim.res.params.shear_rate.unwrap_or(1.0);
        let cells = read_columns(
            &dir.join("cells.csv"),
            Some(("cell", "0")),
            &["t", "angle", "tt_velocity", "max_strain"],
        )?;
        let t_end = cells.last().map_or(0.0, |r| r[0]);
        let from = t_end - strain_units / gs;
        let tail: Vec<&Vec<f64>> = cells.iter().filter(|r| r[0] > from).collect();
        let (psi, psi_lo, psi_hi) = stats(tail.iter().map(|r| r[1].to_degrees()));
        Ok(Settled {
            strain: t_end * gs,
            from,
            steady: matches!(sim.res.counters.get("SteadyState.time"), Some(x) if x.samples > 0),
            psi,
            psi_lo,
            psi_hi,
            vtt: stats(tail.iter().map(|r| r[2])).0.abs(),
            max_strain: cells.iter().map(|r| r[3]).fold(0.0, f64::max),
            history: cells
                .iter()
                .map(|r| (r[0] * gs, r[1].to_degrees()))
                .collect(),
        })
    }

    /// The cells of [`SETTLED_COLUMNS`], against the reference ψ `ref_psi`.
    fn cells(&self, ref_psi: f64) -> Vec<(String, String)> {
        let steady = if self.steady { " (steady)" } else { "" };
        vec![
            cell(format!("{:.1}{steady}", self.strain), self.strain),
            cell("", self.steady),
            cell(
                format!("{:.2} ({:.2}–{:.2})", self.psi, self.psi_lo, self.psi_hi),
                self.psi,
            ),
            cell("", self.psi_lo),
            cell("", self.psi_hi),
            // no reference ψ (the nearly circular cell): a dash, not NaN
            if ref_psi.is_nan() {
                cell("–", ref_psi)
            } else {
                cell(format!("{ref_psi:.2}"), ref_psi)
            },
            if ref_psi.is_nan() {
                cell("–", "")
            } else {
                cell(format!("{:+.2}", self.psi - ref_psi), "")
            },
        ]
    }
}

/// The bending capillary number µ γ̇ R0³ / κ_c of the first cell of a
/// sheared run, κ_c = kb l0 / 4 the bending rigidity of the spring
/// network's continuum limit (E_b = kb/2 Σ tan²(θ/2) ≈ κ_c/2 ∮ c² ds).
fn capillary_number(sim: &Simulation) -> f64 {
    let gs = sim.res.params.shear_rate.unwrap_or(f64::NAN);
    let mut ca = f64::NAN;
    sim.for_each_cell(|id, m| {
        if id.0 == 0 {
            let kappa = m.material.bending_stiffness * m.rest_length / 4.0;
            ca = sim.res.params.viscosity * gs * m.radius.powi(3) / kappa;
        }
    });
    ca
}

/// Line colours of the plots' history panels.
const PALETTE: [plotters::style::RGBColor; 8] = [
    plotters::style::RED,
    plotters::style::BLUE,
    plotters::style::GREEN,
    plotters::style::MAGENTA,
    plotters::style::CYAN,
    plotters::style::BLACK,
    plotters::style::RGBColor(255, 128, 0),
    plotters::style::RGBColor(128, 0, 255),
];

/// A panel of time histories on `area`: one line per (label, points), from
/// t = 0 to the longest, colours from [`PALETTE`], legend lower right.
fn histories<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    y: std::ops::Range<f64>,
    axes: (&str, &str),
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    use plotters::prelude::*;
    let end = series
        .iter()
        .filter_map(|s| s.1.last().map(|p| p.0))
        .fold(1.0_f64, f64::max);
    let mut chart = chart(area, caption, 0.0..end, y, axes)?;
    for (k, (label, points)) in series.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(points.iter().copied(), c))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight)
}

/// A white PNG canvas of `size` pixels at `path`, fonts registered.
fn canvas(
    path: &Path,
    size: (u32, u32),
) -> Result<
    plotters::prelude::DrawingArea<plotters::prelude::BitMapBackend<'_>, plotters::coord::Shift>,
    String,
> {
    use plotters::prelude::*;
    crate::output::png::register_font();
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    Ok(root)
}

/// The plots' chart: caption, margins, axes `x` × `y` with their labels, grid.
fn chart<'a, DB: plotters::prelude::DrawingBackend + 'a>(
    area: &'a plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
) -> Result<
    plotters::prelude::ChartContext<
        'a,
        DB,
        plotters::prelude::Cartesian2d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    String,
> {
    use plotters::prelude::*;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// The legend box of `chart` at `position`.
fn legend<'a, DB: plotters::prelude::DrawingBackend + 'a>(
    chart: &mut plotters::prelude::ChartContext<
        'a,
        DB,
        plotters::prelude::Cartesian2d<
            plotters::coord::types::RangedCoordf64,
            plotters::coord::types::RangedCoordf64,
        >,
    >,
    position: plotters::prelude::SeriesLabelPosition,
) -> Result<(), String> {
    use plotters::prelude::*;
    chart
        .configure_series_labels()
        .background_style(WHITE)
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}

/// The shipped scenario `name` with overrides `sets`.
fn scenario_text(
    opts: &Options,
    name: &str,
    sets: &[String],
    registry: &Registry,
) -> Result<Loaded, String> {
    let mut sets = sets.to_vec();
    if let Some(solver) = opts.solver {
        sets.push(format!("fluid.solver={solver:?}"));
    }
    let sets = &sets[..];
    let text = SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| format!("no shipped scenario `{name}`"))?;
    let file = PathBuf::from(format!("scenarios/{name}.ron"));
    crate::scenario::load_str(&file, text, sets, registry).map_err(|e| e.to_string())
}

/// Runs the shipped scenario `name` with `sets` to its stop in run folder
/// `dir`, continuing from the folder's checkpoint when it holds the same
/// scenario (a validation stopped earlier), and returns the final state. A
/// run that already ended there is read back from its checkpoint, not run.
/// With `opts.only` naming another folder, a run that has not ended is
/// skipped (`None`).
fn run_folder(
    opts: &Options,
    dir: &Path,
    name: &str,
    sets: &[String],
    registry: &Registry,
) -> Result<Option<Simulation>, String> {
    run_folder_to(opts, dir, name, sets, None, registry)
}

/// [`run_folder`], ending after `steps` steps in all when given (before the
/// scenario's stop), as `cellflow run --steps` does; the scenario, and so
/// the folder, is the same as without the limit.
fn run_folder_to(
    opts: &Options,
    dir: &Path,
    name: &str,
    sets: &[String],
    steps: Option<u64>,
    registry: &Registry,
) -> Result<Option<Simulation>, String> {
    let loaded = scenario_text(opts, name, sets, registry)?;
    let want = scenario_hash(&loaded.setup);
    let threads = rayon::current_num_threads();
    let same = std::fs::read(dir.join("scenario.ron"))
        .is_ok_and(|t| format!("{:016x}", crate::output::fnv1a64(&t)) == want);
    let resumable = same && dir.join(crate::output::checkpoint::FILE).exists();
    // a run that already ended there (done, or stopped by SteadyState) is
    // only read back, not continued
    let ended = resumable
        && std::fs::read(dir.join("summary.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .is_some_and(|v| v["status"] == "done" || v["status"].get("stopped").is_some());
    let folder = dir.file_name().map(|f| f.to_string_lossy().into_owned());
    opts.folders.borrow_mut().extend(folder.clone());
    if ended {
        let (sim, _) = crate::output::checkpoint::restore(dir, registry)?;
        return Ok(Some(sim));
    }
    if opts.peek || (opts.only.is_some() && opts.only != folder) {
        return Ok(None);
    }
    let (mut sim, mut outputs) = if resumable {
        let (sim, o) = crate::output::checkpoint::resume(dir, threads, registry)?;
        eprintln!(
            "{name}: continuing {} at step {}",
            dir.display(),
            sim.res.clock.step
        );
        (sim, o)
    } else {
        let sim = Simulation::new(loaded).map_err(|e| e.to_string())?;
        // a folder of the case's that cannot be continued (another scenario,
        // no checkpoint) is the harness's own to start over
        let o = Outputs::create(dir, &sim, threads, crate::output::Existing::Overwrite)
            .map_err(|e| e.to_string())?;
        (sim, o)
    };
    let total = steps.unwrap_or_else(|| sim.setup.time.total_steps());
    let mut progress =
        crate::cli::progress::Progress::new(total, false, std::time::Duration::from_secs(30));
    let status = sim
        .run(total, Some(&mut outputs), opts.interrupt, &mut progress)
        .map_err(|e| e.to_string())?;
    if status == crate::sim::Status::Interrupted {
        return Err(format!(
            "interrupted at step {} of {}; run the validation again to continue",
            sim.res.clock.step,
            dir.display()
        ));
    }
    Ok(Some(sim))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column with one empty header appears in the other format only.
    #[test]
    fn table_keeps_markdown_and_csv_columns_apart() {
        let mut t = Table::new("# t\n\n", &[("a", "a"), ("", "b_raw"), ("c", "")]);
        t.row(&[cell("1.0", 1.0), cell("", 2.5), cell("+3 %", "")]);
        assert_eq!(t.md, "# t\n\n| a | c |\n|---|---|\n| 1.0 | +3 % |\n");
        assert_eq!(t.csv, "a,b_raw\n1,2.5\n");
    }
}
