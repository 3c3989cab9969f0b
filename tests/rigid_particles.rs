//! Rigid particles by DLM/FD (docs/method.md §7a, §8): the collocation operators and
//! the one-shot Uzawa solve.

mod common;
use common::Rng;

use cellflow::fluid::dlm::{RigidBody, collocation_points};
use cellflow::fluid::{Boundary, Flow, Mesh, XBoundary};
use cellflow::prelude::*;

fn mesh() -> Mesh {
    let b = Boundary {
        x: XBoundary::Periodic,
        periodic_y: false,
        flow: Flow::Rest,
        body_force: DVec2::ZERO,
    };
    Mesh::new(1.0 / 32.0, [64, 64], b)
}

/// The multipliers' warm start: all of them carry over while the interior
/// collocation nodes stay the same; once the body has crossed the grid far
/// enough to gain or lose interior nodes, the interior ones start from zero
/// and the boundary ones still carry over by index. (Carrying the interior
/// ones node by node across such changes made them grow without bound on
/// the compound vesicle in Poiseuille flow: see `RigidBody::start_from`.)
#[test]
fn warm_start_carries_the_multipliers_only_onto_the_same_interior() {
    let m = mesh();
    let mut rng = Rng(3);
    // centred off the grid's nodes, so that no node is at the threshold depth
    let disk = |dx: f64| {
        let centre = DVec2::new(1.0 + (0.3 + dx) * m.h, 1.0 + 0.2 * m.h);
        RigidParticle::new(ParticleShape::Disk { radius: 0.2 }, centre, 0.0, 1.0)
    };
    let mut from = RigidBody::new(&disk(0.0), &m, DVec2::ZERO, 1.0);
    for l in &mut from.lambda {
        *l = DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
    }
    let guess = from.warm_start();
    // a small move keeps the interior nodes: everything carries over
    let mut near = RigidBody::new(&disk(0.01), &m, DVec2::ZERO, 1.0);
    assert_eq!(near.interior, from.interior);
    near.start_from(&guess);
    assert_eq!(near.lambda, from.lambda);
    // a move of 0.6 h changes the interior set (same number of boundary points)
    let mut far = RigidBody::new(&disk(0.6), &m, DVec2::ZERO, 1.0);
    let nodes = |b: &RigidBody| (0..b.interior).map(|k| b.node_of(k)).collect::<Vec<_>>();
    assert_ne!(nodes(&far), nodes(&from));
    assert_eq!(
        far.points.len() - far.interior,
        from.points.len() - from.interior
    );
    far.start_from(&guess);
    assert!(far.lambda[..far.interior].iter().all(|l| *l == DVec2::ZERO));
    assert_eq!(far.lambda[far.interior..], from.lambda[from.interior..]);
}

/// A poor start of the multipliers does not loosen the solve: one step of a
/// disk in shear from a wildly wrong warm start (random multipliers 10⁴
/// times the converged ones' size) gives the same V and ω as the step from
/// zero. Both meet tolerance 1e-7 against the flow's own scale (wall speed
/// 1): ω is then fixed to about 1e-7 · speed / reach ≈ 5e-7, and the bound
/// 1e-5 leaves room. When the scale was taken of the first iterate, which
/// such a start inflates (and the start's load kicks V and ω by Δt/Mp and
/// Δt/Ip), the solve stopped early: ω then missed by 3.4e-4.
#[test]
fn a_bad_warm_start_does_not_loosen_the_solve() {
    use cellflow::fluid::{SolverSettings, StokesSolver};
    let b = Boundary {
        x: XBoundary::Periodic,
        periodic_y: false,
        flow: Flow::Shear { rate: 1.0 },
        body_force: DVec2::ZERO,
    };
    let m = Mesh::new(1.0 / 32.0, [64, 64], b);
    let u0: Vec<DVec2> = (0..m.len())
        .map(|k| b.flow.velocity((k / m.nodes[0]) as f64 * m.h, 2.0))
        .collect();
    let disk = RigidParticle::new(
        ParticleShape::Disk { radius: 0.2 },
        DVec2::new(1.0 + 0.3 * m.h, 1.0 + 0.2 * m.h),
        0.0,
        1.0,
    );
    let settings = SolverSettings {
        tolerance: 1e-7,
        max_iterations: 3000,
        extrapolate: false,
        ..SolverSettings::default()
    };
    let mut rng = Rng(5);
    let mut step = |scale: f64| {
        let mut solver = StokesSolver::new(m.clone(), 0.0, 1.0);
        let mut body = RigidBody::new(&disk, &m, DVec2::ZERO, 1.0);
        for l in &mut body.lambda {
            *l = DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)) * scale;
        }
        let (mut u, mut p) = (u0.clone(), vec![0.0; m.coarse_len()]);
        let f = vec![DVec2::ZERO; m.len()];
        let rep = solver.solve_with_bodies(
            &mut u,
            &mut p,
            &f,
            std::slice::from_mut(&mut body),
            1e-3,
            &settings,
        );
        assert!(rep.converged, "{rep:?}");
        (body, rep.iterations)
    };
    let (exact, its0) = step(0.0);
    let size = exact.lambda.iter().fold(0.0_f64, |m, l| m.max(l.length()));
    let (started, its1) = step(1e4 * size);
    println!(
        "omega {:.8} from zero ({its0} iterations), {:.8} from the bad start ({its1})",
        exact.omega, started.omega
    );
    // both solves stop at the solver's tolerance: they agree to 1e-8 in ω
    // (printed); a start the iteration did not forget would leave an O(1)
    // difference
    assert!((started.omega - exact.omega).abs() < 1e-5, "omega");
    assert!((started.velocity - exact.velocity).length() < 1e-5, "V");
}

/// (C u, λ) = (u, Cᵀ λ) to round-off, for a disk and an ellipse, one of them
/// across the periodic seam; collocation points are the nodes deeper than
/// h/2 inside plus boundary points about h apart.
#[test]
fn collocation_and_its_transpose_are_adjoint() {
    let m = mesh();
    let mut rng = Rng(9);
    for p in [
        RigidParticle::new(
            ParticleShape::Disk { radius: 0.2 },
            DVec2::new(1.0, 1.0),
            0.0,
            1.0,
        ),
        RigidParticle::new(
            ParticleShape::Ellipse {
                semi_major: 0.3,
                semi_minor: 0.15,
            },
            DVec2::new(0.05, 0.7),
            0.6,
            1.0,
        ),
    ] {
        let (pts, interior) = collocation_points(&p, &m, DVec2::ZERO, 0.5);
        for (k, x) in pts.iter().enumerate() {
            let (_, d) = p.surface_point(*x);
            if k < interior {
                assert!(d < -0.5 * m.h, "interior point {x} at depth {d}");
            } else {
                // placed on the surface by the shape's own parametrisation:
                // round-off of coordinates ~1
                assert!(d.abs() < 1e-12, "boundary point {x} off the surface by {d}");
            }
        }
        let body = RigidBody::new(&p, &m, DVec2::ZERO, 0.5);
        let u: Vec<DVec2> = (0..m.len())
            .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
            .collect();
        let lambda: Vec<DVec2> = (0..body.points.len())
            .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
            .collect();
        let mut cu = Vec::new();
        body.collocate(&u, &mut cu);
        let mut ctl = vec![DVec2::ZERO; m.len()];
        body.scatter(&lambda, &mut ctl);
        let a: f64 = cu.iter().zip(&lambda).map(|(x, y)| x.dot(*y)).sum();
        let b: f64 = u.iter().zip(&ctl).map(|(x, y)| x.dot(*y)).sum();
        assert!(
            (a - b).abs() < 1e-12 * a.abs().max(1.0),
            "(Cu, l) = {a}, (u, CTl) = {b}"
        );
        // a linear field is reproduced exactly at the points
        let lin: Vec<DVec2> = (0..m.len())
            .map(|k| {
                let (i, j) = ((k % m.nodes[0]) as f64 * m.h, (k / m.nodes[0]) as f64 * m.h);
                DVec2::new(0.3 + 0.5 * j, -0.2 * i + 0.1 * j)
            })
            .collect();
        body.collocate(&lin, &mut cu);
        for (x, v) in body.points.iter().zip(&cu) {
            // the seam: the field is not periodic, skip points whose triangle wraps
            if x.x < m.h || x.x > 2.0 - 2.0 * m.h {
                continue;
            }
            let want = DVec2::new(0.3 + 0.5 * x.y, -0.2 * x.x + 0.1 * x.y);
            assert!((*v - want).length() < 1e-12, "at {x}: {v} vs {want}");
        }
    }
}

fn circle(h: f64, tolerance: f64) -> Simulation {
    circle_with(&[
        &format!("domain.h={h}"),
        &format!("systems=[StokesStep(tolerance: {tolerance}, max_iterations: 5000)]"),
    ])
}

/// The seed's circle (`scenarios/jeffery_circle.ron`) without outputs, with `sets`.
fn circle_with(sets: &[&str]) -> Simulation {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jeffery_circle.ron");
    let sets: Vec<String> = ["outputs.csv=None", "outputs.png=None"]
        .iter()
        .chain(sets)
        .map(|s| s.to_string())
        .collect();
    let loaded = cellflow::scenario::load(&path, &sets, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded).unwrap()
}

/// After a step, the fluid moves rigidly at the collocation points: the rms
/// of u(x_k) − V − ω(x_k − G)^⊥ is below the solver tolerance times the
/// largest speed (the convergence criterion, checked here from the fields).
#[test]
fn fluid_moves_rigidly_at_the_collocation_points() {
    let tol = 1e-6;
    let mut sim = circle(1.0 / 32.0, tol);
    sim.proceed(3).unwrap();
    let mut particle = None;
    sim.for_each_particle(|_, p| particle = Some(p.clone()));
    let p = particle.unwrap();
    let mesh = sim.res.fluid.mesh(&sim.res.domain);
    let body = RigidBody::new(&p, &mesh, sim.res.domain.origin, 1.0);
    let mut at = Vec::new();
    body.collocate(&sim.res.fluid.velocity, &mut at);
    let rms = (at
        .iter()
        .enumerate()
        .map(|(k, v)| {
            (*v - body.rigid_velocity(p.velocity, p.angular_velocity, k)).length_squared()
        })
        .sum::<f64>()
        / at.len() as f64)
        .sqrt();
    let speed = sim.res.fluid.max_speed();
    println!(
        "omega {:.5}, rms rigid-motion defect {rms:.2e} (speed {speed:.3})",
        p.angular_velocity
    );
    assert!(
        p.angular_velocity < -0.3,
        "the circle spins clockwise in this shear"
    );
    assert!(rms <= tol * speed, "defect {rms}");
}

/// `CompoundVesicle` places a disk of area φ·se at the membrane's centre;
/// in shear (`scenarios/compound_vesicle_shear.ron` on an 80² grid, 100 steps, φ = 0.2)
/// no membrane node enters the particle and the particle stays inside the
/// membrane, and the disk turns with the shear, clockwise, clearly slower
/// than a free disk (the membrane around it resists): −0.45 Gs < Ω < 0 at
/// every check. Ω/Gs is measured −0.37 at the first, falling in magnitude
/// to −0.23 as the membrane's tension builds; a free disk would turn at
/// about −Gs/2 (the fluid's rotation, less a little for the walls), a disk
/// coupled to no flow at 0: both fail. 100 steps are 2.5e-3 strain
/// units, so the membrane moves little; the long runs that test the
/// repulsion under tank-treading are `cellflow validate compound_vesicle_shear`.
#[test]
fn compound_vesicle_keeps_its_particle_inside() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/compound_vesicle_shear.ron");
    let sets: Vec<String> = [
        "domain.h=0.25",
        "time.stop=0.05",
        "outputs.csv=None",
        "outputs.png=None",
        "bodies[0].filling_fraction=0.2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let loaded = cellflow::scenario::load(&path, &sets, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(loaded).unwrap();
    let (mut se, mut area) = (0.0, 0.0);
    sim.for_each_cell(|_, m| se = m.target_area);
    sim.for_each_particle(|_, p| area = p.shape.area());
    assert!(
        (area / se - 0.2).abs() < 1e-12,
        "filling fraction {}",
        area / se
    );
    for _ in 0..5 {
        sim.proceed(20).unwrap();
        let mut p = None;
        sim.for_each_particle(|_, q| p = Some(q.clone()));
        let p = p.unwrap();
        let mut closest = f64::MAX;
        let mut encloses = false;
        sim.for_each_cell(|_, m| {
            for x in &m.positions {
                closest = closest.min(p.surface_point(*x).1);
            }
            // the particle centre inside the membrane polygon (crossing number)
            let n = m.positions.len();
            for i in 0..n {
                let (a, b) = (m.positions[i], m.positions[(i + 1) % n]);
                if (a.y > p.centre.y) != (b.y > p.centre.y)
                    && p.centre.x < a.x + (p.centre.y - a.y) / (b.y - a.y) * (b.x - a.x)
                {
                    encloses = !encloses;
                }
            }
        });
        println!(
            "t = {:.2e} s: closest node {closest:.3e} m from the particle, omega {:.3}",
            sim.res.clock.time, p.angular_velocity
        );
        assert!(closest > 0.0, "a membrane node entered the particle");
        assert!(encloses, "the particle left the membrane");
        let gs = 50.0;
        assert!(
            -0.45 * gs < p.angular_velocity && p.angular_velocity < 0.0,
            "omega {} outside (-0.45 Gs, 0)",
            p.angular_velocity
        );
    }
}

/// The collocation depth (the seed's ½h, the default 1h) changes the
/// result by a discretisation-level amount: on the seed's circle at h = 1/32
/// after 30 steps the two ω agree within 1 % (0.71 % measured after 40
/// steps; 4e-4 at h = 1/64, see `fluid::dlm`), and both are within 1 % of the
/// confined Stokes value 0.987473 Gs/2 (docs/references.md §1).
#[test]
fn collocation_depth_agrees_with_the_seeds_choice() {
    let omega = |depth: f64| {
        let mut sim = circle_with(&[
            "domain.h=0.03125",
            &format!(
                "systems=[StokesStep(tolerance: 1e-6, max_iterations: 3000, collocation_depth: {depth})]"
            ),
        ]);
        sim.proceed(30).unwrap();
        let mut w = 0.0;
        sim.for_each_particle(|_, p| w = p.angular_velocity);
        w
    };
    let (seed, default) = (omega(0.5), omega(1.0));
    let exact = -0.987473 / 2.0;
    println!("omega: depth 0.5 {seed:.6}, depth 1 {default:.6}, confined Stokes {exact:.6}");
    assert!((seed / default - 1.0).abs() < 0.01);
    for w in [seed, default] {
        assert!((w / exact - 1.0).abs() < 0.01, "omega {w} vs {exact}");
    }
}

/// Navier–Stokes with a rigid particle (docs/method.md §7c: the rigid-body
/// projection after the fluid step): the seed's circle a = 0.15 in Couette
/// flow at Re = Gs a²/ν = 0.02, h = 1/32, so nearly Stokes. The projection
/// leaves the fluid rigid at the collocation points (defect below 1e-9 of
/// the rigid speed) with multipliers of zero net force and torque, the
/// circle stays centred, and over t = 0.5–0.6 it turns at |ω|/(Gs/2) =
/// 0.9931 (measured): +0.57 % from the confined Stokes value 0.987473
/// (+0.40 % at h = 1/64, settled at 0.9914 by t = 1), where the one-shot DLM
/// solve of `StokesStep` gives 0.9875 on this grid. Asserted: within 1 %.
/// Without the zero-force-and-torque condition the projection fed momentum
/// into the channel and the particle oscillated with a growing amplitude.
#[test]
fn navier_stokes_carries_a_rigid_particle_by_projection() {
    let mut sim = circle_with(&[
        "domain.h=0.03125",
        "fluid=NavierStokes(density: 1.0, viscosity: 1.0, flow: Shear(rate: 1.0))",
        "systems=[]",
    ]);
    let (mut sum, mut n) = (0.0, 0);
    for step in 1..=600 {
        sim.step().unwrap();
        if step > 500 {
            sim.for_each_particle(|_, p| sum += p.angular_velocity);
            n += 1;
        }
    }
    let ratio = (sum / n as f64).abs() / 0.5;
    let defect = sim
        .res
        .counters
        .get("NavierStokesStep.rigid_defect")
        .unwrap()
        .max;
    let mut centre = DVec2::ZERO;
    sim.for_each_particle(|_, p| centre = p.centre);
    eprintln!(
        "NS circle: |omega|/(Gs/2) = {ratio:.5}, projection defect {defect:.1e}, centre {centre}"
    );
    // the projection sets the velocity inside the particle to a rigid
    // motion exactly: round-off (4.4e-14 measured)
    assert!(defect < 1e-12, "rigid defect {defect}");
    assert!(
        (centre - DVec2::new(1.0, 1.0)).length() < 1e-3,
        "centre {centre}"
    );
    assert!(
        (ratio / 0.987473 - 1.0).abs() < 0.01,
        "|omega|/(Gs/2) = {ratio}"
    );
}

/// The two multiplier preconditioners (`fluid::dlm`) solve the same
/// problem: on the seed's ellipse at h = 1/64, 20 steps at tolerance 1e-7,
/// ω and θ agree to the solver's accuracy, and `Green` needs fewer Uzawa
/// iterations than `Local` (measured: 45.8 against 230.9 a step; ω apart by
/// 5e-6 relative, θ by 4e-8 rad). The bound on ω: a defect of ε = 1e-7 of
/// the largest speed U = 1 at the n ≈ 80 points leaves ω uncertain by about
/// ε·U·√n/(|ω| a) ≈ 2e-5 relative (a = 0.1, |ω| ≈ 0.5); asserted 1e-4.
/// The `Green` factor forms at every step (no fallback to `Local`).
#[test]
fn multiplier_preconditioners_agree_and_green_iterates_less() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jeffery_ellipse.ron");
    let run = |pc: &str| {
        let sets: Vec<String> = [
            "outputs.csv=None".to_string(),
            "outputs.png=None".to_string(),
            "domain.h=0.015625".to_string(),
            format!(
                "systems=[StokesStep(tolerance: 1e-7, max_iterations: 3000, multiplier_preconditioner: {pc})]"
            ),
        ]
        .to_vec();
        let loaded = cellflow::scenario::load(&path, &sets, &Registry::builtin())
            .unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(loaded).unwrap();
        sim.proceed(20).unwrap();
        let mut p = None;
        sim.for_each_particle(|_, q| p = Some(q.clone()));
        let p = p.unwrap();
        let counter = |name: &str| sim.res.counters.get(name).map_or(0.0, |c| c.sum);
        (
            p.angular_velocity,
            p.angle,
            counter("StokesStep.iterations") / 20.0,
            counter("StokesStep.local_fallbacks"),
        )
    };
    let (w_local, th_local, it_local, _) = run("Local");
    let (w_green, th_green, it_green, fallbacks) = run("Green");
    println!(
        "Local: omega {w_local:.9}, theta {th_local:.9}, {it_local:.1} its/step; \
         Green: omega {w_green:.9}, theta {th_green:.9}, {it_green:.1} its/step"
    );
    assert!(
        (w_green / w_local - 1.0).abs() < 1e-4,
        "omega {w_green} vs {w_local}"
    );
    assert!(
        (th_green - th_local).abs() < 1e-6,
        "theta {th_green} vs {th_local}"
    );
    assert!(
        it_green < it_local,
        "Green {it_green} its/step, Local {it_local}"
    );
    assert_eq!(fallbacks, 0.0, "the Green factor failed to form");
}

/// The `Green` preconditioner of a `Direct` solve is the exact multiplier
/// block of the body at its reference pose (`fluid::dlm::ExactGeometry`):
/// a disk of radius 0.2 in Stokes Poiseuille flow (x periodic, h = 1/32),
/// centred on the reference lattice (h/8), from rest and zero multipliers,
/// so that the reference geometry is the body's own. The CG on the
/// multipliers then has the block's exact inverse (up to the relative
/// shift of 1e-8 that keeps its factor finite on the multipliers the fluid
/// does not feel) and converges in one or two iterations to tolerance
/// 1e-10 (measured: 2); the translated Green's function of H (`Green`
/// before this block, and still where x is not periodic) took 71 and
/// `Local` 333. A block assembled with the responses of the wrong column
/// parity (the pressure lives on the coarse grid, so only shifts by two
/// columns are exact) took 44.
#[test]
fn the_direct_solve_inverts_the_exact_multiplier_block_in_a_step() {
    let h = 1.0 / 32.0;
    let text = |pc: &str, x: f64| {
        format!(
            "Scenario(name: \"disk\", domain: (size: (4.0, 1.0), h: {h}, periodic: (true, false)),
             fluid: Stokes(viscosity: 1.0, flow: Poiseuille(centre_speed: 1.0)),
             systems: [StokesStep(solver: Direct, tolerance: 1e-10, max_iterations: 2000, multiplier_preconditioner: {pc})],
             bodies: [Particle(shape: Disk(radius: 0.2), centre: ({x}, {y}), density: 1.0)],
             time: (dt: 1e-3, max_steps: 1), outputs: (csv: None), nan_check: false)",
            y = 13.25 * h
        )
    };
    let iterations = |pc: &str, x: f64| {
        let loaded = cellflow::scenario::load_str(
            std::path::Path::new("disk.ron"),
            &text(pc, x),
            &[],
            &Registry::builtin(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(loaded).unwrap();
        sim.step().unwrap();
        let c = |name: &str| sim.res.counters.get(name).copied().unwrap();
        assert_eq!(c("StokesStep.local_fallbacks").sum, 0.0, "{pc}: no factor");
        assert!(
            c("StokesStep.residual").last <= 1e-10,
            "{pc}: not converged"
        );
        c("StokesStep.iterations").sum
    };
    let on_lattice = iterations("Green", 2.0 + 0.375 * h);
    let local = iterations("Local", 2.0 + 0.375 * h);
    println!("exact block: {on_lattice} iterations, Local {local}");
    assert!(
        on_lattice <= 2.0,
        "{on_lattice} iterations with the exact block"
    );
    assert!(local > 20.0 * on_lattice, "Local took {local}");
}
