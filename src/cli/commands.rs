//! What each subcommand does, and how it ends: the exit codes, a stop by signal.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use clap::Parser;

use super::args::{Cli, Command, ValidateArgs};
use super::print::{bytes, print_setup, print_systems, print_timing, rest_shape_short};
use super::progress::Progress;
use super::signals;
use crate::error::ScenarioError;
use crate::output::{Existing, Outputs};
use crate::prelude::*;
use crate::scenario::{self, Setup};
use crate::sim::Status;

const EXIT_FAILED: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;

/// The `cellflow` command line with the built-in systems.
pub fn main() -> ExitCode {
    main_with(Registry::builtin())
}

/// The whole `cellflow` command line (run, check, systems, validate,
/// status, `--set`, `--resume`) with the systems of `registry`: a user's
/// own `main` registers their systems on [`Registry::builtin`] and calls
/// this, so scenarios can name them.
pub fn main_with(registry: Registry) -> ExitCode {
    main_from(std::env::args_os(), registry)
}

/// The command line of [`main_with`] on the arguments `args` (the first
/// being the program's name), for a test or a program that builds its
/// own: `main_from(["cellflow", "run", "s.ron"], registry)`. A bad
/// argument prints clap's message and returns exit 2 (`--help` and
/// `--version` print and return 0); nothing exits the process.
pub fn main_from<I, T>(args: I, registry: Registry) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { EXIT_BAD_INPUT } else { 0 });
        }
    };
    if matches!(
        cli.command,
        Command::Systems | Command::Check { .. } | Command::Status { .. } | Command::Collect { .. }
    ) {
        signals::quiet_broken_pipe();
    }
    match cli.command {
        Command::Systems => {
            print_systems(&registry);
            ExitCode::SUCCESS
        }
        Command::Status { dirs } => status(dirs),
        Command::Sweep {
            file,
            out,
            jobs,
            point,
            slurm,
            threads,
            quiet,
            max_memory,
        } => {
            let sweep = match super::sweep::file::load(&file, &registry) {
                Ok(s) => s,
                Err(e) => return bad_input(&e),
            };
            let dir = super::sweep::folder(&sweep, out);
            let how = SweepRun {
                file: &file,
                dir: &dir,
                quiet,
                max_memory,
            };
            match (slurm, point) {
                (true, _) => sweep_slurm(&sweep, &how),
                (false, Some(k)) => sweep_point(&sweep, &how, k, threads, &registry),
                (false, None) => sweep_local(&sweep, &how, jobs, &registry),
            }
        }
        Command::Collect { dir, plot, against } => collect(&dir, plot, against),
        Command::Check {
            scenario,
            sets,
            max_memory,
            strict,
        } => match scenario::load(&scenario, &sets, &registry) {
            Ok(loaded) => {
                print_setup(&loaded, &registry);
                let (limit, of) = memory_limit(max_memory);
                println!(
                    "memory     about {} ({} {of})",
                    bytes(loaded.memory_estimate()),
                    bytes(limit)
                );
                match memory_fits(&loaded, &scenario, max_memory)
                    .and_then(|()| step_fits(&loaded, &scenario, strict))
                    .and_then(|()| set_up(loaded, &scenario))
                {
                    Ok(()) => ExitCode::SUCCESS,
                    Err(code) => code,
                }
            }
            Err(e) => bad_input(&e),
        },
        Command::Run {
            scenario,
            out,
            sets,
            resume,
            steps,
            threads,
            quiet,
            overwrite,
            max_memory,
            strict,
        } => {
            let from = match (scenario, resume) {
                (_, Some(dir)) => Start::Checkpoint { dir, max_memory },
                (Some(file), None) => Start::Scenario {
                    file,
                    out,
                    sets,
                    overwrite,
                    max_memory,
                    strict,
                },
                (None, None) => unreachable!("clap requires a scenario without --resume"),
            };
            run(from, steps, threads, quiet, &registry)
        }
        Command::Validate(args) => validate(args, &registry),
    }
}

/// `cellflow validate`: the case's runs, tables and plots, and with
/// `--publish` their copy into docs/validation/.
fn validate(args: ValidateArgs, registry: &Registry) -> ExitCode {
    let ValidateArgs {
        case,
        out,
        quick,
        only,
        threads,
        solver,
        steps,
        publish,
        keep,
    } = args;
    if let Err(code) = set_threads(threads) {
        return code;
    }
    let out = out.unwrap_or_else(|| {
        let quick = if quick { "-quick" } else { "" };
        let solver = solver.map_or(String::new(), |s| format!("-{s:?}").to_lowercase());
        let capped = steps.map_or(String::new(), |n| format!("-steps{n}"));
        PathBuf::from("out/validate").join(format!("{case}{quick}{solver}{capped}"))
    });
    let mut opts = super::validate::Options::new(out, quick, only, &signals::INTERRUPT);
    opts.solver = solver;
    opts.steps = steps;
    let root = Path::new(".");
    // the kept run folders belong to the case's own full runs
    if !quick && steps.is_none() && solver.is_none() {
        opts.kept = Some(super::validate::kept::kept_dir(root, &case));
    }
    if keep {
        return keep_runs(&case, &opts, root, registry);
    }
    if let Err(e) = super::validate::check_only(&case, &opts, registry).and_then(|()| {
        if publish {
            super::validate::publish::check_root(root)
        } else {
            Ok(())
        }
    }) {
        eprintln!("error: validate {case}: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    signals::install();
    match super::validate::run(&case, &opts, registry) {
        Ok(()) => {
            eprintln!("tables and plot in {}", opts.out.display());
            if !publish {
                return ExitCode::SUCCESS;
            }
            match super::validate::publish::publish(&case, &opts, root) {
                Ok(files) => {
                    for f in files {
                        println!("published {}", f.display());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: validate {case} --publish: {e}");
                    ExitCode::from(EXIT_FAILED)
                }
            }
        }
        Err(e) => {
            eprintln!("error: validate {case}: {e}");
            ExitCode::from(if signals::INTERRUPT.load(Ordering::SeqCst) {
                signals::exit_code()
            } else if super::validate::CASES.contains(&case.as_str()) {
                EXIT_FAILED
            } else {
                EXIT_BAD_INPUT
            })
        }
    }
}

/// `validate CASE --keep`: the case's checkpointed run folders copied into
/// the repository ([`super::validate::kept`]).
fn keep_runs(
    case: &str,
    opts: &super::validate::Options,
    root: &Path,
    registry: &Registry,
) -> ExitCode {
    use super::validate::{folders, kept, publish};
    let listed = publish::check_root(root).and_then(|()| folders(case, opts, registry));
    let folders = match listed {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: validate {case} --keep: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let to = kept::kept_dir(root, case);
    match kept::keep(&opts.out, &folders, &to) {
        Ok(done) if done.is_empty() => {
            eprintln!(
                "error: validate {case} --keep: no run folder in {} has a checkpoint yet",
                opts.out.display()
            );
            ExitCode::from(EXIT_FAILED)
        }
        Ok(done) => {
            for k in done {
                println!(
                    "kept {}: step {}, {}, {:.1} MB",
                    to.join(&k.folder).display(),
                    k.step,
                    if k.ended { "ended" } else { "to continue" },
                    k.bytes as f64 / 1e6
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: validate {case} --keep: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

fn bad_input(e: &ScenarioError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(EXIT_BAD_INPUT)
}

/// The most worker threads `--threads` takes: far above any core count a
/// 2D case can use, and below the count at which starting the pool stalls
/// the machine (100 000 hung with nothing printed).
const MAX_THREADS: usize = 1024;

/// Starts the worker pool with `threads` (rayon's default when `None`),
/// the main thread among them ([`crate::sim::start_workers`]); a count
/// outside 1..=MAX_THREADS is bad input.
fn set_threads(threads: Option<usize>) -> Result<(), ExitCode> {
    let Some(n) = threads else {
        // rayon's count, on this thread too; a pool already started (a
        // second `main_from` in one process) is kept
        let _ = crate::sim::start_workers(0);
        return Ok(());
    };
    let built = (1..=MAX_THREADS).contains(&n) && crate::sim::start_workers(n).is_ok();
    if built {
        Ok(())
    } else {
        eprintln!("error: --threads {n}: expected a thread count from 1 to {MAX_THREADS}");
        Err(ExitCode::from(EXIT_BAD_INPUT))
    }
}

/// The memory a run may take: `--max-memory`, else the machine's
/// (`MemTotal` of /proc/meminfo), with which of the two it is.
fn memory_limit(max_memory: Option<u64>) -> (u64, &'static str) {
    if let Some(m) = max_memory {
        return (m, "--max-memory");
    }
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
    });
    match total {
        Some(kb) => (kb.saturating_mul(1024), "the machine's memory"),
        None => (u64::MAX, "no limit known"),
    }
}

/// Sets the scenario up as `run` would (every system's `setup`: the fluid
/// solver's factorisation among them) without stepping it, and prints how
/// long that took and what the factorisations hold; a set-up error is the
/// same error (exit 2) that `run` gives.
fn set_up(loaded: crate::sim::Loaded, file: &Path) -> Result<(), ExitCode> {
    let t0 = std::time::Instant::now();
    let sim = Simulation::new(loaded).map_err(|e| {
        eprintln!("error: {}: {e}", file.display());
        ExitCode::from(EXIT_BAD_INPUT)
    })?;
    println!(
        "set-up     {:.1} ms (every system's set-up, the fluid solver's factorisation included)",
        t0.elapsed().as_secs_f64() * 1e3
    );
    for (name, c) in &sim.res.counters.0 {
        if let Some(system) = name.strip_suffix(".factor_bytes") {
            println!(
                "solver     {system}: Direct, factorisation {}",
                bytes(c.last as u64)
            );
        }
    }
    Ok(())
}

/// Refuses (exit 2) a scenario whose estimated memory is above the limit,
/// before anything is allocated.
fn memory_fits(
    loaded: &crate::sim::Loaded,
    file: &Path,
    max_memory: Option<u64>,
) -> Result<(), ExitCode> {
    let (setup, need) = (&loaded.setup, loaded.memory_estimate());
    let (limit, of) = memory_limit(max_memory);
    if need <= limit {
        return Ok(());
    }
    let n = setup.domain.nodes();
    let systems = loaded.pipeline.memory_estimate(setup);
    let factor = if systems > 0 {
        format!(
            ", {} of it a solver's factorisation (solver: Uzawa needs none)",
            bytes(systems)
        )
    } else {
        String::new()
    };
    eprintln!(
        "error: {}: the run needs about {} (a grid of {} x {} nodes, {} bodies{factor}), above {} ({of}); use a coarser h, a smaller domain or fewer nodes",
        file.display(),
        bytes(need),
        n[0],
        n[1],
        setup.bodies.len(),
        bytes(limit)
    );
    Err(ExitCode::from(EXIT_BAD_INPUT))
}

/// Warns (on stderr) about a time step past a stability estimate of the
/// fluid models, or refuses it (exit 2) when `strict`. (The free-draining
/// limit is exact and enforced when the scenario loads.)
fn step_fits(loaded: &crate::sim::Loaded, file: &Path, strict: bool) -> Result<(), ExitCode> {
    let setup = &loaded.setup;
    let dt = setup.time.dt;
    let lifted = loaded.pipeline.lifted_limits();
    let mut refused = false;
    for name in [scenario::IB_ESTIMATE, scenario::CFL_ESTIMATE] {
        let Some(&limit) = setup.stability.get(name) else {
            continue;
        };
        if lifted.iter().any(|(l, _)| *l == name) {
            continue;
        }
        if dt > limit {
            let what = if strict { "error" } else { "warning" };
            eprintln!(
                "{what}: {}: time.dt = {dt:.3e} s is {:.1} times the {name} {limit:.3e} s; the run may blow up{}",
                file.display(),
                dt / limit,
                if strict { "" } else { " (--strict refuses it)" }
            );
            refused |= strict;
        }
    }
    if refused {
        Err(ExitCode::from(EXIT_BAD_INPUT))
    } else {
        Ok(())
    }
}

/// Says, on stderr, which cells' rest shapes stopped short of their tolerance.
fn warn_rest_shapes(setup: &Setup) {
    for (i, b) in setup.bodies.iter().enumerate() {
        if let scenario::Body::Cell(c) = b
            && !c.rest_shape.converged()
        {
            eprintln!("bodies[{i}]: {}", rest_shape_short(&c.rest_shape));
        }
    }
}

/// Where a run starts.
enum Start {
    /// A scenario file with overrides, into a new folder (or one cleared
    /// of its earlier run when `overwrite`).
    Scenario {
        file: PathBuf,
        out: Option<PathBuf>,
        sets: Vec<String>,
        overwrite: bool,
        max_memory: Option<u64>,
        strict: bool,
    },
    /// A run folder's checkpoint.
    Checkpoint {
        dir: PathBuf,
        max_memory: Option<u64>,
    },
}

fn run(
    from: Start,
    steps: Option<u64>,
    threads: Option<usize>,
    quiet: bool,
    registry: &Registry,
) -> ExitCode {
    if let Err(code) = set_threads(threads) {
        return code;
    }
    let threads = rayon::current_num_threads();
    let (mut sim, mut outputs, dir) = match from {
        Start::Scenario {
            file,
            out,
            sets,
            overwrite,
            max_memory,
            strict,
        } => {
            let loaded = match scenario::load(&file, &sets, registry) {
                Ok(l) => l,
                Err(e) => return bad_input(&e),
            };
            if let Err(code) = memory_fits(&loaded, &file, max_memory)
                .and_then(|()| step_fits(&loaded, &file, strict))
            {
                return code;
            }
            if !quiet {
                warn_rest_shapes(&loaded.setup);
            }
            let dir = out.unwrap_or_else(|| Path::new("out").join(&loaded.setup.name));
            let sim = match Simulation::new(loaded) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {}: {e}", file.display());
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            let existing = if overwrite {
                Existing::Overwrite
            } else {
                Existing::Refuse
            };
            match Outputs::create(&dir, &sim, threads, existing) {
                Ok(o) => (sim, o, dir),
                Err(e) => return bad_input(&e),
            }
        }
        Start::Checkpoint { dir, max_memory } => {
            // the folder's scenario, sized before the restore allocates it
            // (a scenario.ron that does not load is the restore's to report)
            let file = dir.join("scenario.ron");
            if let Ok(loaded) = scenario::load(&file, &[], registry)
                && let Err(code) = memory_fits(&loaded, &file, max_memory)
            {
                return code;
            }
            match crate::output::checkpoint::resume(&dir, threads, registry) {
                Ok((sim, o)) => {
                    if !quiet {
                        eprintln!("resuming {} at step {}", dir.display(), sim.res.clock.step);
                    }
                    (sim, o, dir)
                }
                Err(m) => {
                    eprintln!("error: --resume {}: {m}", dir.display());
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            }
        }
    };
    let total = steps.unwrap_or_else(|| sim.setup.time.total_steps());
    signals::install();
    let mut progress = Progress::new(total, quiet, Duration::from_secs(10));
    let result = sim.run(
        total,
        Some(&mut outputs),
        &signals::INTERRUPT,
        &mut progress,
    );
    if !quiet {
        print_timing(&sim);
        println!("outputs in {}", dir.display());
    }
    match result {
        Ok(Status::Done) => ExitCode::SUCCESS,
        Ok(Status::Interrupted) => {
            eprintln!(
                "interrupted at step {}; outputs are complete up to it; continue with: cellflow run --resume {}",
                sim.res.clock.step,
                dir.display()
            );
            ExitCode::from(signals::exit_code())
        }
        Ok(Status::Stopped(reason)) => {
            if !quiet {
                eprintln!("stopped at step {}: {reason}", sim.res.clock.step);
            }
            ExitCode::SUCCESS
        }
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: simulation failed: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

/// Where and how a sweep runs.
struct SweepRun<'a> {
    file: &'a Path,
    dir: &'a Path,
    quiet: bool,
    max_memory: Option<u64>,
}

/// `sweep --slurm`: the job scripts, and the command that submits them.
fn sweep_slurm(sweep: &super::sweep::Sweep, how: &SweepRun) -> ExitCode {
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("cellflow"));
    let written = super::sweep::write_expanded(sweep, how.dir)
        .and_then(|()| super::sweep::slurm::write(sweep, how.file, how.dir, &exe));
    match written {
        Ok(command) => {
            eprintln!(
                "{} points: sweep.sbatch and collect.sbatch in {}; submit both with:",
                sweep.points.len(),
                how.dir.display()
            );
            println!("{command}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// `sweep --point K`: point K alone, on `threads` threads.
fn sweep_point(
    sweep: &super::sweep::Sweep,
    how: &SweepRun,
    k: usize,
    threads: Option<usize>,
    registry: &Registry,
) -> ExitCode {
    use super::sweep::Outcome;
    let Some(p) = sweep.points.get(k) else {
        eprintln!(
            "error: {}: --point {k}: the sweep has {} points, 0 to {}",
            how.file.display(),
            sweep.points.len(),
            sweep.points.len() - 1
        );
        return ExitCode::from(EXIT_BAD_INPUT);
    };
    if let Err(code) = set_threads(threads).and_then(|()| sweep_memory_fits(sweep, how, 1)) {
        return code;
    }
    if !how.dir.join(super::sweep::SWEEP_JSON).exists()
        && let Err(e) = super::sweep::write_expanded(sweep, how.dir)
    {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_FAILED);
    }
    signals::install();
    let mut progress = Progress::new(0, how.quiet, Duration::from_secs(10));
    let what = format!("point {k} ({})", super::sweep::describe(sweep, p));
    match super::sweep::run_point(
        sweep,
        how.dir,
        p,
        &signals::INTERRUPT,
        &mut progress,
        registry,
    ) {
        Outcome::Before => {
            eprintln!("{what}: ended before, not run again");
            ExitCode::SUCCESS
        }
        Outcome::Ended(_) => ExitCode::SUCCESS,
        Outcome::Interrupted => {
            eprintln!("{what}: interrupted; run it again to continue");
            ExitCode::from(signals::exit_code())
        }
        Outcome::Failed(e) => {
            eprintln!("error: {what}: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

/// Refuses (exit 2) a sweep whose `jobs` largest points, running at once,
/// are estimated above the memory limit.
fn sweep_memory_fits(
    sweep: &super::sweep::Sweep,
    how: &SweepRun,
    jobs: usize,
) -> Result<(), ExitCode> {
    let mut needs: Vec<u64> = sweep.points.iter().map(|p| p.memory).collect();
    needs.sort_unstable_by(|a, b| b.cmp(a));
    let together: u64 = needs.iter().take(jobs).sum();
    let (limit, of) = memory_limit(how.max_memory);
    if together <= limit {
        return Ok(());
    }
    eprintln!(
        "error: {}: {jobs} points at once need about {}, above {} ({of}); use fewer --jobs",
        how.file.display(),
        bytes(together),
        bytes(limit)
    );
    Err(ExitCode::from(EXIT_BAD_INPUT))
}

/// `sweep --jobs N`: every point, N at a time here, then the table.
fn sweep_local(
    sweep: &super::sweep::Sweep,
    how: &SweepRun,
    jobs: usize,
    registry: &Registry,
) -> ExitCode {
    use super::sweep::Outcome;
    if !(1..=MAX_THREADS).contains(&jobs) {
        eprintln!("error: --jobs {jobs}: expected from 1 to {MAX_THREADS}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if let Err(code) = sweep_memory_fits(sweep, how, jobs) {
        return code;
    }
    if let Err(e) = super::sweep::write_expanded(sweep, how.dir) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if !how.quiet {
        eprintln!(
            "sweep {}: {} points in {}, {jobs} at a time, one thread each",
            sweep.name,
            sweep.points.len(),
            how.dir.display()
        );
    }
    signals::install();
    let tally = super::sweep::run_local(
        sweep,
        how.dir,
        jobs,
        how.quiet,
        Duration::from_secs(10),
        &signals::INTERRUPT,
        registry,
    );
    if let Err(e) = super::sweep::collect::collect(sweep, how.dir, None) {
        eprintln!("error: collecting {}: {e}", how.dir.display());
        return ExitCode::from(EXIT_FAILED);
    }
    let failed = tally.count(|o| matches!(o, Outcome::Failed(_)));
    eprintln!(
        "sweep {}: {} ended ({} before), {failed} failed, {} not run; table in {}",
        sweep.name,
        tally.count(|o| matches!(o, Outcome::Ended(_) | Outcome::Before)),
        tally.count(|o| *o == Outcome::Before),
        sweep.points.len() - tally.0.len() + tally.count(|o| *o == Outcome::Interrupted),
        how.dir.join("sweep.md").display()
    );
    if signals::INTERRUPT.load(Ordering::SeqCst) {
        eprintln!("interrupted; run the sweep again to continue");
        ExitCode::from(signals::exit_code())
    } else if failed > 0 {
        ExitCode::from(EXIT_FAILED)
    } else {
        ExitCode::SUCCESS
    }
}

/// `collect DIR`: the table (printed, and written with the plot).
fn collect(dir: &Path, plot: Option<String>, against: Option<String>) -> ExitCode {
    use super::sweep::file::PlotSpec;
    let sweep = match super::sweep::read_expanded(dir) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let spec = plot.map(|y| PlotSpec {
        y,
        x: against
            .or_else(|| sweep.plot.as_ref().map(|p| p.x.clone()))
            .unwrap_or_else(|| sweep.axes[0].name.clone()),
    });
    if let Some(p) = &spec
        && let Err((field, e)) = super::sweep::file::check_plot(&sweep.axes, &sweep.metrics, p)
    {
        let flag = if field == "x" { "--against" } else { "--plot" };
        eprintln!("error: {flag}: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    match super::sweep::collect::collect(&sweep, dir, spec.as_ref()) {
        Ok(rows) => {
            print!("{}", super::sweep::collect::table(&sweep, &rows).md);
            eprintln!("tables and plot in {}", dir.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}

fn status(dirs: Vec<PathBuf>) -> ExitCode {
    use crate::output::status;
    let dirs = if dirs.is_empty() {
        vec![PathBuf::from("out")]
    } else {
        dirs
    };
    let mut code = ExitCode::SUCCESS;
    for d in &dirs {
        if !d.is_dir() {
            eprintln!("error: {}: no such folder", d.display());
            code = ExitCode::from(EXIT_BAD_INPUT);
        }
    }
    let now = std::time::SystemTime::now();
    let mut rows = Vec::new();
    for dir in status::find_runs(&dirs) {
        match status::read(&dir, now) {
            Ok(r) => rows.push(r),
            Err(e) => {
                eprintln!("error: {}: {e}", dir.display());
                code = ExitCode::from(EXIT_BAD_INPUT);
            }
        }
    }
    if rows.is_empty() {
        eprintln!("no run folders (a folder holding manifest.json) below the given folders");
    } else {
        let base = if dirs.len() == 1 {
            dirs[0].as_path()
        } else {
            Path::new("")
        };
        print!("{}", status::table(&rows, base));
    }
    code
}
