//! `cellflow validate` end to end on its quick tiers that take seconds:
//! the runs, the analysis, the Markdown and CSV tables and the plot, and
//! the agreement the table reports. (The quick tiers of minutes and the
//! full validations are run by hand: VALIDATION.md.)

mod common;
use common::*;

/// `validate jeffery_circle --quick` into `<temp>/<name>/out`, which it returns.
fn circle_quick(name: &str) -> std::path::PathBuf {
    let out = temp_dir(name).join("out");
    ok(&[
        "validate",
        "jeffery_circle",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    out
}

/// `validate jeffery_circle --quick`: the rotation rate of a circle between
/// walls, a = 0.1 and 0.15 at h = 1/32 and 1/64. Every row within 1 % of
/// the confined Stokes reference (measured −0.52 %, +0.00 %, +0.55 %,
/// −0.05 %: the collocation on grids this coarse; the verdict column says
/// `pass` for the rows within its ±0.5 % and names |ω| for the two
/// others); a rotation rate off by
/// the confinement's own effect (the unbounded 1, 1.3 % from a = 0.15's
/// reference 0.98747) fails at a = 0.15.
#[test]
fn validate_jeffery_circle_quick_end_to_end() {
    let out = circle_quick("validate_circle");
    for f in ["jeffery_circle.md", "jeffery_circle.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("jeffery_circle.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let verdicts: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col("verdict")).unwrap())
        .collect();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    for (r, verdict) in rows.iter().zip(&verdicts) {
        let (measured, reference) = (r[col("omega_scaled")], r[col("reference")]);
        // the verdict is the table's stated ±0.5 %
        let within = (measured / reference - 1.0).abs() <= 0.005;
        assert_eq!(*verdict, if within { "pass" } else { "fail: |ω|" }, "{csv}");
        assert!(
            (measured / reference - 1.0).abs() < 0.01,
            "a = {}, h = {}: {measured} against {reference}",
            r[col("a")],
            r[col("h")]
        );
        assert_eq!(r[col("rel_error")], measured / reference - 1.0);
    }
}

/// The other cases' harness end to end, each run capped at 30 steps
/// (`--steps`, the tier that fits the test suite; their quick tiers take
/// 1.5 to 7.5 minutes and are run by hand): every run folder of the quick
/// tier runs its 30 steps, and the case writes its Markdown and CSV tables,
/// a row per run, and its plot. This catches a case whose run list, runs,
/// analysis or writing fails (as the capillary and compound cases did when
/// their sweeps were missing from the binary); the numbers of 30 steps are
/// not checked.
#[test]
fn validate_harness_runs_every_case_end_to_end() {
    let dir = temp_dir("validate_harness");
    for (case, runs, table) in [
        ("jeffery_ellipse", 3, "jeffery_ellipse"),
        ("compound_vesicle_shear", 2, "compound_vesicle_shear"),
        (
            "compound_vesicle_poiseuille",
            4,
            "compound_vesicle_poiseuille",
        ),
        ("tank_treading", 4, "tank_treading"),
        ("capillary", 3, "capillary"),
    ] {
        let out = dir.join(case);
        ok(&[
            "validate",
            case,
            "--quick",
            "--steps",
            "30",
            "--out",
            out.to_str().unwrap(),
        ]);
        let folders = cellflow_run_folders(&out);
        assert_eq!(folders.len(), runs, "{case}: {folders:?}");
        for f in &folders {
            assert_eq!(
                read_json(&f.join("summary.json"))["steps"],
                30,
                "{}",
                f.display()
            );
        }
        let csv = std::fs::read_to_string(out.join(format!("{table}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), 1 + runs, "{case}:\n{csv}");
        for ext in ["md", "png"] {
            assert!(
                out.join(format!("{table}.{ext}")).is_file(),
                "{case}: {table}.{ext}"
            );
        }
    }
}

/// The run folders (holding manifest.json) directly under `dir`.
fn cellflow_run_folders(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("manifest.json").is_file())
        .collect();
    v.sort();
    v
}

/// `--publish` copies a case's tables and plots into docs/validation/<case>/
/// of the repository with their provenance (this build, the run folders'
/// builds): here the quick tier's results (the command line publishes
/// full runs only) into a folder standing in for a repository.
#[test]
fn publish_copies_the_tables_and_plot_with_their_provenance() {
    let out = circle_quick("validate_publish");
    let dir = out.parent().unwrap().to_path_buf();
    let repo = dir.join("repo");
    std::fs::create_dir_all(repo.join("docs")).unwrap();
    static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let opts = cellflow::cli::validate::Options::new(out.clone(), true, None, &STOP);
    let files = cellflow::cli::validate::publish::publish("jeffery_circle", &opts, &repo).unwrap();
    let dest = repo.join("docs/validation/jeffery_circle");
    for f in [
        "jeffery_circle.md",
        "jeffery_circle.csv",
        "jeffery_circle.png",
    ] {
        assert_eq!(
            std::fs::read(dest.join(f)).unwrap(),
            std::fs::read(out.join(f)).unwrap(),
            "{f}"
        );
    }
    assert_eq!(files.len(), 4, "{files:?}");
    let note = std::fs::read_to_string(dest.join("PROVENANCE.md")).unwrap();
    assert!(
        note.contains(&format!("build {}", cellflow::BUILD)),
        "{note}"
    );
    // a folder that is not a repository's root is refused, naming docs/
    let err = cellflow::cli::validate::publish::publish("jeffery_circle", &opts, &dir).unwrap_err();
    assert!(err.contains("no docs/ folder"), "{err}");
}

/// `--publish` is refused before anything runs where it could not write
/// (no docs/ in the working folder) and with a partial case (`--quick`).
#[test]
fn publish_is_refused_up_front() {
    let dir = temp_dir("validate_publish_refused");
    let r = cellflow_in(&dir, &["validate", "jeffery_circle", "--publish"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no docs/ folder"), "{err}");
    assert!(!dir.join("out").exists(), "nothing ran");
    let r = cellflow_in(
        &dir,
        &["validate", "jeffery_circle", "--publish", "--quick"],
    );
    assert_eq!(r.status.code(), Some(2));
}

/// Kept runs (`--keep`): a case's run folders copied into the repository
/// and taken back on a machine whose output folder lacks them. Here the
/// quick tank-treading runs capped at 30 steps (the command line keeps the
/// full runs only). Taken back, an ended run is not run again: its
/// manifest and series are byte for byte the original's, and so is the
/// table, with each run's wall time (which a run made again would
/// change); its checkpoint holds the run's bodies, clock and counters,
/// its grid fields zeroed (what an ended run's kept copy leaves out), and
/// `run --resume` refuses to extend it. A run
/// kept after an interruption and taken back continues from the kept step
/// (its manifest records the resume) to the series of the uninterrupted
/// run, byte for byte.
#[test]
fn kept_runs_are_taken_back_instead_of_run_again() {
    use cellflow::cli::validate::{Options, folders, kept, run};
    use std::sync::atomic::{AtomicBool, Ordering};
    static GO: AtomicBool = AtomicBool::new(false);
    static CUT: AtomicBool = AtomicBool::new(false);
    let dir = temp_dir("validate_kept");
    let registry = cellflow::prelude::Registry::builtin();
    let opts = |out: &str, stop: &'static AtomicBool, kept: Option<&std::path::Path>| {
        let mut o = Options::new(dir.join(out), true, None, stop);
        o.steps = Some(30);
        o.kept = kept.map(std::path::Path::to_path_buf);
        o
    };
    let first = opts("first", &GO, None);
    run("tank_treading", &first, &registry).unwrap();
    let names = folders("tank_treading", &first, &registry).unwrap();
    assert_eq!(names.len(), 4, "{names:?}");
    let store = dir.join("repo/docs/validation/tank_treading/runs");
    let done = kept::keep(&first.out, &names, &store).unwrap();
    assert_eq!(done.len(), 4);
    assert!(done.iter().all(|k| k.step == 30 && k.ended && k.bytes > 0));

    let again = opts("again", &GO, Some(&store));
    run("tank_treading", &again, &registry).unwrap();
    for f in &names {
        for file in ["manifest.json", "cells.csv"] {
            let read = |out: &std::path::Path| std::fs::read(out.join(f).join(file)).unwrap();
            assert!(read(&again.out) == read(&first.out), "{f}/{file} differs");
        }
        let state =
            |out: &std::path::Path| cellflow::output::checkpoint::read(&out.join(f)).unwrap().1;
        let (was, is) = (state(&first.out), state(&again.out));
        let names: Vec<&str> = was.names().collect();
        let left_out = cellflow::output::checkpoint::FIELDS_LEFT_OUT;
        let kept: Vec<&str> = is.names().filter(|n| *n != left_out).collect();
        assert_eq!(names, kept);
        // marked, so that it is not continued with zero fields
        let err = cellflow::output::checkpoint::resume(&again.out.join(f), 1, &registry)
            .err()
            .unwrap();
        assert!(err.contains("fluid fields left out"), "{err}");
        for name in names {
            let (a, b) = (was.get(name).unwrap(), is.get(name).unwrap());
            if name.starts_with("fluid.") {
                assert!(
                    b.iter().all(|x| *x == 0.0) && a.iter().any(|x| *x != 0.0),
                    "{name}"
                );
            } else if name.starts_with("cell.")
                || name.starts_with("counter.")
                || name.starts_with("clock")
            {
                assert!(a == b, "{f}: {name}");
            }
        }
    }
    assert_eq!(
        std::fs::read(again.out.join("tank_treading.csv")).unwrap(),
        std::fs::read(first.out.join("tank_treading.csv")).unwrap()
    );

    // interrupted before its first step, the first run keeps a checkpoint
    // (at step 0: still a resume, which a run started over would not log)
    CUT.store(true, Ordering::SeqCst);
    let cut = opts("cut", &CUT, None);
    assert!(run("tank_treading", &cut, &registry).is_err());
    let store = dir.join("repo2/runs");
    let done = kept::keep(&cut.out, &names, &store).unwrap();
    assert_eq!(done.len(), 1);
    let (f, step) = (&done[0].folder, done[0].step);
    assert!(!done[0].ended && step < 30, "step {step}");
    CUT.store(false, Ordering::SeqCst);
    let resumed = opts("resumed", &CUT, Some(&store));
    run("tank_treading", &resumed, &registry).unwrap();
    let manifest = read_json(&resumed.out.join(f).join("manifest.json"));
    let log = manifest["resumed"].as_array().unwrap();
    assert_eq!(log.len(), 1, "{f}: {manifest}");
    assert!(
        log[0].as_str().unwrap().contains(&format!("step {step}")),
        "{manifest}"
    );
    assert_eq!(
        std::fs::read(resumed.out.join(f).join("cells.csv")).unwrap(),
        std::fs::read(first.out.join(f).join("cells.csv")).unwrap(),
        "{f}"
    );
}

/// `--keep` outside a repository's root is refused naming docs/, before
/// anything is read; with nothing checkpointed it says so and fails; it
/// keeps only a case's own full runs (not with --quick).
#[test]
fn keep_is_refused_where_it_has_nothing_to_keep() {
    let dir = temp_dir("validate_keep_refused");
    let r = cellflow_in(&dir, &["validate", "tank_treading", "--keep"]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("no docs/ folder"), "{err}");
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    let r = cellflow_in(&dir, &["validate", "tank_treading", "--keep"]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("has a checkpoint yet"), "{err}");
    assert!(!dir.join("docs/validation").exists());
    let r = cellflow_in(&dir, &["validate", "tank_treading", "--keep", "--quick"]);
    assert_eq!(r.status.code(), Some(2));
}
