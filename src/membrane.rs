//! Membrane geometry, rest-shape generation and per-cell diagnostics (SPEC §3, §10).

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

use glam::DVec2;
use serde::Serialize;

use crate::components::{Material, Membrane};
use crate::systems::area_penalty::area_penalty;
use crate::systems::bending_force::bending_force;
use crate::systems::spring_force::spring_force;

/// Signed enclosed area (shoelace; positive counter-clockwise).
pub fn polygon_area(p: &[DVec2]) -> f64 {
    let n = p.len();
    let mut s = 0.0;
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        s += p[i].x * p[j].y - p[j].x * p[i].y;
    }
    0.5 * s
}

/// The area of the part of the closed polygon `p` with x0 ≤ x ≤ x1: the
/// polygon is clipped by the two lines (Sutherland–Hodgman; exact for any
/// simple polygon, convex or not, as the clip region is convex), then the
/// shoelace formula. Counter-clockwise polygons give a positive area.
pub fn area_in_strip(p: &[DVec2], x0: f64, x1: f64) -> f64 {
    /// Keeps the part of `poly` where `side(x) >= 0`, side linear in x.
    fn clip(poly: &[DVec2], side: impl Fn(f64) -> f64) -> Vec<DVec2> {
        let mut out = Vec::with_capacity(poly.len() + 4);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let (sa, sb) = (side(a.x), side(b.x));
            if sa >= 0.0 {
                out.push(a);
            }
            if (sa >= 0.0) != (sb >= 0.0) {
                out.push(a + (b - a) * (sa / (sa - sb)));
            }
        }
        out
    }
    let left = clip(p, |x| x - x0);
    let both = clip(&left, |x| x1 - x);
    if both.len() < 3 {
        0.0
    } else {
        polygon_area(&both)
    }
}

/// Sum of the spring lengths.
pub fn perimeter(p: &[DVec2]) -> f64 {
    let n = p.len();
    (0..n).map(|i| (p[(i + 1) % n] - p[i]).length()).sum()
}

/// Area centroid of the polygon.
pub fn centroid(p: &[DVec2]) -> DVec2 {
    let n = p.len();
    // about the first node, for round-off
    let o = p[0];
    let (mut a, mut c) = (0.0, DVec2::ZERO);
    for i in 0..n {
        let (u, v) = (p[i] - o, p[(i + 1) % n] - o);
        let w = u.x * v.y - v.x * u.y;
        a += w;
        c += (u + v) * w;
    }
    if a == 0.0 {
        return p.iter().copied().sum::<DVec2>() / n as f64;
    }
    o + c / (3.0 * a)
}

/// Second area moments (∫x², ∫y², ∫xy) about `c`.
pub fn second_moments(p: &[DVec2], c: DVec2) -> (f64, f64, f64) {
    let n = p.len();
    let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (u, v) = (p[i] - c, p[(i + 1) % n] - c);
        let w = u.x * v.y - v.x * u.y;
        ixx += w * (u.x * u.x + u.x * v.x + v.x * v.x);
        iyy += w * (u.y * u.y + u.y * v.y + v.y * v.y);
        ixy += w * (u.x * v.y + 2.0 * u.x * u.y + 2.0 * v.x * v.y + v.x * u.y);
    }
    (ixx / 12.0, iyy / 12.0, ixy / 24.0)
}

/// Wraps an axis angle into (−π/2, π/2].
pub fn wrap_axis(a: f64) -> f64 {
    let mut a = a.rem_euclid(PI);
    if a > PI / 2.0 {
        a -= PI;
    }
    a
}

/// Angle of the long principal axis of the second area moment, in (−π/2, π/2].
pub fn inclination(p: &[DVec2]) -> f64 {
    let c = centroid(p);
    let (ixx, iyy, ixy) = second_moments(p, c);
    wrap_axis(0.5 * (2.0 * ixy).atan2(ixx - iyy))
}

/// a/b of the ellipse with the polygon's second area moments: √(λ1/λ2) of
/// the moment tensor (1 for a circle, a/b for an ellipse).
pub fn aspect_ratio(p: &[DVec2]) -> f64 {
    let (ixx, iyy, ixy) = second_moments(p, centroid(p));
    let mean = 0.5 * (ixx + iyy);
    let dev = (0.25 * (ixx - iyy) * (ixx - iyy) + ixy * ixy).sqrt();
    ((mean + dev) / (mean - dev)).sqrt()
}

/// The seed's inclination: the direction from the centroid to the farthest node.
pub fn farthest_node_angle(p: &[DVec2]) -> f64 {
    let c = centroid(p);
    let far = p
        .iter()
        .copied()
        .max_by(|a, b| {
            (*a - c)
                .length_squared()
                .total_cmp(&(*b - c).length_squared())
        })
        .unwrap_or(c);
    let d = far - c;
    wrap_axis(d.y.atan2(d.x))
}

/// max_i |l_i − l0| / l0
pub fn max_strain(p: &[DVec2], rest_length: f64) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| ((p[(i + 1) % n] - p[i]).length() - rest_length).abs() / rest_length)
        .fold(0.0, f64::max)
}

/// Mean tangential node velocity relative to the centroid velocity
/// (counter-clockwise positive). The shape's own rotation is not subtracted:
/// it is zero for a cell tank-treading at a steady angle.
pub fn tank_treading_velocity(p: &[DVec2], v: &[DVec2]) -> f64 {
    let n = p.len();
    let vc = v.iter().copied().sum::<DVec2>() / n as f64;
    let mut s = 0.0;
    for i in 0..n {
        let t = (p[(i + 1) % n] - p[(i + n - 1) % n]).normalize_or_zero();
        s += (v[i] - vc).dot(t);
    }
    s / n as f64
}

/// Length along the long axis, and thickness across it at the rim (the
/// largest) and at the centre, of a shape whose long axis is `angle`.
pub fn dimensions(p: &[DVec2], angle: f64) -> ShapeDimensions {
    let c = centroid(p);
    let rot = DVec2::from_angle(-angle);
    let q: Vec<DVec2> = p.iter().map(|x| rot.rotate(*x - c)).collect();
    let (xmin, xmax) = q
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.x), b.max(r.x)));
    // thickness at abscissa x: the extent in y of the polygon's crossings of that line
    let thickness_at = |x: f64| -> f64 {
        let n = q.len();
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for i in 0..n {
            let (a, b) = (q[i], q[(i + 1) % n]);
            if (a.x - x) * (b.x - x) <= 0.0 && a.x != b.x {
                let y = a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        if hi >= lo { hi - lo } else { 0.0 }
    };
    let samples = 400;
    let rim = (1..samples)
        .map(|k| thickness_at(xmin + (xmax - xmin) * k as f64 / samples as f64))
        .fold(0.0, f64::max);
    ShapeDimensions {
        length: xmax - xmin,
        rim_thickness: rim,
        centre_thickness: thickness_at(0.0),
    }
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct ShapeDimensions {
    pub length: f64,
    pub rim_thickness: f64,
    pub centre_thickness: f64,
}

/// The regular N-gon inscribed in the circle of radius `radius`, node 0 on the +x axis.
pub fn regular_polygon(n: usize, radius: f64) -> Vec<DVec2> {
    (0..n)
        .map(|k| DVec2::from_angle(TAU * k as f64 / n as f64) * radius)
        .collect()
}

/// The rest length l0 = 2 R0 sin(π/N).
pub fn rest_length(n: usize, radius: f64) -> f64 {
    2.0 * radius * (PI / n as f64).sin()
}

/// A generated rest shape and how it was obtained.
#[derive(Clone, Debug, Serialize)]
pub struct RestShape {
    /// Node positions about the centroid, long axis along x \[m\].
    #[serde(skip)]
    pub nodes: Vec<DVec2>,
    pub rest_length: f64,
    pub target_area: f64,
    pub iterations: usize,
    pub seconds: f64,
    /// (s − se)/se
    pub area_error: f64,
    /// (P − N l0)/(N l0)
    pub perimeter_error: f64,
    /// The largest node force at the end, relative to k_l / R0.
    pub residual: f64,
}

/// Relative force tolerance of the rest-shape minimiser: max |F_i| below this
/// times k_l/R0. At 1e-10 the area and perimeter have settled to ~1e-12.
pub const REST_SHAPE_TOLERANCE: f64 = 1e-10;

/// Generates the rest shape of a cell (SPEC §3, Remark 3.2.1): from the N-gon
/// in the circle of radius R0, the area target se = s*·πR0² is imposed and the
/// total energy E_l + E_b + Γ_s is minimised.
///
/// The seed relaxes m r̈ + γ ṙ = F; this uses FIRE (Bitzek et al. 2006), which
/// is that damped dynamics with an adaptive damping and step, reaching the same
/// minimum in far fewer steps. A small elliptic (mode-2) perturbation of the
/// initial circle, 1e-3 R0, picks the two-fold (biconcave) buckling branch
/// deterministically and puts the long axis along x.
pub fn generate_rest_shape(
    n: usize,
    radius: f64,
    swelling_ratio: f64,
    material: &Material,
) -> RestShape {
    let t0 = Instant::now();
    let l0 = rest_length(n, radius);
    let se = swelling_ratio * PI * radius * radius;
    // Work in units of R0 and k_l so the step sizes below are scale-free.
    let kl = material.stretch_stiffness.max(f64::MIN_POSITIVE);
    let (kb, ks) = (
        material.bending_stiffness / kl,
        material.area_stiffness / kl,
    );
    let (l0s, ses) = (l0 / radius, se / (radius * radius));
    let mut x: Vec<DVec2> = regular_polygon(n, 1.0)
        .into_iter()
        .map(|p| {
            let phi = p.y.atan2(p.x);
            p * (1.0 + 1e-3 * (2.0 * phi).cos())
        })
        .collect();
    let mut v = vec![DVec2::ZERO; n];
    let mut f = vec![DVec2::ZERO; n];
    let forces = |x: &[DVec2], f: &mut [DVec2]| {
        f.fill(DVec2::ZERO);
        spring_force(x, l0s, 1.0, f);
        bending_force(x, kb, f);
        area_penalty(x, ses, ks, f);
    };
    // FIRE parameters (Bitzek et al.), step bounded by the stiffest spring mode.
    let dt_max = 0.5 * l0s;
    let mut dt = 0.1 * dt_max;
    let mut alpha = 0.1;
    let mut since_negative = 0usize;
    let mut iterations = 0;
    let max_iterations = 2_000_000;
    let mut residual = f64::INFINITY;
    while iterations < max_iterations {
        forces(&x, &mut f);
        residual = f.iter().fold(0.0_f64, |m, g| m.max(g.length()));
        if residual < REST_SHAPE_TOLERANCE {
            break;
        }
        iterations += 1;
        let power: f64 = f.iter().zip(&v).map(|(a, b)| a.dot(*b)).sum();
        let fnorm = f.iter().map(|g| g.length_squared()).sum::<f64>().sqrt();
        let vnorm = v.iter().map(|g| g.length_squared()).sum::<f64>().sqrt();
        if power > 0.0 {
            for (vi, fi) in v.iter_mut().zip(&f) {
                *vi = *vi * (1.0 - alpha) + *fi * (alpha * vnorm / fnorm);
            }
            since_negative += 1;
            if since_negative > 5 {
                dt = (dt * 1.1).min(dt_max);
                alpha *= 0.99;
            }
        } else {
            v.fill(DVec2::ZERO);
            dt *= 0.5;
            alpha = 0.1;
            since_negative = 0;
        }
        for ((xi, vi), fi) in x.iter_mut().zip(v.iter_mut()).zip(&f) {
            *vi += *fi * dt;
            *xi += *vi * dt;
        }
    }
    let c = centroid(&x);
    let angle = inclination(&x);
    let rot = DVec2::from_angle(-angle);
    let nodes: Vec<DVec2> = x.iter().map(|p| rot.rotate(*p - c) * radius).collect();
    RestShape {
        area_error: (polygon_area(&nodes) - se) / se,
        perimeter_error: (perimeter(&nodes) - n as f64 * l0) / (n as f64 * l0),
        nodes,
        rest_length: l0,
        target_area: se,
        iterations,
        seconds: t0.elapsed().as_secs_f64(),
        residual,
    }
}

/// Generated rest shapes by their parameters, so identical cells cost one relaxation.
#[derive(Default)]
pub struct ShapeCache(HashMap<[u64; 6], RestShape>);

impl ShapeCache {
    pub fn get(&mut self, n: usize, radius: f64, s: f64, m: &Material) -> &RestShape {
        let key = [
            n as u64,
            radius.to_bits(),
            s.to_bits(),
            m.stretch_stiffness.to_bits(),
            m.bending_stiffness.to_bits(),
            m.area_stiffness.to_bits(),
        ];
        self.0
            .entry(key)
            .or_insert_with(|| generate_rest_shape(n, radius, s, m))
    }

    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Diagnostics of one cell (SPEC §10), as written to cells.csv.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CellDiagnostics {
    pub cx: f64,
    pub cy: f64,
    /// Principal-axis inclination \[rad\], (−π/2, π/2].
    pub angle: f64,
    /// The seed's farthest-node inclination \[rad\].
    pub angle_far: f64,
    /// Tank-treading velocity: [m/s], or scaled by γ̇R0/2 when a shear rate is defined.
    pub tt_velocity: f64,
    pub area_rel_err: f64,
    pub max_strain: f64,
    pub perimeter: f64,
    /// a/b of the ellipse with the same second area moments.
    pub aspect_ratio: f64,
}

impl CellDiagnostics {
    pub fn of(m: &Membrane, shear_rate: Option<f64>) -> Self {
        let c = centroid(&m.positions);
        let vtt = tank_treading_velocity(&m.positions, &m.velocities);
        CellDiagnostics {
            cx: c.x,
            cy: c.y,
            angle: inclination(&m.positions),
            angle_far: farthest_node_angle(&m.positions),
            tt_velocity: match shear_rate {
                Some(g) if g != 0.0 => vtt / (g * m.radius / 2.0),
                _ => vtt,
            },
            area_rel_err: (polygon_area(&m.positions) - m.target_area) / m.target_area,
            max_strain: max_strain(&m.positions, m.rest_length),
            perimeter: perimeter(&m.positions),
            aspect_ratio: aspect_ratio(&m.positions),
        }
    }
}
