//! The membrane force kernels: each adds −∂E/∂r of one energy to a force
//! slice and returns the energy (docs/method.md §3).
//!
//! - [`spring_force`]: E_l = k_l/2 · Σ_i ((l_i − l0)/l0)², l_i = |r_{i+1} − r_i| (eq. 3.2.6);
//! - [`bending_force`]: E_b = k_b/2 · Σ_i tan²(θ_i/2), θ_i the turning angle
//!   between a = r_i − r_{i−1} and b = r_{i+1} − r_i, with
//!   tan(θ/2) = (a×b)/(|a||b| + a·b) (eq. 3.2.7);
//! - [`area_penalty`]: Γ_s = k_s/2 · ((s − se)/se)², s by the shoelace formula,
//!   ∂s/∂r_i = ½ (y_{i+1} − y_{i−1}, x_{i−1} − x_{i+1}) (eq. 3.2.9).
//!
//! They are plain functions on slices so that the systems (`SpringForce`,
//! `BendingForce`, `AreaPenalty`), the rest-shape generator and the tests
//! share one formula. Each only adds to `forces`.

use glam::DVec2;

use super::geometry::polygon_area;

/// Adds −∂E_l/∂r to `forces` and returns E_l \[N\].
pub fn spring_force(
    positions: &[DVec2],
    rest_length: f64,
    stiffness: f64,
    forces: &mut [DVec2],
) -> f64 {
    let n = positions.len();
    let inv_l0 = 1.0 / rest_length;
    let mut energy = 0.0;
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let d = positions[j] - positions[i];
        let l = d.length();
        let strain = (l - rest_length) * inv_l0;
        energy += strain * strain;
        // ∂E/∂r_j = k_l · strain/l0 · d/l
        let g = d * (stiffness * strain * inv_l0 / l);
        forces[i] += g;
        forces[j] -= g;
    }
    0.5 * stiffness * energy
}

#[inline]
fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Adds −∂E_b/∂r to `forces` and returns E_b \[N\].
pub fn bending_force(positions: &[DVec2], stiffness: f64, forces: &mut [DVec2]) -> f64 {
    let n = positions.len();
    let mut energy = 0.0;
    for i in 0..n {
        let h = if i == 0 { n - 1 } else { i - 1 };
        let j = if i + 1 == n { 0 } else { i + 1 };
        let a = positions[i] - positions[h];
        let b = positions[j] - positions[i];
        let (la, lb) = (a.length(), b.length());
        let c = cross(a, b);
        let d = la * lb + a.dot(b);
        let t = c / d;
        energy += t * t;
        // ∂t/∂a and ∂t/∂b by the quotient rule
        let dc_da = DVec2::new(b.y, -b.x);
        let dc_db = DVec2::new(-a.y, a.x);
        let dd_da = a * (lb / la) + b;
        let dd_db = b * (la / lb) + a;
        let s = stiffness * t / (d * d);
        let ga = (dc_da * d - dd_da * c) * s; // ∂E/∂a
        let gb = (dc_db * d - dd_db * c) * s; // ∂E/∂b
        // a = r_i − r_h, b = r_j − r_i
        forces[h] += ga;
        forces[i] -= ga - gb;
        forces[j] -= gb;
    }
    0.5 * stiffness * energy
}

/// Adds −∂Γ_s/∂r to `forces` and returns Γ_s \[N\].
pub fn area_penalty(
    positions: &[DVec2],
    target_area: f64,
    stiffness: f64,
    forces: &mut [DVec2],
) -> f64 {
    let n = positions.len();
    let s = polygon_area(positions);
    let rel = (s - target_area) / target_area;
    let k = stiffness * rel / target_area;
    for i in 0..n {
        let prev = positions[if i == 0 { n - 1 } else { i - 1 }];
        let next = positions[if i + 1 == n { 0 } else { i + 1 }];
        let ds = DVec2::new(next.y - prev.y, prev.x - next.x) * 0.5;
        forces[i] -= ds * k;
    }
    0.5 * stiffness * rel * rel
}
