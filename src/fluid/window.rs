//! Grid fields carried along a moving window (docs/method.md §9): when the window
//! moves right by whole columns, each row drops its leftmost values and the
//! kept ones move left unchanged, bit for bit.

/// Drops the first `c` values of `row`, moves the others left and fills the
/// last `c` with `fill(k)`, k counted from the first new one.
pub fn shift_row<T: Copy>(row: &mut [T], c: usize, fill: impl Fn(usize) -> T) {
    let n = row.len();
    row.copy_within(c.., 0);
    for k in 0..c {
        row[n - c + k] = fill(k);
    }
}

/// The pressure part of `FluidGrid::shift_columns`, for any coarse field
/// (the solvers' pressure history too): each row of `p` (`nodes` coarse
/// nodes per direction) drops `strides` values on the left and continues
/// linearly on the right. An empty `p` stays empty.
pub fn shift_coarse_columns(p: &mut [f64], nodes: [usize; 2], strides: usize) {
    let [nx, ny] = nodes;
    if p.is_empty() || strides == 0 {
        return;
    }
    assert!(
        strides < nx && nx >= 2,
        "a shift of {strides} coarse columns on a grid {nx} wide"
    );
    for j in 0..ny {
        let row = &mut p[j * nx..(j + 1) * nx];
        let (a, b) = (row[nx - 2], row[nx - 1]);
        shift_row(row, strides, |k| b + (b - a) * (k + 1) as f64);
    }
}
