//! Fluid throughput, elements = grid nodes:
//! - `solver/elliptic/<nx>x<ny>`: one fast solve of (αM + νA) u = r for both
//!   velocity components (Dirichlet in x and y, the seed's moving-window case);
//! - `operator/<name>/<nx>x<ny>`: one divergence B u or gradient Bᵀ p;
//! - `system/fluid_step/<model>/<nx>x<ny>`: one `StokesStep` or
//!   `NavierStokesStep` of a channel in shear flow (Dirichlet ends and
//!   walls) holding one stretched RBC (so the forcing changes every step, as
//!   in a real run); the other systems of the step run untimed. The mean
//!   Uzawa iterations per step are printed. `navier_stokes_direct`: the
//!   same step by the `Direct` solver, on the channels (the capacitance
//!   correction of a periodic embedding), with its set-up time.
//! - `periodic/<what>/<n>x<n>`: IB2d's rubber band (scenarios/rubber_band.ron:
//!   the doubly periodic unit box, µ = 0.01, ρ = 1, Δt = 1e-3, an ellipse of
//!   2n spring-only nodes): one `NavierStokesStep` with the `Direct` and the
//!   `Uzawa` solver, and the elliptic solve of both components on the same
//!   grid (`elliptic`), the unit the step is measured in. The Direct
//!   factorisation's set-up time and memory are printed.
//! - `dense/cholesky/<n>`: the packed Cholesky factor of a rigid body's
//!   exact multiplier block (n = 2 × its points; 1034 is the disk of
//!   radius 0.2 H at h = 1/64), built for every new snapped pose, on the
//!   Kac–Murdock–Szegő matrix ρ^|i−j|, positive definite.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

use cellflow::fluid::elliptic::{Ends, FastSolver};
use cellflow::fluid::{Boundary, Flow, Mesh, XBoundary};
use cellflow::prelude::*;

mod common;

/// (nx, ny) grid cells and the domain in µm at the seed's resolutions.
const GRIDS: [(usize, usize, f64); 6] = [
    (64, 64, 0.15625),
    (256, 256, 0.15625),
    (1024, 1024, 0.15625),
    (640, 56, 0.125),
    (512, 64, 0.15625),
    (1024, 128, 0.15625),
];

/// Whether the `Direct` step is benched on a grid: the channels (the
/// capacitance matrix of non-periodic ends has rank about 5 N_y, dense).
fn channel_grid(nx: usize, ny: usize) -> bool {
    ny <= 128 && nx > ny
}

fn elliptic(c: &mut Criterion) {
    let mut g = c.benchmark_group("solver");
    g.sample_size(20);
    for (nx, ny, h) in GRIDS {
        let (h, mu, rho, dt) = (h * 1e-6, 1.2e-3, 1e3, 1e-8);
        let n = [nx - 1, ny - 1];
        let mut solver =
            FastSolver::new(n, [Ends::Dirichlet, Ends::Dirichlet], rho / dt * h * h, mu);
        let rhs: Vec<f64> = (0..n[0] * n[1])
            .map(|k| ((k * 7919) % 1000) as f64 * 1e-3 - 0.5)
            .collect();
        let mut b = rhs.clone();
        g.throughput(Throughput::Elements(((nx + 1) * (ny + 1)) as u64));
        g.bench_function(BenchmarkId::new("elliptic", format!("{nx}x{ny}")), |bn| {
            bn.iter(|| {
                for _ in 0..2 {
                    b.copy_from_slice(&rhs);
                    solver.solve(&mut b);
                }
            })
        });
    }
    g.finish();
}

fn operators(c: &mut Criterion) {
    let mut g = c.benchmark_group("operator");
    g.sample_size(20);
    for (nx, ny, h) in GRIDS {
        let b = Boundary {
            x: XBoundary::Dirichlet,
            periodic_y: false,
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        };
        let mesh = Mesh::new(h, [nx, ny], b);
        let u: Vec<DVec2> = (0..mesh.len())
            .map(|k| DVec2::new((k % 13) as f64, (k % 7) as f64))
            .collect();
        let p: Vec<f64> = (0..mesh.coarse_len()).map(|k| (k % 11) as f64).collect();
        let mut fine = Vec::new();
        let mut div = vec![0.0; mesh.coarse_len()];
        let mut grad = vec![DVec2::ZERO; mesh.len()];
        g.throughput(Throughput::Elements(mesh.len() as u64));
        g.bench_function(BenchmarkId::new("divergence", format!("{nx}x{ny}")), |bn| {
            bn.iter(|| mesh.divergence(&u, &mut div, &mut fine))
        });
        g.bench_function(BenchmarkId::new("gradient", format!("{nx}x{ny}")), |bn| {
            bn.iter(|| mesh.gradient(&p, &mut grad, &mut fine))
        });
    }
    g.finish();
}

/// A channel of `nx × ny` cells of side `h` µm, Dirichlet shear flow, one
/// stretched RBC at the centre; the fluid solved by `solver`.
fn channel(model: &str, solver: &str, nx: usize, ny: usize, h: f64) -> Simulation {
    let (lx, ly) = (nx as f64 * h, ny as f64 * h);
    let fluid = match model {
        "stokes" => format!("Stokes(viscosity: 0.012, flow: Shear(rate: 275.0), solver: {solver})"),
        _ => format!(
            "NavierStokes(density: 1.0, viscosity: 0.012, flow: Shear(rate: 275.0), solver: {solver})"
        ),
    };
    let text = format!(
        "Scenario(name: \"bench\", units: (base: Seed), domain: (size: ({lx}, {ly}), h: {h}),
         fluid: {fluid}, materials: {{\"rbc\": ()}},
         bodies: [Cell(material: \"rbc\", radius: 2.8, swelling_ratio: 0.7, centre: ({}, {}), stretch: (1.1, 0.9))],
         time: (dt: 1e-5, max_steps: 1000000000), outputs: (csv: None), nan_check: false)",
        lx / 2.0,
        ly / 2.0
    );
    common::simulation(&text)
}

fn fluid_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("system");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    for (model, solver) in [
        ("stokes", "Uzawa"),
        ("navier_stokes", "Uzawa"),
        ("navier_stokes", "Direct"),
    ] {
        for (nx, ny, h) in GRIDS {
            if solver == "Direct" && !channel_grid(nx, ny) {
                continue;
            }
            let t0 = std::time::Instant::now();
            let mut sim = channel(model, solver, nx, ny, h);
            if solver == "Direct" {
                eprintln!(
                    "fluid_step/{model}_direct {nx}x{ny}: set-up (the whole simulation) {:.2} s",
                    t0.elapsed().as_secs_f64()
                );
            }
            let name = if model == "stokes" {
                "StokesStep"
            } else {
                "NavierStokesStep"
            };
            let bench = match solver {
                "Direct" => format!("fluid_step/{model}_direct"),
                _ => format!("fluid_step/{model}"),
            };
            g.throughput(Throughput::Elements(sim.res.fluid.len() as u64));
            g.bench_function(BenchmarkId::new(bench, format!("{nx}x{ny}")), |bn| {
                bn.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let before = seconds_of(&sim, name);
                        sim.step().unwrap();
                        total += Duration::from_secs_f64(seconds_of(&sim, name) - before);
                    }
                    total
                })
            });
            let it = sim
                .res
                .counters
                .get(&format!("{name}.iterations"))
                .map(|c| c.mean())
                .unwrap_or(0.0);
            eprintln!("{name} {nx}x{ny}: mean Uzawa iterations per step {it:.2}");
        }
    }
    g.finish();
}

/// The rubber band of scenarios/rubber_band.ron on an `n`² grid with `2n`
/// nodes, its fluid solved by `solver`.
fn rubber_band(n: usize, solver: &str) -> Simulation {
    let h = 1.0 / n as f64;
    let text = format!(
        "Scenario(name: \"bench\", domain: (size: (1.0, 1.0), h: {h}, periodic: (true, true)),
         fluid: NavierStokes(density: 1.0, viscosity: 0.01), materials: {{\"band\": (kl: 2e-4, kb: 0.0, ks: 0.0)}},
         bodies: [Cell(material: \"band\", radius: 0.28284271247461906, nodes: {}, centre: (0.5, 0.5),
                       stretch: (1.4142135623730951, 0.7071067811865476))],
         default_systems: false,
         systems: [ClearForces, SpringForce, SpreadForces, NavierStokesStep(solver: {solver}),
                   InterpolateVelocity, IntegrateMembranes],
         time: (dt: 1e-3, max_steps: 1000000000), outputs: (csv: None), nan_check: false)",
        2 * n
    );
    common::simulation(&text)
}

fn periodic_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("periodic");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    for n in [128, 256, 512, 1024] {
        let grid = format!("{n}x{n}");
        g.throughput(Throughput::Elements((n * n) as u64));
        for solver in ["Direct", "Uzawa"] {
            let mut sim = rubber_band(n, solver);
            // past the start, where the warm start of Uzawa is in its regime
            sim.proceed(3).unwrap();
            g.bench_function(BenchmarkId::new(solver.to_lowercase(), &grid), |bn| {
                bn.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let before = seconds_of(&sim, "NavierStokesStep");
                        sim.step().unwrap();
                        total +=
                            Duration::from_secs_f64(seconds_of(&sim, "NavierStokesStep") - before);
                    }
                    total
                })
            });
            let it = sim
                .res
                .counters
                .get("NavierStokesStep.iterations")
                .map_or(0.0, |c| c.mean());
            eprintln!("periodic/{solver} {grid}: mean Uzawa iterations per step {it:.2}");
        }
        let (h, mu, rho, dt) = (1.0 / n as f64, 0.01, 1.0, 1e-3);
        let mesh = Mesh::new(h, [n, n], Boundary::at_rest([true, true]));
        let t0 = std::time::Instant::now();
        let mut stokes = cellflow::fluid::StokesSolver::new(mesh, rho / dt, mu);
        stokes.factorise().unwrap();
        eprintln!(
            "periodic/direct {grid}: set-up (solver and factorisation) {:.1} ms, factorisation {:.2} MiB",
            t0.elapsed().as_secs_f64() * 1e3,
            stokes.factor_memory() as f64 / (1 << 20) as f64
        );
        let mut solver = FastSolver::new(
            [n, n],
            [Ends::Periodic, Ends::Periodic],
            rho / dt * h * h,
            mu,
        );
        let rhs: Vec<f64> = (0..n * n)
            .map(|k| ((k * 7919) % 1000) as f64 * 1e-3 - 0.5)
            .collect();
        let mut b = rhs.clone();
        g.bench_function(BenchmarkId::new("elliptic", &grid), |bn| {
            bn.iter(|| {
                for _ in 0..2 {
                    b.copy_from_slice(&rhs);
                    solver.solve(&mut b);
                }
            })
        });
    }
    g.finish();
}

/// The seed's Jeffery domain ([0, 2]², h = 1/128, periodic in x, Couette
/// flow between walls, Stokes, Δt = 1e-3) holding `body` (or nothing),
/// solved by `solver`.
fn jeffery_domain(body: &str, multipliers: &str, solver: &str) -> Simulation {
    let text = format!(
        "Scenario(name: \"bench\", domain: (size: (2.0, 2.0), h: 0.0078125, periodic: (true, false)),
         fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0)),
         systems: [StokesStep(solver: {solver}, tolerance: 1e-5, max_iterations: 3000, multiplier_preconditioner: {multipliers})],
         bodies: [{body}], time: (dt: 1e-3, max_steps: 1000000000), outputs: (csv: None), nan_check: false)"
    );
    common::simulation(&text)
}

/// A free disk of radius 0.2 H in Stokes Poiseuille flow (periodic in x,
/// 4 × 1, h = 1/64: 256 × 64 cells, centre-line speed 1), off the centre
/// line, solved by `solver` (the case: 292 Uzawa iterations a
/// step at tolerance 1e-8 with the `Local` preconditioner).
fn poiseuille_disk(solver: &str, multipliers: &str) -> Simulation {
    let text = format!(
        "Scenario(name: \"bench\", domain: (size: (4.0, 1.0), h: 0.015625, periodic: (true, false)),
         fluid: Stokes(viscosity: 1.0, flow: Poiseuille(centre_speed: 1.0)),
         systems: [StokesStep(solver: {solver}, tolerance: 1e-8, max_iterations: 5000, multiplier_preconditioner: {multipliers})],
         bodies: [Particle(shape: Disk(radius: 0.2), centre: (2.0, 0.4), density: 1.0)],
         time: (dt: 1e-3, max_steps: 1000000000), outputs: (csv: None), nan_check: false)"
    );
    common::simulation(&text)
}

/// The cost of a Stokes step with one rigid particle against one without,
/// in the seed's Jeffery domain, after 20 steps (spin-up from rest, so the
/// multipliers' warm start is in its steady regime), with the default
/// `Green` multiplier preconditioner and with `Local` (`_local`), by Uzawa
/// (the one-shot CG) and by `Direct` (`_direct`: CG on the multipliers, each
/// iteration one exact solve); and the disk in Poiseuille flow.
fn particle_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("system");
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    let disk = "Particle(shape: Disk(radius: 0.15), centre: (1.0, 1.0), density: 1.0)";
    let ellipse = "Particle(shape: Ellipse(semi_major: 0.1, semi_minor: 0.05), centre: (1.0, 1.0), angle: 0.7853981633974483, density: 1.0)";
    for (name, body, multipliers, solver) in [
        ("none", "", "Green", "Uzawa"),
        ("none_direct", "", "Green", "Direct"),
        ("disk", disk, "Green", "Uzawa"),
        ("disk_direct", disk, "Green", "Direct"),
        ("disk_local", disk, "Local", "Uzawa"),
        ("ellipse", ellipse, "Green", "Uzawa"),
        ("ellipse_direct", ellipse, "Green", "Direct"),
        ("ellipse_local", ellipse, "Local", "Uzawa"),
        ("poiseuille_disk_local", "poiseuille", "Local", "Uzawa"),
        ("poiseuille_disk", "poiseuille", "Green", "Uzawa"),
        ("poiseuille_disk_direct", "poiseuille", "Green", "Direct"),
    ] {
        let mut sim = if body == "poiseuille" {
            poiseuille_disk(solver, multipliers)
        } else {
            jeffery_domain(body, multipliers, solver)
        };
        sim.proceed(20).unwrap();
        let before = sim.res.counters.get("StokesStep.iterations").copied();
        g.throughput(Throughput::Elements(sim.res.fluid.len() as u64));
        g.bench_function(BenchmarkId::new("stokes_step_particle", name), |bn| {
            bn.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let t0 = seconds_of(&sim, "StokesStep");
                    sim.step().unwrap();
                    total += Duration::from_secs_f64(seconds_of(&sim, "StokesStep") - t0);
                }
                total
            })
        });
        let after = sim.res.counters.get("StokesStep.iterations").copied();
        if let (Some(a), Some(b)) = (after, before) {
            eprintln!(
                "stokes_step_particle/{name}: mean Uzawa iterations per measured step {:.1}",
                (a.sum - b.sum) / (a.samples - b.samples).max(1) as f64
            );
        }
    }
    g.finish();
}

/// The engine's own accumulated time of system `name` [s].
fn seconds_of(sim: &Simulation, name: &str) -> f64 {
    sim.pipeline
        .timings()
        .iter()
        .find(|r| r.system == name)
        .map(|r| r.timing.seconds)
        .unwrap_or(0.0)
}

/// The dense factor of a rigid body's block.
fn dense(c: &mut Criterion) {
    use cellflow::linalg::{cholesky, packed_index, packed_len};
    let mut g = c.benchmark_group("dense");
    g.sample_size(10);
    for n in [258, 1034] {
        let rho = (-1.0_f64 / 8.0).exp();
        let mut a = vec![0.0; packed_len(n)];
        for i in 0..n {
            for j in 0..=i {
                a[packed_index(i, j)] = rho.powi((i - j) as i32);
            }
        }
        g.bench_function(BenchmarkId::new("cholesky", n), |bn| {
            bn.iter(|| {
                let mut f = a.clone();
                cholesky(&mut f, n).unwrap();
                f
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = common::criterion();
    targets = elliptic, operators, fluid_step, particle_step, periodic_step, dense
}
criterion_main!(benches);
