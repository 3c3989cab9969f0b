//! The scenarios and sweeps shipped with cellflow, built into the binary,
//! so that `validate` runs from any folder.

use std::path::Path;

/// The shipped scenarios the cases start from, built into the binary.
pub const SCENARIOS: &[(&str, &str)] = &[
    (
        "jeffery_circle",
        include_str!("../../scenarios/jeffery_circle.ron"),
    ),
    (
        "jeffery_ellipse",
        include_str!("../../scenarios/jeffery_ellipse.ron"),
    ),
    (
        "compound_vesicle_shear",
        include_str!("../../scenarios/compound_vesicle_shear.ron"),
    ),
    (
        "compound_vesicle_poiseuille",
        include_str!("../../scenarios/compound_vesicle_poiseuille.ron"),
    ),
    (
        "tank_treading",
        include_str!("../../scenarios/tank_treading.ron"),
    ),
    (
        "capillary_12",
        include_str!("../../scenarios/capillary_12.ron"),
    ),
    (
        "capillary_68",
        include_str!("../../scenarios/capillary_68.ron"),
    ),
];

/// The text of the shipped scenario whose file is named as `path`'s
/// (`scenarios/tank_treading.ron`, `../tank_treading.ron`).
pub fn scenario(path: &Path) -> Option<&'static str> {
    let stem = path.file_stem()?.to_str()?;
    SCENARIOS.iter().find(|(n, _)| *n == stem).map(|(_, t)| *t)
}

/// The shipped sweeps (`scenarios/sweeps/`), the run lists of `validate`.
pub const SWEEPS: &[(&str, &str)] = &[
    (
        "capillary",
        include_str!("../../scenarios/sweeps/capillary.ron"),
    ),
    (
        "capillary_68",
        include_str!("../../scenarios/sweeps/capillary_68.ron"),
    ),
    (
        "capillary_quick",
        include_str!("../../scenarios/sweeps/capillary_quick.ron"),
    ),
    (
        "compound_vesicle_poiseuille",
        include_str!("../../scenarios/sweeps/compound_vesicle_poiseuille.ron"),
    ),
    (
        "compound_vesicle_poiseuille_quick",
        include_str!("../../scenarios/sweeps/compound_vesicle_poiseuille_quick.ron"),
    ),
    (
        "compound_vesicle_shear",
        include_str!("../../scenarios/sweeps/compound_vesicle_shear.ron"),
    ),
    (
        "compound_vesicle_shear_quick",
        include_str!("../../scenarios/sweeps/compound_vesicle_shear_quick.ron"),
    ),
    (
        "tank_treading",
        include_str!("../../scenarios/sweeps/tank_treading.ron"),
    ),
    (
        "tank_treading_checks",
        include_str!("../../scenarios/sweeps/tank_treading_checks.ron"),
    ),
    (
        "tank_treading_implicit",
        include_str!("../../scenarios/sweeps/tank_treading_implicit.ron"),
    ),
    (
        "tank_treading_implicit_fig34",
        include_str!("../../scenarios/sweeps/tank_treading_implicit_fig34.ron"),
    ),
    (
        "tank_treading_quick",
        include_str!("../../scenarios/sweeps/tank_treading_quick.ron"),
    ),
];

#[cfg(test)]
mod tests {
    /// Every sweep file in scenarios/sweeps/ is built in, and nothing else.
    #[test]
    fn every_sweep_file_is_shipped() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps");
        let mut files: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
            .collect();
        files.sort();
        let mut shipped: Vec<String> = super::SWEEPS.iter().map(|s| s.0.to_string()).collect();
        shipped.sort();
        assert_eq!(files, shipped);
    }
}
