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

// Jacobian–vector products: δF = (∂F/∂r) v, exact (the derivatives of the
// kernels above written out, not differenced), for the semi-implicit
// coupling of docs/method.md Appendix B.2, which linearises F about the
// current positions. Each adds δF to `out`.

/// Adds (∂F_l/∂r) v of [`spring_force`] to `out`: per spring, with
/// d = r_j − r_i, l = |d|, e = d/l, the force on r_i is
/// f = (k_l/l0²)(l − l0) e, and δf = (k_l/l0²)[(1 − l0/l) δd + (l0/l)(e·δd) e].
pub fn spring_force_jvp(
    positions: &[DVec2],
    rest_length: f64,
    stiffness: f64,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    spring_jvp(positions, rest_length, stiffness, false, v, out);
}

/// [`spring_force_jvp`] without the transverse term of the compressed
/// springs (l < l0, where 1 − l0/l < 0): the negative semi-definite part
/// of the Jacobian, which the semi-implicit coupling takes (`crate::coupling`;
/// the dropped term, a compressed chain's buckling, stays explicit).
pub fn spring_force_jvp_definite(
    positions: &[DVec2],
    rest_length: f64,
    stiffness: f64,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    spring_jvp(positions, rest_length, stiffness, true, v, out);
}

fn spring_jvp(
    positions: &[DVec2],
    rest_length: f64,
    stiffness: f64,
    definite: bool,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    let n = positions.len();
    let c = stiffness / (rest_length * rest_length);
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let d = positions[j] - positions[i];
        let l = d.length();
        let e = d / l;
        let dd = v[j] - v[i];
        let transverse = 1.0 - rest_length / l;
        let transverse = if definite {
            transverse.max(0.0)
        } else {
            transverse
        };
        let df = (dd * transverse + e * (rest_length / l * e.dot(dd))) * c;
        out[i] += df;
        out[j] -= df;
    }
}

/// Adds (∂F_b/∂r) v of [`bending_force`] to `out`: the derivative of its
/// ∂E/∂a = k_b t (∂c/∂a d − ∂d/∂a c)/d² (and of ∂E/∂b) along
/// δa = v_i − v_h, δb = v_j − v_i, term by term.
pub fn bending_force_jvp(positions: &[DVec2], stiffness: f64, v: &[DVec2], out: &mut [DVec2]) {
    let n = positions.len();
    for i in 0..n {
        let h = if i == 0 { n - 1 } else { i - 1 };
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (a, b) = (positions[i] - positions[h], positions[j] - positions[i]);
        let (da, db) = (v[i] - v[h], v[j] - v[i]);
        let (la, lb) = (a.length(), b.length());
        let (dla, dlb) = (a.dot(da) / la, b.dot(db) / lb);
        let c = cross(a, b);
        let d = la * lb + a.dot(b);
        let t = c / d;
        let dc_da = DVec2::new(b.y, -b.x);
        let dc_db = DVec2::new(-a.y, a.x);
        let dd_da = a * (lb / la) + b;
        let dd_db = b * (la / lb) + a;
        // first variations of c, d, t and of the four gradients
        let delta_c = dc_da.dot(da) + dc_db.dot(db);
        let delta_d = dd_da.dot(da) + dd_db.dot(db);
        let delta_t = (delta_c * d - c * delta_d) / (d * d);
        let delta_dc_da = DVec2::new(db.y, -db.x);
        let delta_dc_db = DVec2::new(-da.y, da.x);
        let delta_dd_da = da * (lb / la) + a * ((dlb * la - lb * dla) / (la * la)) + db;
        let delta_dd_db = db * (la / lb) + b * ((dla * lb - la * dlb) / (lb * lb)) + da;
        // g = k_b t N / d², N = ∂c d − ∂d c
        let na = dc_da * d - dd_da * c;
        let nb = dc_db * d - dd_db * c;
        let delta_na = delta_dc_da * d + dc_da * delta_d - delta_dd_da * c - dd_da * delta_c;
        let delta_nb = delta_dc_db * d + dc_db * delta_d - delta_dd_db * c - dd_db * delta_c;
        let d2 = d * d;
        let vary = |nv: DVec2, delta_nv: DVec2| {
            (nv * (delta_t / d2) + delta_nv * (t / d2) - nv * (2.0 * t * delta_d / (d2 * d)))
                * stiffness
        };
        let (dga, dgb) = (vary(na, delta_na), vary(nb, delta_nb));
        out[h] += dga;
        out[i] -= dga - dgb;
        out[j] -= dgb;
    }
}

/// Adds (∂F_s/∂r) v of [`area_penalty`] to `out`: F_i = −k ∂s/∂r_i with
/// k = k_s (s − se)/se², so δF_i = −(k_s/se²) δs ∂s/∂r_i − k δ(∂s/∂r_i),
/// δs = Σ_i ∂s/∂r_i · v_i.
pub fn area_penalty_jvp(
    positions: &[DVec2],
    target_area: f64,
    stiffness: f64,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    area_jvp(positions, target_area, stiffness, false, v, out);
}

/// [`area_penalty_jvp`] without the term −k δ(∂s/∂r) (k times the
/// area's Hessian, indefinite whatever the sign of s − se): the negative
/// semi-definite rank-one part −(k_s/se²) ∇s ∇sᵀ, which the semi-implicit
/// coupling takes (`crate::coupling`).
pub fn area_penalty_jvp_definite(
    positions: &[DVec2],
    target_area: f64,
    stiffness: f64,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    area_jvp(positions, target_area, stiffness, true, v, out);
}

fn area_jvp(
    positions: &[DVec2],
    target_area: f64,
    stiffness: f64,
    definite: bool,
    v: &[DVec2],
    out: &mut [DVec2],
) {
    let n = positions.len();
    let s = polygon_area(positions);
    let k = if definite {
        0.0
    } else {
        stiffness * (s - target_area) / (target_area * target_area)
    };
    let grad = |p: &[DVec2], i: usize| {
        let prev = p[if i == 0 { n - 1 } else { i - 1 }];
        let next = p[if i + 1 == n { 0 } else { i + 1 }];
        DVec2::new(next.y - prev.y, prev.x - next.x) * 0.5
    };
    let delta_s: f64 = (0..n).map(|i| grad(positions, i).dot(v[i])).sum();
    let dk = stiffness * delta_s / (target_area * target_area);
    for i in 0..n {
        // ∂s/∂r_i is linear in the positions: its variation is itself at v
        out[i] -= grad(positions, i) * dk + grad(v, i) * k;
    }
}
