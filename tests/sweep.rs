//! Sweeps: a sweep file's points, its bad forms (exit 2, positioned), the
//! Slurm path run by a fake `sbatch`, and a sweep killed and run again.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// A Navier–Stokes channel with one cell: about a thousand steps a second,
/// CSV every 5 steps, a checkpoint every 10; `max_steps` per point.
fn channel() -> String {
    scenario(
        ONE_CELL,
        "OverlapCheck(every: 5)",
        "dt: 1e-5, max_steps: 20",
    )
    .replace(
        "fluid: FreeDraining(drag: 1.0),",
        "fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0)),",
    )
    .replace(
        "outputs: (csv: (every: Steps(5))),",
        "outputs: (csv: (every: Steps(5)), checkpoint: (every: Steps(10))),",
    )
}

/// Writes the base scenario and the sweep `text` into a fresh folder;
/// returns the sweep file.
fn sweep_file(name: &str, text: &str) -> PathBuf {
    let dir = temp_dir(name);
    std::fs::write(dir.join("base.ron"), channel()).unwrap();
    let f = dir.join("sweep.ron");
    std::fs::write(&f, text).unwrap();
    f
}

/// Three points over the cell's swelling ratio, 20 to 40 steps each.
const THREE: &str = r#"(
    scenario: "base.ron",
    axes: [
        Zip_placeholder
    ],
    combine: Zip,
    metrics: [
        Summary(name: "steps", field: "steps"),
        Last(name: "cx", file: "cells.csv", column: "cx", filter: ("cell", "0")),
        Mean(name: "angle", file: "cells.csv", column: "angle", last: 0.5, scale: 2.0),
        Summary(name: "gap", field: "counters.OverlapCheck.min_wall_gap.last"),
    ],
    plot: (x: "s", y: "cx"),
    slurm: (partition: "short", time: "00:05:00", memory: "1G", cpus: 1, extra: ["--account=test"]),
)"#;

fn three() -> String {
    THREE.replace(
        "Zip_placeholder",
        r#"Set(path: "bodies[0].swelling_ratio", values: [0.7, 0.8, 0.9], name: "s"),
        Set(path: "time.max_steps", values: [20, 30, 40])"#,
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The table without its wall-time column (the one thing that differs
/// between two runs of the same points).
fn table_without_wall_time(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    text.lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Zip takes the k-th values together, Product every combination with the
/// last axis fastest; points are named by their labels and carry the
/// sweep's sets before the axes'.
#[test]
fn axes_expand_by_zip_and_by_product() {
    let f = sweep_file("sweep_expand", &three());
    let out = f.parent().unwrap().join("zip");
    ok(&["sweep", s(&f), "--slurm", "--out", s(&out)]);
    let j = read_json(&out.join("sweep.json"));
    let folders: Vec<&str> = j["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["folder"].as_str().unwrap())
        .collect();
    assert_eq!(
        folders,
        [
            "s=0.7_max_steps=20",
            "s=0.8_max_steps=30",
            "s=0.9_max_steps=40"
        ]
    );
    let product = three()
        .replace("combine: Zip,", "sets: [\"time.dt=2e-5\"],")
        .replace("[20, 30, 40]", "[20, 30]");
    std::fs::write(&f, product).unwrap();
    let out = f.parent().unwrap().join("product");
    ok(&["sweep", s(&f), "--slurm", "--out", s(&out)]);
    let j = read_json(&out.join("sweep.json"));
    let points = j["points"].as_array().unwrap();
    let labels: Vec<String> = points
        .iter()
        .map(|p| format!("{}/{}", p["labels"][0], p["labels"][1]).replace('"', ""))
        .collect();
    assert_eq!(
        labels,
        ["0.7/20", "0.7/30", "0.8/20", "0.8/30", "0.9/20", "0.9/30"]
    );
    assert_eq!(
        points[3]["sets"],
        serde_json::json!([
            "time.dt=2e-5",
            "bodies[0].swelling_ratio=0.8",
            "time.max_steps=30"
        ])
    );
}

/// Each bad form exits 2 with one line naming the sweep file, the line and
/// column of the value at fault, its field and what was expected.
#[test]
fn bad_sweep_files_are_named_errors_with_exit_code_2() {
    let cases: &[(&str, String, &[&str])] = &[
        (
            "unknown path",
            three().replace("time.max_steps", "time.max_stepz"),
            &[
                "sweep.ron:5:",
                "axes[1].values[0]",
                "point 0",
                "unknown path",
                "max_stepz",
            ],
        ),
        (
            "bad value",
            three().replace("[0.7, 0.8, 0.9]", "[0.7, 1.8, 0.9]"),
            &[
                "sweep.ron:4:",
                "axes[0].values[1]",
                "point 1",
                "swelling_ratio",
            ],
        ),
        (
            "empty axis",
            three().replace("[0.7, 0.8, 0.9]", "[]"),
            &["sweep.ron:4:", "axes[0].values", "empty axis `s`"],
        ),
        (
            "unequal zip",
            three().replace("[20, 30, 40]", "[20, 30]"),
            &[
                "sweep.ron:5:",
                "axes[1]",
                "one length",
                "has 3 values",
                "has 2",
            ],
        ),
        (
            "unknown metric kind",
            three().replace("Last(name", "Final(name"),
            &["sweep.ron:10:", "Final", "Summary", "Last", "Mean"],
        ),
        (
            "unknown column",
            three().replace("column: \"cx\"", "column: \"cz\""),
            &[
                "sweep.ron:10:",
                "metrics[1].column",
                "no column `cz`",
                "tt_velocity",
            ],
        ),
        (
            "unknown summary field",
            three().replace("field: \"steps\"", "field: \"stepz\""),
            &[
                "metrics[0].field",
                "unknown summary.json field `stepz`",
                "wall_time",
            ],
        ),
        (
            "plot of no metric",
            three().replace("y: \"cx\"", "y: \"cy\""),
            &["plot.y", "`cy` is not a metric", "steps, cx, angle"],
        ),
        (
            "repeated value",
            three()
                .replace("[0.7, 0.8, 0.9]", "[0.7, 0.8, 0.7]")
                .replace("combine: Zip,", ""),
            &["axes[0].values[2]", "repeats a value"],
        ),
        (
            "no scenario",
            three().replace("base.ron", "nothing.ron"),
            &[
                "sweep.ron:2:15: scenario",
                "cannot read the scenario",
                "nothing.ron",
            ],
        ),
        (
            "mean over no fraction",
            three().replace("last: 0.5", "last: 0.0"),
            &["metrics[2].last", "fraction"],
        ),
    ];
    for (what, text, expect) in cases {
        let f = sweep_file("sweep_bad", text);
        let r = cellflow(&["sweep", s(&f), "--out", s(&f.parent().unwrap().join("out"))]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{what}: {err}");
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
        for e in *expect {
            assert!(err.contains(e), "{what}: `{e}` not in: {err}");
        }
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(
            !f.parent().unwrap().join("out").exists(),
            "{what}: nothing is written"
        );
    }
}

/// A fake `sbatch` that records its arguments, runs an array script once
/// per task with SLURM_ARRAY_TASK_ID set (printing a job id), and runs any
/// other script as it is.
const FAKE_SBATCH: &str = r#"#!/bin/bash
echo "$*" >> "$SBATCH_LOG"
script="${@: -1}"
array=$(sed -n 's/^#SBATCH --array=//p' "$script")
if [ -n "$array" ]; then
    for i in $(seq "${array%-*}" "${array#*-}"); do
        SLURM_ARRAY_TASK_ID=$i SLURM_CPUS_PER_TASK=1 bash "$script" || exit 1
    done
    echo "4242;cluster"
else
    bash "$script" || exit 1
    echo 4243
fi
"#;

/// `--slurm` writes a job array and a collecting job after it; run by a
/// fake sbatch, they give the table that `--jobs 2` gives.
#[test]
fn the_slurm_array_gives_the_table_of_a_local_sweep() {
    use std::os::unix::fs::PermissionsExt;
    let f = sweep_file("sweep_slurm", &three());
    let dir = f.parent().unwrap();
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::fs::write(bin.join("sbatch"), FAKE_SBATCH).unwrap();
    std::fs::set_permissions(bin.join("sbatch"), std::fs::Permissions::from_mode(0o755)).unwrap();
    let slurm = dir.join("slurm");
    let command = ok(&["sweep", s(&f), "--slurm", "--out", s(&slurm)]);
    assert!(
        !slurm.join("s=0.7_max_steps=20").exists(),
        "--slurm runs nothing"
    );
    let array = std::fs::read_to_string(slurm.join("sweep.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --partition=short",
        "#SBATCH --time=00:05:00",
        "#SBATCH --mem=1G",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --account=test",
        "#SBATCH --signal=B:TERM@300",
        "--point \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(
            array.contains(line),
            "`{line}` not in sweep.sbatch:\n{array}"
        );
    }
    let log = dir.join("sbatch.log");
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let r = Command::new("sh")
        .args(["-c", command.trim()])
        .env("PATH", path)
        .env("SBATCH_LOG", &log)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let calls = std::fs::read_to_string(&log).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    let abs = std::path::absolute(&slurm).unwrap();
    assert_eq!(
        calls,
        [
            format!("--parsable {}", abs.join("sweep.sbatch").display()),
            format!(
                "--dependency=afterok:4242 {}",
                abs.join("collect.sbatch").display()
            ),
        ]
    );
    let local = dir.join("local");
    ok(&["sweep", s(&f), "--jobs", "2", "--quiet", "--out", s(&local)]);
    let table = table_without_wall_time(&slurm);
    assert_eq!(table, table_without_wall_time(&local));
    // every point ran to its steps; the metrics are numbers
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(
        rows[0],
        "point,folder,s,max_steps,status,steps,cx,angle,gap"
    );
    for (k, steps) in [20, 30, 40].iter().enumerate() {
        let f: Vec<&str> = rows[k + 1].split(',').collect();
        assert_eq!(f[4], "done", "{}", rows[k + 1]);
        assert_eq!(f[5], steps.to_string());
        for x in &f[6..] {
            assert!(
                x.parse::<f64>().is_ok_and(f64::is_finite),
                "{}",
                rows[k + 1]
            );
        }
    }
    assert!(slurm.join("sweep.png").exists() && slurm.join("sweep.md").exists());
}

/// A sweep killed (SIGKILL) while its second point runs, then run again,
/// ends with every point once: the first is not rerun (its files
/// untouched), the second continues from its checkpoint to the bytes of an
/// uninterrupted sweep, the third runs.
#[test]
fn a_killed_sweep_run_again_finishes_every_point_once() {
    let text = three().replace("[20, 30, 40]", "[20, 2000, 30]");
    let f = sweep_file("sweep_killed", &text);
    let dir = f.parent().unwrap();
    let whole = dir.join("whole");
    ok(&["sweep", s(&f), "--quiet", "--out", s(&whole)]);
    let out = dir.join("killed");
    let mut child = Reaper(
        Command::new(env!("CARGO_BIN_EXE_cellflow"))
            .args(["sweep", s(&f), "--quiet", "--out", s(&out)])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let (first, second, third) = (
        out.join("s=0.7_max_steps=20"),
        out.join("s=0.8_max_steps=2000"),
        out.join("s=0.9_max_steps=30"),
    );
    let marker = second.join("checkpoint.bin");
    wait_until(&mut child, "the second point's checkpoint", || {
        marker.exists()
    });
    child.0.kill().unwrap();
    child.0.wait().unwrap();
    let summary = read_json(&second.join("summary.json"));
    assert_eq!(summary["status"], "running", "killed mid-run");
    assert!(!third.exists(), "the third point had not started");
    let first_files: Vec<Vec<u8>> = ["summary.json", "manifest.json", "cells.csv"]
        .iter()
        .map(|n| std::fs::read(first.join(n)).unwrap())
        .collect();
    let r = cellflow(&["sweep", s(&f), "--out", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(0), "{err}");
    assert!(
        err.contains("point 0 (s=0.7, max_steps=20): ended before, not run again"),
        "{err}"
    );
    for (k, n) in ["summary.json", "manifest.json", "cells.csv"]
        .iter()
        .enumerate()
    {
        assert_eq!(
            std::fs::read(first.join(n)).unwrap(),
            first_files[k],
            "{n} untouched"
        );
    }
    let manifest = read_json(&second.join("manifest.json"));
    assert_eq!(
        manifest["resumed"].as_array().unwrap().len(),
        1,
        "resumed once"
    );
    for p in [&first, &second, &third] {
        assert_eq!(read_json(&p.join("summary.json"))["status"], "done");
        for file in ["cells.csv", "domain.csv"] {
            let name = p.file_name().unwrap();
            assert_eq!(
                std::fs::read(p.join(file)).unwrap(),
                std::fs::read(whole.join(name).join(file)).unwrap(),
                "{}/{file}: the rows of an uninterrupted sweep, each once",
                name.to_string_lossy()
            );
        }
    }
    assert_eq!(
        table_without_wall_time(&out),
        table_without_wall_time(&whole)
    );
}

/// A point that fails is reported with its error and the others still
/// run; the sweep exits 1 and its table says which point and why. (The
/// failure here: the point's folder already holds another run.)
#[test]
fn a_failed_point_is_reported_and_the_others_run() {
    let f = sweep_file("sweep_failed", &three());
    let dir = f.parent().unwrap();
    let out = dir.join("out");
    let taken = out.join("s=0.8_max_steps=30");
    run_into(&dir.join("base.ron"), &taken, &[]);
    let before = std::fs::read(taken.join("cells.csv")).unwrap();
    let r = cellflow(&["sweep", s(&f), "--jobs", "2", "--out", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("point 1 (s=0.8, max_steps=30): failed: ")
            && err.contains("holds a run of another scenario"),
        "{err}"
    );
    assert!(err.contains("2 ended (0 before), 1 failed"), "{err}");
    assert_eq!(
        std::fs::read(taken.join("cells.csv")).unwrap(),
        before,
        "the other run is kept"
    );
    let table = table_without_wall_time(&out);
    let status: Vec<&str> = table
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(4).unwrap())
        .collect();
    assert_eq!(status, ["done", "holds another scenario", "done"]);
}

/// Every shipped sweep (scenarios/sweeps/) loads: each point's scenario
/// resolves, as `validate` and `cellflow sweep` need.
#[test]
fn every_shipped_sweep_loads() {
    let dir = temp_dir("sweep_shipped");
    let mut n = 0;
    for e in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/sweeps")).unwrap() {
        let f = e.unwrap().path();
        let out = dir.join(f.file_stem().unwrap());
        ok(&["sweep", s(&f), "--slurm", "--out", s(&out)]);
        assert!(out.join("sweep.json").exists());
        n += 1;
    }
    assert!(n >= 10, "{n} sweep files");
}

/// Points running at once that are estimated above the memory limit are
/// refused before any runs (exit 2, saying so); the estimate is each point's
/// own, kept from the sweep's load.
#[test]
fn a_sweep_too_large_for_the_memory_is_refused() {
    let f = sweep_file("sweep_memory", &three());
    let out = f.parent().unwrap().join("out");
    let r = cellflow(&[
        "sweep",
        s(&f),
        "--jobs",
        "2",
        "--max-memory",
        "1K",
        "--out",
        s(&out),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("2 points at once need about") && err.contains("use fewer --jobs"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is run");
}
