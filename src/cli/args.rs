//! The command line's grammar (clap): the subcommands and their flags.
//! `--help` is generated from the doc comments here.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cellflow",
    version = concat!(env!("CARGO_PKG_VERSION"), " (build ", env!("CELLFLOW_BUILD"), ")"),
    about = "2D red blood cells, vesicles and rigid particles in microchannel flow"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run a scenario, writing its outputs to a folder.
    ///
    /// The run folder gets `checkpoint.bin` on the scenario's
    /// `outputs.checkpoint` schedule (default every 10 minutes of wall time)
    /// and at the end; `--resume DIR` continues from it, and the outputs come
    /// out byte for byte as an uninterrupted run's.
    ///
    /// Exit codes: 0 done, 1 the simulation failed, 2 bad input, 130 or 143 stopped by
    /// Ctrl-C or SIGTERM (after the current step, with a checkpoint: continue with --resume).
    Run {
        /// The scenario file (RON).
        #[arg(required_unless_present = "resume")]
        scenario: Option<PathBuf>,
        /// Output folder [default: out/<scenario name>/].
        #[arg(long, conflicts_with = "resume")]
        out: Option<PathBuf>,
        /// Override a scenario value by its path, in the file's units:
        /// `--set time.stop=2e-3`, `--set bodies[0].swelling_ratio=0.7`.
        #[arg(long = "set", value_name = "PATH=VALUE", conflicts_with = "resume")]
        sets: Vec<String>,
        /// Continue the run in this folder from its checkpoint (its own
        /// scenario.ron; no scenario file or --set).
        #[arg(long, value_name = "DIR", conflicts_with = "scenario")]
        resume: Option<PathBuf>,
        /// Stop after N steps in all (counting a resumed run's earlier
        /// steps), whatever the scenario's stop criterion says.
        #[arg(long)]
        steps: Option<u64>,
        /// Worker threads, 1 to 1024 [default: all cores]. Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress and no timing table.
        #[arg(long)]
        quiet: bool,
        /// Clear the output folder first when it holds an earlier run (a run
        /// into such a folder is refused without it).
        #[arg(long, conflicts_with = "resume")]
        overwrite: bool,
        /// The most memory the run may take, e.g. `8G`, `500M` [default: the
        /// machine's]. A run estimated above it is refused before it starts.
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max_memory: Option<u64>,
        /// Refuse a time step past a stability estimate (the explicit
        /// immersed-boundary coupling, the advection sub-steps) instead of
        /// warning about it.
        #[arg(long)]
        strict: bool,
    },
    /// Validate a scenario, print the resolved setup in its own units, and set it up
    /// (the systems' set-up, a Direct factorisation included) without
    /// stepping it.
    Check {
        scenario: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
        /// As for `run`: the most memory the run may take [default: the
        /// machine's].
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max_memory: Option<u64>,
        /// As for `run`: a time step past a stability estimate is an error.
        #[arg(long)]
        strict: bool,
    },
    /// List every registered system with its parameters, units and defaults.
    Systems,
    /// Run a seed case at full resolution against its reference: a Markdown
    /// and CSV table and a PNG plot in the output folder. Long runs are
    /// checkpointed run folders inside it; running the case again continues
    /// them.
    Validate(ValidateArgs),
    /// Run a sweep: a base scenario over axes of `--set` overrides, each
    /// point in a run folder of its own under the sweep's folder (format:
    /// scenarios/README.md). Running it again skips the points that have
    /// ended and continues the checkpointed ones. Ends with the table of
    /// `collect`.
    ///
    /// Exit codes: 0 every point ended, 1 a point failed (the others still
    /// ran), 2 bad input, 130 or 143 stopped by a signal (continue by
    /// running the sweep again).
    Sweep {
        /// The sweep file (RON).
        file: PathBuf,
        /// The sweep's folder [default: out/sweeps/<sweep file name>/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Points run at once, in this process, each on one thread.
        #[arg(long, default_value_t = 1, value_name = "N")]
        jobs: usize,
        /// Run point K alone (0 to points − 1, in the order of sweep.json):
        /// what a Slurm array task runs, with K = $SLURM_ARRAY_TASK_ID.
        #[arg(long, value_name = "K", conflicts_with = "slurm")]
        point: Option<usize>,
        /// Write sweep.sbatch (a job array, one task per point) and
        /// collect.sbatch (the table, after every task has succeeded) into
        /// the sweep's folder, print the command that submits them, and run
        /// nothing.
        #[arg(long)]
        slurm: bool,
        /// With --point: the point's worker threads [default: all cores].
        #[arg(long, requires = "point")]
        threads: Option<usize>,
        /// Only a line per point (no progress lines).
        #[arg(long)]
        quiet: bool,
        /// The most memory the points running at once may take together
        /// [default: the machine's].
        #[arg(long, value_name = "SIZE", value_parser = parse_size)]
        max_memory: Option<u64>,
    },
    /// Gather a sweep's points into one table, sweep.md and sweep.csv in its
    /// folder (a row per point: axis values, status, metrics, wall time),
    /// and plot a metric against an axis (sweep.png). Reads the folders
    /// only, so it runs beside a sweep that is still going.
    Collect {
        /// The sweep's folder (holding sweep.json).
        dir: PathBuf,
        /// The metric to plot [default: the sweep file's `plot`].
        #[arg(long, value_name = "METRIC")]
        plot: Option<String>,
        /// The axis to plot it against [default: the sweep file's `plot`,
        /// else the first axis].
        #[arg(long, value_name = "AXIS", requires = "plot")]
        against: Option<String>,
    },
    /// Where every run folder below the given folders stands (status, steps,
    /// simulated time against the stop time, wall time, steps/s, the age of
    /// its last write, the builds that ran it), read from its manifest.json
    /// and summary.json; safe beside running processes. A run killed without
    /// writing its end says `running, no process`.
    Status {
        /// Folders to search [default: out].
        dirs: Vec<PathBuf>,
    },
}

/// A size in bytes: a number with an optional K, M, G or T (binary units).
fn parse_size(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let (digits, scale) = match t.char_indices().last() {
        Some((k, c)) if c.is_ascii_alphabetic() => {
            let scale = match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(format!("expected a size such as 8G or 500M, got `{text}`")),
            };
            (&t[..k], scale)
        }
        _ => (t, 1),
    };
    let x: f64 = digits
        .parse()
        .map_err(|_| format!("expected a size such as 8G or 500M, got `{text}`"))?;
    if !(x > 0.0) || !(x * scale as f64).is_finite() {
        return Err(format!("expected a positive size, got `{text}`"));
    }
    Ok((x * scale as f64).min(u64::MAX as f64) as u64)
}

/// `Uzawa` or `Direct` (any case).
fn parse_solver(s: &str) -> Result<crate::fluid::Solver, String> {
    match s.to_ascii_lowercase().as_str() {
        "uzawa" => Ok(crate::fluid::Solver::Uzawa),
        "direct" => Ok(crate::fluid::Solver::Direct),
        _ => Err(format!("expected Uzawa or Direct, got `{s}`")),
    }
}

/// `cellflow validate`'s arguments.
#[derive(clap::Args)]
pub struct ValidateArgs {
    /// The case: jeffery_circle, jeffery_ellipse, compound_vesicle_shear,
    /// compound_vesicle_poiseuille, tank_treading, capillary.
    pub case: String,
    /// Output folder [default: out/validate/<case>/, <case>-quick/ with
    /// --quick, with -uzawa or -direct after it with --solver].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The coarse version (minutes instead of hours).
    #[arg(long)]
    pub quick: bool,
    /// Run only this run folder of the case (e.g. s=0.7_dt=2e-5); the others
    /// that have ended are still tabulated, before the run starts. Lets
    /// several processes share a case's runs. A name that is not one of
    /// the case's folders is an error that lists them.
    #[arg(long, value_name = "FOLDER")]
    pub only: Option<String>,
    /// Worker threads, 1 to 1024 [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// The fluid solver of every run (Uzawa or Direct, as the
    /// scenarios' `fluid.solver`) [default: the scenarios' own]; the
    /// default output folder then ends in -uzawa or -direct.
    #[arg(long, value_parser = parse_solver)]
    pub solver: Option<crate::fluid::Solver>,
    /// End every run folder's run after N steps: the harness end to end
    /// in seconds (runs, analysis, tables, plots), into its own folder
    /// [default: out/validate/<case>[-quick]-steps<N>/]; the numbers are
    /// not the validation's. (jeffery_circle runs in memory, uncapped.)
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// Once the case is done, copy its tables and plots into
    /// docs/validation/<case>/ of the repository (run from its root),
    /// with PROVENANCE.md: the builds, threads, steps and wall time of
    /// every run. The full runs only: not with --quick, --steps or --only.
    #[arg(long, conflicts_with_all = ["quick", "steps", "only"])]
    pub publish: bool,
    /// Copy the case's run folders that have a checkpoint, ended or not,
    /// into docs/validation/<case>/runs/ of the repository (run from its
    /// root; series and checkpoint gzipped, an ended run's checkpoint
    /// without its grid fields; no frames), and run nothing.
    /// `validate` on a machine that lacks a run folder takes the kept one
    /// (same scenario): an ended run is tabulated, a checkpointed one
    /// continues. Safe beside the processes running the folders.
    #[arg(long, conflicts_with_all = ["quick", "steps", "only", "solver", "publish"])]
    pub keep: bool,
}
