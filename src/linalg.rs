//! Small dense linear algebra for the few places that need it (a rigid
//! body's 3 × 3 momentum fit, least-squares fits in the validations, the
//! dense multiplier preconditioner of a particle).

use glam::DVec2;

/// Solves the N × N system A x = b by Gauss–Jordan elimination with partial
/// pivoting. A zero pivot (a singular system) gives 0 for that unknown.
pub fn solve_dense<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for col in 0..N {
        let piv = (col..N)
            .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        b.swap(col, piv);
        if a[col][col] == 0.0 {
            continue;
        }
        for row in 0..N {
            if row != col {
                let f = a[row][col] / a[col][col];
                for k in col..N {
                    a[row][k] -= f * a[col][k];
                }
                b[row] -= f * b[col];
            }
        }
    }
    std::array::from_fn(|i| if a[i][i] != 0.0 { b[i] / a[i][i] } else { 0.0 })
}

/// Factors the symmetric positive definite n × n matrix `a` (row-major;
/// only its lower triangle is read) in place into its Cholesky factor L,
/// lower triangular with A = L Lᵀ (the upper triangle is left as it was).
/// Fails, leaving `a` spoiled, when a pivot is not positive beyond
/// round-off, i.e. `a` is not (numerically) positive definite.
pub fn cholesky(a: &mut [f64], n: usize) -> Result<(), NotPositiveDefinite> {
    assert_eq!(a.len(), n * n, "cholesky: the matrix is not n × n");
    let largest = (0..n).map(|i| a[i * n + i]).fold(0.0_f64, f64::max);
    for j in 0..n {
        let row_j = &mut a[j * n..j * n + n];
        let d = row_j[j] - row_j[..j].iter().map(|x| x * x).sum::<f64>();
        if !(d > 1e-13 * largest) {
            return Err(NotPositiveDefinite { pivot: j });
        }
        let d = d.sqrt();
        row_j[j] = d;
        // L_ij = (A_ij − Σ_{k<j} L_ik L_jk) / L_jj for the rows below
        let (head, tail) = a.split_at_mut((j + 1) * n);
        let row_j = &head[j * n..j * n + j];
        for row_i in tail.chunks_exact_mut(n) {
            let s: f64 = row_i[..j].iter().zip(row_j).map(|(x, y)| x * y).sum();
            row_i[j] = (row_i[j] - s) / d;
        }
    }
    Ok(())
}

/// [`cholesky`] met a pivot that is not positive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotPositiveDefinite {
    pub pivot: usize,
}

/// Solves L Lᵀ x = b in place for the factor `l` of [`cholesky`], with a
/// vector right-hand side per unknown (both components share the matrix).
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [DVec2]) {
    assert_eq!(
        b.len(),
        n,
        "cholesky_solve: the right-hand side has the wrong length"
    );
    // L y = b, row by row
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let s: DVec2 = row.iter().zip(&b[..i]).map(|(x, y)| *y * *x).sum();
        b[i] = (b[i] - s) / l[i * n + i];
    }
    // Lᵀ x = y, by columns of Lᵀ (rows of L), so the reads stay contiguous
    for i in (0..n).rev() {
        let row = &l[i * n..i * n + i];
        b[i] /= l[i * n + i];
        let xi = b[i];
        for (bk, x) in b[..i].iter_mut().zip(row) {
            *bk -= xi * *x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_positive_definite_system_and_refuses_an_indefinite_one() {
        // A = Bᵀ B + I for a fixed B: symmetric positive definite
        let n = 7;
        let bm: Vec<f64> = (0..n * n)
            .map(|k| ((k * 37 % 11) as f64 - 5.0) / 3.0)
            .collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| bm[k * n + i] * bm[k * n + j]).sum::<f64>()
                    + if i == j { 1.0 } else { 0.0 };
            }
        }
        let x: Vec<DVec2> = (0..n)
            .map(|k| DVec2::new(k as f64 - 3.0, 0.5 * k as f64))
            .collect();
        let mut b: Vec<DVec2> = (0..n)
            .map(|i| (0..n).map(|j| x[j] * a[i * n + j]).sum())
            .collect();
        let mut l = a.clone();
        cholesky(&mut l, n).unwrap();
        cholesky_solve(&l, n, &mut b);
        for (got, want) in b.iter().zip(&x) {
            // A's eigenvalues lie in [1, ~200]: 1e-12 is a few hundred ulps
            assert!((*got - *want).length() < 1e-12, "{got} against {want}");
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0]; // eigenvalues 3 and −1
        assert_eq!(
            cholesky(&mut indefinite, 2),
            Err(NotPositiveDefinite { pivot: 1 })
        );
    }

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [3.0, 0.0, 1.0]];
        let x = [1.0, -2.0, 0.5];
        let b: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| a[i][j] * x[j]).sum());
        let got = solve_dense(a, b);
        for i in 0..3 {
            assert!((got[i] - x[i]).abs() < 1e-14, "{got:?}");
        }
    }
}
