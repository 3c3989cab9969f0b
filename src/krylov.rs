//! GMRES(m) with right preconditioning, for the semi-implicit coupling's
//! solve on the membrane nodes (docs/method.md Appendix B.2):
//! A x = b with A given only as a product, x and b flat f64 slices.
//!
//! Arnoldi with modified Gram–Schmidt builds an orthonormal basis of the
//! Krylov space of A M⁻¹; Givens rotations keep the least-squares residual,
//! so ‖b − A x‖ is known at every iteration without forming x. Restarted
//! every `restart` iterations. Deterministic: every sum in a fixed order.

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    pub iterations: usize,
    /// ‖b − A x‖ / ‖b‖ at the end (converged: the rotations' estimate).
    pub residual: f64,
    pub converged: bool,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves A x = b to ‖b − A x‖ ≤ tol ‖b‖, from the x given, with at most
/// `max_iterations` products after the first residual's; `apply(v, out)`
/// sets out = A v and `precondition(r, out)` out = M⁻¹ r (the identity:
/// copy). Convergence is judged by the Givens rotations' residual, which
/// equals ‖b − A x‖ up to rounding, so a converged solve costs
/// `iterations` + 1 products (the one for b − A x₀).
pub fn gmres(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    restart: usize,
    max_iterations: usize,
) -> Outcome {
    let n = b.len();
    let bnorm = dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return Outcome {
            iterations: 0,
            residual: 0.0,
            converged: true,
        };
    }
    let m = restart.max(1);
    let (mut w, mut z) = (vec![0.0; n], vec![0.0; n]);
    let mut iterations = 0;
    loop {
        // r = b − A x (b itself from x = 0: no product)
        let r: Vec<f64> = if x.iter().all(|v| *v == 0.0) {
            b.to_vec()
        } else {
            apply(x, &mut w);
            b.iter().zip(&w).map(|(b, a)| b - a).collect()
        };
        let beta = dot(&r, &r).sqrt();
        if beta <= tol * bnorm || iterations >= max_iterations {
            return Outcome {
                iterations,
                residual: beta / bnorm,
                converged: beta <= tol * bnorm,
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
            apply(&z, &mut w);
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
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-symmetric, diagonally dominant tridiagonal system: GMRES
    /// reaches 1e-12 and its x satisfies A x = b to that; with restarts
    /// too, and a Jacobi preconditioner takes fewer iterations.
    #[test]
    fn gmres_solves_a_nonsymmetric_system() {
        let n = 60;
        let apply = |v: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let l = if i > 0 { v[i - 1] } else { 0.0 };
                let r = if i + 1 < n { v[i + 1] } else { 0.0 };
                out[i] = (3.0 + i as f64 * 0.1) * v[i] - 1.3 * l - 0.4 * r;
            }
        };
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
                gmres(apply, jacobi, &b, &mut x, 1e-12, restart, 500)
            } else {
                gmres(apply, identity, &b, &mut x, 1e-12, restart, 500)
            };
            let mut ax = vec![0.0; n];
            apply(&x, &mut ax);
            let res = ax
                .iter()
                .zip(&b)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt()
                / b.iter().map(|b| b * b).sum::<f64>().sqrt();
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
