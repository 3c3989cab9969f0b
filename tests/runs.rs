//! Whole runs through the CLI: every shipped scenario passes `check` and
//! takes a few steps, Ctrl-C leaves intact outputs, a user system plugs in.
//! (Thread-count independence: tests/determinism.rs.)

mod common;
use common::*;

use std::path::Path;

#[test]
fn every_shipped_scenario_passes_check() {
    let mut n = 0;
    for dir in ["scenarios", "examples"] {
        for e in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") {
                // the examples' scenarios name systems only the examples
                // register (tests/custom_force.rs loads them with those)
                if p.ends_with("custom_force.ron") || p.ends_with("porous_drag.ron") {
                    continue;
                }
                let out = cellflow(&["check", p.to_str().unwrap()]);
                assert_eq!(
                    out.status.code(),
                    Some(0),
                    "{}: {}",
                    p.display(),
                    String::from_utf8_lossy(&out.stderr)
                );
                n += 1;
            }
        }
    }
    assert!(n >= 1, "no scenarios found");
}

/// Every shipped scenario runs as shipped (full resolution, its own
/// outputs) for two steps: each ends `done` with finite diagnostics, so a
/// scenario that sets up but cannot step (a system that fails on its first
/// call, a blow-up) is caught here rather than hours into a validation.
#[test]
fn every_shipped_scenario_takes_two_steps() {
    let dir = temp_dir("shipped_steps");
    let mut n = 0;
    let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<_> = std::fs::read_dir(scenarios)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    for p in files {
        let out = dir.join(p.file_stem().unwrap());
        ok(&[
            "run",
            p.to_str().unwrap(),
            "--quiet",
            "--steps",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        let s = read_json(&out.join("summary.json"));
        assert_eq!(s["status"], "done", "{}", p.display());
        assert_eq!(s["steps"], 2, "{}", p.display());
        for c in s["cells"].as_array().unwrap() {
            assert!(
                c["cx"].as_f64().is_some_and(f64::is_finite),
                "{}: {c}",
                p.display()
            );
        }
        n += 1;
    }
    assert!(n >= 13, "{n} scenarios");
}

#[test]
fn ctrl_c_leaves_a_valid_summary_and_complete_rows() {
    let text =
        scenario(THREE_CELLS, "", "dt: 1e-7, max_steps: 100000000").replace("Steps(5)", "Steps(1)");
    interrupt_and_check("interrupt", &text, 300, false);
}

/// `timeout -s INT` signals the process and then its process group: the
/// same interrupt can arrive twice, moments apart, and must stop the run as
/// one Ctrl-C does (a true second Ctrl-C, a second or more later, exits at
/// once, leaving the last checkpoint). Here the second is sent as soon as
/// the first has been delivered (no longer pending in /proc/PID/status, so
/// the two are not merged into one), during a step of a 1000 × 500
/// Navier–Stokes grid (0.7 s on the 2-core machine beside two runs), so it
/// arrives while the first is being honoured. Tried with the handler that took any second signal
/// for a second Ctrl-C, the run exits at once and its summary still says
/// `running`.
#[test]
fn an_interrupt_delivered_twice_stops_the_run_as_one_does() {
    let text = scenario(THREE_CELLS, "", "dt: 1e-5, max_steps: 100000000")
        .replace("h: 0.25", "h: 0.02")
        .replace(
            "FreeDraining(drag: 1.0)",
            "NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0))",
        )
        .replace("Steps(5)", "Steps(1)");
    // the header and the first two samples (steps 0 and 1) of the three cells
    interrupt_and_check("interrupt_twice", &text, 1 + 3 * 2, true);
}

/// Whether process `pid` has a SIGINT pending (not yet delivered): bit 2 of
/// the SigPnd (thread) or ShdPnd (process) mask of /proc/PID/status.
fn sigint_pending(pid: u32) -> bool {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status.lines().any(|l| {
        let mask = l
            .strip_prefix("SigPnd:")
            .or_else(|| l.strip_prefix("ShdPnd:"));
        mask.and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
            .is_some_and(|m| m & (1 << (2 - 1)) != 0)
    })
}

/// Runs scenario `text`, sends SIGINT once cells.csv has `lines` lines
/// (`twice`: a second once the first is delivered), and
/// checks the clean stop: exit 130, summary `interrupted`, every row
/// complete, the last sample (of the three cells) at the last step.
fn interrupt_and_check(name: &str, text: &str, lines: usize, twice: bool) {
    let dir = temp_dir(name);
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    let o = dir.join("out");
    let mut child = spawn_run_with(&f, &o, std::process::Stdio::piped());
    let csv = o.join("cells.csv");
    wait_until(&mut child, "its first rows", || {
        std::fs::read_to_string(&csv).map_or(0, |s| s.lines().count()) >= lines
    });
    let pid = child.id();
    signal(pid, "-INT");
    if twice {
        wait_until(&mut child, "the first SIGINT delivered", || {
            !sigint_pending(pid)
        });
        signal(pid, "-INT");
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "interrupted");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps > 0);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.ends_with('\n'), "the last row is complete");
    let columns = text.lines().next().unwrap().split(',').count();
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert!(
        rows.iter().all(|r| r.split(',').count() == columns),
        "every row has all {columns} columns"
    );
    // the last sample is the step the run stopped at, for every cell
    let last_steps: Vec<u64> = rows
        .iter()
        .rev()
        .take(3)
        .map(|r| r.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(last_steps, vec![steps; 3]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(o.join("manifest.json")).unwrap()).unwrap();
    assert!(manifest["ended"].is_string());
}

/// A fluid solver that cannot reach its tolerance stops the run with an
/// error naming the system, the step, the iterations and the residual: exit
/// code 1, and summary.json says `failed` with the same message.
#[test]
fn a_solver_that_does_not_converge_fails_the_run_naming_the_step() {
    let text = scenario(
        ONE_CELL
            .replace(
                "centre: (10.0, 5.0)",
                "centre: (10.0, 5.0), stretch: (1.2, 0.8)",
            )
            .as_str(),
        "NavierStokesStep(tolerance: 1e-15, max_iterations: 2)",
        "dt: 1e-5, max_steps: 10",
    )
    .replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012),",
    );
    fails_in_one_line(
        "diverged",
        &text,
        "NavierStokesStep did not converge at step 0: 2 iterations",
        "did not converge",
    );
}

/// Runs `text`, which must fail (exit 1) with one line on stderr containing
/// `message`, and leave summary.json's status containing `status`.
fn fails_in_one_line(name: &str, text: &str, message: &str, status: &str) {
    let (r, o) = run_scenario(name, text, &[]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "stderr: {err}");
    assert!(err.contains(message), "stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    let summary = read_json(&o.join("summary.json"));
    let got = summary["status"].to_string();
    assert!(got.contains(status), "summary status {got}");
}

/// A flow that has blown up needs ever more advection sub-steps (their count
/// grows with the largest speed); beyond `max_advection_substeps` the step
/// fails with an error naming the speed and the count, instead of the run
/// sub-stepping for hours. Here start-up Couette at Δt = 0.2 ms: the walls'
/// 1.375 mm/s on h = 0.25 µm at cfl 0.5 needs ⌈0.2e-3 · 1.375e-3 · √2 /
/// (0.5 · 0.25e-6)⌉ = 4 sub-steps at step 0, against a limit of 3.
#[test]
fn a_step_needing_too_many_advection_substeps_fails_naming_the_speed() {
    let text = include_str!("../scenarios/couette.ron").replace(
            "time: (dt: 1e-4, stop: 0.2),",
            "systems: [NavierStokesStep(max_advection_substeps: 3)],\n    time: (dt: 0.2, max_steps: 3),",
        );
    assert!(text.contains("max_advection_substeps: 3"));
    fails_in_one_line(
        "substeps",
        &text,
        "NavierStokesStep at step 0: the flow's largest speed, 1.375e-3 m/s, needs 4 advection sub-steps",
        "max_advection_substeps = 3",
    );
}

/// `validate` names its cases: an unknown one is bad input (exit 2, one
/// line), and its help lists every case it knows.
#[test]
fn validate_rejects_an_unknown_case() {
    let dir = temp_dir("validate_unknown");
    let r = cellflow(&["validate", "nosuch", "--out", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "stderr: {err}");
    assert!(
        err.contains("unknown case `nosuch`; known: jeffery_circle"),
        "stderr: {err}"
    );
    let help = String::from_utf8_lossy(&cellflow(&["validate", "--help"]).stdout).to_string();
    for case in cellflow::cli::validate::CASES {
        assert!(
            help.contains(case),
            "validate --help does not name {case}: {help}"
        );
    }
}

/// `--only` names one of the case's run folders: another name is bad input
/// (exit 2) that lists them, and nothing is run.
#[test]
fn validate_only_names_a_run_folder_of_the_case() {
    let dir = temp_dir("validate_only");
    let out = dir.to_str().unwrap();
    let refused = |case: &[&str], says: &str| {
        let args = [case, &["--only", "nosuch", "--out", out]].concat();
        let r = cellflow(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "stderr: {err}");
        assert!(err.contains(says), "stderr: {err}");
    };
    refused(
        &["validate", "tank_treading", "--quick"],
        "--only nosuch: case `tank_treading` --quick has no run folder of that name; its folders: s=0.6, s=0.7, s=0.8, s=0.9",
    );
    assert!(!dir.join("s=0.7").exists(), "a run folder was made");
    // the full case's folders are the points of its shipped sweeps
    refused(
        &["validate", "tank_treading"],
        "its folders: implicit=2e-3_case=II_s=0.6, implicit=2e-3_case=II_s=0.7, \
         implicit=2e-3_case=II_s=0.8, implicit=2e-3_case=II_s=0.9, implicit=2e-3_case=I_s=0.6, \
         implicit=2e-3_case=I_s=0.7, implicit=2e-3_case=I_s=0.8, implicit=2e-3_case=I_s=0.9, \
         implicit=2e-3_case=III_s=0.6, implicit=2e-3_case=III_s=0.7, implicit=2e-3_case=III_s=0.8, \
         implicit=2e-3_case=III_s=0.9, implicit_dt=1e-4, implicit_dt=5e-4, implicit_dt=2e-3, \
         s=0.7_dt=2e-5, s=0.7_dt=1e-5, s=0.9_dt=2e-5, s=0.99_dt=2e-5",
    );
    refused(
        &["validate", "jeffery_circle"],
        "--only nosuch: case `jeffery_circle` has no run folders",
    );
    // every case's run list resolves (its sweeps load), quick or full
    for (case, quick, first) in [
        ("capillary", "--quick", "run=n12_h32"),
        (
            "capillary",
            "",
            "run=n12_h64, run=n12_tol1e-6, run=n12_implicit_10x, run=n12_implicit_100x, \
             run=n12_implicit_100x_gmres1e-4, run=n12_implicit_100x_gmres1e-3, run=n12_kr2, \
             run=n12_h80, run=n68, run=n68_implicit_100x, run=n68_implicit_100x_gmres1e-4",
        ),
        (
            "compound_vesicle_shear",
            "--quick",
            "s=0.84_phi=0.05, s=0.84_phi=0.2",
        ),
        ("compound_vesicle_shear", "", "s=0.84_phi=0.05"),
        (
            "compound_vesicle_poiseuille",
            "--quick",
            "model=Stokes_tol1e-4_phi=0.2, model=Stokes_tol1e-3_phi=0.2",
        ),
        (
            "compound_vesicle_poiseuille",
            "",
            "model=Stokes_tol1e-4_phi=0.2",
        ),
        ("jeffery_ellipse", "--quick", "its folders: "),
    ] {
        let args: Vec<&str> = ["validate", case, quick]
            .into_iter()
            .filter(|a| !a.is_empty())
            .collect();
        refused(&args, first);
    }
}

/// `SteadyState` ends a run once the window means of every cell's
/// inclination and tank-treading velocity agree: a cell barely moving over
/// 2e-3 ms of a sheared channel is steady within 5° after its first three
/// windows of 10 steps (step 30), and summary.json says why; with an angle
/// tolerance no run meets, the same run goes to its stop. Each criterion
/// decides on its own: with the other at 100 (always met), the velocity
/// means' spread at step 30 is between 1e-6 and 1e-5 of their magnitude,
/// so a velocity tolerance of 1e-5 stops the run there and one of 1e-6
/// lets it go to its stop (a check that ignored the velocities would stop
/// it at 30).
#[test]
fn steady_state_ends_a_run_whose_cells_have_settled() {
    let run_tolerances = |name: &str,
                          angle_tolerance: f64,
                          velocity_tolerance: f64|
     -> serde_json::Value {
        let text = scenario(
            ONE_CELL,
            &format!(
                "SteadyState(window: 1e-4, windows: 3, angle_tolerance: {angle_tolerance}, velocity_tolerance: {velocity_tolerance})"
            ),
            "dt: 1e-5, max_steps: 200",
        )
        .replace(
            "fluid: FreeDraining(drag: 1.0),",
            "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
        );
        run_ok(name, &text)
    };
    let run = |name: &str, angle_tolerance: f64| run_tolerances(name, angle_tolerance, 100.0);
    let steady = run("steady_stop", 5f64.to_radians());
    assert_eq!(steady["steps"], 30);
    assert!(
        steady["status"]["stopped"]
            .as_str()
            .is_some_and(|s| s.starts_with("steady")),
        "{}",
        steady["status"]
    );
    assert!(
        steady["counters"]["SteadyState.time"]["last"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    let never = run("steady_never", 1e-15);
    assert_eq!(never["steps"], 200);
    assert_eq!(never["status"], "done");
    assert_eq!(run_tolerances("steady_velocity", 100.0, 1e-5)["steps"], 30);
    let unsteady = run_tolerances("steady_velocity_never", 100.0, 1e-6);
    assert_eq!(unsteady["steps"], 200);
    assert_eq!(unsteady["status"], "done");
}

/// `OverlapCheck` counts membrane nodes inside other cells and beyond the
/// walls: two cells whose centres are 3 µm apart (radius 2.8 µm) overlap,
/// two 12 µm apart do not, and their nearest node is R0 = 2.8 µm below the
/// centre line, 2.2 µm from the walls. (A cell beyond a wall is refused at
/// load: the walls' and ends' counts are seen above zero in
/// `overlap_check_counts_nodes_beyond_walls_and_ends`.)
#[test]
fn overlap_check_counts_nodes_inside_other_cells_and_beyond_walls() {
    let run = |name: &str, bodies: &str| -> serde_json::Value {
        let text = scenario(bodies, "OverlapCheck", "dt: 1e-7, max_steps: 2")
            .replace("h: 0.25),", "h: 0.25, periodic: (true, false)),");
        run_ok(name, &text)["counters"].clone()
    };
    let cell = |x: f64, y: f64| {
        format!(r#"Cell(material: "rbc", radius: 2.8, nodes: 40, centre: ({x}, {y}))"#)
    };
    let apart = run(
        "overlap_apart",
        &[cell(4.0, 5.0), cell(16.0, 5.0)].join(", "),
    );
    assert_eq!(apart["OverlapCheck.nodes_in_cells"]["max"], 0.0);
    assert_eq!(apart["OverlapCheck.nodes_beyond_walls"]["max"], 0.0);
    let gap = apart["OverlapCheck.min_wall_gap"]["last"].as_f64().unwrap();
    // the nearest node is R0 below the centre: 5 − 2.8 = 2.2 µm, less the
    // rest shape's departure from the circle (a 40-gon's nodes sit on it)
    // and the 2 steps' relaxation, far below 0.05 µm
    assert!((gap - 2.2e-6).abs() < 0.05e-6, "wall gap {gap}");
    let overlapping = run(
        "overlap_cells",
        &[cell(8.0, 5.0), cell(11.0, 5.0)].join(", "),
    );
    assert!(
        overlapping["OverlapCheck.nodes_in_cells"]["max"]
            .as_f64()
            .unwrap()
            > 0.0
    );
}

/// Two squashed cells relax, free-draining, across the bottom wall and the
/// left end of a closed box (nothing stops them: no fluid, no repulsion):
/// OverlapCheck's counts of nodes beyond the walls and beyond the ends, and
/// its least wall gap, equal those of the final positions counted here.
#[test]
fn overlap_check_counts_nodes_beyond_walls_and_ends() {
    let text = scenario(
        r#"Cell(material: "rbc", radius: 2.8, nodes: 40, centre: (10.0, 1.6), stretch: (1.8, 0.5)),
           Cell(material: "rbc", radius: 2.8, nodes: 40, centre: (1.8, 5.0), stretch: (0.5, 1.5))"#,
        "OverlapCheck(every: 10)",
        "dt: 1e-4, max_steps: 2000",
    );
    let loaded = cellflow::scenario::load_str(
        "o.ron".as_ref(),
        &text,
        &[],
        &cellflow::prelude::Registry::builtin(),
    )
    .unwrap();
    let mut sim = cellflow::prelude::Simulation::new(loaded).unwrap();
    sim.proceed(2000).unwrap();
    let (mut walls, mut ends, mut gap) = (0.0, 0.0, f64::INFINITY);
    let (lx, ly) = (20e-6, 10e-6);
    sim.for_each_cell(|_, m| {
        for p in &m.positions {
            walls += f64::from(u8::from(p.y < 0.0 || p.y > ly));
            ends += f64::from(u8::from(p.x < 0.0 || p.x > lx));
            gap = gap.min(p.y).min(ly - p.y);
        }
    });
    let c = &sim.res.counters;
    let last = |k: &str| c.get(&format!("OverlapCheck.{k}")).unwrap().last;
    assert!(
        walls > 0.0 && ends > 0.0,
        "the cells crossed: {walls}, {ends}"
    );
    assert_eq!(last("nodes_beyond_walls"), walls);
    assert_eq!(last("nodes_beyond_ends"), ends);
    assert_eq!(last("min_wall_gap"), gap);
    assert!(gap < 0.0, "a node is beyond the wall: gap {gap}");
}

/// `cellflow status` finds the run folders below a folder and reports each
/// from its own files: steps, the share of the stop time reached, the build
/// that ran it. A missing folder is bad input: exit 2, naming it.
#[test]
fn status_reports_each_run_folder_from_its_files() {
    let dir = temp_dir("status");
    let f = dir.join("s.ron");
    std::fs::write(&f, scenario(ONE_CELL, "", "dt: 1e-7, stop: 2e-6")).unwrap();
    let runs = dir.join("runs");
    run_into(&f, &runs.join("full"), &[]);
    run_into(&f, &runs.join("part"), &["--steps", "5"]);
    let r = cellflow(&["status", runs.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0));
    let text = String::from_utf8_lossy(&r.stdout).to_string();
    let row = |name: &str| -> Vec<String> {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row for {name} in\n{text}"));
        line.split('|').map(|c| c.trim().to_string()).collect()
    };
    // columns: run, scenario, status, steps, t / stop, wall, steps/s, last write, build
    let full = row("full");
    assert_eq!(full[2..5], ["t", "done", "20"]);
    assert!(full[5].ends_with("(100.0 %)"), "{}", full[5]);
    assert_eq!(full[9], cellflow::BUILD);
    let part = row("part");
    assert_eq!(part[4], "5");
    assert!(part[5].ends_with("(25.0 %)"), "{}", part[5]);
    let missing = dir.join("nothing");
    let r = cellflow(&["status", missing.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("nothing: no such folder"), "{err}");
}

/// A run into a folder that holds an earlier run is refused (exit 2, one
/// line naming the folder and the three ways on: --resume, another --out,
/// --overwrite) and the earlier run's files are left as they were; with
/// --overwrite the folder is cleared first, so no frame of the earlier run
/// stays beside the new ones. Before, the second run exited 0, truncated the
/// CSVs and left the earlier run's extra frames.
#[test]
fn a_run_into_a_folder_holding_a_run_is_refused_unless_overwritten() {
    let dir = temp_dir("rerun");
    let f = dir.join("s.ron");
    std::fs::write(&f, scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10")).unwrap();
    let out = dir.join("out");
    run_into(&f, &out, &[]);
    let before = std::fs::read(out.join("cells.csv")).unwrap();
    let leftover = out.join("png_from_an_earlier_run.png");
    std::fs::write(&leftover, b"old").unwrap();
    let args = [
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    let r = cellflow(&args);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for part in [
        out.to_str().unwrap(),
        "holds a run (done)",
        "--resume",
        "--out",
        "--overwrite",
    ] {
        assert!(err.contains(part), "`{part}` in: {err}");
    }
    assert_eq!(
        std::fs::read(out.join("cells.csv")).unwrap(),
        before,
        "the earlier run is kept"
    );
    let mut again = args.to_vec();
    again.push("--overwrite");
    ok(&again);
    assert!(!leftover.exists(), "--overwrite clears the folder first");
    assert_eq!(
        std::fs::read(out.join("cells.csv")).unwrap(),
        before,
        "the same run again"
    );
}
