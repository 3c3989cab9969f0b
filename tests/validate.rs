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
