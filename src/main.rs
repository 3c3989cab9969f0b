//! The `cellflow` command line: run, check and list.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::{Parser, Subcommand};

use cellflow::error::ScenarioError;
use cellflow::output::Outputs;
use cellflow::output::progress::Progress;
use cellflow::prelude::*;
use cellflow::scenario::{self, Body, FluidModel, Loaded};
use cellflow::sim::Status;

/// Exit codes.
const EXIT_FAILED: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;
const EXIT_INTERRUPTED: u8 = 130;

#[derive(Parser)]
#[command(
    name = "cellflow",
    version = concat!(env!("CARGO_PKG_VERSION"), " (build ", env!("CELLFLOW_BUILD"), ")"),
    about = "2D red blood cells, vesicles and rigid particles in microchannel flow"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario, writing its outputs to a folder.
    ///
    /// The run folder gets `checkpoint.bin` on the scenario's
    /// `outputs.checkpoint` schedule (default every 10 minutes of wall time)
    /// and at the end; `--resume DIR` continues from it, and the outputs come
    /// out byte for byte as an uninterrupted run's.
    ///
    /// Exit codes: 0 done, 1 the simulation failed, 2 bad input, 130 interrupted (Ctrl-C).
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
        /// Worker threads [default: all cores]. Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress and no timing table.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scenario and print the resolved setup in SI.
    Check {
        scenario: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        sets: Vec<String>,
    },
    /// List every registered system with its parameters, units and defaults.
    Systems,
    /// Run a seed case at full resolution against its reference: a Markdown
    /// and CSV table and a PNG plot in the output folder. Long runs are
    /// checkpointed run folders inside it; running the case again continues
    /// them.
    Validate {
        /// The case: jeffery_circle, jeffery_ellipse, compound_vesicle_shear,
        /// compound_vesicle_poiseuille, tank_treading, capillary.
        case: String,
        /// Output folder [default: out/validate/<case>/, or <case>-quick/ with --quick].
        #[arg(long)]
        out: Option<PathBuf>,
        /// The coarse version (minutes instead of hours).
        #[arg(long)]
        quick: bool,
        /// Run only this run folder of the case (e.g. II_s0.70); the others
        /// that have ended are still tabulated, before the run starts. Lets
        /// several processes share a case's runs. A name that is not one of
        /// the case's folders is an error that lists them.
        #[arg(long, value_name = "FOLDER")]
        only: Option<String>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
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

static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// First Ctrl-C: stop after the current step with every output intact (and
/// a checkpoint). A second one, a second or more after the first, exits at
/// once; one sooner is the same interrupt delivered twice (`timeout -s INT`
/// signals the process and then its process group), not a second request.
fn handle_ctrl_c() {
    static FIRST: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    let _ = ctrlc::set_handler(|| {
        INTERRUPT.store(true, Ordering::SeqCst);
        let first = *FIRST.get_or_init(std::time::Instant::now);
        if first.elapsed() >= Duration::from_secs(1) {
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        }
    });
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let registry = Registry::builtin();
    match cli.command {
        Command::Systems => {
            print_systems(&registry);
            ExitCode::SUCCESS
        }
        Command::Status { dirs } => status(dirs),
        Command::Check { scenario, sets } => match scenario::load(&scenario, &sets, &registry) {
            Ok(loaded) => {
                print_setup(&loaded);
                ExitCode::SUCCESS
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
        } => {
            let from = match (scenario, resume) {
                (_, Some(dir)) => Start::Checkpoint(dir),
                (Some(file), None) => Start::Scenario { file, out, sets },
                (None, None) => unreachable!("clap requires a scenario without --resume"),
            };
            run(from, steps, threads, quiet, &registry)
        }
        Command::Validate {
            case,
            out,
            quick,
            only,
            threads,
        } => {
            if let Some(n) = threads {
                let _ = rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global();
            }
            let out = out.unwrap_or_else(|| {
                PathBuf::from("out/validate").join(if quick {
                    format!("{case}-quick")
                } else {
                    case.clone()
                })
            });
            let opts = cellflow::validate::Options::new(out, quick, only, &INTERRUPT);
            if let Err(e) = cellflow::validate::check_only(&case, &opts, &registry) {
                eprintln!("error: validate {case}: {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            handle_ctrl_c();
            match cellflow::validate::run(&case, &opts, &registry) {
                Ok(()) => {
                    eprintln!("tables and plot in {}", opts.out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: validate {case}: {e}");
                    ExitCode::from(if INTERRUPT.load(Ordering::SeqCst) {
                        EXIT_INTERRUPTED
                    } else if cellflow::validate::CASES.contains(&case.as_str()) {
                        EXIT_FAILED
                    } else {
                        EXIT_BAD_INPUT
                    })
                }
            }
        }
    }
}

fn bad_input(e: &ScenarioError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(EXIT_BAD_INPUT)
}

/// Where a run starts.
enum Start {
    /// A scenario file with overrides, into a new (or overwritten) folder.
    Scenario {
        file: PathBuf,
        out: Option<PathBuf>,
        sets: Vec<String>,
    },
    /// A run folder's checkpoint.
    Checkpoint(PathBuf),
}

fn run(
    from: Start,
    steps: Option<u64>,
    threads: Option<usize>,
    quiet: bool,
    registry: &Registry,
) -> ExitCode {
    if let Some(n) = threads
        && (n == 0
            || rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .is_err())
    {
        eprintln!("error: --threads {n}: expected a thread count of at least 1");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let threads = rayon::current_num_threads();
    let (mut sim, mut outputs, dir) = match from {
        Start::Scenario { file, out, sets } => {
            let loaded = match scenario::load(&file, &sets, registry) {
                Ok(l) => l,
                Err(e) => return bad_input(&e),
            };
            let dir = out.unwrap_or_else(|| Path::new("out").join(&loaded.setup.name));
            let sim = match Simulation::new(loaded) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: {}: {e}", file.display());
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
            };
            match Outputs::create(&dir, &sim, threads) {
                Ok(o) => (sim, o, dir),
                Err(e) => return bad_input(&e),
            }
        }
        Start::Checkpoint(dir) => match cellflow::checkpoint::resume(&dir, threads, registry) {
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
        },
    };
    let total = steps.unwrap_or_else(|| sim.setup.time.total_steps());
    handle_ctrl_c();
    let mut progress = Progress::new(total, quiet, Duration::from_secs(10));
    let result = sim.run(total, Some(&mut outputs), &INTERRUPT, &mut progress);
    if !quiet {
        print_timing(&sim);
        eprintln!("outputs in {}", dir.display());
    }
    match result {
        Ok(Status::Done) => ExitCode::SUCCESS,
        Ok(Status::Interrupted) => {
            eprintln!(
                "interrupted at step {}; outputs are complete up to it; continue with: cellflow run --resume {}",
                sim.res.clock.step,
                dir.display()
            );
            ExitCode::from(EXIT_INTERRUPTED)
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

fn status(dirs: Vec<PathBuf>) -> ExitCode {
    use cellflow::output::status;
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

fn print_timing(sim: &Simulation) {
    let rows = sim.pipeline.timings();
    let total: f64 = rows.iter().map(|r| r.timing.seconds).sum();
    let steps = sim.res.clock.step;
    eprintln!(
        "\n{steps} steps in {:.3} s ({:.1} steps/s)",
        sim.wall_seconds,
        steps as f64 / sim.wall_seconds.max(1e-12)
    );
    eprintln!(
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
        eprintln!(
            "{:<24} {:>10} {:>12.4} {:>7.1}% {:>14}",
            r.system,
            t.calls,
            t.seconds,
            100.0 * t.seconds / total.max(1e-300),
            rate
        );
    }
}

fn print_systems(registry: &Registry) {
    for r in registry.iter() {
        println!("{}  [stage {}]", r.name, r.stage);
        println!("    {}", r.doc);
        println!("    defaults (SI): {}", r.defaults());
        for p in r.params {
            println!("    - {} [{}]: {}", p.name, p.dim.si_unit(), p.doc);
        }
    }
}

fn print_setup(loaded: &Loaded) {
    let s = &loaded.setup;
    let d = &s.domain;
    println!("scenario   {} ({})", s.name, s.file.display());
    if !s.description.is_empty() {
        println!("           {}", s.description);
    }
    for o in &s.overrides {
        println!("override   {o}");
    }
    println!(
        "domain     {:e} x {:e} m, origin ({:e}, {:e}) m, periodic x: {}, y: {}",
        d.size.x, d.size.y, d.origin.x, d.origin.y, d.periodic[0], d.periodic[1]
    );
    let n = d.nodes();
    println!(
        "grid       h = {:e} m, {} x {} cells, {} x {} velocity nodes",
        d.h, d.cells[0], d.cells[1], n[0], n[1]
    );
    println!("fluid      {}", describe_fluid(&s.fluid, &s.domain));
    if let Some(w) = &s.window {
        let what = match w {
            cellflow::components::Follow::Cell(id) => format!("the centroid of cell {}", id.0),
            cellflow::components::Follow::Interface { speed, start } => {
                format!("an interface at x = {start:e} m + {speed:e} m/s t")
            }
        };
        println!(
            "window     moves right with {what}, 2h = {:e} m at a time (AdvanceDomain)",
            2.0 * d.h
        );
    }
    let t = &s.time;
    println!(
        "time       dt = {:e} s, stop = {}, max_steps = {}, {} steps",
        t.dt,
        t.stop.map_or("-".into(), |x| format!("{x:e} s")),
        t.max_steps.map_or("-".into(), |x| x.to_string()),
        t.total_steps()
    );
    for (name, limit) in &s.stability {
        println!(
            "stability  {name}: dt <= {limit:e} s (dt is {:.3} of it)",
            t.dt / limit
        );
    }
    println!("bodies     {}", s.bodies.len());
    for (i, b) in s.bodies.iter().enumerate() {
        match b {
            Body::Cell(c) => println!(
                "  [{i}] cell   material {}, R0 = {:e} m, N = {}, s* = {}, centre ({:e}, {:e}) m; rest shape: {} iterations, area error {:.2e}, perimeter error {:.2e}",
                c.material_name,
                c.radius,
                c.nodes,
                c.swelling_ratio,
                c.centre.x,
                c.centre.y,
                c.rest_shape.iterations,
                c.rest_shape.area_error,
                c.rest_shape.perimeter_error
            ),
            Body::Particle(p) => println!(
                "  [{i}] particle {:?}, centre ({:e}, {:e}) m, density {} kg/m^3",
                p.shape, p.centre.x, p.centre.y, p.density
            ),
        }
    }
    let o = &s.outputs;
    println!(
        "outputs    csv: {:?}, vtk: {:?}, png: {:?}",
        o.csv, o.vtk, o.png
    );
    println!("pipeline   (run order)");
    print!("{}", loaded.pipeline);
}

/// One line per fluid model for `check`, in SI.
fn describe_fluid(f: &FluidModel, d: &cellflow::resources::Domain) -> String {
    use cellflow::fluid::{Flow, XBoundary};
    let bc = |b: &cellflow::fluid::Boundary, undisturbed: bool| {
        let x = match b.x {
            XBoundary::Periodic => "periodic",
            XBoundary::Dirichlet => "Dirichlet at both ends",
            XBoundary::DoNothingLeft => "do-nothing left end, Dirichlet right end",
        };
        let flow = match b.flow {
            Flow::Rest => "rest".to_string(),
            Flow::Shear { rate } => format!(
                "shear {rate:e} 1/s (walls at -/+ {:e} m/s)",
                0.5 * rate * d.size.y
            ),
            Flow::Poiseuille { centre_speed } => {
                format!("Poiseuille, centre-line {centre_speed:e} m/s")
            }
            Flow::Uniform { speed } => format!("uniform {speed:e} m/s (walls sliding)"),
            Flow::Interface { speed } => {
                format!("an interface advancing at {speed:e} m/s on the right end, walls at rest")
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
                "\n           body force ({:e}, {:e}) N/m^3",
                b.body_force.x, b.body_force.y
            );
        }
        s += &format!(
            "\n           pressure on {} x {} coarse nodes (P1-iso-P2 / P1)",
            d.cells[0] / 2 + usize::from(!d.periodic[0]),
            d.cells[1] / 2 + usize::from(!d.periodic[1])
        );
        s
    };
    match f {
        FluidModel::FreeDraining { drag } => {
            format!("FreeDraining, drag {drag:e} Pa*s (no fluid solve)")
        }
        FluidModel::Stokes {
            viscosity,
            boundary,
            undisturbed,
        } => {
            format!(
                "Stokes, mu = {viscosity:e} Pa*s{}",
                bc(boundary, *undisturbed)
            )
        }
        FluidModel::NavierStokes {
            density,
            viscosity,
            boundary,
            undisturbed,
        } => format!(
            "NavierStokes, rho = {density:e} kg/m^3, mu = {viscosity:e} Pa*s{}",
            bc(boundary, *undisturbed)
        ),
    }
}
