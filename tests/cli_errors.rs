//! Bad input gives one clear line naming the file, line:column (where it
//! applies), the field path and what was expected, and exit code 2.

mod common;
use common::*;

struct Case {
    name: &'static str,
    text: String,
    extra: Vec<String>,
    /// fragments the message must contain
    expect: Vec<&'static str>,
}

fn case(name: &'static str, text: String, extra: &[&str], expect: &[&'static str]) -> Case {
    Case {
        name,
        text,
        extra: extra.iter().map(|s| s.to_string()).collect(),
        expect: expect.to_vec(),
    }
}

#[test]
fn bad_inputs_give_one_line_errors_and_exit_code_2() {
    let good = scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10");
    let dir = temp_dir("cli_errors");
    let blocker = dir.join("a_file");
    std::fs::write(&blocker, "not a folder").unwrap();
    let unwritable = blocker.join("out");
    let ns = good.replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012),",
    );
    let cases = vec![
        case(
            "odd cell count for the fluid mesh",
            ns.replace("h: 0.25)", "h: 0.4)"),
            &[],
            &[":5:", "domain.h", "even number of cells", "50 x 25"],
        ),
        case(
            "negative viscosity",
            ns.replace("viscosity: 0.012", "viscosity: -0.012"),
            &[],
            &[":6:", "fluid.viscosity", "positive"],
        ),
        case(
            "do-nothing end on a periodic domain",
            ns.replace("h: 0.25)", "h: 0.25, periodic: (true, false))")
                .replace("viscosity: 0.012", "viscosity: 0.012, left: DoNothing"),
            &[],
            &[":6:", "fluid.left", "not periodic in x"],
        ),
        case(
            "a moving window that follows a cell the scenario lacks",
            ns.replace(
                "    materials:",
                "    window: FollowCell(cell: 1),\n    materials:",
            ),
            &[],
            &[":7:", "window.cell", "below 1"],
        ),
        case(
            "a moving window on a periodic domain",
            ns.replace("h: 0.25)", "h: 0.25, periodic: (true, false))")
                .replace(
                    "    materials:",
                    "    window: FollowCell(cell: 0),\n    materials:",
                ),
            &[],
            &[":7:", "window", "not periodic in x"],
        ),
        case(
            "a cell array whose slots are too small for a cell",
            ns.replace(
                ONE_CELL,
                r#"CellArray(material: "rbc", radius: 2.8, swelling_ratio: 0.481, region: ((1.0, 1.0), (19.0, 9.0)), rows: 4, columns: 2)"#,
            ),
            &[],
            &[":8:85", "bodies[0].region", "the slots are 9.000 x 2.000", "fewer rows"],
        ),
        case(
            "following an interface without an interface flow",
            ns.replace("    materials:", "    window: FollowInterface,\n    materials:"),
            &[],
            &[":7:", "window", "Interface(speed: U)"],
        ),
        case(
            "shear without walls",
            ns.replace("h: 0.25)", "h: 0.25, periodic: (true, true))")
                .replace(
                    "viscosity: 0.012",
                    "viscosity: 0.012, flow: Shear(rate: 10.0)",
                ),
            &[],
            &[":6:", "fluid.flow", "walls in y"],
        ),
        case(
            "unknown flow",
            ns.replace(
                "viscosity: 0.012",
                "viscosity: 0.012, flow: Couette(rate: 1.0)",
            ),
            &[],
            &[":6:", "Couette", "Shear"],
        ),
        case(
            "ron syntax",
            good.replace("h: 0.25)", "h: 0.25) )"),
            &[],
            &[":5:", "expected"],
        ),
        case(
            "unknown field",
            good.replace("max_steps: 10", "max_steps: 10, stpo: 1"),
            &[],
            &[":10:", "time.stpo", "stpo", "expected one of"],
        ),
        case(
            "wrong type",
            good.replace("dt: 1e-6", "dt: \"fast\""),
            &[],
            &[":10:", "time.dt", "float"],
        ),
        case(
            "negative dt",
            good.replace("dt: 1e-6", "dt: -1e-6"),
            &[],
            &[":10:", "time.dt", "positive"],
        ),
        case(
            "zero dt",
            good.replace("dt: 1e-6", "dt: 0.0"),
            &[],
            &[":10:", "time.dt", "positive"],
        ),
        case(
            "missing stop criterion",
            good.replace("dt: 1e-6, max_steps: 10", "dt: 1e-6"),
            &[],
            &[":10:", "time", "missing stop criterion", "max_steps"],
        ),
        case(
            "unknown system",
            scenario(ONE_CELL, "Teleport(speed: 1.0)", "dt: 1e-6, max_steps: 10"),
            &[],
            &[
                ":9:",
                "systems[0]",
                "unknown system `Teleport`",
                "SpringForce",
            ],
        ),
        case(
            "bad system parameter",
            scenario(
                ONE_CELL,
                "SpringForce(stiff: 1.0)",
                "dt: 1e-6, max_steps: 10",
            ),
            &[],
            &[":9:", "systems[0]", "stiff"],
        ),
        case(
            "unknown unit",
            good.replace(
                "units: (base: Seed)",
                "units: (base: Seed, length: \"furlong\")",
            ),
            &[],
            &[":4:", "units.length", "furlong", "\"um\""],
        ),
        case(
            "bad --set path",
            good.clone(),
            &["--set", "time.stopp=1"],
            &["--set time.stopp=1", "unknown path"],
        ),
        case(
            "bad --set index",
            good.clone(),
            &["--set", "bodies[3].radius=1"],
            &["bodies[3]", "1 entries"],
        ),
        case(
            "bad --set value",
            good.clone(),
            &["--set", "time.dt=abc"],
            &["--set time.dt=abc", "time.dt", "bad value"],
        ),
        case(
            "frame times out of order",
            good.clone(),
            &["--set", "outputs.png=(every: Times([2e-3, 1e-3]))"],
            &["outputs.png.every", "ascending"],
        ),
        case(
            "--set without =",
            good.clone(),
            &["--set", "time.dt"],
            &["--set time.dt", "PATH=VALUE"],
        ),
        case(
            "body outside the domain",
            scenario(
                r#"Cell(material: "rbc", radius: 2.8, nodes: 40, centre: (1.0, 5.0))"#,
                "",
                "dt: 1e-6, max_steps: 10",
            ),
            &[],
            &[":8:", "bodies[0].centre", "outside the domain"],
        ),
        case(
            "unknown material",
            scenario(
                r#"Cell(material: "wbc", radius: 2.8, centre: (10.0, 5.0))"#,
                "",
                "dt: 1e-6, max_steps: 10",
            ),
            &[],
            &[
                ":8:",
                "bodies[0].material",
                "unknown material \"wbc\"",
                "rbc",
            ],
        ),
        case(
            "h does not divide the domain",
            good.replace("h: 0.25", "h: 0.3"),
            &[],
            &[":5:", "domain.h", "whole number"],
        ),
        case(
            "unstable dt",
            good.replace("dt: 1e-6", "dt: 1.0"),
            &[],
            &[":10:", "time.dt", "stability limit"],
        ),
        // `..` named the current folder's parent as out/.., `.` out/ itself
        case(
            "a name that is a path",
            good.replace("name: \"t\"", "name: \"..\""),
            &[],
            &[":3:", "name", "not only dots"],
        ),
        // the value was spliced in as text and set a second field
        case(
            "a --set value of two fields",
            good.clone(),
            &["--set", "time.max_steps=5, stop: 1e-3"],
            &["--set time.max_steps=5, stop: 1e-3", "time.max_steps", "expected one value"],
        ),
        // 30 000 levels overflowed the parser's stack (exit 134)
        case(
            "nesting past the limit",
            good.replace("systems: []", &format!("systems: {}{}", "[".repeat(30_000), "]".repeat(30_000))),
            &[],
            &[":9:", "nested deeper than 64 levels"],
        ),
        // a million nodes made check hang in rest-shape generation
        case(
            "too many nodes",
            good.replace("nodes: 40", "nodes: 1000000"),
            &[],
            &[":8:", "bodies[0].nodes", "expected 8 to 100000 nodes"],
        ),
        case(
            "missing file",
            String::new(),
            &[],
            &["nosuch.ron", "cannot read"],
        ),
        case(
            "unwritable output folder",
            good.clone(),
            &["--out", unwritable.to_str().unwrap()],
            &["cannot write the output folder"],
        ),
    ];
    assert!(cases.len() >= 12);
    for c in cases {
        let file = if c.name == "missing file" {
            dir.join("nosuch.ron")
        } else {
            let f = dir.join(format!(
                "{}.ron",
                c.name.replace(' ', "_").replace("--", "")
            ));
            std::fs::write(&f, &c.text).unwrap();
            f
        };
        let mut args = vec![
            "run".to_string(),
            file.to_str().unwrap().to_string(),
            "--quiet".into(),
        ];
        if !c.extra.iter().any(|a| a == "--out") {
            args.push("--out".into());
            args.push(dir.join("out").to_str().unwrap().into());
        }
        args.extend(c.extra.iter().cloned());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = cellflow(&argv);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{}: exit code; stderr: {err}",
            c.name
        );
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{}: one line, got: {err}",
            c.name
        );
        assert!(
            !err.contains("panicked") && !err.contains("backtrace"),
            "{}: {err}",
            c.name
        );
        // the file at fault: the scenario, or the output folder
        let at_fault = if c.name == "unwritable output folder" {
            "a_file/out"
        } else {
            file.file_name().unwrap().to_str().unwrap()
        };
        assert!(err.contains(at_fault), "{}: names the file: {err}", c.name);
        for e in &c.expect {
            assert!(err.contains(e), "{}: expected `{e}` in: {err}", c.name);
        }
        // `check` rejects the same input the same way (except output-folder problems)
        if c.name != "unwritable output folder" {
            let mut check = vec!["check", argv[1]];
            let sets: Vec<&str> = c.extra.iter().map(String::as_str).collect();
            check.extend(sets);
            let out2 = cellflow(&check);
            assert_eq!(out2.status.code(), Some(2), "{}: check exit code", c.name);
        }
    }
}

#[test]
fn overrides_reach_the_resolved_scenario() {
    let dir = temp_dir("cli_set");
    let f = dir.join("s.ron");
    std::fs::write(&f, scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10")).unwrap();
    let out_dir = dir.join("out");
    let out = cellflow(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out_dir.to_str().unwrap(),
        "--set",
        "time.max_steps=4",
        "--set",
        "bodies[0].centre=(11.0, 5.0)",
        "--set",
        "time.stop=1e-2",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let resolved = std::fs::read_to_string(out_dir.join("scenario.ron")).unwrap();
    assert!(
        resolved.contains("max_steps: 4")
            && resolved.contains("centre: (11.0, 5.0)")
            && resolved.contains("stop: 1e-2")
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 4);
    assert_eq!(summary["status"], "done");
    // 11 µm in Seed units is 1.1e-5 m (the conversion and one step of a
    // cell at rest: round-off, 1e-12 m being 1e-7 of it)
    let cx = summary["cells"][0]["cx"].as_f64().unwrap();
    assert!((cx - 11e-6).abs() < 1e-12, "cx = {cx}");
    // the resolved scenario reproduces the run by itself
    let again = cellflow(&["check", out_dir.join("scenario.ron").to_str().unwrap()]);
    assert_eq!(again.status.code(), Some(0));
}

/// `--threads` past its stated maximum is bad input at once (100 000 hung
/// with nothing printed), for `run` and `validate`.
#[test]
fn a_thread_count_past_the_maximum_is_refused() {
    let dir = temp_dir("cli_threads");
    let f = dir.join("s.ron");
    std::fs::write(&f, scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10")).unwrap();
    for args in [
        vec!["run", f.to_str().unwrap(), "--quiet", "--threads", "100000"],
        vec!["run", f.to_str().unwrap(), "--quiet", "--threads", "0"],
        vec![
            "validate",
            "tank_treading",
            "--quick",
            "--threads",
            "100000",
        ],
    ] {
        let out = cellflow(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("expected a thread count from 1 to 1024"),
            "{args:?}: {err}"
        );
    }
}

/// A scenario path that is not a regular file is refused: a FIFO with no
/// writer blocked the read forever, a folder gave an OS error.
#[test]
fn a_scenario_that_is_not_a_regular_file_is_refused() {
    let dir = temp_dir("cli_fifo");
    let fifo = dir.join("pipe.ron");
    let _ = std::fs::remove_file(&fifo);
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    for path in [&fifo, &dir] {
        for cmd in ["check", "run"] {
            let out = cellflow(&[cmd, path.to_str().unwrap()]);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{cmd} {}: {err}",
                path.display()
            );
            assert!(
                err.contains("not a regular file") && err.contains(path.to_str().unwrap()),
                "{err}"
            );
        }
    }
}

/// A grid needing far more memory than the machine has is refused from its
/// estimate, before anything is allocated: `check` and `run` exit 2 naming
/// the estimate and the limit (before, `check` exited 0 and `run` aborted
/// with "memory allocation of 2560012800016 bytes failed", exit 134; an
/// attempt to allocate 300 PiB here would abort the same way). A
/// `--max-memory` below a small run's estimate refuses it too.
#[test]
fn a_run_too_large_for_the_memory_is_refused_before_it_allocates() {
    let dir = temp_dir("cli_memory");
    let huge = dir.join("huge.ron");
    std::fs::write(
        &huge,
        scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10").replace("h: 0.25", "h: 0.000001"),
    )
    .unwrap();
    let small = dir.join("small.ron");
    std::fs::write(&small, scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 10")).unwrap();
    let out = dir.join("out");
    for (args, limit) in [
        (
            vec!["check", huge.to_str().unwrap()],
            "the machine's memory",
        ),
        (
            vec![
                "run",
                huge.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            "the machine's memory",
        ),
        (
            vec![
                "run",
                small.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--max-memory",
                "1M",
            ],
            "--max-memory",
        ),
    ] {
        let r = cellflow(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("the run needs about") && err.contains(limit),
            "{args:?}: {err}"
        );
    }
    assert!(!out.join("manifest.json").exists(), "nothing was written");
    // a Direct factorisation is counted: a tall walled grid whose fields
    // take 1.8 GiB but whose Schur blocks (65 x-modes of 8193² complex)
    // take 65 GiB is refused before set-up, and the message says why
    let tall = dir.join("tall.ron");
    let text = "Scenario(name: \"tall\", domain: (size: (1.0, 64.0), h: 0.00390625, periodic: (true, false)),
        fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0)),
        systems: [StokesStep(solver: SOLVER)], time: (dt: 1e-3, max_steps: 2), outputs: (csv: None))";
    std::fs::write(&tall, text.replace("SOLVER", "Direct")).unwrap();
    let r = cellflow(&["check", tall.to_str().unwrap(), "--max-memory", "8G"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("of it a solver's factorisation (solver: Uzawa needs none)"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&r.stdout).contains("memory     about 66.8 GiB"));
    // the estimate is printed by check, and a limit above it passes
    let r = cellflow(&["check", small.to_str().unwrap(), "--max-memory", "1G"]);
    assert_eq!(r.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&r.stdout).contains("memory     about"));
    // a resume is sized from the folder's scenario before it is restored
    let r = cellflow(&[
        "run",
        small.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--steps",
        "5",
    ]);
    assert_eq!(r.status.code(), Some(0));
    let r = cellflow(&[
        "run",
        "--resume",
        out.to_str().unwrap(),
        "--quiet",
        "--max-memory",
        "1M",
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("scenario.ron") && err.contains("the run needs about"),
        "{err}"
    );
}

/// A time step past the explicit immersed-boundary estimate of a fluid
/// scenario is warned about by `check` and `run`, and refused with
/// `--strict` (exit 2). tank_treading at 10 times its 1e-5 ms (which
/// `validate` runs at 2e-5 and which blows up at 4e-5, the case the
/// estimate was fitted to): the warning gives the ratio, 3.6 times the
/// estimate of 2.8e-5 ms. Before, `check` exited 0 without a word (only
/// FreeDraining had an estimate) and the run failed at step 12.
#[test]
fn a_step_past_the_fluid_stability_estimate_is_warned_or_refused() {
    let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/tank_treading.ron");
    let f = f.to_str().unwrap();
    let r = cellflow(&["check", f, "--set", "time.dt=1e-4"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{err}");
    assert!(
        err.contains("warning")
            && err.contains("time.dt = 1.000e-7 s is 3.6 times the immersed boundary"),
        "{err}"
    );
    let r = cellflow(&["check", f, "--set", "time.dt=1e-4", "--strict"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("error") && err.contains("tank_treading.ron"),
        "{err}"
    );
    let dir = temp_dir("cli_strict");
    let out = dir.join("out");
    let r = cellflow(&[
        "run",
        f,
        "--set",
        "time.dt=1e-4",
        "--strict",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        !out.join("manifest.json").exists(),
        "refused before it starts"
    );
    // the scenario's own step and validate's 2e-5 ms pass without a word
    for dt in ["1e-5", "2e-5"] {
        let r = cellflow(&["check", f, "--set", &format!("time.dt={dt}"), "--strict"]);
        assert_eq!(
            r.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&r.stderr)
        );
        assert!(!String::from_utf8_lossy(&r.stderr).contains("warning"));
    }
}
