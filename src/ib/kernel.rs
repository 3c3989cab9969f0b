//! Peskin's 4-point kernel, r = |z|/h:
//! δh(z) = (3 − 2r + √(1 + 4r − 4r²)) / (8h) for r ≤ 1,
//!         (5 − 2r − √(−7 + 12r − 4r²)) / (8h) for 1 ≤ r ≤ 2, 0 beyond
//! (docs/method.md §4), and its one-dimensional stencil.

/// Peskin's 4-point function φ(r) = h δh(r h), dimensionless, r in grid units.
#[inline]
pub fn phi(r: f64) -> f64 {
    let r = r.abs();
    if r <= 1.0 {
        (3.0 - 2.0 * r + (1.0 + 4.0 * r - 4.0 * r * r).sqrt()) / 8.0
    } else if r < 2.0 {
        (5.0 - 2.0 * r - (-7.0 + 12.0 * r - 4.0 * r * r).max(0.0).sqrt()) / 8.0
    } else {
        0.0
    }
}

/// The 4 grid indices a point touches along one direction and their weights
/// φ (dimensionless, summing to 1). An index is `None` where it lies beyond a wall.
#[inline]
pub fn stencil_1d(s: f64, cells: usize, periodic: bool) -> [(Option<usize>, f64); 4] {
    let base = s.floor() as i64 - 1;
    let mut out = [(None, 0.0); 4];
    for (k, o) in out.iter_mut().enumerate() {
        let i = base + k as i64;
        let w = phi(s - i as f64);
        let idx = if periodic {
            Some(i.rem_euclid(cells as i64) as usize)
        } else if (0..=cells as i64).contains(&i) {
            Some(i as usize)
        } else {
            None
        };
        *o = (idx, w);
    }
    out
}
