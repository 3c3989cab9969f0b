//! Rest-shape generation (docs/method.md §3, Remark 3.2.1): the N-gon relaxed to
//! the minimum of E_l + E_b + Γ_s at the target area s*·πR0².

use std::collections::HashMap;
use std::f64::consts::PI;
use std::time::Instant;

use glam::DVec2;
use serde::Serialize;

use super::forces::{area_penalty, bending_force, spring_force};
use super::geometry::{
    centroid, inclination, perimeter, polygon_area, regular_polygon, rest_length,
};
use super::material::Material;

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

/// The most work one rest shape may take, in node-iterations (nodes times
/// minimiser iterations, about 20 ns each: some 10 s), and the most
/// iterations whatever the node count. A shape that has not reached
/// [`REST_SHAPE_TOLERANCE`] by then stops short, and says so
/// ([`RestShape::converged`]).
pub const REST_SHAPE_WORK: usize = 500_000_000;
pub const REST_SHAPE_MAX_ITERATIONS: usize = 2_000_000;

impl RestShape {
    /// Whether the minimiser reached [`REST_SHAPE_TOLERANCE`] (else it
    /// stopped at its work bound).
    pub fn converged(&self) -> bool {
        self.residual < REST_SHAPE_TOLERANCE
    }
}

/// Generates the rest shape of a cell (docs/method.md §3, Remark 3.2.1): from the N-gon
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
    generate_within(n, radius, swelling_ratio, material, REST_SHAPE_WORK)
}

/// [`generate_rest_shape`] within `work` node-iterations.
fn generate_within(
    n: usize,
    radius: f64,
    swelling_ratio: f64,
    material: &Material,
    work: usize,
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
    let max_iterations = (work / n.max(1)).min(REST_SHAPE_MAX_ITERATIONS);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimiser stops at its work bound and says so: the biconcave
    /// shape (N = 76, s* = 0.481) needs some 28 000 iterations; allowed 760
    /// node-iterations (10 iterations) it stops at 10, not converged, while
    /// the full bound converges.
    #[test]
    fn a_rest_shape_stops_at_its_work_bound_and_says_so() {
        let m = Material {
            stretch_stiffness: 5e-8,
            bending_stiffness: 5e-10,
            area_stiffness: 1e-5,
        };
        let short = generate_within(76, 2.8e-6, 0.481, &m, 760);
        assert_eq!(short.iterations, 10);
        assert!(!short.converged(), "residual {}", short.residual);
        let full = generate_rest_shape(76, 2.8e-6, 0.481, &m);
        assert!(
            full.converged() && full.iterations > 10,
            "{} iterations",
            full.iterations
        );
    }
}
