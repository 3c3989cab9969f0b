//! Membrane geometry on node slices: area, perimeter, centroid, moments,
//! inclination, strain and tank-treading velocity (docs/method.md §3, §10).
//!
//! Every function takes the nodes of one closed polygon, counter-clockwise,
//! and returns a number; the diagnostics of cells.csv are built from them.

use std::f64::consts::{PI, TAU};

use glam::DVec2;
use serde::Serialize;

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
