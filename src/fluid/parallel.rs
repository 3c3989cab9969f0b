//! How the fluid's loops are cut into rayon tasks. The cut depends only on
//! the sizes, never on the thread count, so every sum is taken in the same
//! order on any pool: results are bitwise identical for any thread count.

/// Elements per rayon task in element-wise loops: smaller tasks cost more
/// in scheduling than they save on a few cores.
pub const PAR_ELEMS: usize = 32768;

/// Rows per rayon task for rows of `row_len` elements.
pub fn rows_per_task(row_len: usize) -> usize {
    (PAR_ELEMS / 2 / row_len.max(1)).max(1)
}

/// The largest |v| over `v` (0 for none), in parallel: the largest |v|²
/// by tasks of `PAR_ELEMS` and its square root, which is the largest of
/// the square roots bit for bit (the square root is monotone and correctly
/// rounded, the maximum exact): the same for any thread count, and the
/// same as a sequential fold of `length()`.
pub fn max_speed(v: &[glam::DVec2]) -> f64 {
    use rayon::prelude::*;
    v.par_chunks(PAR_ELEMS)
        .map(|c| c.iter().fold(0.0_f64, |m, x| m.max(x.length_squared())))
        .reduce(|| 0.0, f64::max)
        .sqrt()
}
