//! The command line's paths that a user meets first: `systems`, `check`'s
//! printout, a run into the default folder with its progress and timing
//! table, a finished run extended by `--resume --steps`, and a reader that
//! goes away.

mod common;
use common::*;

use std::process::{Command, Stdio};

/// `systems` lists every built-in system with its stage, its documentation
/// line and its parameters with units and defaults.
#[test]
fn systems_lists_every_system_with_its_parameters() {
    let text = ok(&["systems"]);
    for name in [
        "AdvanceDomain",
        "AreaPenalty",
        "BendingForce",
        "ClearForces",
        "FreeDrainingVelocity",
        "Hematocrit",
        "IntegrateMembranes",
        "InterpolateVelocity",
        "MorseRepulsion",
        "NavierStokesStep",
        "OverlapCheck",
        "SpreadForces",
        "SpringForce",
        "SteadyState",
        "StokesStep",
    ] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(&format!("{name}  [stage "))),
            "{name} not listed:\n{text}"
        );
    }
    // a parameter line: name, unit, what it is, default
    assert!(
        text.contains("- widths [m]: sample widths w behind the interface (default 4, 6, 8 um)"),
        "{text}"
    );
    assert!(
        text.contains("defaults (SI): (solver:Uzawa,tolerance:1e-8"),
        "{text}"
    );
}

/// `check` prints the resolved setup in the scenario's units (µm, ms,
/// g/(cm s) for the seed's), section by section, rounded, with the outputs
/// in words, the pipeline in run order, the memory estimate and the set-up
/// time, and exits 0 without writing anything. No float noise
/// (`0.30000000000000004`, `9.999999999999999e-6`) and no Rust debug text
/// (`Some(`, `Steps(`).
#[test]
fn check_prints_the_resolved_setup() {
    let dir = temp_dir("cli_check");
    let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/couette.ron");
    let r = cellflow_in(&dir, &["check", f.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0));
    let text = String::from_utf8_lossy(&r.stdout);
    for (head, has) in [
        ("scenario", "couette"),
        (
            "domain",
            "20 x 10 µm, lower left corner at (0, 0) µm, periodic in x",
        ),
        ("grid", "h = 0.25 µm, 80 x 40 cells, 80 x 41 velocity nodes"),
        ("fluid", "NavierStokes, rho = 1 g/cm^3, mu = 0.012 g/(cm s)"),
        ("time", "dt = 1e-4 ms, to t = 0.2 ms: 2000 steps"),
        (
            "outputs",
            "CSV time series (cells, particles, domain) every 100 steps",
        ),
        (
            "pipeline",
            "(run order; parameters in the scenario's units)",
        ),
        ("memory", "MiB"),
        ("set-up", "ms"),
    ] {
        let line = text
            .lines()
            .find(|l| l.starts_with(head))
            .unwrap_or_else(|| panic!("no `{head}` line:\n{text}"));
        assert!(line.contains(has), "`{head}` line without `{has}`: {line}");
    }
    assert!(text.contains("7. Fluid        NavierStokesStep"), "{text}");
    assert!(
        text.contains("shear 275 1/s (walls at -/+ 0.1375 cm/s)"),
        "{text}"
    );
    assert!(
        text.contains("PNG frames (png/) every 500 steps, 800 px wide, speed |u|"),
        "{text}"
    );
    for noise in ["0000000", "999999", "Some(", "Steps(", "e-0"] {
        assert!(!text.contains(noise), "`{noise}` in:\n{text}");
    }
    assert!(!dir.join("out").exists(), "check writes nothing");
}

/// A run with no `--out` and no `--quiet` writes to `out/<scenario name>/`
/// of the working folder, and ends its stdout with the timing table (a row
/// per system) and where the outputs are; stderr has the progress only.
#[test]
fn a_run_goes_to_the_default_folder_and_reports_its_timing() {
    let dir = temp_dir("cli_default_out");
    std::fs::write(
        dir.join("s.ron"),
        scenario(ONE_CELL, "", "dt: 1e-7, max_steps: 20"),
    )
    .unwrap();
    let r = cellflow_in(&dir, &["run", "s.ron"]);
    let err = String::from_utf8_lossy(&r.stderr);
    let text = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(0), "{err}");
    let out = dir.join("out/t");
    assert_eq!(read_json(&out.join("summary.json"))["steps"], 20);
    for system in ["SpringForce", "BendingForce", "IntegrateMembranes"] {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(system)),
            "no timing row for {system}:\n{text}"
        );
        assert!(
            !err.lines().any(|l| l.trim_start().starts_with(system)),
            "a timing row on stderr:\n{err}"
        );
    }
    assert!(text.trim_end().ends_with("outputs in out/t"), "{text}");
}

/// A finished run is extended by `--resume DIR --steps N`: it continues to
/// step N, and its outputs are those of one run straight to N.
#[test]
fn resume_extends_a_finished_run() {
    let dir = temp_dir("cli_extend");
    let f = dir.join("s.ron");
    std::fs::write(
        &f,
        scenario(THREE_CELLS, "", "dt: 1e-7, max_steps: 20").replace(
            "outputs: (csv: (every: Steps(5))),",
            "outputs: (csv: (every: Steps(3))),",
        ),
    )
    .unwrap();
    let (part, whole) = (dir.join("part"), dir.join("whole"));
    run_into(&f, &part, &[]);
    assert_eq!(read_json(&part.join("summary.json"))["status"], "done");
    ok(&[
        "run",
        "--resume",
        part.to_str().unwrap(),
        "--steps",
        "40",
        "--quiet",
    ]);
    run_into(&f, &whole, &["--steps", "40"]);
    let s = read_json(&part.join("summary.json"));
    assert_eq!(
        (s["steps"].as_u64(), s["status"].as_str()),
        (Some(40), Some("done"))
    );
    for file in ["cells.csv", "domain.csv"] {
        assert_eq!(
            std::fs::read(part.join(file)).unwrap(),
            std::fs::read(whole.join(file)).unwrap(),
            "{file}"
        );
    }
}

/// A reader that has gone away (`cellflow systems | head -1`) ends a
/// printing command quietly, by SIGPIPE as a Unix tool does, without a
/// panic: here stdout is a pipe whose read end is closed before the
/// command writes, so the first write fails, every time.
#[test]
fn a_closed_stdout_ends_a_printing_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    for args in [&["systems"][..], &["check", "scenarios/couette.ron"][..]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let r = Command::new(env!("CARGO_BIN_EXE_cellflow"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(args)
            .stdout(Stdio::from(writer))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(
            r.status.signal(),
            Some(13),
            "{args:?}: {:?} {err}",
            r.status
        );
    }
}
