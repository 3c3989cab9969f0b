//! `cellflow validate` end to end on its quick tiers that take seconds:
//! the runs, the analysis, the Markdown and CSV tables and the plot, and
//! the agreement the table reports. (The quick tiers of minutes and the
//! full validations are run by hand: VALIDATION.md.)

mod common;
use common::*;

/// `validate jeffery_circle --quick`: the rotation rate of a circle between
/// walls, a = 0.1 and 0.15 at h = 1/32 and 1/64. Every row within 1 % of
/// the confined Stokes reference (measured −0.52 %, +0.00 %, +0.55 %,
/// −0.05 %: the collocation on grids this coarse); a rotation rate off by
/// the confinement's own effect (the unbounded 1, 1.3 % from a = 0.15's
/// reference 0.98747) fails at a = 0.15.
#[test]
fn validate_jeffery_circle_quick_end_to_end() {
    let dir = temp_dir("validate_circle");
    let out = dir.join("out");
    ok(&[
        "validate",
        "jeffery_circle",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    for f in ["jeffery_circle.md", "jeffery_circle.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("jeffery_circle.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4, "{csv}");
    for r in &rows {
        let (measured, reference) = (r[col("omega_scaled")], r[col("reference")]);
        assert!(
            (measured / reference - 1.0).abs() < 0.01,
            "a = {}, h = {}: {measured} against {reference}",
            r[col("a")],
            r[col("h")]
        );
        assert_eq!(r[col("rel_error")], measured / reference - 1.0);
    }
}
