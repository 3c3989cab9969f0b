//! Small dense linear algebra for the few places that need it (a rigid
//! body's 3 × 3 momentum fit, least-squares fits in the validations, the
//! dense multiplier preconditioner of a particle, the capacitance matrix,
//! the implicit coupling's cell blocks).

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

/// The positions of row i (its i + 1 values) in a packed lower triangle.
/// The packed form holds rows 0..n of the lower triangle one after the
/// other, n (n + 1) / 2 values: half the memory of the full matrix (a
/// thousand-point body's factor is 4 MB instead of 8).
fn packed_row(i: usize) -> std::ops::Range<usize> {
    let start = i * (i + 1) / 2;
    start..start + i + 1
}

/// The length n (n + 1) / 2 of an n × n packed lower triangle.
pub fn packed_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Index of (i, j), j ≤ i, in a packed lower triangle.
pub fn packed_index(i: usize, j: usize) -> usize {
    debug_assert!(j <= i);
    i * (i + 1) / 2 + j
}

/// Factors the symmetric positive definite n × n matrix whose lower
/// triangle `a` holds, packed by rows ([`packed_index`]), in place into its
/// Cholesky factor L, lower triangular with A = L Lᵀ, packed the same way.
/// Fails, leaving `a` spoiled, when a pivot is not positive beyond
/// round-off, i.e. `a` is not (numerically) positive definite.
pub fn cholesky(a: &mut [f64], n: usize) -> Result<(), NotPositiveDefinite> {
    assert_eq!(
        a.len(),
        packed_len(n),
        "cholesky: not a packed n × n lower triangle"
    );
    let largest = (0..n)
        .map(|i| a[packed_index(i, i)])
        .fold(0.0_f64, f64::max);
    for j in 0..n {
        let row_j = &mut a[packed_row(j)];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if !(d > 1e-13 * largest) {
            return Err(NotPositiveDefinite { pivot: j });
        }
        let d = d.sqrt();
        row_j[j] = d;
        // L_ij = (A_ij − Σ_{k<j} L_ik L_jk) / L_jj for the rows below
        let (head, tail) = a.split_at_mut(packed_row(j).end);
        let row_j = &head[packed_row(j)][..j];
        let mut rest = tail;
        for i in j + 1..n {
            let (row_i, more) = rest.split_at_mut(i + 1);
            row_i[j] = (row_i[j] - dot(&row_i[..j], row_j)) / d;
            rest = more;
        }
    }
    Ok(())
}

/// [`cholesky`] met a pivot that is not positive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NotPositiveDefinite {
    pub pivot: usize,
}

/// An unknown's right-hand side in [`cholesky_solve`]: a number, or a
/// vector whose components share the matrix.
pub trait Rhs:
    Copy
    + std::ops::Sub<Output = Self>
    + std::ops::Div<f64, Output = Self>
    + std::ops::Mul<f64, Output = Self>
    + std::ops::SubAssign
    + std::ops::DivAssign<f64>
{
    /// Σ a_k b_k, in interleaved partial sums (fixed order).
    fn dot(a: &[f64], b: &[Self]) -> Self;
}

impl Rhs for f64 {
    fn dot(a: &[f64], b: &[f64]) -> f64 {
        dot(a, b)
    }
}

impl Rhs for DVec2 {
    fn dot(a: &[f64], b: &[DVec2]) -> DVec2 {
        dot_vec(a, b)
    }
}

/// Solves L Lᵀ x = b in place for the packed factor `l` of [`cholesky`]:
/// one right-hand side of numbers, or of vectors (both components sharing
/// the matrix).
pub fn cholesky_solve<T: Rhs>(l: &[f64], n: usize, b: &mut [T]) {
    assert_eq!(
        l.len(),
        packed_len(n),
        "cholesky_solve: not an n × n factor"
    );
    assert_eq!(
        b.len(),
        n,
        "cholesky_solve: the right-hand side has the wrong length"
    );
    // L y = b, row by row
    for i in 0..n {
        let row = &l[packed_row(i)];
        let s = T::dot(&row[..i], &b[..i]);
        b[i] = (b[i] - s) / row[i];
    }
    // Lᵀ x = y, by columns of Lᵀ (rows of L), so the reads stay contiguous
    for i in (0..n).rev() {
        let (row, diag) = l[packed_row(i)].split_at(i);
        b[i] /= diag[0];
        let xi = b[i];
        for (bk, x) in b[..i].iter_mut().zip(row) {
            *bk -= xi * *x;
        }
    }
}

/// Lanes of the dot products: independent partial sums, so that the
/// additions pipeline and vectorise instead of waiting on one another (a
/// single running sum is bound by the latency of each addition). The order
/// of the additions is fixed, so the result does not depend on anything but
/// the operands.
const LANES: usize = 8;

/// Σ a_k b_k, summed in [`LANES`] interleaved partial sums.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; LANES];
    for (x, y) in ca.zip(cb) {
        for k in 0..LANES {
            acc[k] += x[k] * y[k];
        }
    }
    pairwise(acc) + tail
}

/// Σ a_k b_k for vector b_k, summed like [`dot`].
fn dot_vec(a: &[f64], b: &[DVec2]) -> DVec2 {
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: DVec2 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| *y * *x)
        .sum();
    let (mut ax, mut ay) = ([0.0; LANES], [0.0; LANES]);
    for (x, y) in ca.zip(cb) {
        for k in 0..LANES {
            ax[k] += x[k] * y[k].x;
            ay[k] += x[k] * y[k].y;
        }
    }
    DVec2::new(pairwise(ax), pairwise(ay)) + tail
}

/// The lanes' sum, as a balanced tree.
fn pairwise(v: [f64; LANES]) -> f64 {
    ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]))
}

/// A zero pivot: the matrix is singular.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Singular;

/// Columns per panel of [`lu_factor`].
const LU_PANEL: usize = 32;

/// LU with partial pivoting of the m × m row-major `a`, in place (the
/// capacitance matrix, the implicit coupling's cell blocks); fails on a
/// zero pivot.
///
/// Blocked by panels of [`LU_PANEL`] columns with the updates of the
/// trailing rows delayed to the panel's end, so that a trailing row is
/// swept once a panel (with the panel's rows of U in cache) rather than once
/// a column. Every entry receives the same subtractions in the same order
/// as the column-by-column elimination: the factors are the same to the
/// bit.
pub fn lu_factor(a: &mut [f64], m: usize) -> Result<Vec<usize>, Singular> {
    let mut piv = vec![0; m];
    for k0 in (0..m).step_by(LU_PANEL) {
        let kend = (k0 + LU_PANEL).min(m);
        // the panel's columns, eliminated column by column
        for k in k0..kend {
            let p = (k..m)
                .max_by(|&x, &y| a[x * m + k].abs().total_cmp(&a[y * m + k].abs()))
                .unwrap_or(k);
            if !(a[p * m + k].abs() > 0.0) {
                return Err(Singular);
            }
            piv[k] = p;
            if p != k {
                for c in 0..m {
                    a.swap(k * m + c, p * m + c);
                }
            }
            let d = a[k * m + k];
            for r in k + 1..m {
                let f = a[r * m + k] / d;
                a[r * m + k] = f;
                if f != 0.0 {
                    let (top, bottom) = a.split_at_mut(r * m);
                    let pivot_row = &top[k * m + k + 1..k * m + kend];
                    for (x, y) in bottom[k + 1..kend].iter_mut().zip(pivot_row) {
                        *x -= f * y;
                    }
                }
            }
        }
        // the columns right of the panel: the panel's rows of U, then every
        // row below, each taking the panel's eliminations in order
        for r in k0 + 1..m {
            let (top, bottom) = a.split_at_mut(r * m);
            let row = &mut bottom[..m];
            for k in k0..kend.min(r) {
                let f = row[k];
                if f != 0.0 {
                    let pivot_row = &top[k * m + kend..k * m + m];
                    for (x, y) in row[kend..].iter_mut().zip(pivot_row) {
                        *x -= f * y;
                    }
                }
            }
        }
    }
    Ok(piv)
}

/// x ← A⁻¹ x with the factors of [`lu_factor`].
pub fn lu_solve(lu: &[f64], piv: &[usize], x: &mut [f64]) {
    let m = x.len();
    for k in 0..m {
        x.swap(k, piv[k]);
    }
    for r in 0..m {
        let s = dot(&lu[r * m..r * m + r], &x[..r]);
        x[r] -= s;
    }
    for r in (0..m).rev() {
        let s = dot(&lu[r * m + r + 1..r * m + m], &x[r + 1..]);
        x[r] = (x[r] - s) / lu[r * m + r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A = Bᵀ B + I for a fixed B is symmetric positive definite with
    /// eigenvalues in [1, ‖A‖∞], so its condition number κ ≤ ‖A‖∞; Cholesky
    /// is backward stable, and x is recovered to 10 n ε κ |x|. n = 7 takes
    /// only the dot products' tails, n = 37 their lanes and tails.
    #[test]
    fn cholesky_solves_a_positive_definite_system_and_refuses_an_indefinite_one() {
        for n in [7, 37] {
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
            let mut l: Vec<f64> = (0..n)
                .flat_map(|i| a[i * n..i * n + i + 1].to_vec())
                .collect();
            cholesky(&mut l, n).unwrap();
            cholesky_solve(&l, n, &mut b);
            let scale = x.iter().fold(0.0_f64, |m, v| m.max(v.length()));
            let kappa = (0..n)
                .map(|i| a[i * n..(i + 1) * n].iter().map(|v| v.abs()).sum::<f64>())
                .fold(0.0_f64, f64::max);
            let tol = 10.0 * n as f64 * f64::EPSILON * kappa * scale;
            let err = b
                .iter()
                .zip(&x)
                .fold(0.0_f64, |m, (got, want)| m.max((*got - *want).length()));
            println!("n = {n}: max error {err:.2e}, tolerance {tol:.2e} (kappa <= {kappa:.0})");
            assert!(err < tol, "n = {n}: error {err:e} against {tol:e}");
        }
        let mut indefinite = vec![1.0, 2.0, 1.0]; // [[1, 2], [2, 1]]: eigenvalues 3 and −1
        assert_eq!(
            cholesky(&mut indefinite, 2),
            Err(NotPositiveDefinite { pivot: 1 })
        );
    }

    /// The column-by-column elimination the blocked one must equal.
    fn lu_by_columns(a: &mut [f64], m: usize) -> Vec<usize> {
        let mut piv = vec![0; m];
        for k in 0..m {
            let p = (k..m)
                .max_by(|&x, &y| a[x * m + k].abs().total_cmp(&a[y * m + k].abs()))
                .unwrap();
            piv[k] = p;
            for c in 0..m {
                a.swap(k * m + c, p * m + c);
            }
            for r in k + 1..m {
                let f = a[r * m + k] / a[k * m + k];
                a[r * m + k] = f;
                if f != 0.0 {
                    for c in k + 1..m {
                        a[r * m + c] -= f * a[k * m + c];
                    }
                }
            }
        }
        piv
    }

    /// The blocked LU is the column-by-column elimination to the bit: the
    /// same pivots and factors, on sizes below, at and across the panel
    /// width, with rows that pivoting must swap and zeros it must skip.
    #[test]
    fn the_blocked_lu_is_the_elimination_by_columns_to_the_bit() {
        for m in [5, 32, 33, 70, 129] {
            let mut state = 12345_u64;
            let a: Vec<f64> = (0..m * m)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let v = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    if state >> 60 == 0 { 0.0 } else { v }
                })
                .collect();
            let (mut blocked, mut columns) = (a.clone(), a);
            let pb = lu_factor(&mut blocked, m).unwrap_or_else(|_| panic!("m = {m}: singular"));
            let pc = lu_by_columns(&mut columns, m);
            assert_eq!(pb, pc, "m = {m}: pivots");
            assert!(
                pb.iter().enumerate().any(|(k, p)| *p != k),
                "m = {m}: no row swapped"
            );
            for (k, (x, y)) in blocked.iter().zip(&columns).enumerate() {
                assert_eq!(x.to_bits(), y.to_bits(), "m = {m}: entry {k}: {x} vs {y}");
            }
        }
    }

    /// A diagonally dominant system with a zero leading entry (so that it
    /// pivots) of n = 37 (the dot products' lanes and tails): LU with
    /// partial pivoting is backward stable and κ is below 3 here, so x is
    /// recovered to 1e-13.
    #[test]
    fn lu_solves_a_pivoting_system_through_its_lanes() {
        let m = 37;
        let mut a: Vec<f64> = (0..m * m)
            .map(|k| (((k * 7919) % 97) as f64 / 97.0 - 0.5) / m as f64)
            .collect();
        for i in 1..m {
            a[i * m + i] += 2.0;
        }
        a[0] = 0.0;
        a[1] = 2.0;
        a[m] = 2.0;
        let x: Vec<f64> = (0..m).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b: Vec<f64> = (0..m)
            .map(|i| (0..m).map(|j| a[i * m + j] * x[j]).sum())
            .collect();
        let mut lu = a.clone();
        let piv = lu_factor(&mut lu, m).unwrap();
        lu_solve(&lu, &piv, &mut b);
        for i in 0..m {
            assert!(
                (b[i] - x[i]).abs() < 1e-13,
                "{i}: {} against {}",
                b[i],
                x[i]
            );
        }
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
