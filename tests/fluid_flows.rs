//! Fluid solver validations against exact flows (docs/method.md §6, §7; docs/references.md §6).

use cellflow::fluid::{Boundary, Flow, Mesh, SolverSettings, StokesSolver, XBoundary};
use glam::DVec2;

/// A channel [0, L] × [0, H] with walls in y.
fn channel(
    x: XBoundary,
    flow: Flow,
    mu: f64,
    cells: [usize; 2],
    size: DVec2,
) -> (Mesh, Vec<DVec2>) {
    let h = size.y / cells[1] as f64;
    let body_force = match (x, flow) {
        (XBoundary::Periodic, Flow::Poiseuille { centre_speed }) => {
            DVec2::new(8.0 * mu * centre_speed / (size.y * size.y), 0.0)
        }
        _ => DVec2::ZERO,
    };
    let b = Boundary {
        x,
        periodic_y: false,
        flow,
        body_force,
    };
    let mesh = Mesh::new(h, cells, b);
    let mut u = vec![DVec2::ZERO; mesh.len()];
    for j in 0..mesh.nodes[1] {
        for i in 0..mesh.nodes[0] {
            if mesh.is_dirichlet(i, j) {
                u[mesh.idx(i, j)] = flow.velocity(j as f64 * h, size.y);
            }
        }
    }
    (mesh, u)
}

/// Steady Stokes from rest reproduces the Couette and Poiseuille profiles at
/// every node to the solver tolerance (the P1 solution of a 1D quadratic is
/// nodally exact), for each x boundary; the pressure gradient is −G when the
/// ends drive a Poiseuille flow; the returned divergence is below tolerance.
#[test]
fn steady_couette_and_poiseuille_are_exact_for_every_boundary() {
    let mu = 1.2e-3;
    let size = DVec2::new(20e-6, 8e-6);
    let settings = SolverSettings {
        tolerance: 1e-11,
        max_iterations: 300,
        extrapolate: false,
        ..SolverSettings::default()
    };
    for x in [
        XBoundary::Periodic,
        XBoundary::Dirichlet,
        XBoundary::DoNothingLeft,
    ] {
        for flow in [
            Flow::Shear { rate: 300.0 },
            Flow::Poiseuille { centre_speed: 1e-2 },
        ] {
            for alpha in [0.0, 1e3 / 1e-8] {
                let (mesh, mut u) = channel(x, flow, mu, [40, 16], size);
                let f = vec![mesh.boundary.body_force; mesh.len()];
                let mut p = vec![0.0; mesh.coarse_len()];
                let mut solver = StokesSolver::new(mesh.clone(), alpha, mu);
                if alpha > 0.0 {
                    // quasi-Stokes: the steady profile is its fixed point
                    for j in 0..mesh.nodes[1] {
                        for i in 0..mesh.nodes[0] {
                            u[mesh.idx(i, j)] = flow.velocity(j as f64 * mesh.h, size.y);
                        }
                    }
                }
                let rep = solver.solve(&mut u, &mut p, &f, &settings);
                assert!(rep.converged, "{x:?} {flow:?} α={alpha}: {rep:?}");
                let umax = flow
                    .velocity(0.5 * size.y, size.y)
                    .x
                    .abs()
                    .max(flow.velocity(size.y, size.y).x.abs());
                let mut err = 0.0_f64;
                for j in 0..mesh.nodes[1] {
                    for i in 0..mesh.nodes[0] {
                        let e = u[mesh.idx(i, j)] - flow.velocity(j as f64 * mesh.h, size.y);
                        err = err.max(e.length());
                    }
                }
                println!(
                    "{x:?} {flow:?} α={alpha:e}: {} its, residual {:e}, max error {:e}",
                    rep.iterations,
                    rep.residual,
                    err / umax
                );
                assert!(
                    err / umax < 1e-9,
                    "{x:?} {flow:?}: max nodal error {:e}",
                    err / umax
                );
                assert!(
                    rep.residual <= settings.tolerance,
                    "divergence after the step {:e}",
                    rep.residual
                );
                // the pressure: a linear field, which P1 holds exactly, of
                // slope −G = µ u'' = −8µU/H² where the ends drive the
                // Poiseuille flow, 0 where a body force does (periodic x)
                // and for Couette; between coarse neighbours along x
                let g = match (x, flow) {
                    (XBoundary::Periodic, _) => 0.0,
                    (_, Flow::Poiseuille { centre_speed }) => {
                        8.0 * mu * centre_speed / (size.y * size.y)
                    }
                    _ => 0.0,
                };
                let scale = 8.0 * mu * 1e-2 / (size.y * size.y) * 2.0 * mesh.h;
                let mut perr = 0.0_f64;
                for cj in 0..mesh.coarse[1] {
                    for ci in 0..mesh.coarse[0] - 1 {
                        let dp = p[mesh.coarse_idx(ci + 1, cj)] - p[mesh.coarse_idx(ci, cj)];
                        perr = perr.max((dp + g * 2.0 * mesh.h).abs() / scale);
                    }
                }
                // measured ≤ 5.2e-9 (the pressure of an Uzawa solve to 1e-11
                // on the divergence); 5e-8, which a gradient off by 1e-7
                // relative, a sign or a missing body force all exceed
                println!("    pressure step error {perr:.2e} of G·2h");
                assert!(
                    perr < 5e-8,
                    "{x:?} {flow:?}: pressure gradient off −G by {perr:e}"
                );
            }
        }
    }
}

use std::f64::consts::PI;

use cellflow::fluid::advection::Advection;

/// Errors of the (quasi-)Stokes solution of the manufactured flow
/// u = (sin πx cos πy, −cos πx sin πy), p = sin πx sin πy, ν = 1, with
/// f = (α + 2π²ν) u + ∇p, on an `n`-cell-high grid: (velocity max nodal
/// error, velocity discrete L², pressure discrete L² after removing the mean).
fn manufactured(n: usize, x: XBoundary, periodic_y: bool, alpha: f64) -> (f64, f64, f64, usize) {
    let (lx, ly) = (
        if x == XBoundary::Periodic { 2.0 } else { 1.0 },
        if periodic_y { 2.0 } else { 1.0 },
    );
    let h = 1.0 / n as f64;
    let cells = [(lx * n as f64) as usize, (ly * n as f64) as usize];
    let b = Boundary {
        x,
        periodic_y,
        flow: Flow::Rest,
        body_force: DVec2::ZERO,
    };
    let mesh = Mesh::new(h, cells, b);
    let exact_u = |x: f64, y: f64| {
        DVec2::new(
            (PI * x).sin() * (PI * y).cos(),
            -(PI * x).cos() * (PI * y).sin(),
        )
    };
    let exact_p = |x: f64, y: f64| (PI * x).sin() * (PI * y).sin();
    let nu = 1.0;
    let mut u = vec![DVec2::ZERO; mesh.len()];
    let mut f = vec![DVec2::ZERO; mesh.len()];
    for j in 0..mesh.nodes[1] {
        for i in 0..mesh.nodes[0] {
            let (x, y) = (i as f64 * h, j as f64 * h);
            let k = mesh.idx(i, j);
            let grad_p = PI
                * DVec2::new(
                    (PI * x).cos() * (PI * y).sin(),
                    (PI * x).sin() * (PI * y).cos(),
                );
            f[k] = exact_u(x, y) * (alpha + 2.0 * PI * PI * nu) + grad_p;
            if mesh.is_dirichlet(i, j) {
                u[k] = exact_u(x, y);
            }
        }
    }
    let mut p = vec![0.0; mesh.coarse_len()];
    let mut solver = StokesSolver::new(mesh.clone(), alpha, nu);
    let settings = SolverSettings {
        tolerance: 1e-12,
        max_iterations: 500,
        extrapolate: false,
        ..SolverSettings::default()
    };
    let rep = solver.solve(&mut u, &mut p, &f, &settings);
    assert!(rep.converged, "n = {n}: {rep:?}");
    let (mut emax, mut e2) = (0.0_f64, 0.0);
    for j in 0..mesh.nodes[1] {
        for i in 0..mesh.nodes[0] {
            let e = (u[mesh.idx(i, j)] - exact_u(i as f64 * h, j as f64 * h)).length();
            emax = emax.max(e);
            e2 += mesh.mass(i, j) * e * e;
        }
    }
    // pressure: compare after removing the (mass-weighted) means of both
    let (mut pm, mut em, mut m) = (0.0, 0.0, 0.0);
    for cj in 0..mesh.coarse[1] {
        for ci in 0..mesh.coarse[0] {
            let w = mesh.coarse_mass(ci, cj);
            pm += w * p[mesh.coarse_idx(ci, cj)];
            em += w * exact_p(2.0 * ci as f64 * h, 2.0 * cj as f64 * h);
            m += w;
        }
    }
    let mut ep2 = 0.0;
    for cj in 0..mesh.coarse[1] {
        for ci in 0..mesh.coarse[0] {
            let w = mesh.coarse_mass(ci, cj);
            let e = (p[mesh.coarse_idx(ci, cj)] - pm / m)
                - (exact_p(2.0 * ci as f64 * h, 2.0 * cj as f64 * h) - em / m);
            ep2 += w * e * e;
        }
    }
    (emax, e2.sqrt(), ep2.sqrt(), rep.iterations)
}

/// Second order for the velocity and at least 1.5 for the pressure, over
/// four grids, for Stokes (α = 0) and quasi-Stokes (α = 100), walled and
/// periodic. The velocity's is the theory's for P1-iso-P2/P1 (2 in L² and
/// at the nodes), less 0.15 for the pre-asymptotic spread between the
/// coarsest grids. The pressure's theory is 1 in L², the worst case; on
/// these uniform grids it converges faster, 1.56–2.03 between the finer
/// grids (walls: 1.64, 1.56, 1.94, 1.74; periodic x: 1.68, 1.58, 2.00,
/// 1.87; doubly periodic: 2.01–2.03), and the README states ≥ 1.5: the
/// bound. A seeded fault that leaves the velocity untouched, the wall row of
/// pressure nodes weighted 0.98 in both the divergence and the gradient,
/// gives 1.49 at n = 64 and fails it (the former 0.85 passed it).
#[test]
fn manufactured_stokes_converges_at_second_order() {
    for (x, py) in [
        (XBoundary::Dirichlet, false),
        (XBoundary::Periodic, false),
        (XBoundary::Periodic, true),
    ] {
        for alpha in [0.0, 100.0] {
            let grids = [8, 16, 32, 64];
            let errs: Vec<(f64, f64, f64, usize)> = grids
                .iter()
                .map(|n| manufactured(*n, x, py, alpha))
                .collect();
            println!("{x:?}, periodic y {py}, alpha {alpha}:");
            println!("| 1/h | u max | order | u L2 | order | p L2 | order | Uzawa its |");
            for (k, (n, e)) in grids.iter().zip(&errs).enumerate() {
                let o = |a: f64, b: f64| (a / b).log2();
                if k == 0 {
                    println!(
                        "| {n} | {:.3e} | | {:.3e} | | {:.3e} | | {} |",
                        e.0, e.1, e.2, e.3
                    );
                } else {
                    let p = errs[k - 1];
                    println!(
                        "| {n} | {:.3e} | {:.2} | {:.3e} | {:.2} | {:.3e} | {:.2} | {} |",
                        e.0,
                        o(p.0, e.0),
                        e.1,
                        o(p.1, e.1),
                        e.2,
                        o(p.2, e.2),
                        e.3
                    );
                    if k >= 2 {
                        assert!(
                            o(p.0, e.0) > 1.85 && o(p.1, e.1) > 1.85,
                            "velocity order at n = {n}"
                        );
                        assert!(o(p.2, e.2) > 1.5, "pressure order at n = {n}");
                    }
                }
            }
        }
    }
}

/// The wave-like advection of u0 = (sin 2πx cos 2πy, cos 2π(x+y)) by the
/// divergence-free V = (sin 2πy, 1/2) in the unit periodic box to t = 1/4,
/// against the exact solution u0(x + (cos 2πy − cos 2πy0)/π, y0), y0 = y − t/2.
/// The method is second order in space and time (τ ∝ h): asserted > 1.8.
#[test]
fn wave_like_advection_converges_at_second_order() {
    let t = 0.25;
    let u0 = |x: f64, y: f64| {
        DVec2::new(
            (2.0 * PI * x).sin() * (2.0 * PI * y).cos(),
            (2.0 * PI * (x + y)).cos(),
        )
    };
    let mut errs = Vec::new();
    let grids = [32, 64, 128, 256];
    for n in grids {
        let h = 1.0 / n as f64;
        let b = Boundary {
            x: XBoundary::Periodic,
            periodic_y: true,
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        };
        let mesh = Mesh::new(h, [n, n], b);
        let pos = |k: usize| ((k % n) as f64 * h, (k / n) as f64 * h);
        let v: Vec<DVec2> = (0..mesh.len())
            .map(|k| DVec2::new((2.0 * PI * pos(k).1).sin(), 0.5))
            .collect();
        let mut u: Vec<DVec2> = (0..mesh.len()).map(|k| u0(pos(k).0, pos(k).1)).collect();
        let (q, _) = Advection::substeps(&mesh, &v, t, 0.5);
        Advection::default().advect(&mesh, &mut u, &v, t, q);
        let mut e = 0.0_f64;
        for (k, uk) in u.iter().enumerate() {
            let (x, y) = pos(k);
            let y0 = y - 0.5 * t;
            let x0 = x + ((2.0 * PI * y).cos() - (2.0 * PI * y0).cos()) / PI;
            e = e.max((*uk - u0(x0, y0)).length());
        }
        println!("n = {n}: {q} sub-steps, max error {e:.3e}");
        errs.push(e);
    }
    for k in 1..errs.len() {
        let order = (errs[k - 1] / errs[k]).log2();
        println!("order {} -> {}: {order:.2}", grids[k - 1], grids[k]);
        assert!(
            order > 1.8,
            "advection order {order} between n = {} and {}",
            grids[k - 1],
            grids[k]
        );
    }
}

use cellflow::prelude::*;

fn load(file: &str, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let loaded =
        cellflow::scenario::load(&path, &sets, &Registry::builtin()).expect("scenario loads");
    Simulation::new(loaded).expect("simulation starts")
}

/// Largest |u_x − exact(y, t)| over the nodes, relative to `scale`.
fn profile_error(sim: &Simulation, exact: impl Fn(f64, f64) -> f64, scale: f64) -> f64 {
    let g = &sim.res.fluid;
    let (h, t) = (sim.res.domain.h, sim.res.clock.time);
    let mut e = 0.0_f64;
    for j in 0..g.nodes[1] {
        for i in 0..g.nodes[0] {
            let u = g.velocity[g.idx(i, j)];
            e = e.max((u.x - exact(j as f64 * h, t)).abs()).max(u.y.abs());
        }
    }
    e / scale
}

/// Start-up Couette (walls at ∓U/2, fluid at rest at t = 0) follows
/// u = γ̇(y − H/2) + Σ_{n even} (2U/(nπ)) sin(nπy/H) e^{−n²π²νt/H²}.
/// The time scheme is backward Euler in the viscous term: for mode n = 2
/// (λ = 4π²ν/H², λΔt = 0.047 at Δt = 1e-7 s) its error peaks near
/// (λΔt/2) e⁻¹ times the mode's amplitude U/π, 2.8e-3 U; asserted < 5e-3 U
/// at three times, and the profile is exact at the end (t = 12 H²/ν).
#[test]
fn startup_couette_follows_the_series_solution() {
    let mut sim = load(
        "scenarios/couette.ron",
        &[
            "domain.h=0.5",
            "outputs.csv=None",
            "outputs.vtk=None",
            "outputs.png=None",
        ],
    );
    let (rate, hgt, nu) = (275.0, 10e-6, 1.2e-3 / 1e3);
    let big_u = rate * hgt;
    let exact = |y: f64, t: f64| {
        let mut u = rate * (y - 0.5 * hgt);
        for n in (2..400).step_by(2) {
            let k = n as f64 * PI / hgt;
            u += 2.0 * big_u / (n as f64 * PI) * (k * y).sin() * (-k * k * nu * t).exp();
        }
        u
    };
    for steps in [100, 200, 500] {
        let done = sim.res.clock.step;
        sim.proceed(steps - done).unwrap();
        let e = profile_error(&sim, exact, big_u);
        println!(
            "Couette t = {:.1e} s: max error {e:.2e} U",
            sim.res.clock.time
        );
        assert!(e < 5e-3, "Couette start-up at step {steps}: error {e:e} U");
    }
    // at t = 12 H²/ν every mode has decayed (backward Euler damps mode 2 by
    // (1 + λΔt)^−n, e^−460 here): the linear profile, which the P1 velocity
    // holds exactly, to round-off (7.1e-16 U measured)
    let end = (12.0 * hgt * hgt / nu / 1e-7).round() as u64;
    sim.proceed(end - sim.res.clock.step).unwrap();
    let e = profile_error(&sim, |y, _| rate * (y - 0.5 * hgt), big_u);
    println!(
        "Couette t = {:.1e} s (12 H²/ν): max error {e:.2e} U",
        sim.res.clock.time
    );
    assert!(e < 1e-12, "Couette at 12 H²/ν: error {e:e} U");
}

/// Start-up Poiseuille from rest under the body force G follows
/// u = G y(H−y)/(2µ) − (4GH²/(µπ³)) Σ_{n odd} n⁻³ sin(nπy/H) e^{−n²π²νt/H²};
/// the same backward-Euler bound for mode 1 (λΔt = 0.012, amplitude
/// 32U/π³) gives 2.1e-3 U; the higher modes add to it early on (measured
/// 3.0e-3 U at 10 µs, 1.3e-4 U at 50 µs): asserted < 4e-3 U.
#[test]
fn startup_poiseuille_follows_the_series_solution() {
    let mut sim = load(
        "scenarios/poiseuille.ron",
        &[
            "domain.h=0.5",
            "outputs.csv=None",
            "outputs.vtk=None",
            "outputs.png=None",
        ],
    );
    let (u_c, hgt, mu, rho) = (1e-2, 10e-6, 1.2e-3, 1e3);
    let g = 8.0 * mu * u_c / (hgt * hgt);
    let exact = |y: f64, t: f64| {
        let mut u = g * y * (hgt - y) / (2.0 * mu);
        for n in (1..401).step_by(2) {
            let k = n as f64 * PI / hgt;
            u -= 4.0 * g * hgt * hgt / (mu * PI.powi(3)) / (n as f64).powi(3)
                * (k * y).sin()
                * (-k * k * mu / rho * t).exp();
        }
        u
    };
    for steps in [100, 200, 500] {
        let done = sim.res.clock.step;
        sim.proceed(steps - done).unwrap();
        let e = profile_error(&sim, exact, u_c);
        println!(
            "Poiseuille t = {:.1e} s: max error {e:.2e} U",
            sim.res.clock.time
        );
        assert!(
            e < 4e-3,
            "Poiseuille start-up at step {steps}: error {e:e} U"
        );
    }
}

/// Taylor–Green in the doubly periodic unit box, k = 2π, ν = 0.01, ρ = 1:
/// the amplitude decays as F = exp(−2νk²t) = 0.454041 at t = 1. The Lie
/// splitting (advection by the frozen uⁿ, then quasi-Stokes) is first order
/// in Δt: the error of F(1) must halve (ratio 1.8–2.2) when Δt halves, and
/// the Richardson extrapolation 2F(Δt/2) − F(Δt) must match the exact decay
/// within 0.5 % (what remains is the O(Δt²) and O(h²) error on 32²).
#[test]
fn taylor_green_decays_at_the_exact_rate() {
    let ron = |dt: f64| {
        format!(
            r#"Scenario(name: "tg", domain: (size: (1.0, 1.0), h: 0.03125, periodic: (true, true)),
            fluid: NavierStokes(density: 1.0, viscosity: 0.01), time: (dt: {dt}, stop: 1.0),
            outputs: (csv: None))"#
        )
    };
    let k = 2.0 * PI;
    let mut errors = Vec::new();
    let mut amplitudes = Vec::new();
    for dt in [0.01, 0.005] {
        let loaded =
            cellflow::scenario::load_str("tg.ron".as_ref(), &ron(dt), &[], &Registry::builtin())
                .unwrap();
        let mut sim = Simulation::new(loaded).unwrap();
        let h = sim.res.domain.h;
        let nx = sim.res.fluid.nodes[0];
        for (idx, u) in sim.res.fluid.velocity.iter_mut().enumerate() {
            let (x, y) = ((idx % nx) as f64 * h, (idx / nx) as f64 * h);
            *u = DVec2::new(
                -(k * x).cos() * (k * y).sin(),
                (k * x).sin() * (k * y).cos(),
            );
        }
        let steps = (1.0 / dt).round() as u64;
        sim.proceed(steps).unwrap();
        // amplitude by projection on the initial mode
        let (mut num, mut den) = (0.0, 0.0);
        for (idx, u) in sim.res.fluid.velocity.iter().enumerate() {
            let (x, y) = ((idx % nx) as f64 * h, (idx / nx) as f64 * h);
            let m = DVec2::new(
                -(k * x).cos() * (k * y).sin(),
                (k * x).sin() * (k * y).cos(),
            );
            num += u.dot(m);
            den += m.dot(m);
        }
        let f = num / den;
        let exact = (-2.0 * 0.01 * k * k).exp();
        let it = sim
            .res
            .counters
            .get("NavierStokesStep.iterations")
            .unwrap()
            .mean();
        println!(
            "Taylor-Green dt = {dt}: F(1) = {f:.6} (exact {exact:.6}), error {:.2e}, mean Uzawa iterations {it:.2}",
            (f - exact) / exact
        );
        errors.push(((f - exact) / exact).abs());
        amplitudes.push(f);
    }
    let exact = (-2.0 * 0.01 * k * k).exp();
    let ratio = errors[0] / errors[1];
    let extrapolated = 2.0 * amplitudes[1] - amplitudes[0];
    println!(
        "error ratio {ratio:.3}; extrapolated F(1) = {extrapolated:.6}, error {:.2e}",
        (extrapolated - exact) / exact
    );
    assert!(
        (1.8..2.2).contains(&ratio),
        "first order in dt: errors {errors:?}"
    );
    assert!(
        ((extrapolated - exact) / exact).abs() < 5e-3,
        "extrapolated F(1) = {extrapolated}"
    );
}
