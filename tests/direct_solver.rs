//! The `Direct` solver (docs/method.md Appendix B.1) against Uzawa run to 1e-12: the
//! same discrete system, so the same answer, on every boundary set it
//! takes (x periodic with walls, doubly periodic, Dirichlet ends and a
//! do-nothing left end between walls), for steady Stokes and the
//! quasi-Stokes step of Navier–Stokes, with and without a rigid particle.

use cellflow::components::{ParticleShape, RigidParticle};
use cellflow::fluid::dlm::RigidBody;
use cellflow::fluid::{Boundary, Flow, Mesh, Solver, SolverSettings, StokesSolver, XBoundary};
use glam::DVec2;

/// A deterministic, non-trivial field: smooth waves plus a hash (so no
/// mode of the solve is left unexercised).
fn field(mesh: &Mesh, scale: f64, seed: u64) -> Vec<DVec2> {
    (0..mesh.len())
        .map(|k| {
            let (i, j) = ((k % mesh.nodes[0]) as f64, (k / mesh.nodes[0]) as f64);
            let hash = |s: u64| {
                let x = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15 ^ s);
                ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            };
            DVec2::new(
                (0.7 * i + 0.3 * j).sin() + 0.3 * hash(seed),
                (0.4 * i - 0.9 * j).cos() + 0.3 * hash(seed + 1),
            ) * scale
        })
        .collect()
}

/// The boundary sets `Direct` takes: x periodic between walls (shear, and
/// a body-force Poiseuille), the doubly periodic box, Dirichlet ends and a
/// do-nothing left end between walls (Poiseuille ends, an interface).
fn meshes() -> Vec<(&'static str, Mesh)> {
    let walls = |flow: Flow, body_force: DVec2| Boundary {
        x: XBoundary::Periodic,
        periodic_y: false,
        flow,
        body_force,
    };
    let ends = |x: XBoundary, flow: Flow| Boundary {
        x,
        periodic_y: false,
        flow,
        body_force: DVec2::ZERO,
    };
    vec![
        (
            "x periodic, sheared walls",
            Mesh::new(
                0.25e-6,
                [48, 20],
                walls(Flow::Shear { rate: 300.0 }, DVec2::ZERO),
            ),
        ),
        (
            "x periodic, Poiseuille walls",
            Mesh::new(
                0.25e-6,
                [40, 24],
                walls(
                    Flow::Poiseuille { centre_speed: 1e-2 },
                    DVec2::new(1e5, 0.0),
                ),
            ),
        ),
        (
            "doubly periodic",
            Mesh::new(1.0 / 32.0, [32, 24], Boundary::at_rest([true, true])),
        ),
        (
            "Dirichlet ends, Poiseuille",
            Mesh::new(
                0.25e-6,
                [44, 20],
                ends(
                    XBoundary::Dirichlet,
                    Flow::Poiseuille { centre_speed: 1e-2 },
                ),
            ),
        ),
        (
            "Dirichlet ends, shear",
            Mesh::new(
                0.25e-6,
                [40, 16],
                ends(XBoundary::Dirichlet, Flow::Shear { rate: 300.0 }),
            ),
        ),
        (
            "do-nothing left end, Poiseuille",
            Mesh::new(
                0.25e-6,
                [36, 20],
                ends(
                    XBoundary::DoNothingLeft,
                    Flow::Poiseuille { centre_speed: 1e-2 },
                ),
            ),
        ),
        (
            "do-nothing left end, interface",
            Mesh::new(
                0.25e-6,
                [40, 16],
                ends(XBoundary::DoNothingLeft, Flow::Interface { speed: 2.7e-2 }),
            ),
        ),
    ]
}

/// The Dirichlet values of the mesh's undisturbed flow, zero elsewhere.
fn boundary_values(mesh: &Mesh) -> Vec<DVec2> {
    let height = mesh.cells[1] as f64 * mesh.h;
    (0..mesh.len())
        .map(|k| {
            let (i, j) = (k % mesh.nodes[0], k / mesh.nodes[0]);
            if mesh.is_dirichlet(i, j) {
                mesh.boundary.flow.velocity(j as f64 * mesh.h, height)
            } else {
                DVec2::ZERO
            }
        })
        .collect()
}

fn settings(solver: Solver) -> SolverSettings {
    SolverSettings {
        tolerance: 1e-12,
        max_iterations: 5000,
        extrapolate: false,
        solver,
        ..SolverSettings::default()
    }
}

fn max_diff<T: Copy>(a: &[T], b: &[T], norm: impl Fn(T, T) -> f64, size: impl Fn(T) -> f64) -> f64 {
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| norm(*x, *y))
        .fold(0.0, f64::max);
    let s = a.iter().map(|x| size(*x)).fold(0.0, f64::max);
    d / s
}

/// One solve of each solver from the same data: (u, p, the Direct report's
/// residual, the Uzawa iterations).
fn both(
    label: &str,
    mesh: &Mesh,
    alpha: f64,
    mu: f64,
    f: &[DVec2],
    start: &[DVec2],
) -> [(Vec<DVec2>, Vec<f64>, f64, usize); 2] {
    [Solver::Direct, Solver::Uzawa].map(|which| {
        let mut s = StokesSolver::new(mesh.clone(), alpha, mu);
        if which == Solver::Direct {
            s.factorise().expect("x is periodic");
        }
        let (mut u, mut p) = (start.to_vec(), vec![0.0; mesh.coarse_len()]);
        let rep = s.solve(&mut u, &mut p, f, &settings(which));
        assert!(rep.converged, "{label}, {which:?}: {rep:?}");
        (u, p, rep.residual, rep.iterations)
    })
}

/// Direct and Uzawa (tolerance 1e-12) agree to 1e-9 relative in velocity
/// and pressure: Uzawa's answer is within about its tolerance times the
/// Schur complement's condition (O(10²) here) of the discrete solution, and
/// Direct's within round-off. A Direct that solved a slightly different
/// system (one probed column off, a block transposed, the regularisation
/// not of the constant) misses by 1e-3 or more. Direct leaves a divergence
/// below 1e-12 in one pass, without iterations.
#[test]
fn direct_matches_uzawa_on_every_boundary_set() {
    let mu = 1.2e-3;
    for (name, mesh) in meshes() {
        for (kind, alpha) in [("Stokes", 0.0), ("Navier-Stokes step", 1e3 / 1e-5)] {
            let scale = if mesh.h < 1e-3 { 1e6 } else { 1.0 };
            let f = field(&mesh, scale, 3);
            // u* of the quasi-Stokes step (α > 0), the Dirichlet values on the boundary
            let mut start = if alpha > 0.0 {
                field(&mesh, 1e-3, 7)
            } else {
                vec![DVec2::ZERO; mesh.len()]
            };
            for (k, g) in boundary_values(&mesh).into_iter().enumerate() {
                if mesh.is_dirichlet(k % mesh.nodes[0], k / mesh.nodes[0]) {
                    start[k] = g;
                }
            }
            let nu = if mesh.h < 1e-3 { mu } else { 1.0 };
            let [(ud, pd, residual, _), (uu, pu, _, its)] =
                both(&format!("{name}, {kind}"), &mesh, alpha, nu, &f, &start);
            let du = max_diff(&ud, &uu, |a, b| (a - b).length(), |a| a.length());
            let dp = max_diff(&pd, &pu, |a, b| (a - b).abs(), f64::abs);
            println!(
                "{name}, {kind}: |du| {du:.2e}, |dp| {dp:.2e}, Direct residual {residual:.1e}, Uzawa {its} its"
            );
            assert!(
                du <= 1e-9 && dp <= 1e-9,
                "{name}, {kind}: du {du:.3e} dp {dp:.3e}"
            );
            assert!(
                residual < 1e-12,
                "{name}, {kind}: Direct residual {residual:.3e}"
            );
        }
    }
}

/// With a rigid disk (Stokes, DLM): the Direct route (CG on the multipliers
/// alone, each iteration one exact saddle solve) and Uzawa (the one-shot CG
/// on the pressure and the multipliers), both to 1e-12, give the same u, p
/// and the same disk motion to 1e-9 relative, on every boundary set; Direct
/// takes fewer iterations (each about the cost of one of Uzawa's).
#[test]
fn direct_matches_uzawa_with_a_rigid_particle() {
    for (name, mesh) in meshes().into_iter().filter(|(_, m)| m.h > 1e-3).chain([(
        "x periodic, sheared walls (unit box)",
        Mesh::new(
            1.0 / 32.0,
            [64, 32],
            Boundary {
                x: XBoundary::Periodic,
                periodic_y: false,
                flow: Flow::Shear { rate: 1.0 },
                body_force: DVec2::ZERO,
            },
        ),
    )]) {
        let size = DVec2::new(mesh.cells[0] as f64, mesh.cells[1] as f64) * mesh.h;
        let disk = RigidParticle::new(
            ParticleShape::Disk {
                radius: 0.15 * size.y,
            },
            size * 0.5 + DVec2::new(0.3, 0.2) * mesh.h,
            0.0,
            1.0,
        );
        let f = field(&mesh, 0.1, 11);
        let start = boundary_values(&mesh);
        let run = |which: Solver| {
            let mut s = StokesSolver::new(mesh.clone(), 0.0, 1.0);
            if which == Solver::Direct {
                s.factorise().expect("x is periodic");
            }
            let mut body = RigidBody::new(&disk, &mesh, DVec2::ZERO, 1.0);
            if which == Solver::Direct {
                // where x is periodic, through the exact multiplier block
                body = body.with_exact_reference(&disk, &mesh, DVec2::ZERO, 1.0);
            }
            let (mut u, mut p) = (start.clone(), vec![0.0; mesh.coarse_len()]);
            let rep = s.solve_with_bodies(
                &mut u,
                &mut p,
                &f,
                std::slice::from_mut(&mut body),
                1e-3,
                &settings(which),
            );
            assert!(rep.converged, "{name} {which:?}: {rep:?}");
            (u, p, body, rep.iterations)
        };
        let (ud, pd, bd, itd) = run(Solver::Direct);
        let (uu, pu, bu, itu) = run(Solver::Uzawa);
        let du = max_diff(&ud, &uu, |a, b| (a - b).length(), |a| a.length());
        // the pressure away from the disk, up to a constant: inside it, a
        // gradient and the multipliers can trade places (the discrete DLM
        // system fixes u, V, ω and the pressure outside, not the split
        // inside), and the gauge (zero mean) then shifts the outside
        let outside: Vec<bool> = (0..mesh.coarse_len())
            .map(|k| {
                let at = DVec2::new((k % mesh.coarse[0]) as f64, (k / mesh.coarse[0]) as f64)
                    * 2.0
                    * mesh.h;
                (at - disk.centre).length() > 0.15 * size.y + 3.0 * mesh.h
            })
            .collect();
        let keep = |p: &[f64]| {
            p.iter()
                .zip(&outside)
                .filter(|(_, o)| **o)
                .map(|(p, _)| *p)
                .collect::<Vec<_>>()
        };
        let (kd, ku) = (keep(&pd), keep(&pu));
        let shift = kd.iter().zip(&ku).map(|(a, b)| a - b).sum::<f64>() / kd.len() as f64;
        let kd: Vec<f64> = kd.iter().map(|a| a - shift).collect();
        let dp = max_diff(&kd, &ku, |a, b| (a - b).abs(), f64::abs);
        let dp_all = max_diff(&pd, &pu, |a, b| (a - b).abs(), f64::abs);
        println!(
            "  inside the disk too, without the shift: |dp| {dp_all:.2e}; the shift {:.2e}",
            shift / ku.iter().fold(0.0_f64, |m, p| m.max(p.abs()))
        );
        let speed = ud.iter().fold(0.0_f64, |m, v| m.max(v.length()));
        let dv = (bd.velocity - bu.velocity).length() / speed;
        let dw = (bd.omega - bu.omega).abs() * 0.15 * size.y / speed;
        println!(
            "{name}, disk: |du| {du:.2e} |dp| {dp:.2e} |dV| {dv:.2e} |dω| {dw:.2e}; iterations Direct {itd}, Uzawa {itu}"
        );
        assert!(
            du <= 1e-9 && dp <= 1e-9 && dv <= 1e-9 && dw <= 1e-9,
            "{name}"
        );
        assert!(itd < itu, "{name}: Direct {itd} iterations, Uzawa {itu}");
    }
}

/// A non-periodic x with a periodic y (no walls to embed the ends
/// between) is refused with a reason, not solved wrongly.
#[test]
fn direct_refuses_non_periodic_ends_without_walls() {
    for x in [XBoundary::Dirichlet, XBoundary::DoNothingLeft] {
        let b = Boundary {
            x,
            periodic_y: true,
            flow: Flow::Rest,
            body_force: DVec2::ZERO,
        };
        let mut s = StokesSolver::new(Mesh::new(0.1, [16, 8], b), 0.0, 1.0);
        let e = s.factorise().unwrap_err().to_string();
        assert!(e.contains("walls in y"), "{e}");
    }
}

/// The same solve on 1, 2 and 4 threads gives the same bits: every row
/// transform and every mode's solve is one task, in a fixed order. Grids
/// above the fluid loops' parallel threshold (2¹⁵ elements), walled and
/// doubly periodic, and with Dirichlet ends (the capacitance solve).
#[test]
fn direct_is_bitwise_identical_for_any_thread_count() {
    let walls = Boundary {
        x: XBoundary::Periodic,
        periodic_y: false,
        flow: Flow::Shear { rate: 1.0 },
        body_force: DVec2::ZERO,
    };
    for mesh in [
        Mesh::new(1.0 / 64.0, [256, 128], walls),
        Mesh::new(1.0 / 256.0, [256, 256], Boundary::at_rest([true, true])),
        Mesh::new(
            1.0 / 64.0,
            [512, 64],
            Boundary {
                x: XBoundary::Dirichlet,
                flow: Flow::Poiseuille { centre_speed: 1.0 },
                ..walls
            },
        ),
    ] {
        let f = field(&mesh, 1.0, 5);
        let start = boundary_values(&mesh);
        let runs: Vec<(Vec<DVec2>, Vec<f64>)> = [1, 2, 4]
            .iter()
            .map(|&threads| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut s = StokesSolver::new(mesh.clone(), 1e3, 1.0);
                    s.factorise().unwrap();
                    let (mut u, mut p) = (start.clone(), vec![0.0; mesh.coarse_len()]);
                    let rep = s.solve(&mut u, &mut p, &f, &settings(Solver::Direct));
                    assert!(rep.converged, "{rep:?}");
                    (u, p)
                })
            })
            .collect();
        let bits = |(u, p): &(Vec<DVec2>, Vec<f64>)| {
            let mut b: Vec<u64> = u
                .iter()
                .flat_map(|v| [v.x.to_bits(), v.y.to_bits()])
                .collect();
            b.extend(p.iter().map(|x| x.to_bits()));
            b
        };
        assert!(bits(&runs[0]) == bits(&runs[1]) && bits(&runs[0]) == bits(&runs[2]));
    }
}

/// A scenario asking for `Direct` where it cannot solve (x not periodic,
/// y periodic) is refused at set-up, naming the system and the way out.
#[test]
fn a_direct_solver_it_cannot_take_is_a_clear_setup_error() {
    use cellflow::registry::Registry;
    let text = "Scenario(name: \"d\", domain: (size: (4.0, 2.0), h: 0.125, periodic: (false, true)),
        fluid: Stokes(viscosity: 1.0),
        systems: [StokesStep(solver: Direct)], time: (dt: 1e-3, max_steps: 2), outputs: (csv: None))";
    let loaded =
        cellflow::scenario::load_str("d.ron".as_ref(), text, &[], &Registry::builtin()).unwrap();
    let e = match cellflow::sim::Simulation::new(loaded) {
        Ok(_) => panic!("set up"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("StokesStep") && e.contains("walls in y") && e.contains("solver: Uzawa"),
        "{e}"
    );
}

/// `fluid.solver` picks the fluid step's solver: the default system takes
/// it, an entry in `systems` takes it unless it names its own, and the
/// positions of that entry's own parameters stay right (an error in them
/// still points at them).
#[test]
fn the_fluid_solver_field_sets_the_fluid_step_solver() {
    use cellflow::registry::Registry;
    let scenario = |fluid_solver: &str, systems: &str| {
        format!(
            "Scenario(name: \"d\", domain: (size: (4.0, 2.0), h: 0.125, periodic: (true, false)),
        fluid: Stokes(viscosity: 1.0, flow: Shear(rate: 1.0){fluid_solver}),
        systems: [{systems}], time: (dt: 1e-3, max_steps: 2), outputs: (csv: None))"
        )
    };
    let pipeline = |text: &str| {
        let loaded =
            cellflow::scenario::load_str("d.ron".as_ref(), text, &[], &Registry::builtin())
                .unwrap();
        format!("{}", loaded.pipeline)
    };
    for (fluid, systems, want) in [
        (", solver: Direct", "", "solver:Direct"),
        (
            ", solver: Direct",
            "StokesStep(tolerance: 1e-5)",
            "solver:Direct",
        ),
        (
            ", solver: Direct",
            "StokesStep(tolerance: 1e-5,)",
            "solver:Direct",
        ),
        (", solver: Direct", "StokesStep()", "solver:Direct"),
        (
            ", solver: Direct",
            "StokesStep(solver: Uzawa)",
            "solver:Uzawa",
        ),
        ("", "", "solver:Uzawa"),
    ] {
        let p = pipeline(&scenario(fluid, systems));
        let line = p.lines().find(|l| l.contains("StokesStep")).unwrap();
        assert!(
            line.contains(want),
            "fluid {fluid:?}, systems {systems:?}: {line}"
        );
    }
    let text = scenario(", solver: Direct", "StokesStep(tolerance: \"x\")");
    let e = match cellflow::scenario::load_str("d.ron".as_ref(), &text, &[], &Registry::builtin()) {
        Ok(_) => panic!("loaded"),
        Err(e) => e.to_string(),
    };
    let at = text.find("\"x\"").unwrap();
    let line = text[..at].lines().count();
    assert!(e.contains(&format!("d.ron:{line}:")), "{e}");
}

/// The periodic box's solve returns ‖∇u‖² from its spectrum (Parseval on
/// the stiffness symbol), which the report uses instead of a pass over the
/// grid: it equals the mesh's own Σ_T |T| |∇u_T|² to 1e-12 relative (both
/// exact forms of uᵀAu; round-off only). Counting the half spectrum's
/// interior modes once instead of twice misses by 43 %.
#[test]
fn the_box_solve_gives_the_gradient_norm_of_its_answer() {
    use cellflow::fluid::fourier::FourierSaddle;
    for (cells, mass) in [([32, 24], 0.0), ([30, 20], 0.3)] {
        let mesh = Mesh::new(1.0 / 32.0, cells, Boundary::at_rest([true, true]));
        let f = field(&mesh, 1.0, 13);
        let mut saddle = FourierSaddle::new(mesh.cells, mesh.h, mass, 1.0).unwrap();
        let (mut u, mut p) = (vec![DVec2::ZERO; mesh.len()], vec![0.0; mesh.coarse_len()]);
        let spectral = saddle.solve(&f, &mut u, &mut p);
        let direct = mesh.gradient_norm_sq(&u);
        let err = (spectral - direct).abs() / direct;
        println!("{cells:?}: spectral {spectral:.15e}, mesh {direct:.15e}, {err:.1e}");
        assert!(err < 1e-12, "{cells:?}: {err:.3e}");
    }
}
