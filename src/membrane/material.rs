//! The elastic constants of a membrane.

use serde::Serialize;

/// Elastic constants of a membrane, SI (energies per unit thickness, so N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Material {
    /// k_l \[N\], eq. 3.2.6
    pub stretch_stiffness: f64,
    /// k_b \[N\], eq. 3.2.7
    pub bending_stiffness: f64,
    /// k_s \[N\], eq. 3.2.9
    pub area_stiffness: f64,
}
