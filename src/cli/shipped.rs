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
        "tank_treading",
        include_str!("../../scenarios/sweeps/tank_treading.ron"),
    ),
    (
        "tank_treading_checks",
        include_str!("../../scenarios/sweeps/tank_treading_checks.ron"),
    ),
    (
        "tank_treading_quick",
        include_str!("../../scenarios/sweeps/tank_treading_quick.ron"),
    ),
];
