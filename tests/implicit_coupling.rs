//! The semi-implicit coupling (`coupling: Implicit`, docs/method.md
//! Appendix B.2): its step is the explicit step with the force at X^{n+1}
//! linearised, and it runs past the explicit limit where the explicit
//! coupling blows up.

use cellflow::prelude::*;

/// The stretched ring of `scenarios/relaxing_ring.ron` on a 64² grid
/// (h = 0.3125 µm), with an area penalty (so all three force systems have
/// a Jacobian at work), the fluid system set by `fluid_system`, Δt in ms.
fn ring(fluid_system: &str, dt: f64) -> String {
    include_str!("../scenarios/relaxing_ring.ron")
        .replace("h: 0.15625", "h: 0.3125")
        .replace("ks: 0.0", "ks: 1e-5")
        .replace(
            "time: (dt: 1e-5, stop: 0.01),",
            &format!("systems: [{fluid_system}],\n    time: (dt: {dt:e}, stop: 1.0),"),
        )
        .replace("png: (every: Steps(250), width: 800),", "")
}

fn load(text: &str) -> Simulation {
    let loaded = cellflow::scenario::load_str(
        std::path::Path::new("ring.ron"),
        text,
        &[],
        &Registry::builtin(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    Simulation::new(loaded).unwrap()
}

fn membrane(sim: &Simulation) -> Membrane {
    let mut out = None;
    sim.for_each_cell(|_, m| out = Some(m.clone()));
    out.unwrap()
}

/// Adds a given force to the ring's nodes, the next of the list each step.
struct Push(Vec<Vec<DVec2>>);

impl System for Push {
    fn name(&self) -> &'static str {
        "Push"
    }

    fn run(&mut self, ctx: &mut StepCtx<'_>) -> Result<(), SimError> {
        let push = self.0.remove(0);
        for (_, m) in cells_mut(ctx.world) {
            m.forces.iter_mut().zip(&push).for_each(|(f, p)| *f += *p);
        }
        Ok(())
    }
}

/// Three implicit steps at 5 × the explicit limit of this grid (8e-5 ms
/// runs, 1e-4 ms blows up), with GMRES to 1e-12, move the nodes by ΔX
/// such that the explicit steps with the force Fⁿ + K ΔX added (K the
/// linearisations the coupling takes at Xⁿ: the springs' and the area's
/// definite parts, bending's exact Jacobian) move them the same, for
/// Navier–Stokes and for Stokes. The first step starts GMRES from the
/// explicit displacement; the later ones fold the start's force S K ΔX₀
/// into the explicit solve and solve for the correction. Tolerance 1e-7
/// of the largest displacement: the displacement is ΔX plus GMRES's
/// residual (≤ 1e-12 of the explicit displacement), which K amplifies by
/// at most Δt‖M K‖ (about 10 here), and the exact solves' round-off. Each
/// explicit step starts from the implicit run's state (nodes, velocity,
/// pressure): run on, the explicit coupling at 5 × its limit would
/// amplify their round-off apart about 25 × a step. Leaving bending
/// out of K, or taking the springs' exact Jacobian instead, misses by 1e-3
/// to 1e-1; leaving the start's force out of the explicit solve misses
/// by about the second step's displacement.
#[test]
fn the_implicit_step_is_the_explicit_step_with_the_force_at_the_new_positions() {
    const STEPS: usize = 3;
    for (fluid, step) in [
        (
            "NavierStokes(density: 1.0, viscosity: 0.012)",
            "NavierStokesStep",
        ),
        ("Stokes(viscosity: 0.012)", "StokesStep"),
    ] {
        let text = |coupling: &str| {
            ring(
                &format!("{step}(solver: Direct, coupling: {coupling}, coupling_tolerance: 1e-12)"),
                4e-4,
            )
            .replace("NavierStokes(density: 1.0, viscosity: 0.012)", fluid)
        };
        let mut implicit = load(&text("Implicit"));
        let state = |sim: &Simulation| {
            let f = &sim.res.fluid;
            (f.velocity.clone(), f.pressure.clone())
        };
        let (mut shapes, mut fluids) = (vec![membrane(&implicit)], vec![state(&implicit)]);
        for _ in 0..STEPS {
            implicit.step().unwrap();
            shapes.push(membrane(&implicit));
            fluids.push(state(&implicit));
        }
        // K(Xⁿ) ΔX of each step, ΔX = X^{n+1} − Xⁿ of the implicit run
        let pushes: Vec<Vec<DVec2>> = shapes
            .windows(2)
            .map(|w| {
                let (m0, x1) = (&w[0], &w[1].positions);
                let dx: Vec<DVec2> = x1.iter().zip(&m0.positions).map(|(a, b)| *a - *b).collect();
                let mut kdx = vec![DVec2::ZERO; dx.len()];
                let mat = &m0.material;
                spring_force_jvp_definite(
                    &m0.positions,
                    m0.rest_length,
                    mat.stretch_stiffness,
                    &dx,
                    &mut kdx,
                );
                bending_force_jvp(&m0.positions, mat.bending_stiffness, &dx, &mut kdx);
                area_penalty_jvp_definite(
                    &m0.positions,
                    m0.target_area,
                    mat.area_stiffness,
                    &dx,
                    &mut kdx,
                );
                kdx
            })
            .collect();

        let mut explicit = load(&text("Explicit"));
        explicit
            .pipeline
            .add(Stage::Forces, Box::new(Push(pushes)), String::new());
        for n in 1..=STEPS {
            let (u, p) = &fluids[n - 1];
            explicit.res.fluid.velocity.clone_from(u);
            explicit.res.fluid.pressure.clone_from(p);
            for (_, m) in cells_mut(&mut explicit.world) {
                m.positions.clone_from(&shapes[n - 1].positions);
            }
            explicit.step().unwrap();
            let x1e = membrane(&explicit).positions;
            let (x0, x1) = (&shapes[n - 1].positions, &shapes[n].positions);
            let scale = x1
                .iter()
                .zip(x0)
                .fold(0.0_f64, |a, (p, q)| a.max((*p - *q).length()));
            let miss = x1
                .iter()
                .zip(&x1e)
                .fold(0.0_f64, |a, (p, q)| a.max((*p - *q).length()));
            println!(
                "{step}, step {n}: largest displacement {scale:.3e} m, implicit − explicit with K ΔX {miss:.3e} m"
            );
            assert!(scale > 0.0);
            assert!(
                miss <= 1e-7 * scale,
                "{step}, step {n}: {miss:e} m against a displacement of {scale:e} m"
            );
        }
    }
}

/// At 30 × the explicit limit of this grid (Δt = 2.4e-3 ms, where the
/// explicit coupling blows up within a few steps), the implicit ring
/// relaxes as the explicit one does at its limit (8e-5 ms, 1200 steps):
/// after 0.096 ms (40 steps; each step's GMRES converges, or the run
/// fails) the aspect ratio, 1.5625 at the start, is within 0.005 of the
/// explicit run's (measured: 1.0120 against 1.0130; first order in Δt, the
/// implicit run lags the slow relaxation by a fraction of a step), and the
/// area error within 1e-4 of the target's of the explicit run's (measured
/// 5e-7). The first step, which takes the ring a third of the way back to
/// round, loses 1.3 % of its area (the linearisation's error, quadratic
/// in ΔX, where the area is quadratic in the positions); the penalty
/// restores it within five steps: bound 2 %.
#[test]
fn the_implicit_ring_relaxes_at_thirty_times_the_explicit_limit() {
    let dt = 2.4e-3;
    let mut unstable = load(&ring("NavierStokesStep(solver: Direct)", dt));
    let blew_up = (0..40).any(|_| unstable.step().is_err());
    assert!(
        blew_up,
        "the explicit coupling ran 40 steps at Δt = {dt} ms"
    );

    let mut explicit = load(&ring("NavierStokesStep(solver: Direct)", 8e-5));
    explicit.proceed(1200).unwrap();
    let mut sim = load(&ring(
        "NavierStokesStep(solver: Direct, coupling: Implicit)",
        dt,
    ));
    let target = membrane(&sim).target_area;
    let mut worst_area = 0.0_f64;
    for k in 0..40 {
        sim.step()
            .unwrap_or_else(|e| panic!("step {k} at Δt = {dt} ms: {e}"));
        let x = membrane(&sim).positions;
        worst_area = worst_area.max((polygon_area(&x) / target - 1.0).abs());
    }
    assert!((sim.res.clock.time - explicit.res.clock.time).abs() < 1e-15);
    let its = sim
        .res
        .counters
        .get("NavierStokesStep.coupling_iterations")
        .unwrap();
    let (mi, me) = (membrane(&sim), membrane(&explicit));
    let aspect = [aspect_ratio(&mi.positions), aspect_ratio(&me.positions)];
    let area = [&mi, &me].map(|m| polygon_area(&m.positions) / target - 1.0);
    println!(
        "aspect ratio {:.4} (explicit {:.4}), area error {:.3e} (explicit {:.3e}), worst {:.2} %, \
         GMRES {:.1} products a step (at most {})",
        aspect[0],
        aspect[1],
        area[0],
        area[1],
        100.0 * worst_area,
        its.sum / its.samples as f64,
        its.max
    );
    assert!(
        (aspect[0] - aspect[1]).abs() < 0.005,
        "aspect ratios {aspect:?}"
    );
    assert!((area[0] - area[1]).abs() < 1e-4, "area errors {area:?}");
    assert!(worst_area < 0.02, "area error {worst_area}");
}

/// First order in Δt, in Stokes flow (no inertia, so the ring relaxes
/// monotonically): the aspect ratio at t = 0.024 and 0.096 ms from
/// implicit runs at Δt = 2.4e-3, 1.2e-3 and 6e-4 ms (30, 15 and 7.5 × the
/// explicit limit of the Navier–Stokes ring). The difference between
/// successive halvings shrinks by two, as the error of a first-order
/// scheme does (measured 2.19 and 2.09; with 3e-4 and 1.5e-4 ms too the
/// ratios go on 2.06, 2.06 and 2.01, 2.02). Bound [1.6, 2.6]: a scheme
/// of order zero gives 1, of order two 4.
#[test]
fn the_implicit_coupling_converges_at_first_order_in_the_step() {
    let times = [0.024, 0.096];
    let aspect: Vec<[f64; 2]> = [2.4e-3, 1.2e-3, 6e-4]
        .iter()
        .map(|dt| {
            let text = ring("StokesStep(solver: Direct, coupling: Implicit)", *dt).replace(
                "NavierStokes(density: 1.0, viscosity: 0.012)",
                "Stokes(viscosity: 0.012)",
            );
            let mut sim = load(&text);
            times.map(|t| {
                let steps = (t / dt).round() as u64 - sim.res.clock.step;
                sim.proceed(steps).unwrap();
                aspect_ratio(&membrane(&sim).positions)
            })
        })
        .collect();
    for (k, t) in times.iter().enumerate() {
        let d = [aspect[0][k] - aspect[1][k], aspect[1][k] - aspect[2][k]];
        let ratio = d[0] / d[1];
        println!(
            "t = {t} ms: aspect ratios {:.6} {:.6} {:.6}, differences {:.3e} {:.3e}, ratio {ratio:.2}",
            aspect[0][k], aspect[1][k], aspect[2][k], d[0], d[1]
        );
        assert!((1.6..=2.6).contains(&ratio), "t = {t} ms: ratio {ratio}");
    }
}

/// A membrane without stiffness (kl = kb = ks = 0) in fluid at rest: the
/// explicit displacement is zero, GMRES makes no product, and the
/// implicit step leaves the nodes and the fluid exactly as they were
/// (this once indexed the products' fields that no product had kept).
#[test]
fn the_implicit_step_is_exact_where_nothing_moves() {
    let text = ring("NavierStokesStep(solver: Direct, coupling: Implicit)", 1e-3)
        .replace("kl: 5e-8, kb: 5e-10, ks: 1e-5", "kl: 0.0, kb: 0.0, ks: 0.0");
    assert!(
        text.contains("kl: 0.0, kb: 0.0, ks: 0.0"),
        "the ring's material moved"
    );
    let mut sim = load(&text);
    let before = membrane(&sim).positions;
    sim.proceed(3).unwrap();
    assert_eq!(membrane(&sim).positions, before);
    assert!(sim.res.fluid.velocity.iter().all(|u| *u == DVec2::ZERO));
    let its = sim
        .res
        .counters
        .get("NavierStokesStep.coupling_iterations")
        .unwrap();
    assert_eq!((its.sum, its.samples), (0.0, 3));
}

/// The preconditioner's block is the cell's own part of the operator,
/// exact where the grid is translation invariant in x: in a channel
/// periodic in x between walls, with the blocks built every step, one
/// GMRES product a step reaches 1e-10 (the block leaves ‖A P⁻¹ r − r‖ at
/// round-off, about 1e-14 ‖r‖), at 30 × the explicit limit. Taking every
/// source's Green's function at one column parity takes up to 82 products
/// a step here.
#[test]
fn the_cell_block_is_exact_in_an_x_periodic_channel() {
    let text = ring(
        "NavierStokesStep(solver: Direct, coupling: Implicit, coupling_tolerance: 1e-10, coupling_refresh: 1)",
        2.4e-3,
    )
    .replace("h: 0.3125)", "h: 0.3125, periodic: (true, false))");
    assert!(text.contains("periodic: (true, false)"));
    let mut sim = load(&text);
    sim.proceed(5).unwrap();
    let its = sim
        .res
        .counters
        .get("NavierStokesStep.coupling_iterations")
        .unwrap();
    assert_eq!((its.max, its.samples), (1.0, 5), "{its:?}");
}
