//! The fluid coupled with membranes by the immersed boundary (docs/method.md §4, §7b;
//! docs/references.md §6, §7).

use cellflow::prelude::*;

fn sim_from(text: &str) -> Simulation {
    let loaded = cellflow::scenario::load_str("test.ron".as_ref(), text, &[], &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded).unwrap()
}

fn load(file: &str, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let loaded = cellflow::scenario::load(&path, &sets, &Registry::builtin())
        .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded).unwrap()
}

fn cell(sim: &Simulation) -> (Vec<DVec2>, Vec<DVec2>) {
    let mut out = (Vec::new(), Vec::new());
    sim.for_each_cell(|_, m| out = (m.positions.clone(), m.velocities.clone()));
    out
}

/// A ring of springs stretched 5 % beyond rest (no bending, no area
/// penalty) in a closed box of Stokes fluid: the tension T = k_l (l − l0)/l0²
/// is balanced by a pressure jump T/R and the exact flow is at rest. Reports
/// the spurious velocity and the jump for two grids. The jump, the mean
/// pressure inside less the mean outside (beyond the kernel's smearing), is
/// −0.27 % off T/R at h = 0.3125 µm and −0.01 % at 0.15625: within 0.5 %
/// and 0.1 % of T/R there, bounds that a spring force 0.5 % off (a seeded
/// fault: +0.49 % at 0.15625) exceeds. The spurious velocity, the IB method's error, falls at
/// first order (8.998e-2 to 4.771e-2 m/s, 0.53 when h halves): it must fall
/// by at least a third, which a method with no convergence in h fails.
#[test]
fn pressurised_ring_balances_its_tension_with_a_pressure_jump() {
    let (r0, kl, mu) = (2.8e-6, 5e-8, 1.2e-3);
    let mut spurious = Vec::new();
    for h in [0.3125, 0.15625] {
        let text = format!(
            r#"Scenario(name: "ring", units: (base: Seed), domain: (size: (20.0, 20.0), h: {h}),
               fluid: Stokes(viscosity: 0.012), materials: {{"ring": (kl: 5e-8, kb: 0.0, ks: 0.0)}},
               bodies: [Cell(material: "ring", radius: 2.8, nodes: 76, centre: (10.0, 10.0), stretch: (1.05, 1.05))],
               time: (dt: 1e-6, max_steps: 1), outputs: (csv: None))"#
        );
        let mut sim = sim_from(&text);
        sim.proceed(1).unwrap();
        let (x, _) = cell(&sim);
        let n = x.len();
        let l = (x[1] - x[0]).length();
        let l0 = l / 1.05;
        let t = kl * (l - l0) / (l0 * l0);
        let r = 1.05 * r0 * 1.0; // circumradius of the stretched polygon (the rest circle's is R0)
        let g = &sim.res.fluid;
        let h_m = sim.res.domain.h;
        let c = DVec2::splat(10e-6);
        let (mut pin, mut nin, mut pout, mut nout) = (0.0, 0, 0.0, 0);
        for cj in 0..g.pressure_nodes[1] {
            for ci in 0..g.pressure_nodes[0] {
                let q = DVec2::new(ci as f64, cj as f64) * 2.0 * h_m;
                let d = (q - c).length();
                let p = g.pressure[cj * g.pressure_nodes[0] + ci];
                if d < 0.5 * r {
                    pin += p;
                    nin += 1;
                } else if d > 1.5 * r {
                    pout += p;
                    nout += 1;
                }
            }
        }
        let jump = pin / nin as f64 - pout / nout as f64;
        let umax = g.max_speed();
        println!(
            "h = {h} um, N = {n}: jump {jump:.4e} Pa vs T/R {:.4e} Pa ({:+.2} %), max spurious speed {umax:.3e} m/s = {:.2e} T/mu",
            t / r,
            100.0 * (jump / (t / r) - 1.0),
            umax / (t / mu)
        );
        spurious.push(umax);
        let tolerance = if h < 0.2 { 1e-3 } else { 5e-3 };
        assert!(
            (jump / (t / r) - 1.0).abs() < tolerance,
            "h = {h}: pressure jump {jump} vs T/R {} (tolerance {tolerance})",
            t / r
        );
    }
    assert!(
        spurious[1] < spurious[0] * (2.0 / 3.0),
        "spurious velocity does not fall at first order with h: {spurious:?}"
    );
}

/// A relaxed circular membrane (s* = 1, the seed's constants, at its energy
/// minimum) in quiescent Navier–Stokes fluid stays at rest. Its node forces
/// F_i must be at the rest-shape tolerance, |F_i| ≤ tol · k_l/R0 (the
/// minimiser's guarantee, not what the force systems produce: a force
/// system 1 % off leaves forces of 1 % of k_l/R0 and fails here), and the
/// flow they can drive is bounded by that of their most, N · tol · k_l/R0,
/// as one regularised 2D Stokeslet, (ln(L/h) + 1)/(4πµ) times it; the nodes
/// move by less than that speed times t. Measured: Σ|F_i| = 7.3e-11 N/m
/// against the 1.36e-10 allowed, speed 1.3e-9 m/s against 4.7e-8.
#[test]
fn relaxed_circle_in_quiescent_fluid_stays_at_rest() {
    let text = r#"Scenario(name: "still", units: (base: Seed), domain: (size: (20.0, 20.0), h: 0.3125),
       fluid: NavierStokes(density: 1.0, viscosity: 0.012), materials: {"rbc": ()},
       bodies: [Cell(material: "rbc", radius: 2.8, nodes: 76, centre: (10.0, 10.0))],
       time: (dt: 1e-5, max_steps: 200), outputs: (csv: None))"#;
    let mut sim = sim_from(text);
    let (x0, _) = cell(&sim);
    sim.proceed(1).unwrap();
    let mut force_sum = 0.0;
    sim.for_each_cell(|_, m| force_sum = m.forces.iter().map(|f| f.length()).sum::<f64>());
    sim.proceed(199).unwrap();
    let (x1, _) = cell(&sim);
    let umax = sim.res.fluid.max_speed();
    let moved = x0
        .iter()
        .zip(&x1)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0_f64, f64::max);
    let allowed = 76.0 * cellflow::membrane::REST_SHAPE_TOLERANCE * 5e-8 / 2.8e-6;
    assert!(
        force_sum <= allowed,
        "residual forces {force_sum:e} N/m above the rest-shape tolerance's {allowed:e}"
    );
    let bound = allowed * ((20.0_f64 / 0.3125).ln() + 1.0) / (4.0 * std::f64::consts::PI * 1.2e-3);
    println!(
        "largest spurious speed {umax:.3e} m/s (bound {bound:.3e}); largest node displacement {moved:.3e} m after 200 steps"
    );
    assert!(umax < bound, "spurious speed {umax} above {bound}");
    assert!(moved < bound * sim.res.clock.time, "node moved {moved} m");
}

/// The stretched ring of `scenarios/relaxing_ring.ron` (here on a 64² grid,
/// to 10 µs) returns to a circle with no area penalty: the aspect ratio of
/// its second area moments falls from 1.5625 to within 1 % of 1 (it passes
/// 1.004 near 7 µs), and the enclosed area changes by less than 1 % (the IB
/// volume leakage). Afterwards the ring, whose springs keep its perimeter
/// while the leak has shrunk its area, settles into a slightly elongated
/// equilibrium (aspect ratio 1.036 by 40 µs): the seed's area penalty is what
/// prevents that.
#[test]
fn relaxing_ring_returns_to_a_circle_conserving_area() {
    let mut sim = load(
        "scenarios/relaxing_ring.ron",
        &["domain.h=0.3125", "outputs.csv=None", "outputs.png=None"],
    );
    let (x0, _) = cell(&sim);
    let a0 = polygon_area(&x0);
    let (mut worst_area, mut roundest) = (0.0_f64, f64::MAX);
    for _ in 0..20 {
        sim.proceed(50).unwrap();
        let (x, _) = cell(&sim);
        let drift = polygon_area(&x) / a0 - 1.0;
        worst_area = worst_area.max(drift.abs());
        roundest = roundest.min(aspect_ratio(&x));
        println!(
            "t = {:.2e} s: aspect ratio {:.5}, area {:+.3} %",
            sim.res.clock.time,
            aspect_ratio(&x),
            100.0 * drift
        );
    }
    assert!(
        roundest - 1.0 < 0.01,
        "never returned to a circle: aspect ratio >= {roundest}"
    );
    assert!(worst_area < 0.01, "area drift {worst_area}");
}

/// The undisturbed Poiseuille speed averaged over the polygon's area (by
/// sampling a 200 × 200 lattice over its bounding box).
fn mean_flow_over(x: &[DVec2], u_c: f64, height: f64) -> f64 {
    let (lo, hi) = x.iter().fold(
        (DVec2::splat(f64::MAX), DVec2::splat(f64::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    let inside = |q: DVec2| {
        let mut c = false;
        for i in 0..x.len() {
            let (a, b) = (x[i], x[(i + 1) % x.len()]);
            if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x) {
                c = !c;
            }
        }
        c
    };
    let (mut s, mut n) = (0.0, 0);
    for j in 0..200 {
        for i in 0..200 {
            let q = lo + (hi - lo) * DVec2::new((i as f64 + 0.5) / 200.0, (j as f64 + 0.5) / 200.0);
            if inside(q) {
                s += 4.0 * u_c * q.y * (height - q.y) / (height * height);
                n += 1;
            }
        }
    }
    s / n as f64
}

/// `scenarios/cell_in_poiseuille.ron` on a 32-point grid: after the start-up
/// (10 µs, 1.5 R0²/ν), the centred cell moves downstream at the local fluid
/// speed — the undisturbed flow averaged over its area — within 5 % (the
/// cell lags the flow it displaces by a few per cent; docs/references.md
/// §7) and stays on the centre line.
#[test]
fn cell_in_poiseuille_travels_near_the_local_fluid_speed() {
    let mut sim = load(
        "scenarios/cell_in_poiseuille.ron",
        &[
            "domain.h=0.3125",
            "domain.size=(20.0, 10.0)",
            "outputs.csv=None",
            "outputs.png=None",
        ],
    );
    sim.proceed(1000).unwrap();
    let (x0, _) = cell(&sim);
    let t0 = sim.res.clock.time;
    sim.proceed(500).unwrap();
    let (x1, _) = cell(&sim);
    let v = (centroid(&x1) - centroid(&x0)) / (sim.res.clock.time - t0);
    let local = mean_flow_over(&x1, 1e-2, 10e-6);
    let ratio = v.x / local;
    println!(
        "cell speed {:.4e} m/s = {:.3} of the centre-line speed, {ratio:.3} of the local mean flow {local:.4e}; lateral {:.2e} m/s",
        v.x,
        v.x / 1e-2,
        v.y
    );
    assert!(
        (0.95..1.0).contains(&ratio),
        "cell speed / local flow {ratio}"
    );
    // on the centre line only the asymmetry of the discrete shape and of
    // the grid pushes the cell sideways: 9.7e-5 of its speed measured; a
    // lateral force of the wrong sign (a drift to a wall) exceeds 1e-3
    assert!(v.y.abs() < 1e-3 * v.x, "lateral drift {}", v.y);
}
