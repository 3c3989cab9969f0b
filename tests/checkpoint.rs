//! Checkpoint and resume: a run stopped (cleanly or killed) and continued
//! with `run --resume` writes the same bytes as one that was never stopped;
//! a folder that cannot be resumed is bad input with a clear message.

mod common;
use common::*;

use std::path::{Path, PathBuf};

/// Two cells in a sheared Navier–Stokes channel, CSV every 7 steps (so a
/// stop between samples leaves a final row that the resumed run must drop),
/// PNG frames every 40; a `SteadyState` detector with windows of 10 steps
/// and tolerances it never meets (its window sums are carried state).
fn cells_ns(max_steps: u64) -> String {
    scenario(
        r#"Cell(material: "rbc", radius: 2.0, nodes: 50, swelling_ratio: 0.7, centre: (6.0, 5.0), angle: 0.3),
    Cell(material: "rbc", radius: 1.8, nodes: 40, centre: (14.0, 5.0), stretch: (1.2, 0.8))"#,
        "SteadyState(window: 1e-4, windows: 2, angle_tolerance: 1e-12, velocity_tolerance: 1e-12)",
        &format!("dt: 1e-5, max_steps: {max_steps}"),
    )
    .replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
    )
    .replace(
        "outputs: (csv: (every: Steps(5))),",
        "outputs: (csv: (every: Steps(7)), png: (every: Steps(40), width: 200), checkpoint: (every: Steps(20))),",
    )
}

/// A rigid ellipse turning in Couette flow between walls (Stokes, DLM/FD):
/// the multipliers' warm start and the pressure history are carried state.
fn ellipse_stokes(max_steps: u64) -> String {
    format!(
        r#"Scenario(
    name: "ellipse",
    domain: (size: (2.0, 1.0), h: 0.03125, periodic: (true, false)),
    fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0)),
    systems: [StokesStep(tolerance: 1e-6, max_iterations: 3000)],
    bodies: [Particle(shape: Ellipse(semi_major: 0.2, semi_minor: 0.1), centre: (1.0, 0.5), angle: 0.7, density: 1.0)],
    time: (dt: 0.01, max_steps: {max_steps}),
    outputs: (csv: (every: Steps(3)), checkpoint: (every: Steps(10))),
)"#
    )
}

/// A disk carried along x by Poiseuille flow (`Direct`): it moves about
/// h/4 a step, so its multiplier preconditioner's reference geometry
/// (`fluid::exact_block`) changes every step or so and comes round again
/// every two columns, at another anchor.
fn disk_poiseuille(max_steps: u64) -> String {
    format!(
        r#"Scenario(
    name: "disk",
    domain: (size: (4.0, 1.0), h: 0.03125, periodic: (true, false)),
    fluid: Stokes(viscosity: 1.0, flow: Poiseuille(centre_speed: 1.0)),
    systems: [StokesStep(solver: Direct, tolerance: 1e-8, max_iterations: 3000)],
    bodies: [Particle(shape: Disk(radius: 0.2), centre: (2.0, 0.4), density: 1.0)],
    time: (dt: 0.01, max_steps: {max_steps}),
    outputs: (csv: (every: Steps(3)), checkpoint: (every: Steps(10))),
)"#
    )
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let f = dir.join("s.ron");
    std::fs::write(&f, text).unwrap();
    f
}

/// The files of `a` and `b` that must agree byte for byte.
fn assert_same_outputs(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(x.len() > 200, "{f} has rows");
        assert!(
            x == y,
            "{f} differs between the resumed and the uninterrupted run"
        );
    }
}

fn resume_after_stop(
    name: &str,
    text: impl Fn(u64) -> String,
    stop: u64,
    total: u64,
    files: &[&str],
) {
    let dir = temp_dir(name);
    let full = dir.join("full");
    let part = dir.join("part");
    let f = write(&dir, &text(total));
    run_into(&f, &full, &[]);
    // the same scenario stopped early by --steps, then resumed to its end
    run_into(&f, &part, &["--steps", &stop.to_string()]);
    ok(&["run", "--resume", part.to_str().unwrap(), "--quiet"]);
    assert_same_outputs(&full, &part, files);
    let summary = read_json(&part.join("summary.json"));
    assert_eq!(summary["steps"].as_u64(), Some(total));
    let manifest = read_json(&part.join("manifest.json"));
    assert_eq!(manifest["resumed"].as_array().map(Vec::len), Some(1));
    // the resume names the build that continued the run, as the start does
    let build = manifest["build"].as_str().unwrap();
    assert_eq!(build, cellflow::BUILD);
    assert!(
        manifest["resumed"][0]
            .as_str()
            .unwrap()
            .ends_with(&format!("build {build}"))
    );
    // the counters (solver iterations, window means) continue exactly
    let full_summary = read_json(&full.join("summary.json"));
    assert_eq!(summary["counters"], full_summary["counters"]);
}

#[test]
fn a_stopped_navier_stokes_run_resumes_to_the_same_bytes() {
    // stop at 45: not a CSV step (7), not a checkpoint step (20); frames
    // are named by step, so the one drawn at the stop (45) stays beside
    // those of the uninterrupted run (0, 40, 80, 120), which are the same
    resume_after_stop(
        "resume_ns",
        cells_ns,
        45,
        120,
        &[
            "cells.csv",
            "domain.csv",
            "png/step_00000080.png",
            "png/step_00000120.png",
        ],
    );
    let png = Path::new(env!("CARGO_TARGET_TMPDIR")).join("resume_ns/part/png");
    let mut names: Vec<String> = std::fs::read_dir(&png)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [0, 40, 45, 80, 120].map(|k| format!("step_{k:08}.png")),
        "the frames of the interrupted and resumed run"
    );
}

#[test]
fn a_stopped_particle_run_resumes_to_the_same_bytes() {
    resume_after_stop(
        "resume_particle",
        ellipse_stokes,
        16,
        40,
        &["particles.csv", "domain.csv"],
    );
}

/// The resumed run starts with no multiplier factors kept and factors the
/// reference geometries it meets where it meets them, at other anchors than
/// the uninterrupted run did; the factors are the same to the bit (built at
/// the anchor's canonical place), and so are the series. Built where the
/// geometry was met instead, the resumed series differ (seeded).
#[test]
fn a_carried_particle_run_resumes_to_the_same_bytes() {
    resume_after_stop(
        "resume_carried",
        disk_poiseuille,
        20,
        40,
        &["particles.csv", "domain.csv"],
    );
}

/// `run SCENARIO --out OUT` in the background, returned once its first
/// checkpoint is written.
fn spawn_until_checkpoint(scenario: &Path, out: &Path) -> Reaper {
    let mut child = spawn_run(scenario, out);
    let ckpt = out.join("checkpoint.bin");
    wait_until(&mut child, "its first checkpoint", || ckpt.exists());
    child
}

/// The step of the last complete row of CSV file `path` (0 for none).
fn last_row_step(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let complete = text.rsplit_once('\n').map_or("", |(rows, _)| rows);
    complete
        .lines()
        .skip(1)
        .last()
        .and_then(|r| r.split(',').nth(1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

/// The step a checkpoint file is at (its JSON header, the second line).
fn checkpoint_step(ckpt: &Path) -> u64 {
    let text = std::fs::read(ckpt).unwrap();
    let header: serde_json::Value =
        serde_json::from_slice(text.split(|b| *b == b'\n').nth(1).unwrap()).unwrap();
    header["step"].as_u64().unwrap()
}

/// SIGKILL leaves rows past the last checkpoint; the resumed run cuts them
/// back and rewrites them identically. The run is frozen (SIGSTOP) to look
/// at its files, and killed only once cells.csv holds a row past the
/// checkpoint's step (else let go on, SIGCONT, and looked at again), so
/// the rows to cut back are there by construction, not by timing.
#[test]
fn a_killed_run_resumes_from_its_last_checkpoint_to_the_same_bytes() {
    let dir = temp_dir("resume_killed");
    let total = 400;
    let f = write(&dir, &cells_ns(total));
    let full = dir.join("full");
    run_into(&f, &full, &[]);
    let part = dir.join("part");
    let mut child = spawn_until_checkpoint(&f, &part);
    let (ckpt, csv) = (part.join("checkpoint.bin"), part.join("cells.csv"));
    let (pid, mut frozen) = (child.id(), false);
    wait_until(&mut child, "a row past the checkpoint", || {
        if frozen {
            signal(pid, "-CONT");
        }
        signal(pid, "-STOP");
        frozen = true;
        last_row_step(&csv) > checkpoint_step(&ckpt)
    });
    child.kill().unwrap();
    child.wait().unwrap();
    let at = checkpoint_step(&ckpt);
    let past = last_row_step(&csv);
    assert!(
        at < past && past < total,
        "killed before the end with rows past the checkpoint (checkpoint at step {at}, last row {past})"
    );
    ok(&["run", "--resume", part.to_str().unwrap(), "--quiet"]);
    assert_same_outputs(&full, &part, &["cells.csv", "domain.csv"]);
}

/// SIGTERM (what `kill`, `docker stop` and Slurm's time limit send) stops
/// a run as Ctrl-C does: after the current step, with a checkpoint and the
/// summary `interrupted`, exit 143 (128 + 15); the resumed run then writes
/// the bytes of one that was never stopped. Before, SIGTERM killed the
/// process at once (exit 143 too, but no checkpoint past the schedule's, the
/// summary `running` and run.lock left behind).
#[test]
fn a_terminated_run_stops_cleanly_and_resumes_to_the_same_bytes() {
    let dir = temp_dir("resume_terminated");
    let total = 400;
    let f = write(&dir, &cells_ns(total));
    let full = dir.join("full");
    run_into(&f, &full, &[]);
    let part = dir.join("part");
    let mut child = spawn_until_checkpoint(&f, &part);
    let sent = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    assert_eq!(child.wait().unwrap().code(), Some(143));
    let summary = read_json(&part.join("summary.json"));
    assert_eq!(summary["status"], "interrupted");
    let steps = summary["steps"].as_u64().unwrap();
    assert!(steps < total, "stopped before the end (step {steps})");
    // the stop wrote a checkpoint at the step it stopped at
    assert_eq!(checkpoint_step(&part.join("checkpoint.bin")), steps);
    assert!(!part.join("run.lock").exists(), "the lock is removed");
    ok(&["run", "--resume", part.to_str().unwrap(), "--quiet"]);
    assert_same_outputs(&full, &part, &["cells.csv", "domain.csv"]);
}

/// One process at a time in a run folder: while a run is going, resuming
/// its folder or starting another run into it is refused (exit 2, naming
/// the folder and the process) and `status` says it runs; once it is killed
/// (SIGKILL) `status` says `running, no process`, the resume takes the folder
/// over, and its end removes the lock.
#[test]
fn a_live_run_keeps_its_folder_to_itself() {
    let dir = temp_dir("resume_busy");
    let f = write(&dir, &cells_ns(1_000_000));
    let part = dir.join("part");
    let mut child = spawn_until_checkpoint(&f, &part);
    let ckpt = part.join("checkpoint.bin");
    let p = part.to_str().unwrap();
    let busy = format!("in use by process {}", child.id());
    for args in [
        vec!["run", "--resume", p, "--quiet"],
        vec!["run", f.to_str().unwrap(), "--out", p, "--quiet"],
    ] {
        let r = cellflow(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(p) && err.contains(&busy), "{args:?}: {err}");
    }
    let status = |want: &str| {
        let r = cellflow(&["status", p]);
        let out = String::from_utf8_lossy(&r.stdout);
        assert!(out.contains(&format!("| {want} |")), "want {want}:\n{out}");
    };
    status("running");
    child.kill().unwrap();
    child.wait().unwrap();
    status("running, no process");
    let at = checkpoint_step(&ckpt);
    let until = (at + 20).to_string();
    ok(&["run", "--resume", p, "--quiet", "--steps", &until]);
    assert!(
        !part.join("run.lock").exists(),
        "the lock is removed at the end"
    );
    status("done");
}

/// Fifty runs started together into one folder: exactly one runs, the
/// other 49 are refused (exit 2: the folder in use, or, once the run has
/// ended, holding a run). The lock is an exclusive flock, so this holds by
/// construction; before, a just-created, still-empty run.lock was taken as
/// stale and deleted, and two of about 35 simultaneous starts both ran.
/// Each start ends by itself (the run is 20 000 free-draining steps, under
/// a second), so the test waits for all of them, with no clock.
#[test]
fn of_fifty_simultaneous_starts_on_one_folder_exactly_one_runs() {
    let dir = temp_dir("lock_race");
    let f = write(&dir, &scenario(ONE_CELL, "", "dt: 1e-7, max_steps: 20000"));
    let out = dir.join("out");
    let children: Vec<Reaper> = (0..50)
        .map(|_| spawn_run_with(&f, &out, std::process::Stdio::piped()))
        .collect();
    let (mut ran, mut refused) = (0, 0);
    for mut c in children {
        let mut err = String::new();
        std::io::Read::read_to_string(c.stderr.as_mut().unwrap(), &mut err).unwrap();
        match c.wait().unwrap().code() {
            Some(0) => ran += 1,
            Some(2) if err.contains("in use by") || err.contains("holds a run") => refused += 1,
            other => panic!("a start ended with {other:?}: {err}"),
        }
    }
    assert_eq!((ran, refused), (1, 49), "one run, the others refused");
}

/// A checkpoint damaged by one flipped bit is refused (exit 2, naming the
/// section that fails its checksum) rather than resumed; before, a flip in
/// the data resumed with exit 0, a `done` run and wrong numbers.
#[test]
fn a_damaged_checkpoint_is_refused_naming_its_section() {
    let dir = temp_dir("resume_damaged");
    let f = write(&dir, &ellipse_stokes(20));
    let out = dir.join("out");
    run_into(&f, &out, &["--steps", "10"]);
    let ckpt = out.join("checkpoint.bin");
    let clean = std::fs::read(&ckpt).unwrap();
    // a bit in the middle of the data (past the three header lines)
    let data = clean
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .nth(2)
        .unwrap()
        .0
        + 1;
    let mut bad = clean.clone();
    let k = data + (clean.len() - data) / 2;
    bad[k] ^= 0x10;
    std::fs::write(&ckpt, &bad).unwrap();
    let r = cellflow(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("checkpoint.bin")
            && err.contains("section `")
            && err.contains("fails its checksum"),
        "{err}"
    );
    // the same file undamaged resumes
    std::fs::write(&ckpt, &clean).unwrap();
    ok(&["run", "--resume", out.to_str().unwrap(), "--quiet"]);
}

/// A full disk, simulated by a file-size limit with SIGXFSZ ignored (so a
/// write past it fails with EFBIG, as ENOSPC does): the run exits 1 naming
/// the file, the summary says `failed`, cells.csv keeps every complete row
/// and no half one, the last checkpoint is kept, and resuming from it (the
/// limit lifted) gives the bytes of a run never stopped. Before, the error
/// named no file, cells.csv ended in a half row and the summary said
/// `running`. Temporaries of a dead process found in the folder are
/// removed by the next process that opens it; a live process's are kept.
#[test]
fn a_full_disk_fails_the_run_naming_the_file_and_losing_nothing() {
    let dir = temp_dir("full_disk");
    let text = scenario(ONE_CELL, "", "dt: 1e-6, max_steps: 3000").replace(
        "outputs: (csv: (every: Steps(5))),",
        "outputs: (csv: (every: Steps(1)), checkpoint: (every: Steps(50))),",
    );
    let f = write(&dir, &text);
    let full = dir.join("full");
    run_into(&f, &full, &[]);
    let part = dir.join("part");
    // 400 KiB: above the checkpoint (about 110 kB), below cells.csv's 450 kB
    let limited = std::process::Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 400; exec {} run {} --quiet --out {}",
            env!("CARGO_BIN_EXE_cellflow"),
            f.display(),
            part.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&limited.stderr);
    assert_eq!(limited.status.code(), Some(1), "{err}");
    let csv = part.join("cells.csv");
    assert!(err.contains(csv.to_str().unwrap()), "names the file: {err}");
    let summary = read_json(&part.join("summary.json"));
    let failed = summary["status"]["failed"].as_str().unwrap_or_default();
    assert!(failed.contains("cells.csv"), "{summary}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert!(rows.ends_with('\n'), "no half row");
    let columns = rows.lines().next().unwrap().split(',').count();
    assert!(
        rows.lines().all(|r| r.split(',').count() == columns),
        "every row whole"
    );
    let at = checkpoint_step(&part.join("checkpoint.bin"));
    assert!(
        at > 0 && at < 3000,
        "the last checkpoint is kept (step {at})"
    );
    // temporaries: a dead process's go, this (live) process's stay
    let dead = part.join(".checkpoint.4194303-0.tmp.bin");
    let live = part.join(format!(".checkpoint.{}-0.tmp.bin", std::process::id()));
    std::fs::write(&dead, b"half").unwrap();
    std::fs::write(&live, b"half").unwrap();
    ok(&["run", "--resume", part.to_str().unwrap(), "--quiet"]);
    assert!(
        !dead.exists() && live.exists(),
        "only the dead process's temporary is removed"
    );
    std::fs::remove_file(&live).unwrap();
    assert_same_outputs(&full, &part, &["cells.csv", "domain.csv"]);
}

#[test]
fn resume_refuses_a_folder_it_cannot_continue() {
    let dir = temp_dir("resume_bad");
    // no run there at all
    let r = cellflow(&["run", "--resume", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("scenario.ron"), "{err}");
    // a run whose scenario.ron was edited after the checkpoint
    let f = write(&dir, &ellipse_stokes(5));
    let out = dir.join("out");
    run_into(&f, &out, &[]);
    let s = out.join("scenario.ron");
    let edited = std::fs::read_to_string(&s)
        .unwrap()
        .replace("angle: 0.7", "angle: 0.8");
    std::fs::write(&s, edited).unwrap();
    let r = cellflow(&["run", "--resume", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("was written for scenario"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    // --resume takes no scenario file
    let r = cellflow(&[
        "run",
        f.to_str().unwrap(),
        "--resume",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
}
