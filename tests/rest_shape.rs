//! Rest-shape generation (docs/method.md §3, Remark 3.2.1; docs/references.md §5).

use cellflow::components::Material;
use cellflow::membrane::{dimensions, generate_rest_shape};

const SEED: Material = Material {
    stretch_stiffness: 5e-8,
    bending_stiffness: 5e-10,
    area_stiffness: 1e-5,
};

#[test]
fn rest_shapes_meet_the_seed_accuracy() {
    println!("| s* | iterations | time [ms] | area error | perimeter error | residual |");
    for s in [0.481, 0.6, 0.7, 0.8, 0.9, 0.95] {
        let r = generate_rest_shape(76, 2.8e-6, s, &SEED);
        println!(
            "| {s} | {} | {:.1} | {:.2e} | {:.2e} | {:.1e} |",
            r.iterations,
            r.seconds * 1e3,
            r.area_error,
            r.perimeter_error,
            r.residual
        );
        assert!(
            r.residual < cellflow::membrane::REST_SHAPE_TOLERANCE,
            "s* = {s} did not converge"
        );
        // docs/method.md §3: area within 0.001 % of se
        assert!(
            r.area_error.abs() < 1e-5,
            "s* = {s}: area error {:e}",
            r.area_error
        );
        // The virial of an equilibrium vanishes: Σ r·F = 0. E_b is scale free
        // (angles only), so k_l Σ ε_i (1 + ε_i) + 2 k_s δ (1 + δ) = 0 with ε_i
        // the spring strains and δ the area error: the springs are compressed
        // by the area penalty's pressure, mean strain ≈ −2 (k_s/k_l) δ / N.
        let n = r.nodes.len();
        let strain_sum: f64 = (0..n)
            .map(|i| {
                let e =
                    ((r.nodes[(i + 1) % n] - r.nodes[i]).length() - r.rest_length) / r.rest_length;
                e * (1.0 + e)
            })
            .sum();
        let d = r.area_error;
        let ratio = SEED.area_stiffness / SEED.stretch_stiffness;
        let virial = strain_sum + 2.0 * ratio * d * (1.0 + d);
        // zero at an exact equilibrium; the minimiser stops at a residual
        // force of 1e-10 k_l/R0 (REST_SHAPE_TOLERANCE), which leaves the
        // virial a small fraction of its area term: 1e-4 of it asserted
        assert!(
            virial.abs() < 1e-4 * 2.0 * ratio * d.abs(),
            "s* = {s}: virial {virial:e}"
        );
        // docs/method.md §3: perimeter within 0.005 % of N l0. By the identity above the
        // exact minimum has perimeter error ≈ −5.26 δ, so the two seed figures
        // can only hold together while δ < 9.5e-6: true up to s* = 0.9; at
        // s* = 0.95 the minimum itself sits at δ = 9.6e-6, perimeter −5.04e-5
        // (a finding, reported in the issue, not a tolerance to loosen).
        if s <= 0.9 {
            assert!(
                r.perimeter_error.abs() < 5e-5,
                "s* = {s}: perimeter error {:e}",
                r.perimeter_error
            );
        } else {
            assert!(
                r.perimeter_error.abs() < 5.3e-5 && d < 9.7e-6,
                "s* = {s}: {:e} {d:e}",
                r.perimeter_error
            );
        }
    }
}

#[test]
fn rbc_rest_shape_is_biconcave() {
    let r = generate_rest_shape(76, 2.8e-6, 0.481, &SEED);
    let d = dimensions(&r.nodes, 0.0);
    println!(
        "s* = 0.481: length {:.4} um, rim {:.4} um, centre {:.4} um (reference 7.652, 1.982, 1.142)",
        d.length * 1e6,
        d.rim_thickness * 1e6,
        d.centre_thickness * 1e6
    );
    // docs/references.md §5: length 7.652 µm; the issue asks for 0.1 µm
    assert!((d.length - 7.65e-6).abs() < 0.1e-6, "length {:e}", d.length);
    // biconcave: a dimple at the centre (1.142 against 1.982 µm, 0.58 of
    // it, in the reference; a convex shape has the centre thickest)
    assert!(d.centre_thickness < 0.6 * d.rim_thickness);
}
