//! Every built-in system keeps its declared contract (`System::reads`,
//! `System::writes`): run alone on a state reached by a few steps of a
//! coarse scenario, it changes nothing outside `writes()`, and what it
//! writes is bit for bit the same when everything it neither reads nor
//! writes is perturbed first.
//!
//! The state is compared bit for bit, part by part: membrane positions,
//! velocities and forces; particle motion and loads; grid velocity,
//! pressure and force; the window; which bodies exist; the diagnostics
//! (counters, series, the stop request). Perturbations are small and
//! deterministic, so every part they touch really differs; the domain's
//! origin is moved by 1e-3 h (its shift count is left alone).

use std::collections::BTreeMap;

use cellflow::prelude::*;
use cellflow::units::Units;

/// Stokes in a walled channel: a cell close to a disk (within the
/// repulsion range) and to a wall.
const STOKES: &str = r#"Scenario(
    name: "contracts_stokes", units: (base: Seed),
    domain: (size: (16.0, 8.0), h: 0.25, periodic: (true, false)),
    fluid: Stokes(viscosity: 1.0, flow: Poiseuille(centre_speed: 1.0)),
    materials: {"rbc": (kl: 5e-8, kb: 5e-10, ks: 1e-5)},
    bodies: [
        Cell(material: "rbc", radius: 2.0, nodes: 48, swelling_ratio: 0.8, centre: (5.0, 3.0)),
        Particle(shape: Disk(radius: 1.0), centre: (8.7, 3.0)),
    ],
    systems: [StokesStep(tolerance: 1e-6), SteadyState(window: 3e-4, windows: 2, min_time: 0.0), OverlapCheck(every: 1)],
    time: (dt: 1e-4, max_steps: 100),
)"#;

/// Navier–Stokes behind an advancing interface, the window following it.
const INTERFACE: &str = r#"Scenario(
    name: "contracts_interface", units: (base: Seed),
    domain: (size: (16.0, 8.0), h: 0.25),
    fluid: NavierStokes(density: 1.0, viscosity: 0.012, flow: Interface(speed: 2.0), left: DoNothing),
    window: FollowInterface,
    materials: {"rbc": (kl: 5e-8, kb: 5e-10, ks: 1e-5)},
    bodies: [
        Cell(material: "rbc", radius: 2.0, nodes: 48, swelling_ratio: 0.8, centre: (11.0, 4.0)),
        Particle(shape: Disk(radius: 0.8), centre: (5.0, 4.0)),
    ],
    systems: [Hematocrit(widths: [4.0, 6.0])],
    time: (dt: 1e-5, max_steps: 100),
)"#;

/// Free draining: membranes move at force / drag.
const FREE: &str = r#"Scenario(
    name: "contracts_free", units: (base: Seed),
    domain: (size: (12.0, 12.0), h: 0.5),
    fluid: FreeDraining(drag: 1.0),
    materials: {"rbc": ()},
    bodies: [Cell(material: "rbc", radius: 2.8, nodes: 40, swelling_ratio: 0.7, centre: (6.0, 6.0))],
    time: (dt: 1e-6, max_steps: 100),
)"#;

/// A state three steps into `scenario` (so velocities, forces and
/// pressure are set).
fn state(scenario: &str) -> Simulation {
    let loaded = cellflow::scenario::load_str(
        "contracts.ron".as_ref(),
        scenario,
        &[],
        &Registry::builtin(),
    )
    .expect("the scenario loads");
    let mut sim = Simulation::new(loaded).expect("the systems set up");
    sim.proceed(3).expect("three steps run");
    sim
}

/// Every part, one bit each.
const PARTS: [Access; 11] = [
    Access::MEMBRANE_POSITIONS,
    Access::MEMBRANE_VELOCITIES,
    Access::MEMBRANE_FORCES,
    Access::PARTICLE_MOTION,
    Access::PARTICLE_LOADS,
    Access::FLUID_VELOCITY,
    Access::FLUID_PRESSURE,
    Access::FLUID_FORCE,
    Access::DOMAIN,
    Access::BODIES,
    Access::DIAGNOSTICS,
];

type Parts = BTreeMap<&'static str, (Access, Vec<u64>)>;

fn bits(v: &[DVec2]) -> impl Iterator<Item = u64> + '_ {
    v.iter().flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
}

/// Every part of the state, as bits.
fn parts(sim: &Simulation) -> Parts {
    let mut p: Parts = BTreeMap::new();
    let mut put = |name, access, v: Vec<u64>| {
        p.entry(name).or_insert((access, Vec::new())).1.extend(v);
    };
    let mut bodies = Vec::new();
    sim.for_each_cell(|id, m| {
        bodies.push(u64::from(id.0));
        put(
            "membrane positions",
            Access::MEMBRANE_POSITIONS,
            bits(&m.positions).collect(),
        );
        put(
            "membrane velocities",
            Access::MEMBRANE_VELOCITIES,
            bits(&m.velocities).collect(),
        );
        put(
            "membrane forces",
            Access::MEMBRANE_FORCES,
            bits(&m.forces).collect(),
        );
    });
    sim.for_each_particle(|id, q| {
        bodies.push(1 << 32 | u64::from(id.0));
        let motion = [
            q.centre.x,
            q.centre.y,
            q.angle,
            q.velocity.x,
            q.velocity.y,
            q.angular_velocity,
        ];
        put(
            "particle motion",
            Access::PARTICLE_MOTION,
            motion.iter().map(|x| x.to_bits()).collect(),
        );
        put(
            "particle loads",
            Access::PARTICLE_LOADS,
            [q.force.x, q.force.y, q.torque]
                .iter()
                .map(|x| x.to_bits())
                .collect(),
        );
    });
    put("bodies", Access::BODIES, bodies);
    let r = &sim.res;
    put(
        "fluid velocity",
        Access::FLUID_VELOCITY,
        bits(&r.fluid.velocity).collect(),
    );
    put(
        "fluid force",
        Access::FLUID_FORCE,
        bits(&r.fluid.force).collect(),
    );
    put(
        "fluid pressure",
        Access::FLUID_PRESSURE,
        r.fluid.pressure.iter().map(|x| x.to_bits()).collect(),
    );
    put(
        "domain",
        Access::DOMAIN,
        vec![
            r.domain.origin.x.to_bits(),
            r.domain.origin.y.to_bits(),
            r.domain.shifts,
        ],
    );
    // Debug prints every f64 exactly (shortest round-trip form)
    let diag = format!("{:?} {:?} {:?}", r.counters, r.series, r.stop);
    put(
        "diagnostics",
        Access::DIAGNOSTICS,
        diag.bytes().map(u64::from).collect(),
    );
    p
}

/// Perturbs every part of `sim` in `which`, slightly and everywhere.
fn perturb(sim: &mut Simulation, which: Access) {
    let h = sim.res.domain.h;
    let wobble = |k: usize| DVec2::new((k as f64 * 0.7).sin(), (k as f64 * 1.3).cos());
    for (_, m) in cells_mut(&mut sim.world) {
        for (k, x) in m.positions.iter_mut().enumerate() {
            if which.contains(Access::MEMBRANE_POSITIONS) {
                *x += wobble(k) * (1e-3 * h);
            }
        }
        if which.contains(Access::MEMBRANE_VELOCITIES) {
            m.velocities
                .iter_mut()
                .enumerate()
                .for_each(|(k, v)| *v += wobble(k) * 1e-6);
        }
        if which.contains(Access::MEMBRANE_FORCES) {
            m.forces
                .iter_mut()
                .enumerate()
                .for_each(|(k, f)| *f += wobble(k) * 1e-9);
        }
    }
    for (_, q) in particles_mut(&mut sim.world) {
        if which.contains(Access::PARTICLE_MOTION) {
            q.centre += DVec2::new(1e-3 * h, -1e-3 * h);
            q.angle += 1e-3;
            q.velocity += DVec2::new(1e-6, 2e-6);
            q.angular_velocity += 1e-3;
        }
        if which.contains(Access::PARTICLE_LOADS) {
            q.force += DVec2::new(1e-9, -1e-9);
            q.torque += 1e-15;
        }
    }
    let f = &mut sim.res.fluid;
    if which.contains(Access::FLUID_VELOCITY) {
        f.velocity
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v += wobble(k) * 1e-6);
    }
    if which.contains(Access::FLUID_FORCE) {
        f.force
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v += wobble(k) * 1e3);
    }
    if which.contains(Access::FLUID_PRESSURE) {
        f.pressure
            .iter_mut()
            .enumerate()
            .for_each(|(k, p)| *p += 1e-3 * wobble(k).x);
    }
    if which.contains(Access::DOMAIN) {
        sim.res.domain.origin.x += 1e-3 * h;
    }
}

/// `name` alone, freshly built with `params` (SI) and set up, run once on
/// `sim`.
fn run_alone(sim: &mut Simulation, name: &str, params: &str) -> (Access, Access) {
    let registry = Registry::builtin();
    let mut system = registry
        .get(name)
        .expect("a built-in system")
        .build(params, &Units::SI)
        .unwrap_or_else(|e| panic!("{name}: {}", e.message))
        .system;
    system
        .setup(&mut sim.world, &mut sim.res)
        .unwrap_or_else(|e| panic!("{name} sets up: {e}"));
    let mut ctx = StepCtx::new(&mut sim.world, &mut sim.res);
    system
        .run(&mut ctx)
        .unwrap_or_else(|e| panic!("{name} runs: {e}"));
    (system.reads(), system.writes())
}

/// The parts that differ between `a` and `b`.
fn differing(a: &Parts, b: &Parts) -> Vec<(&'static str, Access)> {
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(*v))
        .map(|(k, v)| (*k, v.0))
        .collect()
}

/// Holds `name` to its contract on `scenario`; `prepare` sets up what the
/// system needs to do its work (applied to both copies).
fn check(scenario: &str, name: &str, params: &str, prepare: impl Fn(&mut Simulation)) {
    let mut a = state(scenario);
    prepare(&mut a);
    let before = parts(&a);
    let (reads, writes) = run_alone(&mut a, name, params);
    let after = parts(&a);
    let changed = differing(&before, &after);
    assert!(
        !changed.is_empty(),
        "{name} changed nothing: the check would not see a fault"
    );
    let undeclared: Vec<_> = changed
        .iter()
        .filter(|(_, acc)| !writes.contains(*acc))
        .collect();
    assert!(
        undeclared.is_empty(),
        "{name} changed {undeclared:?}, which its writes() ({:?}) does not list",
        writes.names()
    );
    // perturb what it neither reads nor writes: its writes must not move
    let mut others = Access::NOTHING;
    for part in PARTS {
        if !reads.contains(part) && !writes.contains(part) {
            others = others | part;
        }
    }
    let mut b = state(scenario);
    prepare(&mut b);
    perturb(&mut b, others);
    let perturbed = parts(&b);
    let moved: Vec<_> = differing(&before, &perturbed)
        .into_iter()
        .map(|(k, _)| k)
        .collect();
    run_alone(&mut b, name, params);
    let after_b = parts(&b);
    let depends: Vec<&str> = after
        .iter()
        .filter(|(k, (acc, v))| writes.contains(*acc) && after_b.get(*k).map(|x| &x.1) != Some(v))
        .map(|(k, _)| *k)
        .collect();
    assert!(
        depends.is_empty(),
        "{name}'s writes {depends:?} changed when {moved:?} (not in its reads() {:?}) were perturbed",
        reads.names()
    );
}

/// Puts the interface three coarse cells ahead of the window, so that
/// `AdvanceDomain` must move it (and the rest of the run is unchanged).
fn interface_ahead(sim: &mut Simulation) {
    let h = sim.res.domain.h;
    for s in sim.world.query_mut::<&mut DomainShifter>() {
        s.anchor -= 6.0 * h;
    }
}

#[test]
fn force_and_transfer_systems_keep_their_contracts() {
    for name in [
        "ClearForces",
        "SpringForce",
        "BendingForce",
        "AreaPenalty",
        "MorseRepulsion",
        "SpreadForces",
        "InterpolateVelocity",
        "IntegrateMembranes",
    ] {
        check(STOKES, name, "()", |_| {});
    }
}

#[test]
fn fluid_systems_keep_their_contracts() {
    check(STOKES, "StokesStep", "(tolerance: 1e-6)", |_| {});
    check(INTERFACE, "NavierStokesStep", "()", |_| {});
    // velocities at rest, so that setting them from the forces changes them
    check(FREE, "FreeDrainingVelocity", "()", |sim| {
        for (_, m) in cells_mut(&mut sim.world) {
            m.velocities.fill(DVec2::ZERO);
        }
    });
}

#[test]
fn window_and_diagnostic_systems_keep_their_contracts() {
    check(INTERFACE, "AdvanceDomain", "()", interface_ahead);
    check(INTERFACE, "Hematocrit", "(widths: [4e-6])", |_| {});
    check(
        STOKES,
        "SteadyState",
        "(window: 3e-7, windows: 2, min_time: 0.0)",
        |_| {},
    );
    check(STOKES, "OverlapCheck", "(every: 1)", |_| {});
}

/// Every built-in system is checked above.
#[test]
fn every_builtin_system_is_checked() {
    let src = include_str!("system_contracts.rs");
    for name in Registry::builtin().names() {
        assert!(
            src.contains(&format!("\"{name}\"")),
            "{name} has no contract check"
        );
    }
}
