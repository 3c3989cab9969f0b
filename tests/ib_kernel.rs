//! Immersed-boundary kernel properties (docs/method.md §4).

mod common;
use common::Rng;

use cellflow::ib::{interpolate, phi, spread, stencil};
use cellflow::resources::Domain;
use cellflow::resources::FluidGrid;
use glam::DVec2;

fn domain(periodic: [bool; 2]) -> Domain {
    Domain {
        size: DVec2::new(2.0, 1.0),
        h: 1.0 / 32.0,
        cells: [64, 32],
        periodic,
        origin: DVec2::new(0.5, -0.25),
        shifts: 0,
    }
}

fn random_points(rng: &mut Rng, d: &Domain, n: usize, margin: f64) -> Vec<DVec2> {
    (0..n)
        .map(|_| {
            d.origin
                + DVec2::new(
                    rng.uniform(margin, d.size.x - margin),
                    rng.uniform(margin, d.size.y - margin),
                )
        })
        .collect()
}

#[test]
fn kernel_is_a_partition_of_unity_with_vanishing_first_moments() {
    let d = domain([true, false]);
    let g = FluidGrid::at_rest(&d);
    let mut rng = Rng(1);
    for p in random_points(&mut rng, &d, 1000, 2.0 * d.h) {
        let s = stencil(&d.lattice(), p);
        let sum: f64 = s.iter().map(|(_, w)| w).sum();
        // the 16 weights sum to 1 exactly in exact arithmetic: round-off
        // (a few ulp of 1) only
        assert!((sum - 1.0).abs() < 1e-14, "sum {sum}");
        let mut m1 = DVec2::ZERO;
        for (k, w) in s {
            let (i, j) = (k % g.nodes[0], k / g.nodes[0]);
            let mut x = d.node_position(i, j) - p;
            // unwrap the periodic x direction
            x.x -= (x.x / d.size.x).round() * d.size.x;
            m1 += x * w;
        }
        // likewise the first moments vanish exactly: round-off of terms ~h
        assert!(m1.length() < 1e-14 * d.h, "first moment {m1:?}");
    }
}

#[test]
fn spread_and_interpolate_are_adjoint_and_spreading_conserves_force() {
    for periodic in [[true, false], [true, true], [false, false]] {
        let d = domain(periodic);
        let g = FluidGrid::at_rest(&d);
        let mut rng = Rng(2);
        // points anywhere for the periodic directions (the seam included), 2h from walls
        let pts: Vec<DVec2> = (0..200)
            .map(|_| {
                let m = |p: bool, l: f64| {
                    if p {
                        (-0.5 * l, 1.5 * l)
                    } else {
                        (2.0 * d.h, l - 2.0 * d.h)
                    }
                };
                let (ax, bx) = m(periodic[0], d.size.x);
                let (ay, by) = m(periodic[1], d.size.y);
                d.origin + DVec2::new(rng.uniform(ax, bx), rng.uniform(ay, by))
            })
            .collect();
        let forces: Vec<DVec2> = pts
            .iter()
            .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
            .collect();
        let u: Vec<DVec2> = (0..g.len())
            .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
            .collect();
        let mut f = vec![DVec2::ZERO; g.len()];
        spread(&d.lattice(), &pts, &forces, &mut f);
        let mut uu = vec![DVec2::ZERO; pts.len()];
        interpolate(&d.lattice(), &u, &pts, &mut uu);
        let h2 = d.h * d.h;
        let lhs: f64 = f.iter().zip(&u).map(|(a, b)| h2 * a.dot(*b)).sum();
        let rhs: f64 = forces.iter().zip(&uu).map(|(a, b)| a.dot(*b)).sum();
        // the same weights on both sides: equal in exact arithmetic, so the
        // sums' round-off (200 points × 16 weights of terms ~1)
        assert!(
            (lhs - rhs).abs() < 1e-12 * rhs.abs().max(1.0),
            "{periodic:?}: {lhs} vs {rhs}"
        );
        let total: DVec2 = f.iter().copied().sum::<DVec2>() * h2;
        let given: DVec2 = forces.iter().copied().sum();
        // each point's weights sum to 1: the total force is kept, to the
        // round-off of the sums (per point ~1e-14, 200 points)
        assert!(
            (total - given).length() < 1e-12 * forces.len() as f64,
            "{periodic:?}: {total:?} vs {given:?}"
        );
    }
}

#[test]
fn near_a_wall_the_kernel_share_beyond_it_is_dropped() {
    // A node at distance s·h above the bottom wall (y = 0 holds wall nodes):
    // grid rows at y = -h, -2h are beyond the wall and their weights are
    // dropped, so the fluid (wall nodes included) receives 1 − Σ φ(s + k), k = 1, 2.
    let d = domain([true, false]);
    let g = FluidGrid::at_rest(&d);
    for (s, expected) in [
        (0.0, 0.75),                            // φ(1) = 1/4 lost
        (0.5, 1.0 - (2.0 - 2f64.sqrt()) / 8.0), // φ(1.5) lost
        (1.0, 1.0),                             // φ(2) = 0: nothing lost from h on
        (2.0, 1.0),
    ] {
        // closed forms, equal to round-off of values below 1
        assert!((1.0 - phi(s + 1.0) - phi(s + 2.0) - expected).abs() < 1e-15);
        let p = d.origin + DVec2::new(0.7, s * d.h);
        let mut f = vec![DVec2::ZERO; g.len()];
        spread(&d.lattice(), &[p], &[DVec2::new(0.0, 1.0)], &mut f);
        let share: f64 = f.iter().map(|v| v.y).sum::<f64>() * d.h * d.h;
        println!("distance {s} h from the wall: share reaching the grid {share:.6}");
        assert!(
            (share - expected).abs() < 1e-14,
            "s = {s}: share {share}, expected {expected}"
        );
    }
}

#[test]
fn spreading_is_bitwise_identical_for_any_thread_count() {
    use cellflow::prelude::*;
    // 20 stretched cells in a periodic box: SpreadForces uses its chunked path
    let bodies: Vec<String> = (0..20)
        .map(|k| {
            format!(
                "Cell(material: \"rbc\", radius: 2.0, nodes: 60, centre: ({}, {}), stretch: (1.2, 0.85), angle: {})",
                3.0 + 6.0 * (k % 5) as f64,
                3.0 + 6.0 * (k / 5) as f64,
                0.37 * k as f64
            )
        })
        .collect();
    let text = format!(
        "Scenario(name: \"spread\", units: (base: Seed), domain: (size: (30.0, 24.0), h: 0.25, periodic: (true, true)),
         fluid: FreeDraining(drag: 1.0), materials: {{\"rbc\": ()}}, bodies: [{}],
         default_systems: false, systems: [ClearForces, SpringForce, BendingForce, SpreadForces],
         time: (dt: 1e-7, max_steps: 1))",
        bodies.join(", ")
    );
    let run = |threads: usize| -> Vec<u64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let loaded =
                cellflow::scenario::load_str("s.ron".as_ref(), &text, &[], &Registry::builtin())
                    .unwrap();
            let mut sim = Simulation::new(loaded).unwrap();
            sim.step().unwrap();
            sim.res
                .fluid
                .force
                .iter()
                .flat_map(|v| [v.x.to_bits(), v.y.to_bits()])
                .collect()
        })
    };
    let one = run(1);
    assert!(one.iter().any(|b| *b != 0), "forces were spread");
    for threads in [2, 3] {
        assert!(run(threads) == one, "{threads} threads differ from 1");
    }
}
