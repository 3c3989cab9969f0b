//! GMRES(m) with right preconditioning, for the semi-implicit coupling's
//! solve on the membrane nodes (docs/method.md Appendix B.2):
//! A x = b with A given only as a product, x and b flat f64 slices.
//!
//! Arnoldi with modified Gram–Schmidt builds an orthonormal basis of the
//! Krylov space of A M⁻¹; Givens rotations keep the least-squares residual,
//! so ‖b − A x‖ is known at every iteration without forming x. Restarted
//! every `restart` iterations. Deterministic: every sum in a fixed order.
//!
//! The caller is told what each product is of ([`Product`]) and gets the
//! last cycle's coefficients ([`Outcome::coefficients`]): x at the end is
//! the cycle's start plus Σ_k y_k z_k over its basis products' vectors
//! z_k, so whatever is linear in x and falls out of a product (the
//! coupling's fluid velocity) is had for the solution without one more.

/// What a product `apply(v, out, what)` is of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Product {
    /// v = x at the start of a cycle (for b − A x); not made when x = 0.
    Start,
    /// v = z_k = M⁻¹ q_k, the cycle's k-th basis vector (k from 0).
    Basis(usize),
}

/// When a solve stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    /// Converged at ‖b − A x‖ ≤ tolerance · scale.
    pub tolerance: f64,
    /// The residual's scale (None, or not positive: ‖b‖). A caller that
    /// solves for a correction, b the residual of its own guess, gives the
    /// size of the whole.
    pub scale: Option<f64>,
    /// Restarted after this many basis products.
    pub restart: usize,
    /// Not converged after this many basis products.
    pub max_iterations: usize,
}

/// How a solve ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub iterations: usize,
    /// ‖b − A x‖ / scale at the end (converged: the rotations' estimate).
    pub residual: f64,
    pub converged: bool,
    /// The last cycle's x = x_start + Σ_k y_k z_k: its y (empty when it
    /// ended at its start's residual), and whether x_start was a
    /// [`Product::Start`] (false: x_start = 0).
    pub coefficients: Vec<f64>,
    pub started_from_product: bool,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves A x = b to ‖b − A x‖ ≤ tolerance · scale, from the x given,
/// with at most `max_iterations` basis products ([`Stop`]);
/// `apply(v, out, what)` sets out = A v and `precondition(r, out)` out =
/// M⁻¹ r (the identity: copy).
/// Convergence is judged by the Givens rotations' residual, which equals
/// ‖b − A x‖ up to rounding, so a converged solve from x ≠ 0 without a
/// restart costs `iterations` + 1 products (the one for b − A x₀).
pub fn gmres(
    mut apply: impl FnMut(&[f64], &mut [f64], Product),
    mut precondition: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    stop: Stop,
) -> Outcome {
    let n = b.len();
    let Stop {
        tolerance: tol,
        restart,
        max_iterations,
        ..
    } = stop;
    let bb = dot(b, b).sqrt();
    let bnorm = stop.scale.filter(|s| *s > 0.0).unwrap_or(bb);
    if bb == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Outcome {
            iterations: 0,
            residual: 0.0,
            converged: true,
            coefficients: Vec::new(),
            started_from_product: false,
        };
    }
    let m = restart.max(1);
    let (mut w, mut z) = (vec![0.0; n], vec![0.0; n]);
    let mut iterations = 0;
    loop {
        // r = b − A x (b itself from x = 0: no product)
        let from_product = x.iter().any(|v| *v != 0.0);
        let r: Vec<f64> = if from_product {
            apply(x, &mut w, Product::Start);
            b.iter().zip(&w).map(|(b, a)| b - a).collect()
        } else {
            b.to_vec()
        };
        let beta = dot(&r, &r).sqrt();
        if beta <= tol * bnorm || iterations >= max_iterations {
            return Outcome {
                iterations,
                residual: beta / bnorm,
                converged: beta <= tol * bnorm,
                coefficients: Vec::new(),
                started_from_product: from_product,
            };
        }
        let mut basis: Vec<Vec<f64>> = vec![r.iter().map(|v| v / beta).collect()];
        let mut h = vec![vec![0.0; m]; m + 1];
        let (mut cs, mut sn) = (vec![0.0; m], vec![0.0; m]);
        let mut g = vec![0.0; m + 1];
        g[0] = beta;
        let mut k = 0;
        while k < m && iterations < max_iterations {
            iterations += 1;
            precondition(&basis[k], &mut z);
            apply(&z, &mut w, Product::Basis(k));
            for (i, q) in basis.iter().enumerate() {
                h[i][k] = dot(&w, q);
                w.iter_mut().zip(q).for_each(|(w, q)| *w -= h[i][k] * q);
            }
            h[k + 1][k] = dot(&w, &w).sqrt();
            for i in 0..k {
                let t = cs[i] * h[i][k] + sn[i] * h[i + 1][k];
                h[i + 1][k] = -sn[i] * h[i][k] + cs[i] * h[i + 1][k];
                h[i][k] = t;
            }
            let d = h[k][k].hypot(h[k + 1][k]);
            (cs[k], sn[k]) = if d == 0.0 {
                (1.0, 0.0)
            } else {
                (h[k][k] / d, h[k + 1][k] / d)
            };
            h[k][k] = d;
            h[k + 1][k] = 0.0;
            g[k + 1] = -sn[k] * g[k];
            g[k] *= cs[k];
            let norm = dot(&w, &w).sqrt();
            basis.push(if norm > 0.0 {
                w.iter().map(|v| v / norm).collect()
            } else {
                vec![0.0; n]
            });
            k += 1;
            if g[k].abs() <= tol * bnorm {
                break;
            }
        }
        // y = H⁻¹ g (upper triangular), x += M⁻¹ V y
        let mut y = vec![0.0; k];
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| h[i][j] * y[j]).sum();
            y[i] = (g[i] - s) / h[i][i];
        }
        let mut update = vec![0.0; n];
        for (j, q) in basis.iter().take(k).enumerate() {
            update.iter_mut().zip(q).for_each(|(u, q)| *u += y[j] * q);
        }
        precondition(&update, &mut z);
        x.iter_mut().zip(&z).for_each(|(x, z)| *x += z);
        // converged by the rotations' residual: no product to recheck it
        // (a restart recomputes b − A x, so the estimate never carries
        // over from one cycle to the next)
        if g[k].abs() <= tol * bnorm {
            return Outcome {
                iterations,
                residual: g[k].abs() / bnorm,
                converged: true,
                coefficients: y,
                started_from_product: from_product,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stop(tolerance: f64, restart: usize) -> Stop {
        Stop {
            tolerance,
            scale: None,
            restart,
            max_iterations: 500,
        }
    }

    /// ‖a − b‖.
    fn distance(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// The test operator: non-symmetric, diagonally dominant, tridiagonal.
    fn tridiagonal(v: &[f64], out: &mut [f64]) {
        let n = v.len();
        for i in 0..n {
            let l = if i > 0 { v[i - 1] } else { 0.0 };
            let r = if i + 1 < n { v[i + 1] } else { 0.0 };
            out[i] = (3.0 + i as f64 * 0.1) * v[i] - 1.3 * l - 0.4 * r;
        }
    }

    /// The outcome's coefficients rebuild A x from the last cycle's
    /// products: A x = A x_start + Σ y_k A z_k, to rounding (1e-13 of
    /// ‖A x‖; the sums are of a few tens of terms of size ‖A x‖), with
    /// restarts (cycles of 4) from a nonzero x and from x = 0 (no start
    /// product). Dropping the start's term or shifting the basis index
    /// leaves an error of order ‖A x‖.
    #[test]
    fn coefficients_rebuild_the_products_of_the_solution() {
        let n = 40;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos()).collect();
        let jacobi = |r: &[f64], out: &mut [f64]| {
            for i in 0..n {
                out[i] = r[i] / (3.0 + i as f64 * 0.1);
            }
        };
        for (x0, restart) in [(0.3, 4), (0.0, 4), (0.0, 100)] {
            let mut x = vec![x0; n];
            let (mut start, mut products) = (vec![0.0; n], Vec::<Vec<f64>>::new());
            let o = gmres(
                |v, out, what| {
                    tridiagonal(v, out);
                    match what {
                        Product::Start => {
                            start.copy_from_slice(out);
                            products.clear();
                        }
                        Product::Basis(k) => {
                            products.resize(k + 1, vec![0.0; n]);
                            products[k] = out.to_vec();
                        }
                    }
                },
                jacobi,
                &b,
                &mut x,
                stop(1e-10, restart),
            );
            assert!(o.converged, "{o:?}");
            let mut rebuilt = if o.started_from_product {
                start.clone()
            } else {
                vec![0.0; n]
            };
            for (y, p) in o.coefficients.iter().zip(&products) {
                rebuilt.iter_mut().zip(p).for_each(|(r, p)| *r += y * p);
            }
            let mut ax = vec![0.0; n];
            tridiagonal(&x, &mut ax);
            let err = distance(&ax, &rebuilt);
            let size = dot(&ax, &ax).sqrt();
            assert!(
                err <= 1e-13 * size,
                "x0 {x0}, restart {restart}: {err:e} of {size:e}"
            );
        }
    }

    /// A correction solved against the whole's size: with `scale` s, GMRES
    /// stops once ‖b − A x‖ ≤ tol · s (checked on the true residual, to
    /// rounding), and returns at once, with no product, where b is already
    /// that small. With the scale ignored (‖b‖ instead) the first solve
    /// would go on to tol ‖b‖, 1e-3 of that, with more products, and the
    /// second would not return at once.
    #[test]
    fn the_scale_sets_the_residual_gmres_stops_at() {
        let n = 50;
        let b: Vec<f64> = (0..n).map(|i| 1e-3 * (i as f64 * 0.37).sin()).collect();
        let bnorm = dot(&b, &b).sqrt();
        let identity = |r: &[f64], out: &mut [f64]| out.copy_from_slice(r);
        let apply = |v: &[f64], out: &mut [f64], _: Product| tridiagonal(v, out);
        let solve = |scale: Option<f64>, tol: f64| {
            let mut x = vec![0.0; n];
            let o = gmres(
                apply,
                identity,
                &b,
                &mut x,
                Stop {
                    scale,
                    ..stop(tol, 100)
                },
            );
            let mut ax = vec![0.0; n];
            tridiagonal(&x, &mut ax);
            let true_res = distance(&ax, &b);
            (o, true_res)
        };
        let scale = 1e3 * bnorm;
        let (plain, _) = solve(None, 1e-9);
        let (scaled, res) = solve(Some(scale), 1e-9);
        assert!(
            scaled.converged && res <= 1.01e-9 * scale,
            "{scaled:?}, {res:e}"
        );
        assert!(
            scaled.iterations < plain.iterations,
            "{scaled:?} against {plain:?}"
        );
        let (done, _) = solve(Some(scale), 2e-3);
        assert_eq!((done.iterations, done.converged), (0, true), "{done:?}");
    }

    /// A non-symmetric, diagonally dominant tridiagonal system: GMRES
    /// reaches 1e-12 and its x satisfies A x = b to that; with restarts
    /// too, and a Jacobi preconditioner takes fewer iterations.
    #[test]
    fn gmres_solves_a_nonsymmetric_system() {
        let n = 60;
        let apply = |v: &[f64], out: &mut [f64], _: Product| tridiagonal(v, out);
        let apply_plain = |v: &[f64], out: &mut [f64]| tridiagonal(v, out);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let identity = |r: &[f64], out: &mut [f64]| out.copy_from_slice(r);
        let jacobi = |r: &[f64], out: &mut [f64]| {
            for i in 0..n {
                out[i] = r[i] / (3.0 + i as f64 * 0.1);
            }
        };
        let mut runs = Vec::new();
        for (restart, pre) in [(100, false), (7, false), (100, true)] {
            let mut x = vec![0.0; n];
            let o = if pre {
                gmres(apply, jacobi, &b, &mut x, stop(1e-12, restart))
            } else {
                gmres(apply, identity, &b, &mut x, stop(1e-12, restart))
            };
            let mut ax = vec![0.0; n];
            apply_plain(&x, &mut ax);
            let res = distance(&ax, &b) / dot(&b, &b).sqrt();
            assert!(
                o.converged && res < 1e-11,
                "restart {restart}, pre {pre}: {o:?}, true {res:e}"
            );
            runs.push(o.iterations);
        }
        assert!(
            runs[2] < runs[0],
            "Jacobi {} against none {}",
            runs[2],
            runs[0]
        );
    }
}
