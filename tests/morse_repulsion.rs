//! `MorseRepulsion` (docs/method.md §5): exact gradients, momentum balance, and the
//! broad phase finding every interacting pair.

mod common;
use common::Rng;

use cellflow::prelude::*;
use cellflow::systems::morse_repulsion::{
    morse_node_particle, morse_node_segment, morse_node_wall,
};

/// Cells and particles within reach of each other and of the bottom wall,
/// one pair across the periodic seam in x (when `periodic`); only
/// ClearForces and MorseRepulsion run, so nothing moves.
fn close_bodies(periodic: bool, walls: bool) -> Simulation {
    let text = format!(
        r#"Scenario(name: "m", units: (base: Seed), domain: (size: (20.0, 10.0), h: 0.25, periodic: ({periodic}, false)),
           fluid: FreeDraining(drag: 1.0), materials: {{"rbc": ()}},
           bodies: [
             Cell(material: "rbc", radius: 2.0, nodes: 40, swelling_ratio: 0.8, centre: (5.0, 2.6)),
             Cell(material: "rbc", radius: 2.0, nodes: 40, swelling_ratio: 0.8, centre: (9.45, 2.7), angle: 0.4),
             Cell(material: "rbc", radius: 2.0, nodes: 40, swelling_ratio: 0.8, centre: ({x3}, 2.6)),
             Particle(shape: Ellipse(semi_major: 1.0, semi_minor: 0.6), centre: (5.0, 4.9), angle: 0.3),
             Particle(shape: Disk(radius: 0.8), centre: (1.4, 2.6)),
           ],
           default_systems: false,
           systems: [ClearForces, MorseRepulsion(strength: 1e-9, steepness: 4.0, range: 0.6, walls: {walls})],
           time: (dt: 1e-6, max_steps: 10), outputs: (csv: None))"#,
        // across the seam from the disk when periodic, beside cell 1 otherwise
        x3 = if periodic { 17.6 } else { 14.9 }
    );
    let loaded = cellflow::scenario::load_str("m.ron".as_ref(), &text, &[], &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded).unwrap()
}

fn energy(sim: &mut Simulation) -> f64 {
    sim.step().unwrap();
    sim.res.counters.get("energy.repulsion").unwrap().last
}

fn node_forces(sim: &Simulation) -> Vec<Vec<DVec2>> {
    let mut v = Vec::new();
    sim.for_each_cell(|_, m| v.push(m.forces.clone()));
    v
}

fn move_node(sim: &mut Simulation, cell: usize, node: usize, by: DVec2) {
    for (id, m) in sim.world.query_mut::<(&CellId, &mut Membrane)>() {
        if id.0 as usize == cell {
            m.positions[node] += by;
        }
    }
}

/// Every node force is −∂E/∂x by central differences (relative 1e-6), for
/// the nodes that interact with a wall, a particle or another membrane.
#[test]
fn repulsion_is_minus_the_energy_gradient() {
    let mut sim = close_bodies(true, true);
    let e0 = energy(&mut sim);
    assert!(e0 > 0.0, "the bodies interact");
    // both particles (one across the periodic seam) are within reach of a membrane
    sim.for_each_particle(|id, p| assert!(p.force.length() > 0.0, "particle {} untouched", id.0));
    let forces = node_forces(&sim);
    let eps = 1e-12;
    let mut checked = 0;
    for (c, f) in forces.iter().enumerate() {
        for (i, fi) in f.iter().enumerate() {
            if fi.length() == 0.0 {
                continue;
            }
            for k in 0..2 {
                let mut d = DVec2::ZERO;
                d[k] = eps;
                move_node(&mut sim, c, i, d);
                let ep = energy(&mut sim);
                move_node(&mut sim, c, i, -2.0 * d);
                let em = energy(&mut sim);
                move_node(&mut sim, c, i, d);
                let grad = (ep - em) / (2.0 * eps);
                let scale = fi.length();
                assert!(
                    (fi[k] + grad).abs() < 1e-6 * scale + 1e-12,
                    "cell {c} node {i} component {k}: force {} vs -dE/dx {}",
                    fi[k],
                    -grad
                );
                checked += 1;
            }
        }
    }
    println!("checked {checked} force components; E = {e0:e}");
    assert!(checked >= 20, "only {checked} components interact");
}

/// Without walls every force has its reaction: the membrane and particle
/// forces sum to zero, and so do their torques about the origin (in a
/// non-periodic box, where the torque of a pair does not depend on images).
#[test]
fn repulsion_conserves_momentum_and_angular_momentum() {
    let mut sim = close_bodies(false, false);
    sim.step().unwrap();
    let (mut f, mut t, mut scale) = (DVec2::ZERO, 0.0, 0.0);
    sim.for_each_cell(|_, m| {
        for (x, fi) in m.positions.iter().zip(&m.forces) {
            f += *fi;
            t += x.perp_dot(*fi);
            scale += fi.length();
        }
    });
    let mut particle_force = 0.0;
    sim.for_each_particle(|_, p| {
        f += p.force;
        t += p.torque + p.centre.perp_dot(p.force);
        particle_force += p.force.length();
    });
    assert!(particle_force > 0.0, "a particle is pushed");
    // each pair's force and reaction cancel exactly: the sums' round-off
    assert!(f.length() < 1e-12 * scale, "net force {f} of {scale}");
    assert!(t.abs() < 1e-12 * scale * 20e-6, "net torque {t}");
}

/// The broad phase misses nothing: 40 cells at random in a periodic box get
/// the forces of an all-pairs, all-segments reference built from the same
/// kernels, to round-off: the reference adds the same contributions in
/// another order, so 1085 of the 1200 nodes agree bitwise and the others
/// within 5.5e-15 of the largest force; asserted within 1e-13 of it. A
/// missed pair leaves a node a whole contribution off: the disks' overlap
/// test without its d0 (a seeded fault) fails.
#[test]
fn broad_phase_finds_every_interacting_pair() {
    let mut rng = Rng(11);
    let mut bodies = Vec::new();
    for _ in 0..40 {
        bodies.push(format!(
            "Cell(material: \"rbc\", radius: 1.5, nodes: 30, swelling_ratio: 0.8, centre: ({}, {}), angle: {})",
            rng.uniform(0.0, 30.0),
            rng.uniform(0.0, 30.0),
            rng.uniform(0.0, 3.0)
        ));
    }
    let text = format!(
        r#"Scenario(name: "b", units: (base: Seed), domain: (size: (30.0, 30.0), h: 0.25, periodic: (true, true)),
           fluid: FreeDraining(drag: 1.0), materials: {{"rbc": ()}}, bodies: [{}],
           default_systems: false, systems: [ClearForces, MorseRepulsion(steepness: 4.0, range: 0.6)],
           time: (dt: 1e-6, max_steps: 1), outputs: (csv: None))"#,
        bodies.join(", ")
    );
    let loaded =
        cellflow::scenario::load_str("b.ron".as_ref(), &text, &[], &Registry::builtin()).unwrap();
    let mut sim = Simulation::new(loaded).unwrap();
    let mut cells: Vec<Vec<DVec2>> = Vec::new();
    sim.for_each_cell(|_, m| cells.push(m.positions.clone()));
    sim.step().unwrap();
    let got = node_forces(&sim);
    // reference: every node against every segment of every other cell
    let (kr, beta, d0, l) = (1e-9, 4e6, 0.6e-6, 30e-6);
    let mut want: Vec<Vec<DVec2>> = cells.iter().map(|c| vec![DVec2::ZERO; c.len()]).collect();
    let mut pairs = 0;
    for a in 0..cells.len() {
        for (i, x) in cells[a].iter().enumerate() {
            for b in 0..cells.len() {
                if b == a {
                    continue;
                }
                let nb = cells[b].len();
                let mut best = (f64::MAX, DVec2::ZERO, 0usize, [0.0; 2]);
                for s in 0..nb {
                    for (sx, sy) in [
                        (0.0, 0.0),
                        (l, 0.0),
                        (-l, 0.0),
                        (0.0, l),
                        (0.0, -l),
                        (l, l),
                        (-l, -l),
                        (l, -l),
                        (-l, l),
                    ] {
                        let xs = *x + DVec2::new(sx, sy);
                        let (f, w, _) = morse_node_segment(
                            xs,
                            cells[b][s],
                            cells[b][(s + 1) % nb],
                            kr,
                            beta,
                            d0,
                        );
                        let c = cells[b][s] * w[0] + cells[b][(s + 1) % nb] * w[1];
                        let d = (xs - c).length();
                        if d < best.0 {
                            best = (d, f, s, w);
                        }
                    }
                }
                if best.0 < d0 {
                    pairs += 1;
                    want[a][i] += best.1;
                    want[b][best.2] -= best.1 * best.3[0];
                    want[b][(best.2 + 1) % nb] -= best.1 * best.3[1];
                }
            }
        }
    }
    println!("{pairs} interacting node-membrane pairs");
    assert!(pairs > 10, "the random packing has contacts");
    let scale = want
        .iter()
        .flatten()
        .map(|w| w.length())
        .fold(0.0_f64, f64::max);
    let (mut worst, mut exact, mut n) = (0.0_f64, 0, 0);
    for (g, w) in got.iter().zip(&want) {
        for (gi, wi) in g.iter().zip(w) {
            worst = worst.max((*gi - *wi).length() / scale);
            exact += usize::from(gi == wi);
            n += 1;
        }
    }
    println!("largest difference {worst:e} of the largest force; {exact} of {n} nodes bitwise");
    assert!(
        worst < 1e-13,
        "a node's force is {worst:e} of the largest off the reference"
    );
    let _ = (morse_node_wall, morse_node_particle);
}

/// The closest point on an ellipse is exact: on the ellipse to round-off,
/// with q − c along the ellipse's normal there, for points inside and
/// outside, on and off the axes.
#[test]
fn closest_point_on_an_ellipse_is_exact() {
    use cellflow::components::closest_on_ellipse;
    let mut rng = Rng(5);
    for (a, b) in [(1.0, 0.6), (0.5, 2.0), (1.0, 1.0)] {
        for k in 0..400 {
            let q = match k {
                0 => DVec2::new(0.0, 0.3),
                1 => DVec2::new(0.2, 0.0),
                2 => DVec2::new(3.0, 0.0),
                _ => DVec2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)),
            };
            let c = closest_on_ellipse(a, b, q);
            let on = (c.x / a).powi(2) + (c.y / b).powi(2) - 1.0;
            assert!(
                on.abs() < 1e-12,
                "({a}, {b}) q = {q}: c = {c} is off the ellipse by {on}"
            );
            let normal = DVec2::new(c.x / (a * a), c.y / (b * b));
            let sep = q - c;
            if sep.length() > 1e-9 {
                // the bisection runs to round-off in its root t: q − c is
                // normal to round-off, amplified where the root is ill
                // conditioned (q near the ellipse's evolute); 1e-9 leaves
                // that room, and a wrong root misses by O(1)
                assert!(
                    sep.perp_dot(normal).abs() < 1e-9 * sep.length() * normal.length(),
                    "({a}, {b}) q = {q}: q - c is not normal"
                );
            }
        }
    }
}

/// A system's defaults are SI and stay so; values the scenario gives (under
/// a name or an alias) are converted from its units.
#[test]
fn dimensioned_parameters_convert_only_when_given() {
    let registry = Registry::builtin();
    let seed = cellflow::units::Units::resolve(&cellflow::units::UnitsSpec {
        base: cellflow::units::UnitPreset::Seed,
        ..Default::default()
    })
    .unwrap();
    let reg = registry.get("MorseRepulsion").unwrap();
    let params = |text: &str| reg.build(text, &seed).unwrap().params;
    assert!(
        params("()").contains("steepness:1000000.0"),
        "{}",
        params("()")
    );
    assert!(
        params("(beta: 2.0)").contains("steepness:2000000.0"),
        "{}",
        params("(beta: 2.0)")
    );
    assert!(
        params("(steepness: 2.0, d0: 0.5)").contains("range:5e-7"),
        "{}",
        params("(steepness: 2.0, d0: 0.5)")
    );
}
