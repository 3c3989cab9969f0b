//! The FE operators and the fast elliptic solver (docs/method.md Appendix A).

mod common;
use common::Rng;

use cellflow::fluid::elliptic::{Ends, FastSolver};
use cellflow::fluid::{Boundary, Flow, Mesh, XBoundary};
use glam::DVec2;

const ENDS: [Ends; 5] = [
    Ends::Periodic,
    Ends::Dirichlet,
    Ends::NaturalDirichlet,
    Ends::DirichletNatural,
    Ends::Natural,
];

/// 1D weight and stiffness rows of `n` unknowns with the given ends.
fn weight(e: Ends, i: usize, n: usize) -> f64 {
    let natural_first = matches!(e, Ends::NaturalDirichlet | Ends::Natural);
    let natural_last = matches!(e, Ends::DirichletNatural | Ends::Natural);
    if (i == 0 && natural_first) || (i == n - 1 && natural_last) {
        0.5
    } else {
        1.0
    }
}

fn k1d(e: Ends, u: impl Fn(usize) -> f64, i: usize, n: usize) -> f64 {
    let c = u(i);
    let periodic = e == Ends::Periodic;
    let lo = if i > 0 {
        Some(u(i - 1))
    } else if periodic {
        Some(u(n - 1))
    } else {
        None
    };
    let hi = if i + 1 < n {
        Some(u(i + 1))
    } else if periodic {
        Some(u(0))
    } else {
        None
    };
    let natural = weight(e, i, n) == 0.5;
    // a Dirichlet neighbour beyond the end is zero; a natural end has no neighbour there
    let mut s = 0.0;
    match lo {
        Some(v) => s += c - v,
        None if !natural || i != 0 => s += c,
        None => {}
    }
    match hi {
        Some(v) => s += c - v,
        None if !natural || i != n - 1 => s += c,
        None => {}
    }
    s
}

/// L u = m W_x W_y u + s (W_y K_x u + W_x K_y u), applied directly.
fn apply(n: [usize; 2], ends: [Ends; 2], m: f64, s: f64, u: &[f64]) -> Vec<f64> {
    let [nx, ny] = n;
    let mut out = vec![0.0; nx * ny];
    for j in 0..ny {
        for i in 0..nx {
            let wx = weight(ends[0], i, nx);
            let wy = weight(ends[1], j, ny);
            let kx = k1d(ends[0], |a| u[j * nx + a], i, nx);
            let ky = k1d(ends[1], |b| u[b * nx + i], j, ny);
            out[j * nx + i] = m * wx * wy * u[j * nx + i] + s * (wy * kx + wx * ky);
        }
    }
    out
}

/// Plain CG on the same operator, to round-off.
fn cg(n: [usize; 2], ends: [Ends; 2], m: f64, s: f64, b: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut rr: f64 = r.iter().map(|v| v * v).sum();
    let r0 = rr;
    for _ in 0..20 * b.len() {
        let ap = apply(n, ends, m, s, &p);
        let a = rr / p.iter().zip(&ap).map(|(x, y)| x * y).sum::<f64>();
        x.iter_mut().zip(&p).for_each(|(x, p)| *x += a * p);
        r.iter_mut().zip(&ap).for_each(|(r, q)| *r -= a * q);
        let rn: f64 = r.iter().map(|v| v * v).sum();
        if rn <= 1e-30 * r0 {
            break;
        }
        p.iter_mut()
            .zip(&r)
            .for_each(|(p, r)| *p = r + rn / rr * *p);
        rr = rn;
    }
    x
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The fast solution of L u = b and its relative residual max|Lu − b| / max|b|.
fn fast_solve(n: [usize; 2], ends: [Ends; 2], m: f64, s: f64, b: &[f64]) -> (Vec<f64>, f64) {
    let mut u = b.to_vec();
    FastSolver::new(n, ends, m, s).solve(&mut u);
    let lu = apply(n, ends, m, s, &u);
    let res: Vec<f64> = lu.iter().zip(b).map(|(a, c)| a - c).collect();
    (u, max_abs(&res) / max_abs(b))
}

/// Every end combination, with and without mass: the fast solution satisfies
/// L u = b to round-off (relative 1e-12) and matches a CG solve of the same
/// stencil to 1e-10 relative (CG's own accuracy on these condition numbers).
#[test]
fn fast_solver_matches_the_stencil_for_every_boundary_combination() {
    let mut rng = Rng(7);
    for ex in ENDS {
        for ey in [
            Ends::Periodic,
            Ends::Dirichlet,
            Ends::Natural,
            Ends::NaturalDirichlet,
        ] {
            for (n, m) in [([12, 9], 0.0), ([17, 10], 0.37), ([16, 16], 2.5)] {
                let s = 1.3;
                let mut b: Vec<f64> = (0..n[0] * n[1]).map(|_| rng.uniform(-1.0, 1.0)).collect();
                let singular = m == 0.0
                    && matches!(ex, Ends::Periodic | Ends::Natural)
                    && matches!(ey, Ends::Periodic | Ends::Natural);
                if singular {
                    let mean = b.iter().sum::<f64>() / b.len() as f64;
                    b.iter_mut().for_each(|x| *x -= mean);
                }
                let (u, rel) = fast_solve(n, [ex, ey], m, s, &b);
                assert!(
                    rel < 1e-12,
                    "{ex:?} x {ey:?}, n = {n:?}, m = {m}: residual {rel:e}"
                );
                if !singular {
                    let x = cg(n, [ex, ey], m, s, &b);
                    let d: Vec<f64> = x.iter().zip(&u).map(|(a, c)| a - c).collect();
                    let rel = max_abs(&d) / max_abs(&x);
                    assert!(
                        rel < 1e-10,
                        "{ex:?} x {ey:?}, n = {n:?}: CG differs by {rel:e}"
                    );
                }
            }
        }
    }
}

fn meshes() -> Vec<Mesh> {
    let mut v = Vec::new();
    for x in [
        XBoundary::Periodic,
        XBoundary::Dirichlet,
        XBoundary::DoNothingLeft,
    ] {
        for periodic_y in [false, true] {
            let b = Boundary {
                x,
                periodic_y,
                flow: Flow::Rest,
                body_force: DVec2::ZERO,
            };
            v.push(Mesh::new(0.1, [12, 8], b));
        }
    }
    v
}

/// A velocity and a pressure on `mesh`, uniform in [−1, 1].
fn random_fields(rng: &mut Rng, mesh: &Mesh) -> (Vec<DVec2>, Vec<f64>) {
    let v = (0..mesh.len())
        .map(|_| DVec2::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)))
        .collect();
    let q = (0..mesh.coarse_len())
        .map(|_| rng.uniform(-1.0, 1.0))
        .collect();
    (v, q)
}

/// (B v, q) = (v, Bᵀ q) exactly (to round-off) for random v, q on every
/// boundary combination.
#[test]
fn divergence_and_gradient_are_transposes() {
    let mut rng = Rng(3);
    for mesh in meshes() {
        let (v, q) = random_fields(&mut rng, &mesh);
        let mut fine = Vec::new();
        let mut bv = vec![0.0; mesh.coarse_len()];
        mesh.divergence(&v, &mut bv, &mut fine);
        let mut btq = vec![DVec2::ZERO; mesh.len()];
        mesh.gradient(&q, &mut btq, &mut fine);
        let lhs: f64 = bv.iter().zip(&q).map(|(a, b)| a * b).sum();
        let rhs: f64 = v.iter().zip(&btq).map(|(a, b)| a.dot(*b)).sum();
        assert!(
            (lhs - rhs).abs() < 1e-13 * lhs.abs().max(1.0),
            "{:?}: (Bv,q) = {lhs}, (v,Btq) = {rhs}",
            mesh.boundary
        );
    }
}

/// The divergence form integrates ∇·v exactly: for a linear field v the
/// divergence is constant c and Σ_P (Bv)_P q_P = c ∫ q; with q = 1 that is c |Ω|.
/// Bᵀ of a constant pressure vanishes at interior nodes (∇p = 0).
#[test]
fn divergence_of_a_linear_field_is_exact() {
    for mesh in meshes()
        .into_iter()
        .filter(|m| !m.periodic()[0] && !m.periodic()[1])
    {
        let h = mesh.h;
        let v: Vec<DVec2> = (0..mesh.len())
            .map(|k| {
                let (i, j) = (
                    (k % mesh.nodes[0]) as f64 * h,
                    (k / mesh.nodes[0]) as f64 * h,
                );
                DVec2::new(0.3 * i - 0.1 * j, 0.7 * j + 0.2 * i)
            })
            .collect();
        let mut fine = Vec::new();
        let mut bv = vec![0.0; mesh.coarse_len()];
        mesh.divergence(&v, &mut bv, &mut fine);
        let area = mesh.cells[0] as f64 * h * mesh.cells[1] as f64 * h;
        let total: f64 = bv.iter().sum();
        assert!(
            (total - 1.0 * area).abs() < 1e-13,
            "∫∇·v = {total}, expected {area}"
        );
        // node by node: c ∫ψ_P, with ∫ψ_P = (coarse triangles at P) × |T_2h| / 3
        let (ncx, ncy) = (mesh.coarse[0], mesh.coarse[1]);
        let mut integral = vec![0.0; mesh.coarse_len()];
        let third = (2.0 * h) * (2.0 * h) / 2.0 / 3.0;
        for cj in 0..ncy - 1 {
            for ci in 0..ncx - 1 {
                for (a, b) in [(0, 0), (1, 0), (1, 1), (0, 0), (1, 1), (0, 1)] {
                    integral[(cj + b) * ncx + ci + a] += third;
                }
            }
        }
        for (k, b) in bv.iter().enumerate() {
            assert!(
                (b - integral[k]).abs() < 1e-12,
                "coarse node {k}: Bv = {b}, ∫ψ = {}",
                integral[k]
            );
        }
        let q = vec![1.0; mesh.coarse_len()];
        let mut g = vec![DVec2::ZERO; mesh.len()];
        mesh.gradient(&q, &mut g, &mut fine);
        for j in 1..mesh.nodes[1] - 1 {
            for i in 1..mesh.nodes[0] - 1 {
                // the gradient of a constant is zero in the interior: its
                // ±1/6-weighted terms cancel to round-off
                assert!(g[mesh.idx(i, j)].length() < 1e-14);
            }
        }
    }
}

/// The stencil passes (divergence, gradient, stiffness) take a shortcut at
/// nodes with all six triangles; they must equal the operators assembled
/// triangle by triangle through `gather_triangles` on every
/// boundary combination, edges and seams included (to round-off: the sums
/// are ordered differently).
#[test]
fn stencil_operators_match_their_triangle_assembly() {
    let mut rng = Rng(11);
    for mesh in meshes() {
        let h = mesh.h;
        let (v, q) = random_fields(&mut rng, &mesh);
        let close = |a: f64, b: f64, what: &str, k: usize| {
            assert!(
                (a - b).abs() < 1e-13,
                "{:?}: {what} at {k}: stencil {a}, triangles {b}",
                mesh.boundary
            )
        };
        // B v: |T| (∇·v)_T / 3 gathered to the fine nodes, then restricted
        let mut fine_div = vec![0.0; mesh.len()];
        mesh.gather_triangles(
            &mut fine_div,
            |[a, b, c, d]| {
                [
                    ((v[b].x - v[a].x) + (v[c].y - v[b].y)) * h / 6.0,
                    ((v[c].x - v[d].x) + (v[d].y - v[a].y)) * h / 6.0,
                ]
            },
            |acc: &mut f64, t: &f64, _| *acc += *t,
            |_, acc| acc,
        );
        let mut expected = vec![0.0; mesh.coarse_len()];
        mesh.restrict(&fine_div, &mut expected);
        let (mut fine, mut bv) = (Vec::new(), vec![0.0; mesh.coarse_len()]);
        mesh.divergence(&v, &mut bv, &mut fine);
        for (k, (a, b)) in bv.iter().zip(&expected).enumerate() {
            close(*a, *b, "B v", k);
        }
        // Bᵀ q: |T| mean(Q) ∇φ_a on each triangle of node a, Q the prolonged q
        let mut qf = vec![0.0; mesh.len()];
        mesh.prolong(&q, &mut qf);
        let mut expected = vec![DVec2::ZERO; mesh.len()];
        mesh.gather_triangles(
            &mut expected,
            |[a, b, c, d]| [qf[a] + qf[b] + qf[c], qf[a] + qf[c] + qf[d]],
            |acc: &mut DVec2, s: &f64, g| *acc += g * (*s * h / 6.0),
            |_, acc| acc,
        );
        let mut btq = vec![DVec2::ZERO; mesh.len()];
        mesh.gradient(&q, &mut btq, &mut fine);
        for (k, (a, b)) in btq.iter().zip(&expected).enumerate() {
            close(a.x, b.x, "Bᵀq x", k);
            close(a.y, b.y, "Bᵀq y", k);
        }
        // stiffness: Σ_T |T| ∇v_T·∇φ_a = ½ Σ_T (h ∇v_T)·g per component
        let mut expected = vec![DVec2::ZERO; mesh.len()];
        mesh.gather_triangles(
            &mut expected,
            |[a, b, c, d]| [[v[b] - v[a], v[c] - v[b]], [v[c] - v[d], v[d] - v[a]]],
            |acc: &mut DVec2, [dx, dy]: &[DVec2; 2], g| *acc += (*dx * g.x + *dy * g.y) * 0.5,
            |_, acc| acc,
        );
        let mut av = vec![DVec2::ZERO; mesh.len()];
        mesh.stiffness(&v, &mut av);
        for (k, (a, b)) in av.iter().zip(&expected).enumerate() {
            close(a.x, b.x, "A v x", k);
            close(a.y, b.y, "A v y", k);
        }
    }
}

/// At the seed's moving-window grid (640 × 56 cells, h = 0.125 µm), for
/// every x end: the velocity operator at Δt = 2e-5 ms (m = ρh²/Δt, s = µ)
/// and the pressure Laplacian (m = 0) are solved to round-off. The large n
/// is where the DST-I's error shows: it is computed by one half-length FFT
/// and a running sum over the odd coefficients (elliptic.rs `dst1`, chosen
/// for its speed, 0.88 against 1.40 ms per solve), whose rounding error
/// grows like √n. Measured relative residuals: 2.3e-13 for the Laplacian
/// with Dirichlet ends in x (the padded DST gave 2.1e-14), 4.2e-14 for the
/// velocity operator there, at most 2.6e-14 for the other ends (cosine and
/// Fourier transforms, no running sum). Asserted: below 5e-13 with a sine
/// transform in x, 1e-13 otherwise; a running sum that loses precision
/// (accumulated in f32, a seeded fault: 8.1e-6) or a transform that is not
/// the operator's eigenbasis fails.
#[test]
fn fast_solver_residual_at_the_seed_grid() {
    let mut rng = Rng(11);
    let n = [639, 55];
    let h = 0.125e-6;
    for ex in ENDS {
        for (m, s) in [(1e3 * h * h / 2e-8, 1.2e-3), (0.0, 1.0)] {
            let ey = Ends::Dirichlet;
            let b: Vec<f64> = (0..n[0] * n[1]).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let (_, rel) = fast_solve(n, [ex, ey], m, s, &b);
            println!("{ex:?}, m = {m:e}: residual {rel:e}");
            let bound = if matches!(ex, Ends::Dirichlet) {
                5e-13
            } else {
                1e-13
            };
            assert!(rel < bound, "{ex:?}, m = {m:e}: residual {rel:e}");
        }
    }
}
