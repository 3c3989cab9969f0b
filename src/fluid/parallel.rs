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
