//! Bench setups shared by the bench files.
#![allow(dead_code)]

use cellflow::prelude::*;

/// A scenario text: a periodic box of side `side` µm holding `cells` cells of
/// 76 nodes on a square lattice, with `systems` and `default_systems`.
pub fn scenario(cells: usize, defaults: bool, systems: &str) -> String {
    let per_row = (cells as f64).sqrt().ceil().max(1.0) as usize;
    let side = 8.0 * per_row as f64;
    let bodies: Vec<String> = (0..cells)
        .map(|k| {
            let (i, j) = (k % per_row, k / per_row);
            format!(
                "Cell(material: \"rbc\", radius: 2.8, nodes: 76, swelling_ratio: 0.6, centre: ({}, {}), angle: {})",
                4.0 + 8.0 * i as f64,
                4.0 + 8.0 * j as f64,
                0.1 * k as f64
            )
        })
        .collect();
    format!(
        "Scenario(name: \"bench\", units: (base: Seed), domain: (size: ({side}, {side}), h: 0.25, periodic: (true, true)),
         fluid: FreeDraining(drag: 1.0), materials: {{\"rbc\": ()}}, bodies: [{}],
         default_systems: {defaults}, systems: [{systems}], time: (dt: 1e-7, max_steps: 1000000000),
         outputs: (csv: None), nan_check: false)",
        bodies.join(", ")
    )
}

pub fn simulation(text: &str) -> Simulation {
    let loaded =
        cellflow::scenario::load_str("bench.ron".as_ref(), text, &[], &Registry::builtin())
            .unwrap();
    Simulation::new(loaded).unwrap()
}

/// Criterion as every bench here runs: on the worker pool as `cellflow`
/// starts it, the bench's own thread among the workers
/// ([`cellflow::sim::start_workers`]; `RAYON_NUM_THREADS` sets their
/// count), so that a loop a bench starts is timed as a step's is.
pub fn criterion() -> criterion::Criterion {
    let _ = cellflow::sim::start_workers(0);
    criterion::Criterion::default()
}
