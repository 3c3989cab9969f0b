//! `cellflow validate CASE`: a seed case run at full resolution and compared
//! with its reference, writing a Markdown and CSV table and a PNG plot to the
//! output folder. Tables are rewritten (atomically) after every run, so an
//! interrupted validation keeps the rows it finished. Long runs are run
//! folders of their own under the output folder, checkpointed like any run:
//! running the same validation again continues them where they stopped,
//! on another machine too when they were kept in the repository
//! (`--keep`, [`kept`]).
//!
//! The run lists of the cases with run folders are the shipped sweeps of
//! scenarios/sweeps/ (`<case>.ron`, `<case>_quick.ron`), built into the
//! binary: each point is a run folder named by its axis values, run by the
//! same code as `cellflow sweep` ([`super::sweep::point`]), so `cellflow
//! sweep scenarios/sweeps/<case>.ron --jobs N` (or `--slurm`) runs a case's
//! runs side by side, and `validate` pointed at the same folder (`--out`)
//! then tabulates them. The Jeffery cases keep their lists here:
//! `jeffery_circle` runs in memory with no folders, and `jeffery_ellipse`
//! ends runs at step counts of its own (`--steps`), which leave the
//! scenario, and so the folder, that of the whole orbit.
//!
//! Cases:
//! - `jeffery_circle`: the rotation rate of a circle centred between walls in
//!   shear against confinement (seed Fig. 2.3; docs/references.md §1),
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
//!   s* = 0.6–0.9 for the seed's boundary cases I–III (seed Fig. 3.4;
//!   validation.md §4), each run stopped by `SteadyState`, with the
//!   semi-implicit coupling at 200 × the seed's Δt
//!   (scenarios/sweeps/tank_treading_implicit_fig34.ron), held to the
//!   seed's explicit coupling on case II at s* = 0.7 and 0.9
//!   (tank_treading_checks.ron, at twice the seed's Δt; s* = 0.7 also at
//!   the seed's, and 0.99 against the rigid cylinder), and case II at
//!   s* = 0.7 at 10–200 × (tank_treading_implicit.ron).
//!   `--quick`: case II at s* = 0.6–0.9 on a grid twice as coarse in a 20 µm
//!   window (tank_treading_quick.ron).
//! - `capillary`: red blood cells behind an interface advancing in a
//!   capillary (seed Figs. 3.5–3.9; docs/method.md §11 rows 7–9): 12 cells at 64 and
//!   80 points per 10 µm and with doubled repulsion, 68 cells in a 20 µm
//!   channel; hematocrit, ν_eff/ν and the advancing velocity against time.
//!   `--quick`: 12 cells at 32 and 40 points per 10 µm to 1.5 ms.

mod capillary;
mod compound;
mod jeffery;
pub mod kept;
mod poiseuille;
pub mod publish;
mod tank_treading;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

pub(super) use super::report::{
    PALETTE, Table, canvas, cell, chart, grouped_histories, histories, legend, read_columns,
    save_plot, stats,
};
use super::sweep::point::{Folder, folder_state, run_in_folder};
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
    /// `--steps N`: every run folder's run ends after N steps in all (the
    /// harness end to end in seconds; the numbers are not the validation's).
    pub steps: Option<u64>,
    /// Where the case's kept run folders are ([`kept`]): a run folder this
    /// output folder lacks is taken from there when it holds the same
    /// scenario. None: nothing is taken.
    pub kept: Option<PathBuf>,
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
            steps: None,
            kept: None,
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
    let folders = folders(case, opts, registry)?;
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

/// The case's run folders, in order, from a pass that runs nothing (it
/// tabulates the runs that have ended, as every pass does).
pub fn folders(case: &str, opts: &Options, registry: &Registry) -> Result<Vec<String>, String> {
    let peek = Options {
        peek: true,
        solver: opts.solver,
        steps: opts.steps,
        kept: opts.kept.clone(),
        ..Options::new(
            opts.out.clone(),
            opts.quick,
            opts.only.clone(),
            opts.interrupt,
        )
    };
    run(case, &peek, registry)?;
    Ok(peek.folders.into_inner())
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
    ("reference ψ (vesicle, Ca = 10)", "ref_psi"),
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

/// A table row's verdict against the tolerances its table states: `pass`,
/// `FAIL` with what missed, or a note where the row is not a comparison
/// (a run that never settled, a reference of another Ca).
#[derive(Default)]
struct Verdict {
    missed: Vec<&'static str>,
    checked: usize,
    notes: Vec<String>,
}

impl Verdict {
    /// Counts `what` as within its tolerance when `ok`.
    fn check(mut self, what: &'static str, ok: bool) -> Self {
        self.checked += 1;
        if !ok {
            self.missed.push(what);
        }
        self
    }

    /// A reason the comparison is not a plain pass or fail, shown with it.
    fn note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// The column's cell: Markdown `pass`, `**FAIL** (ψ, v_tt)`, `–`, with
    /// the notes after `;`; CSV `pass`, `fail: ψ + v_tt`, `none`.
    fn cell(&self) -> (String, String) {
        let (mut md, mut csv) = if self.checked == 0 {
            ("–".to_string(), "none".to_string())
        } else if self.missed.is_empty() {
            ("pass".into(), "pass".into())
        } else {
            (
                format!("**FAIL** ({})", self.missed.join(", ")),
                format!("fail: {}", self.missed.join(" + ")),
            )
        };
        for n in &self.notes {
            md += &format!("; {n}");
            csv += &format!("; {n}");
        }
        // a `|` would end the Markdown cell, a `,` the CSV one
        (md.replace('|', "\\|"), csv.replace(',', ";"))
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
    let file = PathBuf::from(format!("scenarios/{name}.ron"));
    let text =
        super::shipped::scenario(&file).ok_or_else(|| format!("no shipped scenario `{name}`"))?;
    crate::scenario::load_str(&file, text, sets, registry).map_err(|e| e.to_string())
}

/// The shipped sweep `name` (`scenarios/sweeps/<name>.ron`), on the
/// shipped scenarios.
fn shipped_sweep(name: &str, registry: &Registry) -> Result<super::sweep::Sweep, String> {
    let text = super::shipped::SWEEPS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| format!("no shipped sweep `{name}`"))?;
    let dir = Path::new("scenarios/sweeps");
    super::sweep::file::load_str(
        &dir.join(format!("{name}.ron")),
        text,
        name,
        dir,
        super::sweep::file::Base::Shipped(super::shipped::scenario),
        registry,
    )
    .map_err(|e| e.to_string())
}

/// A run of a case: a point of one of its shipped sweeps.
struct Planned {
    /// The shipped scenario it runs (`capillary_12`).
    scenario: String,
    /// Its run folder under the case's folder.
    folder: String,
    sets: Vec<String>,
    /// (axis, label) of each of its sweep's axes.
    labels: Vec<(String, String)>,
}

impl Planned {
    /// Its label on axis `axis`.
    fn label(&self, axis: &str) -> Option<&str> {
        self.labels
            .iter()
            .find(|(a, _)| a == axis)
            .map(|(_, l)| l.as_str())
    }

    /// The number it sets scenario field `path` to (its last `--set` of
    /// it), else `default`.
    fn number(&self, path: &str, default: f64) -> Result<f64, String> {
        let set = self
            .sets
            .iter()
            .rev()
            .find_map(|s| s.strip_prefix(path).and_then(|r| r.strip_prefix('=')));
        set.map_or(Ok(default), |t| {
            t.parse()
                .map_err(|e| format!("{}: {path}={t}: {e}", self.folder))
        })
    }
}

/// The points of the shipped sweeps `names`, in order: a case's run list.
fn planned(names: &[&str], registry: &Registry) -> Result<Vec<Planned>, String> {
    let mut v = Vec::new();
    for name in names {
        let sweep = shipped_sweep(name, registry)?;
        let scenario = sweep
            .scenario
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for p in &sweep.points {
            v.push(Planned {
                scenario: scenario.clone(),
                folder: p.folder.clone(),
                sets: p.sets.clone(),
                labels: sweep
                    .axes
                    .iter()
                    .zip(&p.labels)
                    .map(|(a, l)| (a.name.clone(), l.clone()))
                    .collect(),
            });
        }
    }
    Ok(v)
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
    // `--steps`: every run capped, the harness's check
    let steps = match (steps, opts.steps) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    if let Some(kept) = &opts.kept
        && kept::restore(kept, dir, &loaded)?
    {
        eprintln!("{name}: {} taken from {}", dir.display(), kept.display());
    }
    let state = folder_state(dir, &loaded);
    let folder = dir.file_name().map(|f| f.to_string_lossy().into_owned());
    opts.folders.borrow_mut().extend(folder.clone());
    if state == Folder::Ended {
        let (sim, _) = crate::output::checkpoint::restore(dir, registry)?;
        return Ok(Some(sim));
    }
    if opts.peek || (opts.only.is_some() && opts.only != folder) {
        return Ok(None);
    }
    if state == Folder::Resumable {
        eprintln!("{name}: continuing {}", dir.display());
    }
    // a folder of the case's that holds another scenario is the harness's
    // own to start over
    let total = steps.unwrap_or_else(|| loaded.setup.time.total_steps());
    let mut progress =
        crate::cli::progress::Progress::new(total, false, std::time::Duration::from_secs(30));
    let (sim, status) = run_in_folder(
        dir,
        loaded,
        state,
        steps,
        opts.interrupt,
        &mut progress,
        registry,
    )?;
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
    use super::Verdict;

    /// A verdict passes only when every check does, names what missed,
    /// keeps its notes, and neither format's cell can break its table.
    #[test]
    fn a_verdict_names_what_missed() {
        let pass = Verdict::default().check("ψ", true).check("v_tt", true);
        assert_eq!(pass.cell(), ("pass".into(), "pass".into()));
        let fail = Verdict::default()
            .check("|ω|max", false)
            .check("period", true)
            .check("v_tt", false)
            .note("not settled after 4.0 strain units, ψ rising");
        let (md, csv) = fail.cell();
        assert_eq!(
            md,
            "**FAIL** (\\|ω\\|max, v_tt); not settled after 4.0 strain units, ψ rising"
        );
        assert_eq!(
            csv,
            "fail: |ω|max + v_tt; not settled after 4.0 strain units; ψ rising"
        );
        let none = Verdict::default().note("no reference");
        assert_eq!(none.cell().0, "–; no reference");
    }
}
