//! Same scenario, same bytes, for any thread count: each case is run with
//! 1, 2 and 4 threads and its CSV outputs compared byte for byte. The
//! fluid's loops split into rayon tasks only above 32 768 elements
//! (src/fluid/parallel.rs), so the cases that exercise them run on grids of
//! at least 65 536 nodes, where every thread count really splits the work;
//! the small cases keep the membrane systems' parallel loops covered.

mod common;
use common::*;

use std::path::{Path, PathBuf};

/// The CSV files a run writes that any case may have.
const FILES: [&str; 4] = ["cells.csv", "particles.csv", "domain.csv", "interface.csv"];

/// `run FILE --threads N --out OUT [extra]`, which must succeed.
fn run_threads(f: &Path, out: &Path, threads: &str, extra: &[&str]) {
    let mut args = vec![
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--threads",
        threads,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    ok(&args);
}

/// The CSV files of `a` and `b` are the same bytes, and there is one that
/// changes over the run (so that the comparison compares something).
fn assert_same_csv(name: &str, a: &Path, b: &Path) {
    let mut compared = 0;
    for file in FILES {
        let Ok(x) = std::fs::read(a.join(file)) else {
            assert!(
                !b.join(file).exists(),
                "{name}: only {} has {file}",
                b.display()
            );
            continue;
        };
        let y = std::fs::read(b.join(file)).unwrap_or_default();
        assert!(
            x == y,
            "{name}: {file} differs between {} and {}",
            a.display(),
            b.display()
        );
        compared += 1;
    }
    assert!(compared >= 2, "{name}: compared {compared} files");
}

/// Runs `text` with 1, 2 and 4 threads and checks every CSV output is the
/// same bytes; returns the 1-thread run's folder. `moving` names a
/// column of a CSV file whose first and last rows must differ.
fn identical_for_threads(name: &str, text: &str, moving: (&str, usize)) -> PathBuf {
    let dir = temp_dir(name);
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    let outs: Vec<PathBuf> = ["1", "2", "4"]
        .iter()
        .map(|t| {
            let o = dir.join(format!("out{t}"));
            run_threads(&f, &o, t, &[]);
            o
        })
        .collect();
    for o in &outs[1..] {
        assert_same_csv(name, &outs[0], o);
    }
    let csv = std::fs::read_to_string(outs[0].join(moving.0)).unwrap();
    let column = |line: &str| line.split(',').nth(moving.1).unwrap().to_string();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows.len() >= 3, "{name}: {} has rows", moving.0);
    assert_ne!(
        column(rows[0]),
        column(rows[rows.len() - 1]),
        "{name}: {} column {} changes during the run",
        moving.0,
        moving.1
    );
    outs[0].clone()
}

/// The number of velocity nodes of a run (from its summary's setup: a
/// periodic direction stores its seam once).
fn nodes(dir: &Path) -> u64 {
    let s = read_json(&dir.join("summary.json"));
    let d = &s["setup"]["domain"];
    (0..2)
        .map(|k| d["cells"][k].as_u64().unwrap() + u64::from(d["periodic"][k] == false))
        .product()
}

/// Stretched cells relaxing (every force system at work), free-draining
/// and in a sheared Navier–Stokes channel (spreading, the fluid solver,
/// interpolation), on small grids: the membrane systems' parallel loops.
#[test]
fn small_cases_are_identical_for_any_thread_count() {
    identical_for_threads(
        "threads_free",
        &scenario(THREE_CELLS, "", "dt: 1e-7, max_steps: 400"),
        ("cells.csv", 9),
    );
    let ns = scenario(THREE_CELLS, "", "dt: 1e-5, max_steps: 200").replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
    );
    identical_for_threads("threads_ns", &ns, ("cells.csv", 9));
}

/// The Jeffery ellipse as shipped (256 × 257 nodes, Stokes, DLM/FD with
/// its multiplier iteration), a few steps, CSV every step.
fn ellipse(steps: u64) -> String {
    include_str!("../scenarios/jeffery_ellipse.ron")
        .replace("stop: 0.5", &format!("stop: 0.5, max_steps: {steps}"))
        .replace(
            "csv: (every: Steps(10)),\n        png: (every: Steps(250), width: 800),",
            "csv: (every: Steps(1)),",
        )
}

/// The same ellipse in Navier–Stokes flow (the rigid-body projection).
fn ellipse_ns(steps: u64) -> String {
    ellipse(steps)
        .replace(
            "fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0)),",
            "fluid: NavierStokes(density: 1.0, viscosity: 1.0, flow: Shear(rate: 1.0)),",
        )
        .replace(
            "systems: [StokesStep(tolerance: 1e-5, max_iterations: 3000)],",
            "systems: [],",
        )
}

#[test]
fn a_particle_in_stokes_flow_is_identical_for_any_thread_count() {
    let d = identical_for_threads("threads_ellipse", &ellipse(3), ("particles.csv", 5));
    assert!(nodes(&d) >= 65_536, "{} nodes", nodes(&d));
}

#[test]
fn a_particle_in_navier_stokes_flow_is_identical_for_any_thread_count() {
    let d = identical_for_threads("threads_ellipse_ns", &ellipse_ns(3), ("particles.csv", 5));
    assert!(nodes(&d) >= 65_536, "{} nodes", nodes(&d));
}

/// The compound vesicle in shear (a membrane with a rigid disk inside,
/// Stokes, IB and DLM together) at h = 20/256 µm: 256 × 257 nodes.
#[test]
fn a_compound_vesicle_is_identical_for_any_thread_count() {
    let text = include_str!("../scenarios/compound_vesicle_shear.ron")
        .replace("h: 0.125", "h: 0.078125")
        .replace("stop: 200.0)", "stop: 200.0, max_steps: 3)")
        .replace(
            "csv: (every: Steps(200)),\n        png: (every: Steps(4000), width: 800),",
            "csv: (every: Steps(1)),",
        );
    let d = identical_for_threads("threads_compound", &text, ("particles.csv", 5));
    assert!(nodes(&d) >= 65_536, "{} nodes", nodes(&d));
}

/// Twelve cells behind an interface advancing twenty times faster than
/// the shipped one (so the window shifts within the run) at h = 0.1 µm:
/// 801 × 101 nodes, the window following the interface, repulsion, the
/// hematocrit series.
#[test]
fn a_moving_window_is_identical_for_any_thread_count() {
    let text = include_str!("../scenarios/capillary_12.ron")
        .replace("h: 0.15625", "h: 0.1")
        .replace("speed: 2.6666666666666665", "speed: 53.333333333333336")
        .replace(
            "dt: 1e-5, stop: 6.25",
            "dt: 1e-5, stop: 6.25, max_steps: 40",
        )
        .replace("csv: (every: Steps(1000))", "csv: (every: Steps(2))")
        .replace("png: (every: Time(0.25), width: 1600, highlight: 1),", "");
    let d = identical_for_threads("threads_window", &text, ("domain.csv", 3));
    assert!(nodes(&d) >= 65_536, "{} nodes", nodes(&d));
}

/// Runs `text` straight through with two threads, and stopped after
/// `stop` steps with one thread and resumed with `threads`; asserts every
/// CSV output is the same bytes and returns the resumed folder's manifest.
fn resumed_is_identical(name: &str, text: &str, stop: &str, threads: &str) -> serde_json::Value {
    let dir = temp_dir(name);
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    let (whole, part) = (dir.join("whole"), dir.join("part"));
    run_threads(&f, &whole, "2", &[]);
    run_threads(&f, &part, "1", &["--steps", stop]);
    assert_eq!(
        read_json(&part.join("summary.json"))["steps"].to_string(),
        stop
    );
    ok(&[
        "run",
        "--resume",
        part.to_str().unwrap(),
        "--quiet",
        "--threads",
        threads,
    ]);
    assert_same_csv(name, &whole, &part);
    read_json(&part.join("manifest.json"))
}

/// A run stopped with one thread and resumed with four writes the bytes of
/// one run straight through with two.
#[test]
fn a_run_resumed_with_another_thread_count_is_identical() {
    let manifest = resumed_is_identical("threads_resume", &ellipse_ns(4), "2", "4");
    assert_eq!(manifest["threads"], 1);
    let resumed = manifest["resumed"][0].as_str().unwrap();
    assert!(resumed.contains("at step 2 with 4 threads"), "{resumed}");
}

/// Three cells in a sheared Navier–Stokes channel with the implicit
/// coupling at 10 × the seed's Δt (GMRES on the nodes, every product an
/// exact solve; the cells' dense preconditioner blocks built in parallel
/// and rebuilt every 3 steps from a snapshot the checkpoint keeps).
fn implicit_cells(steps: u64) -> String {
    scenario(
        THREE_CELLS,
        "NavierStokesStep(solver: Direct, coupling: Implicit, coupling_refresh: 3)",
        &format!("dt: 1e-4, max_steps: {steps}"),
    )
    .replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
    )
    .replace("csv: (every: Steps(5))", "csv: (every: Steps(1))")
}

#[test]
fn the_implicit_coupling_is_identical_for_any_thread_count() {
    identical_for_threads("threads_implicit", &implicit_cells(8), ("cells.csv", 9));
}

/// Stopped at step 4 (between two rebuilds of the preconditioner) with one
/// thread and resumed with two, the implicit run writes the bytes of one
/// run straight through: the blocks are rebuilt from the saved snapshot.
#[test]
fn an_implicit_run_resumed_between_refreshes_is_identical() {
    resumed_is_identical("implicit_resume", &implicit_cells(8), "4", "2");
}
