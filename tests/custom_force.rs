//! A force system from outside the crate (examples/custom_force.rs) is
//! registered by name, built from the RON file that names it, and acts.

#[allow(dead_code)]
#[path = "../examples/custom_force.rs"]
mod custom_force;

use cellflow::prelude::*;
use std::path::Path;

#[test]
fn body_force_from_ron_drifts_the_cell_at_force_over_drag() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_force.ron");
    let mut sim =
        Simulation::from_file(&file, &["time.stop=1e-3".into()], &custom_force::registry())
            .unwrap();
    assert!(sim.pipeline.contains("BodyForce"));
    let mut c0 = DVec2::ZERO;
    sim.for_each_cell(|_, m| c0 = centroid(&m.positions));
    let steps = sim.setup.time.total_steps();
    sim.proceed(steps).unwrap();
    let mut c1 = DVec2::ZERO;
    sim.for_each_cell(|_, m| c1 = centroid(&m.positions));
    // per_node = 1e-7 N/µm = 0.1 N/m, drag 1 g/(cm s) = 0.1 Pa s: 1 m/s for 1 µs.
    // A circle feels no internal force, so the drift is exact up to round-off
    // of the positions (1e-5 m × 1e-15).
    let expected = DVec2::new(1.0 * sim.res.clock.time, 0.0);
    assert!(
        ((c1 - c0) - expected).length() < 1e-18,
        "moved {:?}, expected {expected:?}",
        c1 - c0
    );
}
